"""Many runs: the paper's planner comparison, the robot catalogue and sweeps of line designs.

It builds on the line and the planners and is used by the front ends. Names load when first used, so
importing a submodule (the command line's `sweep --help`) does not load the planners and the catalogue.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.io.lazy import lazy_exports

if TYPE_CHECKING:
    from app.experiments.catalog import RobotFigures as RobotFigures
    from app.experiments.catalog import StandardCycle as StandardCycle
    from app.experiments.catalog import robot_figures as robot_figures
    from app.experiments.catalog import robots_table as robots_table
    from app.experiments.compare import PlannerSummary as PlannerSummary
    from app.experiments.compare import SceneResult as SceneResult
    from app.experiments.compare import run_comparison as run_comparison
    from app.experiments.compare import summarise as summarise
    from app.experiments.report import comparison_dict as comparison_dict
    from app.experiments.report import plan_table as plan_table
    from app.experiments.report import plot_comparison as plot_comparison
    from app.experiments.report import schedule_table as schedule_table
    from app.experiments.sweep import SweepOptions as SweepOptions
    from app.experiments.sweep import SweepSpec as SweepSpec
    from app.experiments.sweep import load_spec as load_spec
    from app.experiments.sweep import run_sweep as run_sweep

_WHERE = {
    "RobotFigures": "catalog",
    "StandardCycle": "catalog",
    "robot_figures": "catalog",
    "robots_table": "catalog",
    "PlannerSummary": "compare",
    "SceneResult": "compare",
    "run_comparison": "compare",
    "summarise": "compare",
    "comparison_dict": "report",
    "plan_table": "report",
    "plot_comparison": "report",
    "schedule_table": "report",
    "SweepOptions": "sweep",
    "SweepSpec": "sweep",
    "load_spec": "sweep",
    "run_sweep": "sweep",
}
__getattr__, __all__ = lazy_exports("app.experiments", _WHERE)
