"""Which of the planner's modules an import of the verifier loads, asked in a fresh interpreter."""

import ast
import subprocess
import sys

from app.paths import DATA_ROOT

# The planner and its model of the world: the verifier must load none of them (nor placo).
PLANNER_MODULES = (
    "placo",
    "app.planning",
    "app.planning.problem",
    "app.planning.schedule",
    "app.world",
    "app.world.collision",
    "app.world.frames",
    "app.world.kinematics",
    "app.world.robot",
    "app.world.scene",
    "app.world.timing",
    "app.line",
    "app.line.engine",
    "app.experiments",
    "app.ui",
    "app.cli",
)


def planner_modules_loaded_by(*modules: str) -> list[str]:
    """The PLANNER_MODULES in sys.modules after a fresh Python imports `modules`."""
    code = f"import sys, {', '.join(modules)}; print([m for m in {PLANNER_MODULES!r} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=DATA_ROOT)
    return ast.literal_eval(out.stdout.strip())
