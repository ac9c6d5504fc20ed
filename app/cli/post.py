"""`sortcell post`: a verified program, or every program of a cell, in a controller's language (RAPID, G-code).

Bad input is refused before the verifier runs, in one line with exit 2: an output that cannot be written,
a file of neither format, a robot the target does not fit. Then the program's own verification runs
(app.verify, the same as `sortcell verify`): a program that fails it is not posted (exit 1, nothing
written), since a controller would run exactly what it says.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import IO, Any

from app.cli.common import check_distinct, check_outputs
from app.errors import SortCellError


def _refused(source: str, lines: list[str]) -> int:
    for line in lines:
        print(line)
    checks = f"{len(lines)} failed check" + ("s" if len(lines) != 1 else "")
    print(f"sortcell: error: {source}: not posted: it fails verification ({checks})", file=sys.stderr)
    return 1


def _verified(code: int, lines: list[str], source: str) -> int | None:
    """None if the verifier passed the file, else the exit code after saying why."""
    from app.verify import EXIT_MALFORMED, EXIT_VALID

    if code == EXIT_VALID:
        return None
    if code == EXIT_MALFORMED:
        raise SortCellError(lines[0])
    return _refused(source, lines)


def post_one(args: argparse.Namespace, program: dict[str, Any]) -> int:
    """One program (parsed from args.program) to -o or stdout, once it fits the target and verifies."""
    from app.programs.format import validate_program
    from app.programs.posts import check_target, post_program

    check_outputs(**{"-o": args.output})
    validate_program(program, source=args.program)
    check_target(program, args.target, source=args.program)
    from app.verify import verify_file  # the verifier loads its URDF and mesh libraries: only once it runs

    refused = _verified(*verify_file(args.program), args.program)
    if refused is not None:
        return refused
    text = post_program(program, args.target, source=args.program)
    if args.output is None or args.output == "-":
        sys.stdout.write(text)
        return 0
    from app.io.files import write_atomic

    def write(f: IO[str]) -> None:
        f.write(text)

    write_atomic(args.output, write)
    lines, cycle = text.count("\n"), program["summary"]["cycle_time_s"]
    print(f"wrote {args.output}: {args.target}, {lines} lines, cycle time {cycle:.3f} s")
    return 0


def post_cell(args: argparse.Namespace, manifest: dict[str, Any]) -> int:
    """One file per robot of a cell manifest, into the folder -o, once the whole cell verifies."""
    from app.io.files import check_output_folder, write_folder_atomic
    from app.io.strict_json import schema_error
    from app.paths import SCHEMAS_DIR
    from app.programs.format import load_program
    from app.programs.posts import check_target, post_program, target_of

    if args.output is None or args.output == "-":
        raise SortCellError(f"-o: {args.program} is a cell manifest: give a folder, it gets one file per robot")
    check_output_folder(args.output, flag="-o")
    problem = schema_error(SCHEMAS_DIR / "cell.schema.json", manifest)  # the verifier's CELL_SCHEMA
    if problem:
        raise SortCellError(f"{args.program}: {problem}")
    folder = Path(args.program).parent
    programs = {}
    for entry in manifest["robots"]:
        path = folder / entry["program"]
        programs[entry["id"]] = program = load_program(path)
        check_target(program, args.target, source=f"{args.program}: robot {entry['id']} ({path})")
    from app.verify import verify_cell_file

    refused = _verified(*verify_cell_file(args.program, manifest), args.program)
    if refused is not None:
        return refused
    suffix = target_of(args.target).suffix
    texts = {
        f"{rid}{suffix}": post_program(program, args.target, source=f"{args.program}: robot {rid}", robot_id=rid)
        for rid, program in programs.items()
    }
    write_folder_atomic(args.output, texts, last=list(texts)[-1])
    for rid, name in zip(programs, texts, strict=True):
        lines = texts[name].count("\n")
        print(f"wrote {Path(args.output) / name}: robot {rid}, {args.target}, {lines} lines")
    return 0


def cmd_post(args: argparse.Namespace) -> int:
    """A program or a cell manifest, told apart by its format; any other file is refused."""
    from app.io.strict_json import read_json
    from app.programs.format import CELL_FORMAT, PROGRAM_FORMAT, ProgramError

    check_distinct({"program": args.program}, {"-o": args.output})
    raw = read_json(args.program, ProgramError)
    kind = raw.get("format") if isinstance(raw, dict) else None
    if kind == CELL_FORMAT:
        return post_cell(args, raw)
    if kind == PROGRAM_FORMAT:
        return post_one(args, raw)
    raise ProgramError(
        f"{args.program}: format {kind!r}: not a robot program ({PROGRAM_FORMAT}) "
        f"nor a cell manifest ({CELL_FORMAT})"
    )


def post_arguments(p: argparse.ArgumentParser) -> None:
    from app.programs.posts import TARGETS

    p.add_argument("program", help="a sortcell.program/1 JSON file, or a cell manifest (sortcell.cell/1)")
    p.add_argument(
        "--target",
        required=True,
        choices=tuple(TARGETS),
        help="; ".join(f"{t.name}: {t.language} for {t.robot_class}" for t in TARGETS.values()),
    )
    p.add_argument(
        "-o",
        "--output",
        default=None,
        help="the file to write (default: stdout); for a cell manifest, a folder: one file per robot "
        "(<robot id>.mod or .ngc)",
    )
    p.set_defaults(func=cmd_post)
