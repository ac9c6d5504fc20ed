"""Run the sorting line on a stream of 30 cubes and print its KPIs beside the hindsight bound.

The same engine and report as `sortcell line --count 30 --hindsight`, through the library: a seeded stream
on scenes/line.json, one robot replanning as the belt runs, then the clairvoyant optimum of the same
cubes. Run from anywhere: `.venv/bin/python examples/02_line_run.py`.
"""

from __future__ import annotations

import sys

from app.line.engine import run_line
from app.line.hindsight import hindsight
from app.line.report import line_report
from app.paths import SCENES_DIR
from app.world.scene_file import load_scene


def main() -> int:
    """Feed 30 cubes of scenes/line.json with the default planner; print value, recovery and the bound."""
    scene_path = SCENES_DIR / "line.json"
    run = run_line(load_scene(scene_path), count=30)
    bound = hindsight(run)
    report = line_report(run, scene=str(scene_path), hindsight=bound)
    kpi = report["kpi"]
    print(f"fed {kpi['fed']}, sorted {kpi['sorted']}, value {kpi['value']:g} of {kpi['fed_value']:g}")
    print(f"recovery {kpi['recovery']:.3f}, {kpi['picks_per_min']:.2f} picks/min over {run.sim_s:.1f} s")
    if bound.value is not None:
        print(f"hindsight optimum {bound.value:g}: online / optimum {report['hindsight']['ratio']:.3f}")
    else:
        print(f"no hindsight bound: {bound.refused}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
