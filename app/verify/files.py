"""Verify a file for the command line: a robot program or a cell manifest, to an exit code and its lines.

The one place that tells the two kinds of file apart; app.verify.program checks a program,
app.verify.cell a cell of several robots, each against a line scene file if given (app.verify.line_scene).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from app.errors import SceneError, SortCellError
from app.io.strict_json import read_json
from app.programs.format import ProgramError, validate_program
from app.verify.cell import CellError, check_manifest, is_cell_manifest
from app.verify.program import verify_program

EXIT_VALID, EXIT_INVALID, EXIT_MALFORMED = 0, 1, 2


def _one_line(exc: SortCellError) -> list[str]:
    return [" ".join(str(exc).split())]  # one line, even if a library's message had more


def verify_cell_file(
    path: str | Path, manifest: Any = None, *, scene: str | Path | None = None
) -> tuple[int, list[str]]:
    """Verify a cell manifest (sortcell.cell/1) and every program it lists; (exit code, lines) for the CLI.

    `manifest` is the file's parsed JSON when the caller has read it already; `scene`, the line scene
    file the run came from: each robot's program must then be the run of its robot there. 0: valid. 1:
    one line per failed check, a program's own failures prefixed with its robot id. 2: the manifest, a
    program, the scene file or a robot model is unreadable or malformed; one line naming the file and
    the field.
    """
    path = Path(path)
    try:
        if manifest is None:
            manifest = read_json(path, CellError)
        reference = read_json(scene, SceneError) if scene is not None else None
        lines = check_manifest(path, manifest, reference=reference, reference_source=str(scene))
    except SortCellError as exc:
        return EXIT_MALFORMED, _one_line(exc)
    return (EXIT_INVALID if lines else EXIT_VALID), lines


def verify_file(path: str | Path, *, scene: str | Path | None = None) -> tuple[int, list[str]]:
    """Verify a program file, against the real scene file `scene` if given; (exit code, lines) for the CLI.

    A cell manifest (format sortcell.cell/1) is verified as a whole by `verify_cell_file`. `scene` may
    be a batch scene or the line scene a line run came from (app.verify.line_scene).

    0: valid, no lines. 1: one line per failed check. 2: the program or the scene file is unreadable,
    malformed or cannot be replayed; one line naming the file and the field.
    """
    try:
        raw = read_json(path, ProgramError)
    except SortCellError as exc:
        return EXIT_MALFORMED, _one_line(exc)
    if is_cell_manifest(raw):
        return verify_cell_file(path, raw, scene=scene)
    try:
        validate_program(raw, source=str(path))
        reference = read_json(scene, SceneError) if scene is not None else None
        lines = verify_program(raw, source=str(path), reference=reference, reference_source=str(scene))
    except SortCellError as exc:
        return EXIT_MALFORMED, _one_line(exc)
    return (EXIT_INVALID if lines else EXIT_VALID), lines
