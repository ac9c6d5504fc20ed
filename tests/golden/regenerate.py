"""Rebuild the golden programs: `python tests/golden/regenerate.py`.

One golden per robot cell (scenes/paper.json for arm4, scenes/scara.json, scenes/gantry.json): the
program of the scene picked in arrival order (the most downstream cube first) by the "sequential"
planner record, with `planner.plan_time_s` left out (it is a wall-clock time) and
the trajectory kept every DECIMATION-th sample so that the file stays small. The test builds the same
view of a fresh program and compares the two with tolerances.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np

from app.io.files import write_atomic
from app.paths import DEFAULT_SCENE, SCENES_DIR
from app.planning.problem import Problem
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.programs.format import dumps_program
from app.world.scene import Scene
from app.world.scene_file import load_scene

GOLDEN = Path(__file__).with_name("paper_sequential.program.json")
# scene file -> golden file, one per robot cell (the paper's first: the other tests know it as GOLDEN)
GOLDENS = {
    DEFAULT_SCENE: GOLDEN,
    SCENES_DIR / "scara.json": GOLDEN.with_name("scara_sequential.program.json"),
    SCENES_DIR / "gantry.json": GOLDEN.with_name("gantry_sequential.program.json"),
}
DECIMATION = 20  # keep every 20th trajectory sample (every 0.2 s at dt = 0.01 s)
PLANNER = {"name": "sequential", "seed": None, "params": {}, "plan_time_s": 0.0}


def arrival_order(scene: Scene) -> list[str]:
    """Cube ids by decreasing distance along the belt (the order in which they reach the arm), from the
    scene file's numbers rather than the planner's own statement of the rule."""
    belt = scene.data["conveyor"]
    start, direction = np.array(belt["start_xyz"], dtype=float), np.array(belt["direction"], dtype=float)
    direction /= np.linalg.norm(direction)
    along = {c["id"]: float((np.array(c["xyz"], dtype=float) - start) @ direction) for c in scene.data["cubes"]}
    return sorted(along, key=lambda cid: -along[cid])


def paper_program_dict(problem: Problem | None = None, scene_path: Path = DEFAULT_SCENE) -> dict[str, Any]:
    """The full program of the paper scene (or another cell's) in arrival order, as plain JSON."""
    problem = problem if problem is not None else Problem(load_scene(scene_path))
    sim = simulate(problem, arrival_order(problem.scene))
    return compile_program(sim, planner=PLANNER).to_dict()


def golden_view(program: dict[str, Any]) -> dict[str, Any]:
    """What the golden file holds: the program without plan_time_s, its trajectory decimated."""
    view = copy.deepcopy(program)
    del view["planner"]["plan_time_s"]
    traj = view["trajectory"]
    traj["decimation"] = DECIMATION
    traj["t"] = traj["t"][::DECIMATION]
    traj["q"] = traj["q"][::DECIMATION]
    return view


def main() -> None:
    """Write every golden of GOLDENS."""
    for scene_path, golden in GOLDENS.items():
        text = dumps_program(golden_view(paper_program_dict(scene_path=scene_path))) + "\n"
        write_atomic(golden, lambda f, text=text: f.write(text))
        print(f"wrote {golden}")


if __name__ == "__main__":
    main()
