"""The committed JSON Schemas (app/schemas/<name>.schema.json) as the tests check files against them.

One place for what six test modules each did by hand: load the schema, check that it is itself a valid
Draft 2020-12 schema, and list an instance's violations.
"""

from __future__ import annotations

import functools
import json
from typing import Any

import jsonschema

from app.paths import SCHEMAS_DIR


@functools.cache
def _schema_text(name: str) -> str:
    return (SCHEMAS_DIR / f"{name}.schema.json").read_text()


def schema(name: str) -> dict[str, Any]:
    """The schema app/schemas/<name>.schema.json (e.g. "program", "line-report"), a fresh copy each call."""
    return json.loads(_schema_text(name))


def check_schema(name: str) -> None:
    """Raise jsonschema.SchemaError unless the committed schema is a valid Draft 2020-12 schema."""
    jsonschema.Draft202012Validator.check_schema(schema(name))


def validator_for(name: str) -> jsonschema.Draft202012Validator:
    """A Draft 2020-12 validator of the named schema."""
    return jsonschema.Draft202012Validator(schema(name))


def validation_errors(instance: Any, name: str) -> list[jsonschema.ValidationError]:
    """Every way `instance` breaks the named schema (empty when it conforms)."""
    return list(validator_for(name).iter_errors(instance))


def assert_valid(instance: Any, name: str) -> None:
    """Fail with each violation's path and message unless `instance` conforms to the named schema."""
    errors = validation_errors(instance, name)
    assert errors == [], [f"{list(e.absolute_path)}: {e.message}" for e in errors[:5]]
