"""The independent checker: replays programs and cells with its own scene reader, FK and distance check.

It shares only the file formats (`app.programs.format`, the JSON Schemas) and `app.io` with the planner.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.io.lazy import lazy_exports

if TYPE_CHECKING:
    from app.verify.cell import CELL_SCHEMA as CELL_SCHEMA
    from app.verify.cell import CLEARANCE_M as CLEARANCE_M
    from app.verify.cell import CellError as CellError
    from app.verify.cell import check_cell_programs as check_cell_programs
    from app.verify.cell import is_cell_manifest as is_cell_manifest
    from app.verify.cell import projection as projection
    from app.verify.distance import DistanceError as DistanceError
    from app.verify.files import EXIT_INVALID as EXIT_INVALID
    from app.verify.files import EXIT_MALFORMED as EXIT_MALFORMED
    from app.verify.files import EXIT_VALID as EXIT_VALID
    from app.verify.files import verify_cell_file as verify_cell_file
    from app.verify.files import verify_file as verify_file
    from app.verify.program import verify_program as verify_program

# Public name -> the module that defines it. Loaded on first use: the verifier brings yourdfpy and coal,
# which `import app.verify` alone must not pay for.
_HOME = {
    "CELL_SCHEMA": "cell",
    "CLEARANCE_M": "cell",
    "CellError": "cell",
    "check_cell_programs": "cell",
    "is_cell_manifest": "cell",
    "projection": "cell",
    "DistanceError": "distance",
    "EXIT_INVALID": "files",
    "EXIT_MALFORMED": "files",
    "EXIT_VALID": "files",
    "verify_cell_file": "files",
    "verify_file": "files",
    "verify_program": "program",
}
__getattr__, __all__ = lazy_exports("app.verify", _HOME)
