"""Strict JSON reading and JSON Schema checks for SortCell's file formats: errors name the file and the field."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import jsonschema

from app.errors import SortCellError


def json_field(path: Any) -> str:
    """A JSON path such as cubes[3].xyz, from a jsonschema error path."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number JSON allows")


def read_json(path: str | Path, error: type[SortCellError]) -> Any:
    """Parse a JSON file, refusing NaN and Infinity; any problem raises `error` naming the file."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise error(f"{path}: cannot read: {reason}") from None
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{path}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except (ValueError, RecursionError) as exc:  # NaN / Infinity literals, absurd nesting
        raise error(f"{path}: {exc}") from None


@cache
def _validator(schema_path: Path) -> jsonschema.Draft202012Validator:
    return jsonschema.Draft202012Validator(json.loads(schema_path.read_text()))


def schema_error(schema_path: Path, data: Any) -> str | None:
    """'field: message' for the shallowest way `data` breaks the schema, or None when it conforms."""
    errors = sorted(
        _validator(schema_path).iter_errors(data), key=lambda e: (len(e.absolute_path), list(e.absolute_path))
    )
    if not errors:
        return None
    err = errors[0]
    message = err.message if len(err.message) < 200 else err.message[:200] + "..."
    return f"{json_field(err.absolute_path)}: {message}"
