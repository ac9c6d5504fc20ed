"""The experiments' commands: `compare` (the paper's experiment), `sweep` (line designs) and `robots`."""

from __future__ import annotations

import argparse
import signal
import sys
from typing import TYPE_CHECKING

from app.cli.common import (
    Interrupt,
    check_distinct,
    check_outputs,
    check_robot,
    csv_list,
    one_robot,
    seed,
    sigterm_as_ctrl_c,
)

if TYPE_CHECKING:
    from app.experiments.sweep import SweepOutcome, SweepSpec

# The sweep's options by their library keywords, as this command line's flags name them.


def cmd_compare(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from app.experiments.compare import run_comparison, summarise
    from app.experiments.report import choices_table, comparison_dict, plot_comparison, refusal_note, summary_table
    from app.planning import PLANNER_NAMES, PlannerError
    from app.planning.problem import ProblemSettings
    from app.world.random_scene import random_scene_dict
    from app.world.scene_file import load_scene, scene_from_dict

    check_outputs(**{"--plot": args.plot, "--json": args.json}, reads={"--scenes": args.scenes})
    check_robot(args.robot)
    planners = csv_list(args.planners) if args.planners else list(PLANNER_NAMES)
    for p in planners:  # before any scene is read: run_comparison would find out after the first planners ran
        if p not in PLANNER_NAMES:
            raise PlannerError(f"--planners: unknown planner {p!r} (known: {', '.join(PLANNER_NAMES)})")
    if args.scenes:
        scenes = [load_scene(f) for f in args.scenes]
        for f, sc in zip(args.scenes, scenes, strict=True):
            one_robot(sc, f)
        if args.robot:
            scenes = [s.with_robot(args.robot) for s in scenes]
    else:
        if not 1 <= args.sets <= 100_000:
            raise PlannerError(f"--sets must be from 1 to 100000, got {args.sets}")
        scenes = []
        for n in range(args.sets):
            data = random_scene_dict(seed=args.seed + n, n_cubes=args.cubes, robot=args.robot)
            scenes.append(scene_from_dict(data, source=data["name"]))
    settings = ProblemSettings(motion=args.motion)
    with tqdm(total=len(scenes), desc="compare", unit="scene", disable=None, leave=False) as bar:
        results = run_comparison(
            scenes, planners, seed=args.seed, settings=settings, on_scene=lambda _n: bar.update()
        )
    rows = summarise(results, planners)
    if len(results) <= 10:
        for p in planners:
            print(choices_table(results, p))
            print()
    else:
        print(f"({len(results)} sets: per-set tables omitted, see --json)")
    print(summary_table(rows))
    note = refusal_note(results)
    if note:
        print(note)
    if args.plot:
        plot_comparison(args.plot, results, rows)
        print(f"wrote {args.plot}")
    if args.json:
        from app.io.files import write_json_atomic

        write_json_atomic(args.json, comparison_dict(results, rows, seed=None if args.scenes else args.seed))
        print(f"wrote {args.json}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """A sweep of line designs (app.experiments.sweep): every combination of the spec's grid and seed."""
    from tqdm import tqdm

    from app.experiments import sweep

    outputs = {"--json": args.json, "--csv": args.csv, "--plot": args.plot}
    check_outputs(**outputs, reads={"--spec": args.spec})
    options = sweep.SweepOptions(
        engine=args.engine, workers=args.workers, address=args.address, max_rows=args.max_rows
    )
    spec = sweep.load_spec(args.spec)
    check_distinct({"--spec": args.spec, "the scene of --spec": str(spec.scene_path)}, outputs)
    sweep.check_rows(spec, options.max_rows)
    plot_kpi, plot_axis = args.plot_kpi, args.plot_axis or sweep.plot_axis_default(spec)
    sweep.check_plot(spec, plot_kpi, plot_axis)
    with (
        sigterm_as_ctrl_c() as stop_signal,  # timeout, CI and systemd stop with SIGTERM: the pool must end too
        tqdm(total=spec.n_rows, desc="sweep", unit="row", disable=None, leave=False) as bar,
    ):
        try:
            outcome = sweep.run_sweep(
                spec, options, json_path=args.json, on_row=lambda n, _: bar.update(n - bar.n)
            )
        except sweep.SweepInterrupted as stop:
            bar.close()
            print(interrupted_line(stop.outcome, spec, args.json, stop_signal), file=sys.stderr)
            return stop_signal.exit_code
    results = outcome.results
    print(f"sweep {args.spec}: {sweep.describe(spec)}, engine {args.engine}{resumed(outcome, args.json)}")
    print(sweep.summary_table(results))
    failed = sweep.failed_rows(results)
    for line in failed:
        print(f"failed: {line}")
    if args.json:
        print(f"wrote {args.json}")
    if args.csv:
        sweep.write_csv(args.csv, results)
        print(f"wrote {args.csv}")
    if args.plot:
        sweep.plot_sweep(args.plot, results, kpi=plot_kpi, axis=plot_axis)
        print(f"wrote {args.plot}")
    return 1 if failed else 0


def interrupted_line(outcome: SweepOutcome, spec: SweepSpec, json_path: str | None, stop: Interrupt) -> str:
    """One line for an interrupted sweep: by what, the rows not done (the first ten), and the file kept."""
    left = outcome.not_done
    shown = [", ".join(f"{k}={v}" for k, v in r["params"].items()) + f", seed {r['seed']}" for r in left]
    more = f" ... and {len(shown) - 10} more" if len(shown) > 10 else ""
    by = "" if stop.signum == signal.SIGINT else f" by {stop.name}"
    wrote = f"; wrote {json_path}: the {spec.n_rows - len(left)} rows done, rerun to finish" if json_path else ""
    return f"sortcell: interrupted{by}: {len(left)} rows not done: {'; '.join(shown[:10])}{more}{wrote}"


def resumed(outcome: SweepOutcome, json_path: str | None) -> str:
    """'; 6 kept from r.json, 2 run', and why rows of the file were run again (its inputs changed, or
    malformed rows: the first one's fault), or '' when nothing was resumed."""
    if outcome.stale:
        return f"; none kept from {json_path}: {outcome.stale}, so every row ran again"
    text = f"; {outcome.kept} kept from {json_path}, {outcome.ran} run" if outcome.kept else ""
    if outcome.malformed:
        n = len(outcome.malformed)
        text += f"; {n} malformed row{'s' if n > 1 else ''} of {json_path} ran again ({outcome.malformed[0]})"
    return text


def cmd_robots(args: argparse.Namespace) -> int:
    from app.experiments.catalog import catalog, robots_table

    rows = catalog()
    if args.json:
        import json

        print(json.dumps({"robots": [r.to_dict() for r in rows]}, indent=2))
    else:
        print(robots_table(rows))
    return 0


def compare_arguments(p: argparse.ArgumentParser) -> None:
    from app.world.motion import MOTIONS

    p.add_argument("--sets", type=int, default=5, help="number of random paper-like scenes")
    p.add_argument("--seed", type=seed, default=0, help="seed of the first scene (then seed+1, ...)")
    p.add_argument("--cubes", type=int, default=9)
    p.add_argument("--robot", default=None)
    p.add_argument("--scenes", nargs="+", default=None, help="scene files instead of random scenes")
    p.add_argument(
        "--planners",
        default=None,
        help="comma-separated (default: all); exact runs as the yardstick wherever it can answer",
    )
    p.add_argument("--plot", default=None, help="write the paper's Fig. 2 as PNG")
    p.add_argument("--json", default=None, help="write every number per scene and planner")
    p.add_argument("--motion", default=None, choices=MOTIONS, help="MoveJ profile (default: the robot's own)")
    p.set_defaults(func=cmd_compare)


def sweep_arguments(p: argparse.ArgumentParser) -> None:
    from app.experiments.sweep import DEFAULT_PLOT_KPI, ENGINES, MAX_ROWS

    p.add_argument("--spec", required=True, help="the sweep (sortcell.sweep/1 JSON)")
    p.add_argument("--engine", default="local", choices=ENGINES, help="a local process pool, or Ray")
    p.add_argument(
        "--address", default=None, help="Ray cluster to join (auto: the running one); none: a local Ray"
    )
    p.add_argument(
        "--workers", type=int, default=None, help="processes (local) or CPUs (a local Ray); default: cores"
    )
    p.add_argument("--json", default=None, help="results (sortcell.sweep-results/1); an existing file is resumed")
    p.add_argument("--csv", default=None, help="one line per row: params, seed, KPIs")
    p.add_argument("--plot", default=None, help="a KPI against an axis as PNG, 95 %% intervals over the seeds")
    p.add_argument("--plot-kpi", default=DEFAULT_PLOT_KPI, help=f"the KPI plotted (default {DEFAULT_PLOT_KPI})")
    p.add_argument("--plot-axis", default=None, help="the grid key along x (default: the first numeric one)")
    p.add_argument(
        "--max-rows", type=int, default=MAX_ROWS, help=f"refuse a sweep of more rows (default {MAX_ROWS})"
    )
    p.set_defaults(func=cmd_sweep)


def robots_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=cmd_robots)
