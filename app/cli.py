"""The `sortcell` command line: every subcommand is a thin shell around library functions.

Bad input prints one line, `sortcell: error: ...`, and exits 2; a traceback is a bug.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from app.errors import SortCellError
from app.paths import DEFAULT_SCENE

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage mistake in one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def _load(scene_path: str, robot: str | None):
    from app.scene import load_scene

    scene = load_scene(scene_path)
    return scene.with_robot(robot) if robot else scene


def cmd_scene(args: argparse.Namespace) -> int:
    from app.fileio import write_json_atomic
    from app.scene import random_scene_dict

    data = random_scene_dict(seed=args.seed, n_cubes=args.cubes, robot=args.robot)
    if args.output == "-":
        import json

        print(json.dumps(data, indent=2))
    else:
        write_json_atomic(args.output, data)
        print(f"wrote {args.output}: {len(data['cubes'])} cubes, robot {data['robot']['model']}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from app.problem import Problem
    from app.report import schedule_table
    from app.simulate import simulate

    scene = _load(args.scene, args.robot)
    problem = Problem(scene)
    if args.order:
        order = [c.strip() for c in args.order.split(",") if c.strip()]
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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="sortcell", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("scene", help="write a random paper-like scene")
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--cubes", type=int, default=9)
    p.add_argument("--robot", default=None, help="robot model (default: the template's, arm4)")
    p.add_argument("-o", "--output", required=True, help="output file, or - for stdout")
    p.set_defaults(func=cmd_scene)

    p = sub.add_parser("simulate", help="simulate a pick order and print its schedule")
    p.add_argument("--scene", default=str(DEFAULT_SCENE))
    p.add_argument("--order", default=None, help="comma-separated cube ids (default: arrival order)")
    p.add_argument("--robot", default=None, help="override the scene's robot model")
    p.set_defaults(func=cmd_simulate)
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


if __name__ == "__main__":
    raise SystemExit(main())
