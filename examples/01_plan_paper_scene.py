"""Plan the paper's scene, write its robot program and verify it independently.

The same steps as `sortcell plan -o program.json` followed by `sortcell verify program.json`, through the
library: load a scene, build its problem tables, run a planner, simulate the order, compile the program,
write it, replay it with the independent verifier. Run from anywhere:
`.venv/bin/python examples/01_plan_paper_scene.py`.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from app.paths import DEFAULT_SCENE
from app.planning import run_planner
from app.planning.problem import Problem
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.programs.format import write_program_json
from app.verify import EXIT_VALID, verify_file
from app.world.scene_file import load_scene


def main() -> int:
    """Plan scenes/paper.json with the default GA, print the picks, write and verify the program."""
    scene = load_scene(DEFAULT_SCENE)
    problem = Problem(scene)
    result = run_planner(problem, "ga", seed=0)
    print(f"{scene.name}: value {result.value:g}, picks {', '.join(result.cube_ids(problem))}")

    program = compile_program(simulate(problem, list(result.order)), planner=result.record())
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "program.json"
        write_program_json(path, program)
        code, lines = verify_file(path)
    print(f"program: {len(program.instructions)} instructions; verify: {'valid' if code == EXIT_VALID else lines}")
    return 0 if code == EXIT_VALID else 1


if __name__ == "__main__":
    sys.exit(main())
