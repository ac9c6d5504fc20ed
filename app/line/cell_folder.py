"""A line run as the files of its folder: one program per robot and the cell manifest, checked first.

The command line writes these files to a folder and the browser offers them as one zip; both refuse
programs that fail the independent cross-check (claims, collisions, totals) of app.verify.cell, so no
bad cell leaves either.
"""

from __future__ import annotations

import io
import json
import zipfile

from app.errors import SortCellError
from app.line.engine import LineRun, cell_manifest
from app.programs.format import Program, dumps_program
from app.verify import check_cell_programs
from app.world.collision import CLEARANCE_M

MANIFEST_FILE = "cell.json"


class CellCheckFailed(SortCellError):
    """The robots' programs fail the cell check; `failures` says each way, one line each."""

    def __init__(self, failures: list[str]) -> None:
        super().__init__(f"the robots' programs fail the cell check: {failures[0]}")
        self.failures = failures


def program_file(robot_id: str) -> str:
    return f"{robot_id}.json"


def cell_folder_texts(run: LineRun, programs: dict[str, Program]) -> dict[str, str]:
    """File name -> text: `r1.json`, `r2.json`, ... and `cell.json`, after the cross-check passes."""
    files = {rid: program_file(rid) for rid in programs}
    manifest = cell_manifest(run, programs, files)
    failures = check_cell_programs(
        run.scene.data, {rid: p.to_dict() for rid, p in programs.items()}, clearance_m=CLEARANCE_M
    )
    if failures:
        raise CellCheckFailed(failures)
    texts = {files[rid]: dumps_program(p.to_dict()) + "\n" for rid, p in programs.items()}
    texts[MANIFEST_FILE] = json.dumps(manifest, indent=2) + "\n"
    return texts


def cell_folder_zip(run: LineRun, programs: dict[str, Program]) -> bytes:
    """The folder's files as one zip (the manifest last, as the folder is written), after the cross-check."""
    texts = cell_folder_texts(run, programs)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name in sorted(texts, key=lambda n: n == MANIFEST_FILE):
            z.writestr(name, texts[name])
    return buf.getvalue()
