"""Strict JSON reading and JSON Schema checks for SortCell's file formats: errors name the file and the field.

Every file format (scenes, robot.json, programs) is read here, so the hostile-input rules live in one
place: anything but a regular file (a FIFO would hang the read), a number no finite float can hold (NaN,
Infinity, 1e999, an integer of hundreds of digits), a key given twice in one object, nesting deeper than
MAX_DEPTH and files larger than MAX_FILE_BYTES are refused while reading, before any work, in one line
naming the file and the field.
"""

from __future__ import annotations

import json
import math
import re
from functools import cache
from pathlib import Path
from typing import Any

import jsonschema

from app.errors import SortCellError
from app.io.reading import NotRegularFileError, open_regular

# Levels of nested arrays and objects a file may have. SortCell's formats need at most 5 (a program's
# instructions[k].q[j] is 3); 32 leaves room for free-form extras, and stays far below the depth at which
# Python's own recursion (parsing, deepcopy, schema checks) would fail.
MAX_DEPTH = 32
# Bytes a file may have: about twice the largest program the format allows (1,000,000 trajectory samples).
MAX_FILE_BYTES = 256 * 1024 * 1024
NUMBER_SHOWN = 12  # characters of a number shown in a message before it is cut short
TEXT_SHOWN = 40  # characters of a string shown in a message before it is cut short
FIELD_SHOWN = 80  # characters of a field path shown in a message before it is cut short
# The schemas refuse names and ids holding any of these ({"not": {"pattern": ...}}): each would break the
# one line an error (or a table row) must be.
ONE_LINE_REFUSES = "[\\u0000-\\u001f\\u007f-\\u009f\\u2028\\u2029]"


_PLAIN_KEY = re.compile(r"[A-Za-z0-9_-]+")


def json_field(path: Any) -> str:
    """A JSON path such as cubes[3].xyz, from a jsonschema error path; other keys are quoted: x["a b"]."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _PLAIN_KEY.fullmatch(part):
            out += f".{part}" if out else part
        else:  # a key with spaces, dots or control characters: quoted, so the message stays one line
            out += f"[{shown(part)}]"
    out = out or "(top level)"
    return out if len(out) <= FIELD_SHOWN else out[:FIELD_SHOWN] + "..."


_LINE_BREAKS = {0x85: "\\u0085", 0x2028: "\\u2028", 0x2029: "\\u2029"}  # str.splitlines() breaks there too


def shown(value: Any) -> str:
    """A value from a file, written as JSON writes it and cut short, for an error message (never a repr)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int) and value.bit_length() > 4000:  # str() refuses integers past 4300 digits
        return f"an integer of about {int(value.bit_length() * math.log10(2))} digits"
    if isinstance(value, int | float):
        return shown_number(str(value) if isinstance(value, int) else repr(float(value)))
    if isinstance(value, str):
        text = json.dumps(value[:TEXT_SHOWN], ensure_ascii=False)  # escapes control characters
        text = text.translate(_LINE_BREAKS)  # and the line breaks JSON leaves alone
        return text if len(value) <= TEXT_SHOWN else text[:-1] + f'..." ({len(value)} characters)'
    if isinstance(value, list | tuple):
        return f"an array of {len(value)} items" if value else "an empty array"
    if isinstance(value, dict):
        return f"an object of {len(value)} fields" if value else "an empty object"
    return type(value).__name__


def shown_number(text: str) -> str:
    """A number as the file spells it, cut short (a 300-digit integer shows its first 12 characters)."""
    return text if len(text) <= NUMBER_SHOWN else text[:NUMBER_SHOWN] + "..."


# ------------------------------------------------------------------------------------------ reading
class _Unusable:
    """A number of the file that no finite float can hold; kept in place so its field can be named."""

    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text


class _Duplicated(dict):
    """An object of the file that gives one key twice (readers disagree on which one counts)."""

    key: str = ""


def _parse_float(text: str) -> float | _Unusable:
    value = float(text)  # 1e999 reads as inf: refuse it like the literal Infinity
    return value if math.isfinite(value) else _Unusable(text)


def _parse_int(text: str) -> int | _Unusable:
    # float() of a long digit string is inf, not an error, and costs no quadratic int conversion.
    if len(text) > 300 and not math.isfinite(float(text)):
        return _Unusable(text)
    return int(text)


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) == len(pairs):
        return out
    seen: set[str] = set()
    dup = _Duplicated(out)
    dup.key = next(k for k, _ in pairs if k in seen or seen.add(k))  # type: ignore[func-returns-value]
    return dup


class _Refused(Exception):
    def __init__(self, path: tuple[Any, ...], message: str) -> None:
        super().__init__(f"{json_field(path)}: {message}")


def _check_tree(data: Any) -> None:
    """Walk the parsed file without recursion for depth, unusable numbers and repeated keys: each container's own
    entries before what they hold, so the field named is the first of the shallowest problem under a container,
    not always the first in the file."""

    def check(value: Any, path: tuple[Any, ...]) -> None:
        if type(value) is _Unusable:
            raise _Refused(path, f"must be a finite number, got {shown_number(value.text)}")
        if type(value) is _Duplicated:
            raise _Refused(path, f"the field {value.key} is given twice")

    check(data, ())
    stack: list[tuple[Any, int, tuple[Any, ...]]] = [(data, 1, ())]
    while stack:
        node, depth, path = stack.pop()
        if isinstance(node, dict):
            items: Any = node.items()
        elif isinstance(node, list):
            items = enumerate(node)
        else:
            continue
        children = []
        for key, value in items:
            if isinstance(value, dict | list):
                if depth >= MAX_DEPTH:
                    raise _Refused((*path, key), f"nested more than {MAX_DEPTH} levels deep")
                check(value, (*path, key))
                children.append((value, depth + 1, (*path, key)))
            elif type(value) is _Unusable:
                check(value, (*path, key))
        stack.extend(reversed(children))


_TOKEN = re.compile(
    r'"(?:[^"\\]|\\.)*"(\s*:)?|[\[\]{},]'
)  # a string (a key when a colon follows), a bracket, a comma


def _too_deep_field(text: str) -> str | None:
    """The field where `text` first nests deeper than MAX_DEPTH, found by scanning its tokens.

    Used only when the parser itself ran out of recursion, so the tree was never built; the scan stops
    at the first container past the limit.
    """
    kinds: list[str] = []  # open containers, outermost first
    path: list[Any] = []  # key or index within each open container
    for m in _TOKEN.finditer(text):
        token = m.group()
        if token[0] == '"':
            if m.group(1) and kinds and kinds[-1] == "{":
                path[-1] = json.loads(token[: token.rindex('"') + 1])
        elif token in "[{":
            if len(kinds) >= MAX_DEPTH:
                return json_field(path)
            kinds.append(token)
            path.append(0 if token == "[" else "")
        elif token in "]}":
            if kinds:
                kinds.pop()
                path.pop()
        elif kinds and kinds[-1] == "[":  # a comma between array items
            path[-1] += 1
    return None


def read_json(path: str | Path, error: type[SortCellError]) -> Any:
    """Parse a JSON file strictly; any problem raises `error` with one line naming the file (and the field).

    Refused: anything but a regular file (a FIFO, a device, a folder: app.io.reading), unreadable or
    non-UTF-8 files, files over MAX_FILE_BYTES, malformed JSON, numbers that are not finite floats (NaN,
    Infinity, 1e999, integers too large for a float), a key given twice in one object, and nesting
    deeper than MAX_DEPTH levels.
    """
    path = Path(path)
    try:
        with open_regular(path) as f:  # a FIFO or a device is refused before any read that could hang
            raw = f.read(MAX_FILE_BYTES + 1)  # at most one byte past the limit
        text = raw.decode("utf-8")
    except NotRegularFileError as exc:
        raise error(str(exc)) from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:  # ValueError: a NUL byte in the path
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise error(f"{path}: cannot read: {reason}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise error(f"{path}: more than the {MAX_FILE_BYTES // 2**20} MB a file may have")
    try:
        data = json.loads(
            text,
            parse_float=_parse_float,
            parse_int=_parse_int,
            parse_constant=_Unusable,
            object_pairs_hook=_object,
        )
    except json.JSONDecodeError as exc:
        raise error(f"{path}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:  # nesting far past MAX_DEPTH: the parser itself gave up
        field = _too_deep_field(text)
        raise error(f"{path}: {field + ': ' if field else ''}nested more than {MAX_DEPTH} levels deep") from None
    except ValueError as exc:  # e.g. an integer past Python's digit limit that float() still reads
        raise error(f"{path}: not valid JSON: {exc}") from None
    try:
        _check_tree(data)
    except _Refused as exc:
        raise error(f"{path}: {exc}") from None
    return data


# ------------------------------------------------------------------------------------------- schemas
@cache
def _validator(schema_path: Path, pointer: str = "") -> jsonschema.Draft202012Validator:
    """The schema's validator, or one of its parts (`pointer`, "/properties/kpi") whose $refs still
    resolve within the whole schema."""
    schema = json.loads(schema_path.read_text())
    if not pointer:
        return jsonschema.Draft202012Validator(schema)
    from referencing import Registry
    from referencing.jsonschema import DRAFT202012

    uri = schema.get("$id") or schema_path.resolve().as_uri()
    registry: Registry = Registry().with_resource(uri, DRAFT202012.create_resource(schema))
    return jsonschema.Draft202012Validator({"$ref": f"{uri}#{pointer}"}, registry=registry)


_TYPE_WORDS = {
    "object": "an object",
    "array": "an array",
    "string": "a string",
    "number": "a number",
    "integer": "a whole number",
    "boolean": "true or false",
    "null": "null",
}


def _plain_message(err: jsonschema.ValidationError) -> str:
    """jsonschema's message for one error in plain words, with values shown as JSON and cut short."""
    kind, want, value = err.validator, err.validator_value, err.instance
    schema = err.schema if isinstance(err.schema, dict) else {}
    prefix = "a field name " if "propertyNames" in err.schema_path else ""
    if kind == "type":
        types = [want] if isinstance(want, str) else list(want)
        return f"{prefix}must be {' or '.join(_TYPE_WORDS.get(t, t) for t in types)}, got {shown(value)}"
    if kind == "required":
        missing = [p for p in want if isinstance(value, dict) and p not in value]
        return f"missing the required field{'s' if len(missing) > 1 else ''} {', '.join(missing)}"
    bounds = {
        "minimum": "at least",
        "maximum": "at most",
        "exclusiveMinimum": "more than",
        "exclusiveMaximum": "less than",
    }
    if kind in bounds:  # the bound is the schema's own number: shown in full
        bound = want if isinstance(want, int) else f"{want:.10g}"
        return f"{prefix}must be {bounds[kind]} {bound}, got {shown(value)}"
    if kind in ("minItems", "maxItems"):
        n = len(value) if isinstance(value, list) else 0
        if schema.get("minItems") == schema.get("maxItems"):
            return f"must hold exactly {want} items, got {n}"
        return f"must hold {'at least' if kind == 'minItems' else 'at most'} {want} items, got {n}"
    if kind in ("minProperties", "maxProperties"):
        n = len(value) if isinstance(value, dict) else 0
        return f"must have {'at least' if kind == 'minProperties' else 'at most'} {want} entries, got {n}"
    if kind == "minLength":
        return f"{prefix}must not be empty" if want == 1 else f"{prefix}must be at least {want} characters long"
    if kind == "maxLength":
        return f"{prefix}must be at most {want} characters long, got {shown(value)}"
    if kind == "const":
        return f"must be {shown(want)}, got {shown(value)}"
    if kind == "enum":
        return f"must be one of {', '.join(shown(w) for w in want)}, got {shown(value)}"
    if kind == "not" and want == {"pattern": ONE_LINE_REFUSES}:
        return f"{prefix}must be one line of text: no control characters or line breaks, got {shown(value)}"
    if kind == "pattern" and "description" in schema:  # the schema says in words what it wants
        return f"{prefix}must be {schema['description']}, got {shown(value)}"
    if kind == "pattern":
        return f"{prefix}must match the pattern {want}, got {shown(value)}"
    if kind == "uniqueItems":
        return "must not hold the same item twice"
    if kind == "multipleOf":
        return f"must be a multiple of {shown(want)}, got {shown(value)}"
    message = err.message  # a keyword the formats do not use today: keep jsonschema's words, cut short
    return message if len(message) <= 200 else message[:200] + "..."


def schema_error(
    schema_path: Path, data: Any, *, root: tuple[str | int, ...] = (), pointer: str = ""
) -> str | None:
    """'field: message' for the shallowest way `data` breaks the schema, or None when it conforms.

    The message is plain words (`must be an object, got null`), never a Python repr; absurd numbers and
    long strings are cut short. `root` is where `data` sits in its file (fields are named from there);
    `pointer` checks `data` against one part of the schema only (a JSON pointer, "/properties/kpi").
    """
    errors = sorted(
        _validator(schema_path, pointer).iter_errors(data),
        key=lambda e: (len(e.absolute_path), list(e.absolute_path)),
    )
    if not errors:
        return None
    err = errors[0]
    return f"{json_field((*root, *err.absolute_path))}: {_plain_message(err)}"
