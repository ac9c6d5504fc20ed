"""The independent checker: replays programs and cells with its own scene reader, FK and distance check.

It shares only the file formats (`app.programs.format`, the JSON Schemas) and `app.io` with the planner.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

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
    from app.verify.files import UsageError as UsageError
    from app.verify.files import verify_cell_file as verify_cell_file
    from app.verify.files import verify_file as verify_file
    from app.verify.program import verify_program as verify_program

# Public name -> the module that defines it. Loaded on first use: the verifier brings yourdfpy and coal,
# which `import app.verify` alone must not pay for.
_HOME = {
    "CELL_SCHEMA": "app.verify.cell",
    "CLEARANCE_M": "app.verify.cell",
    "CellError": "app.verify.cell",
    "check_cell_programs": "app.verify.cell",
    "is_cell_manifest": "app.verify.cell",
    "projection": "app.verify.cell",
    "DistanceError": "app.verify.distance",
    "EXIT_INVALID": "app.verify.files",
    "EXIT_MALFORMED": "app.verify.files",
    "EXIT_VALID": "app.verify.files",
    "UsageError": "app.verify.files",
    "verify_cell_file": "app.verify.files",
    "verify_file": "app.verify.files",
    "verify_program": "app.verify.program",
}
__all__ = sorted(_HOME)


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_HOME[name]), name)
