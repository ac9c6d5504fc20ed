"""Shared fixtures: the paper scene, the robots, and factories of problems built once (tests/support/problems).

Fixtures only: the helpers themselves live in tests/support, which modules import when they need one at
import time (a parametrize list, a module constant); nothing imports this file.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from app.paths import DEFAULT_SCENE
from app.planning.problem import Problem
from app.world.scene import Scene
from app.world.scene_file import load_scene
from tests.support import problems


@pytest.fixture(scope="session")
def paper_scene() -> Scene:
    return load_scene(DEFAULT_SCENE)


@pytest.fixture(scope="session")
def random_problem() -> Callable[..., Problem]:
    """`random_problem(seed, n_cubes=9, robot="arm4")`: a random paper-like scene's problem, built once."""
    return problems.random_problem


@pytest.fixture(scope="session")
def paper_problem() -> Callable[..., Problem]:
    """`paper_problem(robot="arm4")`: the problem of the robot's own standard cell, built once."""
    return problems.paper_problem


@pytest.fixture(params=problems.ROBOTS)
def robot_name(request: pytest.FixtureRequest) -> str:
    return request.param
