"""The `sortcell` command line: every subcommand is a thin shell around library functions.

Bad input prints one line, `sortcell: error: ...`, and exits 2; a traceback is a bug. Flags are checked
(output paths, robot names) before any planning, so a mistake costs no time and writes nothing.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from app.errors import SortCellError
from app.paths import DEFAULT_SCENE, SCENES_DIR

EXIT_BAD_INPUT = 2
LINE_SCENE = SCENES_DIR / "line.json"

DESCRIPTION = """\
Plan which cubes a robot beside a moving conveyor should pick, and in what order, to sort the most
value before they ride out of reach. Simulate a pick order, export the plan as a robot program (JSON)
and joint trajectory (CSV), verify a program by an independent replay, compare the planners on many
scenes (the paper's experiment), or plan in the browser.

start here:  sortcell serve                      the browser planner on http://127.0.0.1:8080
             sortcell plan -o program.json       plan scenes/paper.json and write the robot program
"""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage mistake in one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def _check_robot(robot: str | None) -> None:
    """Blame an unknown --robot on the flag, before the scene file is read."""
    if robot is None:
        return
    from app.errors import RobotError
    from app.world.robot import resolve_robot_dir

    try:  # a folder of robots/, or the user's own robot folder relative to the working directory
        resolve_robot_dir(robot)
    except RobotError as exc:
        raise SortCellError(f"--robot: {exc}") from None


def _check_outputs(**flags: str | None) -> None:
    """Refuse before any work an output that is a folder or lies in a missing folder, naming the flag."""
    from app.io.files import check_output_path

    for flag, target in flags.items():
        if target is not None and target != "-":
            check_output_path(target, flag=flag)


def _load(scene_path: str, robot: str | None):
    from app.world.scene import load_scene

    _check_robot(robot)
    scene = load_scene(scene_path)
    _one_robot(scene, scene_path)
    return scene.with_robot(robot) if robot else scene


def _one_robot(scene, scene_path: str) -> None:
    if len(scene.robots) > 1:
        raise SortCellError(
            f"{scene_path}: holds {len(scene.robots)} robots ({', '.join(scene.robot_ids)}): a several-robot "
            "cell runs as a line (sortcell line --scene ...)"
        )


def cmd_scene(args: argparse.Namespace) -> int:
    from app.io.files import write_json_atomic
    from app.world.scene import random_scene_dict

    _check_outputs(**{"-o": args.output})
    _check_robot(args.robot)
    data = random_scene_dict(seed=args.seed, n_cubes=args.cubes, robot=args.robot)
    if args.output == "-":
        import json

        print(json.dumps(data, indent=2))
    else:
        write_json_atomic(args.output, data)
        print(f"wrote {args.output}: {len(data['cubes'])} cubes, robot {data['robot']['model']}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from app.experiments.report import schedule_table
    from app.planning.problem import Problem, ProblemSettings
    from app.planning.schedule import simulate

    if args.order is not None and not _csv_list(args.order):
        raise SortCellError(f"--order: no cube ids in {args.order!r} (give ids such as c3,c1,c7)")
    scene = _load(args.scene, args.robot)
    problem = Problem(scene, settings=ProblemSettings(motion=args.motion))
    if args.order is not None:
        order = _csv_list(args.order)
        for c in order:
            scene.cube_index(c)  # unknown ids are bad input, not skips
    else:  # arrival order: the most downstream cube first
        order = sorted(
            (c.id for c in scene.cubes),
            key=lambda cid: -scene.conveyor.along(scene.cubes[scene.cube_index(cid)].xyz),
        )
    sim = simulate(problem, order)
    print(schedule_table(sim, order))
    return 0


def _seed(text: str) -> int:
    """argparse type: a whole number, 0 or more."""
    value = int(text)
    if value < 0:
        raise ValueError(text)
    return value


_seed.__name__ = "seed (a whole number, 0 or more)"  # what argparse names in its one-line error


def _csv_list(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


def cmd_plan(args: argparse.Namespace) -> int:
    from app.experiments.report import plan_table
    from app.planning import run_planner
    from app.planning.problem import Problem, ProblemSettings

    _check_outputs(**{"-o": args.output, "--csv": args.csv})
    scene = _load(args.scene, args.robot)
    problem = Problem(scene, settings=ProblemSettings(motion=args.motion))
    result = run_planner(
        problem,
        args.planner,
        seed=args.seed,
        population=args.population,
        generations=args.generations,
        mutation_rate=args.mutation_rate,
        crossover_rate=args.crossover_rate,
    )
    print(plan_table(problem, result))
    if args.output or args.csv:
        from app.planning.schedule import simulate
        from app.programs.format import compile_program, write_program_json, write_trajectory_csv

        sim = simulate(problem, list(result.order))
        program = compile_program(sim, planner=result.record())
        if args.output:
            write_program_json(args.output, program)
            print(f"wrote {args.output}: {len(program.instructions)} instructions, {len(program.t)} samples")
        if args.csv:
            write_trajectory_csv(args.csv, program)
            print(f"wrote {args.csv}")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from app.verify.program import EXIT_MALFORMED, EXIT_VALID, verify_file

    code, lines = verify_file(args.program, scene=args.scene)
    if code == EXIT_MALFORMED:
        print(f"sortcell: error: {lines[0]}", file=sys.stderr)
    else:
        for line in lines:
            print(line)
        if code == EXIT_VALID:
            print(f"{args.program}: valid")
    return code


def cmd_compare(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from app.experiments.compare import run_comparison, summarise
    from app.experiments.report import choices_table, comparison_dict, plot_comparison, refusal_note, summary_table
    from app.planning import PLANNER_NAMES, PlannerError
    from app.planning.problem import ProblemSettings
    from app.world.scene import load_scene, random_scene_dict, scene_from_dict

    _check_outputs(**{"--plot": args.plot, "--json": args.json})
    _check_robot(args.robot)
    planners = _csv_list(args.planners) if args.planners else list(PLANNER_NAMES)
    for p in planners:
        if p not in PLANNER_NAMES:
            raise PlannerError(f"--planners: unknown planner {p!r} (known: {', '.join(PLANNER_NAMES)})")
    if args.scenes:
        scenes = [load_scene(f) for f in args.scenes]
        for f, sc in zip(args.scenes, scenes, strict=True):
            _one_robot(sc, f)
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


LINE_MAX_BUDGET_MS = 60_000.0  # a replan budget past a minute is a typo, not a question


def cmd_line(args: argparse.Namespace) -> int:
    """Run the line: the feed until --duration or --count, then drain; report, plot and programs of the run."""
    from app.line.engine import MAX_COUNT, MAX_DURATION_S, SEED_MODULUS
    from app.world.scene import load_scene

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
    if args.duration is not None and not 0 < args.duration <= MAX_DURATION_S:
        raise SortCellError(
            f"--duration: must be more than 0 and at most {MAX_DURATION_S:,.0f} s, got {args.duration:g}"
        )
    if args.count is not None and not 1 <= args.count <= MAX_COUNT:
        raise SortCellError(f"--count: must be from 1 to {MAX_COUNT:,} cubes, got {args.count}")
    if not 0 < args.replan_budget_ms <= LINE_MAX_BUDGET_MS:
        raise SortCellError(
            f"--replan-budget-ms: must be more than 0 and at most {LINE_MAX_BUDGET_MS:,.0f} ms, "
            f"got {args.replan_budget_ms:g}"
        )
    if args.seed is not None and args.seed >= SEED_MODULUS:
        raise SortCellError(f"--seed: must be at most 2^63 - 1, got {args.seed}")
    scene = load_scene(args.scene)
    if args.robots is not None:
        scene = scene.with_robots(_csv_list(args.robots))
    several = len(scene.robots) > 1
    if args.output is not None:
        from app.io.files import check_output_folder, check_output_path

        if several:
            check_output_folder(args.output, flag="-o")
        else:
            check_output_path(args.output, flag="-o")
    _check_outputs(**{"--json": args.json, "--plot": args.plot})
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
        return _line_comparison(args, scene, "policy")
    if args.compare_robots:
        return _line_comparison(args, scene, "robots")
    return _line_once(args, scene)


def _run_line(args: argparse.Namespace, scene, policy: str | None, label: str):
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


def _line_comparison(args: argparse.Namespace, scene, question: str) -> int:
    """The designer's questions on one stream: each policy's value, or the value each added robot brings."""
    from app.experiments.report import columns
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
        run = _run_line(args, sc, policy, label)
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
    print(f"line {args.scene}: {what}; planner {args.planner}, one stream (seed {run.seed}), {_fed(args)}")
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


def _fed(args: argparse.Namespace) -> str:
    return f"{args.duration:g} s of feed" if args.duration is not None else f"{args.count} cubes of feed"


def _line_once(args: argparse.Namespace, scene) -> int:
    from app.line.engine import line_program, line_programs
    from app.line.hindsight import hindsight as line_hindsight
    from app.line.report import line_report, plot_line, summary_table
    from app.programs.format import Program

    run = _run_line(args, scene, args.policy, "line")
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
        return _write_cell(args.output, run, programs)
    return 0


def _write_cell(folder: str, run, programs) -> int:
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


def cmd_sweep(args: argparse.Namespace) -> int:
    """A sweep of line designs (app.experiments.sweep): every combination of the spec's grid and seed, on a pool or Ray."""
    from tqdm import tqdm

    from app.experiments import sweep

    _check_outputs(**{"--json": args.json, "--csv": args.csv, "--plot": args.plot})
    options = sweep.SweepOptions(
        engine=args.engine, workers=args.workers, address=args.address, max_rows=args.max_rows
    )
    spec = sweep.load_spec(args.spec)
    sweep.check_rows(spec, options.max_rows)
    plot_kpi, plot_axis = args.plot_kpi, args.plot_axis or sweep.plot_axis_default(spec)
    sweep.check_plot(spec, plot_kpi, plot_axis)
    with tqdm(total=spec.n_rows, desc="sweep", unit="row", disable=None, leave=False) as bar:
        try:
            outcome = sweep.run_sweep(
                spec, options, json_path=args.json, on_row=lambda n, _: bar.update(n - bar.n)
            )
        except sweep.SweepInterrupted as stop:
            bar.close()
            left = stop.outcome.not_done
            shown = [", ".join(f"{k}={v}" for k, v in r["params"].items()) + f", seed {r['seed']}" for r in left]
            more = f" ... and {len(shown) - 10} more" if len(shown) > 10 else ""
            print(
                f"sortcell: interrupted: {len(left)} rows not done: {'; '.join(shown[:10])}{more}", file=sys.stderr
            )
            if args.json:
                print(
                    f"wrote {args.json}: the {spec.n_rows - len(left)} rows done; rerun to finish", file=sys.stderr
                )
            return 130
    results = outcome.results
    kept = f"; {outcome.kept} kept from {args.json}, {outcome.ran} run" if outcome.kept else ""
    print(f"sweep {args.spec}: {sweep.describe(spec)}, engine {args.engine}{kept}")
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


def cmd_serve(args: argparse.Namespace) -> int:
    from app.ui import serve

    if not 0 <= args.port <= 65535:
        raise SortCellError(f"--port must be from 0 to 65535, got {args.port}")
    import socket

    try:  # viser retries other ports in silence when it cannot bind: find out first, and say so
        with socket.create_server((args.host, args.port)):
            pass
    except OSError as exc:
        raise SortCellError(
            f"--host {args.host} --port {args.port}: cannot listen there: {exc.strerror or exc}"
        ) from None
    serve(host=args.host, port=args.port, scene_path=args.scene, open_browser=args.open)
    return 0


def cmd_robots(args: argparse.Namespace) -> int:
    from app.experiments.catalog import catalog, robots_table

    rows = catalog()
    if args.json:
        import json

        print(json.dumps({"robots": [r.to_dict() for r in rows]}, indent=2))
    else:
        print(robots_table(rows))
    return 0


def build_parser() -> argparse.ArgumentParser:
    from app.experiments.sweep import DEFAULT_PLOT_KPI, ENGINES, MAX_ROWS
    from app.line.policy import POLICIES
    from app.planning import DEFAULT_PLANNER, PLANNER_NAMES
    from app.world.motion import MOTIONS

    parser = _Parser(
        prog="sortcell", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("serve", help="start the browser planner (http://127.0.0.1:8080)")
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1: this machine only; any other address warns that the "
        "planner is then reachable from the network with no authentication)",
    )
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 picks a free one)")
    p.add_argument("--scene", default=str(DEFAULT_SCENE), help="scene every new tab starts with")
    p.add_argument("--open", action="store_true", help="open a browser on the page")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("scene", help="write a random paper-like scene")
    p.add_argument("--seed", type=_seed, required=True)
    p.add_argument("--cubes", type=int, default=9)
    p.add_argument("--robot", default=None, help="robot model (default: the template's, arm4)")
    p.add_argument("-o", "--output", required=True, help="output file, or - for stdout")
    p.set_defaults(func=cmd_scene)

    p = sub.add_parser("simulate", help="simulate a pick order and print its schedule")
    p.add_argument("--scene", default=str(DEFAULT_SCENE))
    p.add_argument("--order", default=None, help="comma-separated cube ids (default: arrival order)")
    p.add_argument("--robot", default=None, help="override the scene's robot model")
    p.add_argument("--motion", default=None, choices=MOTIONS, help="MoveJ profile (default: the robot's own)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("plan", help="plan a scene and print the chosen picks")
    p.add_argument("--scene", default=str(DEFAULT_SCENE))
    p.add_argument("--planner", default=DEFAULT_PLANNER, choices=PLANNER_NAMES)
    p.add_argument("--seed", type=_seed, default=0)
    p.add_argument("--robot", default=None, help="override the scene's robot model")
    p.add_argument("--population", type=int, default=None, help="GA population size")
    p.add_argument("--generations", type=int, default=None, help="GA generations")
    p.add_argument("--mutation-rate", type=float, default=None, help="GA mutation probability (0..1)")
    p.add_argument("--crossover-rate", type=float, default=None, help="GA crossover probability (0..1)")
    p.add_argument("-o", "--output", default=None, help="write the robot program (sortcell.program/1 JSON)")
    p.add_argument("--csv", default=None, help="write the joint trajectory as CSV")
    p.add_argument("--motion", default=None, choices=MOTIONS, help="MoveJ profile (default: the robot's own)")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("verify", help="replay a robot program (or a cell's programs) independently and check it")
    p.add_argument("program", help="a sortcell.program/1 JSON file, or a cell manifest (sortcell.cell/1)")
    p.add_argument("--scene", default=None, help="the real scene file: the program's cell must match it")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("compare", help="the paper's experiment: every planner on many scenes, against the optimum")
    p.add_argument("--sets", type=int, default=5, help="number of random paper-like scenes")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the first scene (then seed+1, ...)")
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

    p = sub.add_parser(
        "line", help="run the sorting line: a fed belt, rolling-horizon replanning, throughput and recovery KPIs"
    )
    p.add_argument("--scene", default=str(LINE_SCENE), help="a scene with a feed (default scenes/line.json)")
    ends = p.add_mutually_exclusive_group()
    ends.add_argument("--duration", type=float, default=None, help="feed for S s of simulated time (then drain)")
    ends.add_argument("--count", type=int, default=None, help="feed N cubes (then drain)")
    p.add_argument("--planner", default=DEFAULT_PLANNER, choices=PLANNER_NAMES)
    p.add_argument(
        "--seed", type=_seed, default=None, help="the stream (default: the feed's seed); replan n uses seed + n"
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

    p = sub.add_parser(
        "sweep", help="a sweep of line designs: every combination of a grid and seed, on a process pool or Ray"
    )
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

    p = sub.add_parser(
        "robots", help="every robot of robots/: class, reach, limits, standard cycle, picks per minute"
    )
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=cmd_robots)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except SortCellError as exc:
        print(f"sortcell: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (FileNotFoundError, PermissionError, IsADirectoryError) as exc:
        print(f"sortcell: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # the reader went away (`sortcell verify p.json | head`): not our error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit's flush
        return 141  # 128 + SIGPIPE, as a shell reports a command its pipe closed on


if __name__ == "__main__":
    raise SystemExit(main())
