"""`sortcell line`: run the sorting line once, or ask it a designer's question (policies, added robots).

The engine (app.line.engine) validates a run's arguments itself; this front end refuses the same limits
(the engine's own constants) in the flags' words before the scene is read, and the combinations of
flags only a command line has (an output to stdout, a table with files, a feed with no end).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from app.cli.common import check_distinct, check_outputs, csv_list, seed
from app.errors import SortCellError
from app.paths import SCENES_DIR

LINE_SCENE = SCENES_DIR / "line.json"
LINE_MAX_BUDGET_MS = 60_000.0  # a replan budget past a minute is a typo, not a question


def check_run_flags(args: argparse.Namespace) -> None:
    """Refuse, in the flags' words and before any file is read, what the line cannot be asked."""
    from app.line.engine import check_run_limits

    several_out = args.compare_policies or args.compare_robots
    outputs = {"--json": args.json, "--plot": args.plot, "-o": args.output}
    for flag, target in outputs.items():
        if target == "-":
            raise SortCellError(f"{flag}: give a file name (line writes no file to stdout)")
        if target is not None and several_out:
            which = "--compare-policies" if args.compare_policies else "--compare-robots"
            raise SortCellError(
                f"{flag}: {which} prints a table; run one policy to write the report, plot or programs"
            )
    if args.compare_policies and args.compare_robots:
        raise SortCellError("--compare-policies and --compare-robots: ask one question at a time")
    check_run_limits(duration_s=args.duration, count=args.count, seed=args.seed)
    if not 0 < args.replan_budget_ms <= LINE_MAX_BUDGET_MS:
        raise SortCellError(
            f"--replan-budget-ms: must be more than 0 and at most {LINE_MAX_BUDGET_MS:,.0f} ms, "
            f"got {args.replan_budget_ms:g}"
        )


def cmd_line(args: argparse.Namespace) -> int:
    """Run the line: the feed until --duration or --count, then drain; report, plot and programs of the run."""
    from app.world.scene_file import load_scene

    check_run_flags(args)
    check_distinct({"--scene": args.scene}, {"--json": args.json, "--plot": args.plot, "-o": args.output})
    scene = load_scene(args.scene)
    if args.robots is not None:
        scene = scene.with_robots(csv_list(args.robots))
    several = len(scene.robots) > 1
    if args.output is not None:
        from app.io.files import check_output_folder, check_output_path

        if several:
            from app.line.cell_folder import MANIFEST_FILE, program_file

            names = [program_file(rid) for rid in scene.robot_ids] + [MANIFEST_FILE]
            check_output_folder(args.output, flag="-o", names=names)
            # the folder's files are outputs too: --json or --plot on one of them would be overwritten
            files = {f"-o ({n})": str(Path(args.output) / n) for n in names}
            check_distinct({"--scene": args.scene}, {"--json": args.json, "--plot": args.plot, **files})
        else:
            check_output_path(args.output, flag="-o")
    check_outputs(**{"--json": args.json, "--plot": args.plot})
    ends = "--duration" if args.duration is not None else "--count" if args.count is not None else None
    if scene.feed is None and ends is not None:
        raise SortCellError(
            f"{ends}: {args.scene} has no feed: its cubes are a batch, every one known at t = 0; "
            "run it without --duration and --count"
        )
    if scene.feed is not None and ends is None:
        raise SortCellError(f"{args.scene}: its feed never ends by itself: give --duration S or --count N")
    if (args.compare_policies or args.compare_robots) and not several:
        flag = "--compare-policies" if args.compare_policies else "--compare-robots"
        raise SortCellError(f"{flag}: {args.scene} has one robot: there is nothing to share")
    if args.policy is not None and not several and args.policy != "independent":
        raise SortCellError(f"--policy {args.policy}: {args.scene} has one robot (its planner sorts every cube)")
    if args.compare_policies:
        return line_comparison(args, scene, "policy")
    if args.compare_robots:
        return line_comparison(args, scene, "robots")
    return line_once(args, scene)


def run_with_progress(args: argparse.Namespace, scene, policy: str | None, label: str):
    """One line run of the flags' planner, seed, feed and motion, with a progress bar on a terminal."""
    from tqdm import tqdm

    from app.line.engine import run_line
    from app.planning.problem import ProblemSettings

    with tqdm(total=args.duration, desc=label, unit="sim s", disable=None, leave=False) as bar:

        def progress(decided: int, seen: int, t: float) -> None:
            if bar.total is not None and t > bar.total:
                bar.total = t  # the drain runs past the feed's end
            bar.update(t - bar.n)
            bar.set_postfix_str(f"{decided} of {seen} seen cubes decided", refresh=False)

        return run_line(
            scene,
            planner=args.planner,
            policy=policy,
            seed=args.seed,
            duration_s=args.duration,
            count=args.count,
            settings=ProblemSettings(motion=args.motion),
            on_progress=progress,
        )


def line_comparison(args: argparse.Namespace, scene, question: str) -> int:
    """The designer's questions on one stream: each policy's value, or the value each added robot brings."""
    from app.io.tables import columns
    from app.line.policy import POLICIES
    from app.line.report import line_report

    rows = []
    if question == "policy":
        runs = [(p, scene, p) for p in POLICIES]
    else:
        ids = scene.robot_ids
        runs = [("+".join(ids[: n + 1]), scene.with_robots(ids[: n + 1]), args.policy) for n in range(len(ids))]
    previous = None
    for label, sc, policy in runs:
        run = run_with_progress(args, sc, policy, label)
        report = line_report(run, scene=args.scene, budget_ms=args.replan_budget_ms)
        k, r = report["kpi"], report["replans"]
        added = "" if previous is None else f"{run.value - previous:+g}"
        previous = run.value
        rec = "n/a" if k["recovery"] is None else f"{k['recovery'] * 100:.1f}%"
        speed = run.sim_s / run.wall_s if run.wall_s > 0 else float("inf")
        row = [label, run.policy, f"{run.value:g}", added, str(k["sorted"]), str(k["fed"]), rec,
               "n/a" if k["picks_per_min"] is None else f"{k['picks_per_min']:.1f}",
               "n/a" if r["p99_ms"] is None else f"{r['p99_ms']:.1f}", f"{speed:.1f}x"]  # fmt: skip
        rows.append(row)
    what = "policies" if question == "policy" else "robots, upstream first"
    print(f"line {args.scene}: {what}; planner {args.planner}, one stream (seed {run.seed}), {fed(args)}")
    head = [
        "robots",
        "policy",
        "value",
        "added",
        "sorted",
        "fed",
        "recovery",
        "picks/min",
        "replan p99 ms",
        "sim/wall",
    ]
    if question == "policy":  # one row per policy: no robots column, nothing added
        head = [h for h in head if h not in ("robots", "added")]
        rows = [x[1:3] + x[4:] for x in rows]
    align = "l" * (len(head) - 8) + "r" * 8
    print("\n".join(columns(head, rows, align)))
    return 0


def fed(args: argparse.Namespace) -> str:
    """'20 s of feed' or '12 cubes of feed'."""
    return f"{args.duration:g} s of feed" if args.duration is not None else f"{args.count} cubes of feed"


def line_once(args: argparse.Namespace, scene) -> int:
    """One run: its summary, then the report, plot and program(s) the flags ask for."""
    from app.line.engine import line_program, line_programs
    from app.line.hindsight import hindsight as line_hindsight
    from app.line.report import line_report, plot_line, summary_table
    from app.programs.format import Program

    if args.output:
        from app.line.engine import check_program_fits

        check_program_fits(scene, seed=args.seed, duration_s=args.duration, count=args.count)
    run = run_with_progress(args, scene, args.policy, "line")
    several = len(run.robots) > 1
    hindsight = line_hindsight(run) if args.hindsight else None
    report = line_report(run, scene=args.scene, budget_ms=args.replan_budget_ms, hindsight=hindsight)
    programs: dict[str, Program] = {}
    if args.output:
        from app.programs.format import ProgramError, validate_program

        programs = line_programs(run) if several else {run.robots[0].id: line_program(run)}
        for rid, program in programs.items():
            try:  # refuse before anything is written a run too long for one program (the format's limits)
                validate_program(program.to_dict(), source=f"-o {args.output}" + (f" ({rid})" if several else ""))
            except ProgramError as exc:
                raise SortCellError(f"{exc} (the run cannot be written as sortcell.program/1)") from None
    print(summary_table(report))
    if args.json:
        from app.io.files import write_json_atomic

        write_json_atomic(args.json, report)
        print(f"wrote {args.json}")
    if args.plot:
        plot_line(args.plot, report, {m: mat.color for m, mat in scene.materials.items()})
        print(f"wrote {args.plot}")
    if programs and not several:
        from app.programs.format import write_program_json

        program = programs[run.robots[0].id]
        write_program_json(args.output, program)
        print(f"wrote {args.output}: {len(program.instructions)} instructions, {len(program.t)} samples")
    elif programs:
        return write_cell(args.output, run, programs)
    return 0


def write_cell(folder: str, run, programs) -> int:
    """Check the robots' programs against each other (claims, collisions, totals), then write the folder."""
    from app.io.files import write_folder_atomic
    from app.line.cell_folder import MANIFEST_FILE, CellCheckFailed, cell_folder_texts, program_file

    try:
        texts = cell_folder_texts(run, programs)
    except CellCheckFailed as exc:
        for line in exc.failures:
            print(f"sortcell: cell check failed: {line}", file=sys.stderr)
        print(f"sortcell: error: {folder}: not written: the robots' programs fail the cell check", file=sys.stderr)
        return 1
    write_folder_atomic(folder, texts, last=MANIFEST_FILE)
    for rid, p in programs.items():
        print(
            f"wrote {Path(folder) / program_file(rid)}: robot {rid}, {len(p.instructions)} instructions, "
            f"{len(p.t)} samples"
        )
    manifest = Path(folder) / MANIFEST_FILE
    print(f"wrote {manifest} (sortcell.cell/1): check it all with sortcell verify {manifest}")
    return 0


def line_arguments(p: argparse.ArgumentParser) -> None:
    from app.line.policy import POLICIES
    from app.planning import DEFAULT_PLANNER, PLANNER_NAMES
    from app.world.motion import MOTIONS

    p.add_argument("--scene", default=str(LINE_SCENE), help="a scene with a feed (default scenes/line.json)")
    ends = p.add_mutually_exclusive_group()
    ends.add_argument("--duration", type=float, default=None, help="feed for S s of simulated time (then drain)")
    ends.add_argument("--count", type=int, default=None, help="feed N cubes (then drain)")
    p.add_argument("--planner", default=DEFAULT_PLANNER, choices=PLANNER_NAMES)
    p.add_argument(
        "--seed", type=seed, default=None, help="the stream (default: the feed's seed); replan n uses seed + n"
    )
    p.add_argument("--motion", default=None, choices=MOTIONS, help="MoveJ profile (default: the robot's own)")
    p.add_argument(
        "--replan-budget-ms", type=float, default=50.0, help="wall time a replan should take; overruns are counted"
    )
    p.add_argument("--hindsight", action="store_true", help="also solve the run with every cube known at t = 0")
    p.add_argument("--json", default=None, help="write the report (sortcell.line-report/1)")
    p.add_argument("--plot", default=None, help="write the KPIs over time and recovery per material as PNG")
    p.add_argument(
        "-o", "--output", default=None,
        help="write the run's program (sortcell.program/1); several robots: a folder of one program per robot "
        "and cell.json (sortcell.cell/1)",
    )  # fmt: skip
    p.add_argument(
        "--policy", default=None, choices=POLICIES,
        help="how several robots share the stream (default coordinated; --planner is each robot's under "
        "independent and zones)",
    )  # fmt: skip
    p.add_argument("--robots", default=None, help="run only these robots of the scene (comma-separated ids)")
    p.add_argument(
        "--compare-policies", action="store_true", help="run every policy on the same stream and compare them"
    )
    p.add_argument(
        "--compare-robots", action="store_true",
        help="run the first 1, 2, ... robots on the same stream: the value each added robot brings",
    )  # fmt: skip
    p.set_defaults(func=cmd_line)
