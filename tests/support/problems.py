"""Problems the tests share: the robots' standard cells and random paper-like scenes, each built once.

Building a problem's tables (IK over the belt for every cube and bin) dominates many tests, so the
problems are cached per process; under mutation testing a mutant of the tables gets problems of its own.
"""

from __future__ import annotations

import functools
import os

from app.planning.problem import Problem
from app.world.random_scene import cell_for, random_scene_dict
from app.world.scene_file import load_scene, scene_from_dict

ROBOTS = ("arm4", "scara4", "gantry4")


def _table_mutant() -> str:
    """Under mutation testing (mutmut), the mutant being tried if it is in the problem tables' code, else "".

    Workers fork from a process that already built problems with the unmutated code: a problem cached
    then would hide a mutant of the tables, so each such mutant gets problems of its own. Planner
    mutants share the cache, which is what makes a run of the planners' mutants fast.
    """
    mutant = os.environ.get("MUTANT_UNDER_TEST", "")
    return mutant if mutant.startswith("app.planning.problem.") else ""


def random_problem(seed: int, n_cubes: int = 9, robot: str = "arm4") -> Problem:
    """The problem of a random paper-like scene, built once per (seed, cubes, robot)."""
    return _random_problem(seed, n_cubes, robot, _table_mutant())


@functools.cache
def _random_problem(seed: int, n_cubes: int, robot: str, mutant: str) -> Problem:
    data = random_scene_dict(seed=seed, n_cubes=n_cubes, robot=robot)
    return Problem(scene_from_dict(data, source=data["name"]))


def paper_problem(robot: str = "arm4") -> Problem:
    """The problem of the robot's own standard cell (scenes/paper.json for arm4), built once."""
    return _paper_problem(robot, _table_mutant())


@functools.cache
def _paper_problem(robot: str, mutant: str) -> Problem:
    return Problem(load_scene(cell_for(robot)))
