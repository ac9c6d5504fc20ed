"""The batch cell's commands: `scene`, `simulate`, `plan` and `verify` (every cube known at t = 0, one robot).

Each `*_arguments` function adds its command's flags; the library loads inside the command, so asking
for another command's help never imports the planners.
"""

from __future__ import annotations

import argparse
import sys

from app.cli.common import check_outputs, check_robot, csv_list, load_cell, seed
from app.errors import SortCellError
from app.paths import DEFAULT_SCENE


def cmd_scene(args: argparse.Namespace) -> int:
    from app.io.files import write_json_atomic
    from app.world.random_scene import random_scene_dict

    check_outputs(**{"-o": args.output})
    check_robot(args.robot)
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

    if args.order is not None and not csv_list(args.order):
        raise SortCellError(f"--order: no cube ids in {args.order!r} (give ids such as c3,c1,c7)")
    scene = load_cell(args.scene, args.robot)
    problem = Problem(scene, settings=ProblemSettings(motion=args.motion))
    if args.order is not None:
        order = csv_list(args.order)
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


def cmd_plan(args: argparse.Namespace) -> int:
    from app.experiments.report import plan_table
    from app.planning import run_planner
    from app.planning.problem import Problem, ProblemSettings

    check_outputs(**{"-o": args.output, "--csv": args.csv}, reads={"--scene": args.scene})
    scene = load_cell(args.scene, args.robot)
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
        from app.programs.compile import compile_program
        from app.programs.format import write_program_json, write_trajectory_csv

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
    from app.verify import EXIT_MALFORMED, EXIT_VALID, verify_file

    code, lines = verify_file(args.program, scene=args.scene)
    if code == EXIT_MALFORMED:
        print(f"sortcell: error: {lines[0]}", file=sys.stderr)
    else:
        for line in lines:
            print(line)
        if code == EXIT_VALID:
            print(f"{args.program}: valid")
    return code


def scene_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=seed, required=True)
    p.add_argument("--cubes", type=int, default=9)
    p.add_argument("--robot", default=None, help="robot model (default: the template's, arm4)")
    p.add_argument("-o", "--output", required=True, help="output file, or - for stdout")
    p.set_defaults(func=cmd_scene)


def simulate_arguments(p: argparse.ArgumentParser) -> None:
    from app.world.motion import MOTIONS

    p.add_argument("--scene", default=str(DEFAULT_SCENE))
    p.add_argument("--order", default=None, help="comma-separated cube ids (default: arrival order)")
    p.add_argument("--robot", default=None, help="override the scene's robot model")
    p.add_argument("--motion", default=None, choices=MOTIONS, help="MoveJ profile (default: the robot's own)")
    p.set_defaults(func=cmd_simulate)


def plan_arguments(p: argparse.ArgumentParser) -> None:
    from app.planning import DEFAULT_PLANNER, PLANNER_NAMES
    from app.world.motion import MOTIONS

    p.add_argument("--scene", default=str(DEFAULT_SCENE))
    p.add_argument("--planner", default=DEFAULT_PLANNER, choices=PLANNER_NAMES)
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--robot", default=None, help="override the scene's robot model")
    p.add_argument("--population", type=int, default=None, help="GA population size")
    p.add_argument("--generations", type=int, default=None, help="GA generations")
    p.add_argument("--mutation-rate", type=float, default=None, help="GA mutation probability (0..1)")
    p.add_argument("--crossover-rate", type=float, default=None, help="GA crossover probability (0..1)")
    p.add_argument("-o", "--output", default=None, help="write the robot program (sortcell.program/1 JSON)")
    p.add_argument("--csv", default=None, help="write the joint trajectory as CSV")
    p.add_argument("--motion", default=None, choices=MOTIONS, help="MoveJ profile (default: the robot's own)")
    p.set_defaults(func=cmd_plan)


def verify_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("program", help="a sortcell.program/1 JSON file, or a cell manifest (sortcell.cell/1)")
    p.add_argument(
        "--scene",
        default=None,
        help="the real scene file: the program's cell must match it (a line scene: the run's robots, belt, "
        "camera and the cubes of its feed's stream; with a cell manifest, each robot's program)",
    )
    p.set_defaults(func=cmd_verify)
