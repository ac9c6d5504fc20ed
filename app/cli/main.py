"""The `sortcell` command line: the parser, the dispatch to a command, one-line errors and exit codes.

Bad input prints one line, `sortcell: error: ...`, and exits 2; a traceback is a bug. Flags are checked
(output paths, robot names) before any planning, so a mistake costs no time and writes nothing.

Why the parser is built per command: a command's flags name the library's choices (planners, policies,
motions), and those modules load numpy and jsonschema. `sortcell --help` needs none of them, and
`sortcell line --help` only the line's, so main adds the flags of the command asked for alone.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass

from app.cli import batch, experiments, line, post, serve
from app.errors import SortCellError

EXIT_BAD_INPUT = 2
# The library names a bad argument by its keyword (app.errors.Argument); the user typed it as this flag.
FLAG_OF = {
    "duration": "--duration",
    "count": "--count",
    "seed": "--seed",
    "n_cubes": "--cubes",
    "robots": "--robots",
    "scene": "--scene",
    "engine": "--engine",
    "workers": "--workers",
    "address": "--address",
    "max_rows": "--max-rows",
    "json_path": "--json",
    "kpi": "--plot-kpi",
    "axis": "--plot-axis",
    "target": "--target",
    "output": "-o",
}

DESCRIPTION = """\
Plan which cubes a robot beside a moving conveyor should pick, and in what order, to sort the most
value before they ride out of reach. Simulate a pick order, export the plan as a robot program (JSON)
and joint trajectory (CSV), verify a program by an independent replay, compare the planners on many
scenes (the paper's experiment), or plan in the browser.

start here:  sortcell serve                      the browser planner on http://127.0.0.1:8080
             sortcell plan -o program.json       plan scenes/paper.json and write the robot program
"""


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage mistake in one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


@dataclass(frozen=True)
class Command:
    """A subcommand: its name, its line in `sortcell --help`, and the function that adds its flags."""

    name: str
    help: str
    arguments: Callable[[argparse.ArgumentParser], None]  # adds the flags and sets `func`, the command


COMMANDS = (
    Command("serve", "start the browser planner (http://127.0.0.1:8080)", serve.serve_arguments),
    Command("scene", "write a random paper-like scene", batch.scene_arguments),
    Command("simulate", "simulate a pick order and print its schedule", batch.simulate_arguments),
    Command("plan", "plan a scene and print the chosen picks", batch.plan_arguments),
    Command(
        "verify",
        "replay a robot program (or a cell's programs) independently and check it",
        batch.verify_arguments,
    ),
    Command(
        "post",
        "a verified program (or a cell's programs) for a controller: ABB RAPID or G-code",
        post.post_arguments,
    ),
    Command(
        "compare",
        "the paper's experiment: every planner on many scenes, against the optimum",
        experiments.compare_arguments,
    ),
    Command(
        "line",
        "run the sorting line: a fed belt, rolling-horizon replanning, throughput and recovery KPIs",
        line.line_arguments,
    ),
    Command(
        "sweep",
        "a sweep of line designs: every combination of a grid and seed, on a process pool or Ray",
        experiments.sweep_arguments,
    ),
    Command(
        "robots",
        "every robot of robots/: class, reach, limits, standard cycle, picks per minute",
        experiments.robots_arguments,
    ),
)


def build_parser(only: Collection[str] | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or with the flags of the commands in `only` alone (the others parse
    nothing, but `sortcell --help` lists them all the same)."""
    parser = Parser(prog="sortcell", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        p = sub.add_parser(command.name, help=command.help)
        if only is None or command.name in only:
            command.arguments(p)
    return parser


def command_asked(argv: Sequence[str]) -> str | None:
    """The subcommand argparse will pick: the first word that is not an option (sortcell has no option
    that takes a value before the command)."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    asked = command_asked(argv)
    args = build_parser(() if asked is None else (asked,)).parse_args(argv)
    from app.cli.common import Interrupt, sigterm_as_ctrl_c

    stop = Interrupt()
    try:
        with sigterm_as_ctrl_c() as stop:  # timeout, CI runners and systemd stop with SIGTERM: as Ctrl-C
            return int(args.func(args))
    except SortCellError as exc:
        print(f"sortcell: error: {exc.worded(FLAG_OF)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError) as exc:
        print(f"sortcell: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # files are written whole or not at all: nothing is left half-written
        return stop.exit_code
    except BrokenPipeError:  # the reader went away (`sortcell verify p.json | head`): not our error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit's flush
        return 141  # 128 + SIGPIPE, as a shell reports a command its pipe closed on


if __name__ == "__main__":
    raise SystemExit(main())
