"""Strict JSON reading and the schema checks' plain words, called directly, against messages written out by
hand: every refusal of read_json word for word (not a regular file, unreadable, not UTF-8, too large, not
JSON, a number no finite float holds, a key given twice, nesting past the limit and exactly at it), the one
line schema_error gives for each way the real schemas can be broken, and how json_field, shown and
shown_number write paths and values (written to kill mutants of app/io/strict_json.py; docs/benchmarks.md,
"Mutation testing")."""

from __future__ import annotations

import copy
import json
import os

import pytest

from app.errors import RobotError, SceneError
from app.io import strict_json
from app.io.strict_json import json_field, read_json, schema_error, shown, shown_number
from app.paths import SCENES_DIR, SCHEMAS_DIR

SCENE = SCHEMAS_DIR / "scene.schema.json"
PROGRAM = SCHEMAS_DIR / "program.schema.json"
CELL = SCHEMAS_DIR / "cell.schema.json"
PAPER = json.loads((SCENES_DIR / "paper.json").read_text())


# ------------------------------------------------------------------------------------------ json_field
@pytest.mark.parametrize(
    ("path", "field"),
    [
        ((), "(top level)"),
        (("cubes", 3, "xyz"), "cubes[3].xyz"),
        ((2, "a"), "[2].a"),
        (("Z_9-", "b"), "Z_9-.b"),
        (("x", "a b"), 'x["a b"]'),
        (("a.b",), '["a.b"]'),
        (("x", "a\nb", 0), 'x["a\\nb"][0]'),
        (("a" * 80,), "a" * 80),
        (("a" * 81,), "a" * 80 + "..."),
    ],
)
def test_json_field_writes_keys_indexes_and_cuts_long_paths(path, field):
    assert json_field(path) == field


# ------------------------------------------------------------------------------------------ shown
@pytest.mark.parametrize(
    ("value", "text"),
    [
        (None, "null"),
        (True, "true"),
        (False, "false"),
        (0, "0"),
        (-3, "-3"),
        (2.5, "2.5"),
        (1e300, "1e+300"),
        (10**11, "100000000000"),
        (10**12, "100000000000..."),
        (10**1203, "100000000000..."),  # 3997 bits: still written out, and cut
        (10**1205, "an integer of about 1205 digits"),  # 4003 bits: past what str() is asked to write
        ("ab", '"ab"'),
        ('say "hi"', '"say \\"hi\\""'),
        ("a\tb", '"a\\tb"'),
        ("é", '"é"'),
        ("a\u2028b\u2029c\x85", '"a\\u2028b\\u2029c\\u0085"'),
        ("a" * 40, '"' + "a" * 40 + '"'),
        ("a" * 41, '"' + "a" * 40 + '..." (41 characters)'),
        ([], "an empty array"),
        ([1, 2], "an array of 2 items"),
        ((7,), "an array of 1 items"),
        ({}, "an empty object"),
        ({"a": 1, "b": 2}, "an object of 2 fields"),
        (b"x", "bytes"),
    ],
)
def test_shown_writes_values_as_json_does_and_cuts_them(value, text):
    assert shown(value) == text


@pytest.mark.parametrize(
    ("text", "out"),
    [("123456789012", "123456789012"), ("1234567890123", "123456789012..."), ("-1e400", "-1e400")],
)
def test_shown_number_keeps_twelve_characters(text, out):
    assert shown_number(text) == out


# ------------------------------------------------------------------------------------------ read_json
def _file(tmp_path, content: str | bytes):
    p = tmp_path / "f.json"
    if isinstance(content, str):
        p.write_text(content, encoding="utf-8")
    else:
        p.write_bytes(content)
    return p


def test_read_json_reads_a_valid_file_back_exactly(tmp_path):
    p = _file(tmp_path, '{"a": [1, 2.5, "x", null, true, false], "b": {"c": -3, "d": {}}, "e": []}')
    data = read_json(p, SceneError)
    assert data == {"a": [1, 2.5, "x", None, True, False], "b": {"c": -3, "d": {}}, "e": []}
    assert type(data) is dict and type(data["b"]) is dict  # no duplicate-marking subclass
    assert [type(v) for v in data["a"][:2]] == [int, float]
    assert read_json(str(p), SceneError) == data  # a str path too


def test_read_json_keeps_long_finite_integers(tmp_path):
    p = _file(tmp_path, "[" + "1" * 301 + ", -" + "9" * 308 + "]")
    assert read_json(p, SceneError) == [int("1" * 301), -int("9" * 308)]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("", "not valid JSON: Expecting value at line 1 column 1"),
        ('{"a": 1,\n  "b" 2}', "not valid JSON: Expecting ':' delimiter at line 2 column 7"),
        ("[1, 2,]", "not valid JSON: Expecting value at line 1 column 7"),
        ("{'a': 1}", "not valid JSON: Expecting property name enclosed in double quotes at line 1 column 2"),
        ("[1] [2]", "not valid JSON: Extra data at line 1 column 5"),
        ("\ufeff[]", "not valid JSON: Unexpected UTF-8 BOM (decode using utf-8-sig) at line 1 column 1"),
        ("NaN", "(top level): must be a finite number, got NaN"),
        ('{"a": NaN}', "a: must be a finite number, got NaN"),
        ('{"a": [0, Infinity]}', "a[1]: must be a finite number, got Infinity"),
        ('{"a": {"b c": -Infinity}}', 'a["b c"]: must be a finite number, got -Infinity'),
        ('{"x": 1e400}', "x: must be a finite number, got 1e400"),
        ('{"x": [-1.5e999]}', "x[0]: must be a finite number, got -1.5e999"),
        ('{"n": ' + "9" * 309 + "}", "n: must be a finite number, got 999999999999..."),
        ('{"n": [-' + "9" * 400 + "]}", "n[0]: must be a finite number, got -99999999999..."),
        ('{"a": 1, "a": 2}', "(top level): the field a is given twice"),
        ('{"b": 1, "a": 1, "b": 2, "a": 2}', "(top level): the field b is given twice"),
        ('{"x": [{"k": 1}, {"j": 1, "k": 1, "k": 2}]}', "x[1]: the field k is given twice"),
        ('{"x": {"y": {"z": {"k": 1, "k": 1}}}}', "x.y.z: the field k is given twice"),
        # in document order: the first field of the file that breaks a rule is the one named
        ('{"a": {"x": NaN}, "b": {"y": NaN}}', "a.x: must be a finite number, got NaN"),
        ('[{"k": 1, "k": 2}, NaN]', "[0]: the field k is given twice"),
        ('{"a": ' * 33 + "1" + "}" * 33, ".".join(["a"] * 32) + ": nested more than 32 levels deep"),
        ("[" * 33 + "]" * 33, "[0]" * 26 + "[0...: nested more than 32 levels deep"),
    ],
)
def test_read_json_refuses_in_one_line_naming_the_file_and_field(tmp_path, content, message):
    p = _file(tmp_path, content)
    with pytest.raises(SceneError) as caught:
        read_json(p, SceneError)
    assert str(caught.value) == f"{p}: {message}"


def test_read_json_accepts_nesting_exactly_at_the_limit(tmp_path):
    deep: object = 1
    for _ in range(32):
        deep = {"a": deep}
    assert read_json(_file(tmp_path, '{"a": ' * 32 + "1" + "}" * 32), SceneError) == deep
    assert read_json(_file(tmp_path, "[" * 32 + "]" * 32), SceneError) == json.loads("[" * 32 + "]" * 32)


def test_read_json_names_the_field_when_nesting_overflows_the_parser(tmp_path):
    # far past MAX_DEPTH the parser itself gives up (RecursionError): the field is found by scanning tokens
    n = 100_000
    p = _file(tmp_path, '{"v": "s", "a b": ["x", {"k": 1}, ' + '{"k": ' * n + "1" + "}" * n + "]}")
    with pytest.raises(SceneError) as caught:
        read_json(p, SceneError)
    assert str(caught.value) == f'{p}: ["a b"][2]' + ".k" * 30 + ": nested more than 32 levels deep"


def test_read_json_raises_the_error_class_it_is_given(tmp_path):
    with pytest.raises(RobotError) as caught:
        read_json(_file(tmp_path, "{"), RobotError)
    assert type(caught.value) is RobotError
    assert str(caught.value) == (
        f"{tmp_path / 'f.json'}: not valid JSON: Expecting property name enclosed in double quotes"
        " at line 1 column 2"
    )


def test_read_json_refuses_what_is_not_a_readable_regular_file(tmp_path):
    cases = []
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    cases.append((fifo, f"{fifo}: is a FIFO (named pipe), not a regular file"))
    cases.append((tmp_path, f"{tmp_path}: is a folder, not a regular file"))
    missing = tmp_path / "missing.json"
    cases.append((missing, f"{missing}: cannot read: No such file or directory"))
    nul = str(tmp_path) + "/a\0b.json"
    cases.append((nul, f"{nul}: cannot read: embedded null byte"))
    bad = _file(tmp_path, b'{"a": "\xff"}')
    reason = "'utf-8' codec can't decode byte 0xff in position 7: invalid start byte"
    cases.append((bad, f"{bad}: cannot read: {reason}"))
    for path, message in cases:
        with pytest.raises(SceneError) as caught:
            read_json(path, SceneError)
        assert type(caught.value) is SceneError
        assert str(caught.value) == message


def test_read_json_refuses_a_file_past_the_size_limit(tmp_path, monkeypatch):
    assert strict_json.MAX_FILE_BYTES == 268_435_456  # 256 MB, as the module's docs say
    monkeypatch.setattr(strict_json, "MAX_FILE_BYTES", 2 * 2**20)  # 2 MB, so the test writes little
    at_limit = tmp_path / "at.json"
    at_limit.write_bytes(b"[1]" + b" " * (2 * 2**20 - 3))
    assert read_json(at_limit, SceneError) == [1]
    over = tmp_path / "over.json"
    over.write_bytes(b"[1]" + b" " * (2 * 2**20 - 2))
    with pytest.raises(SceneError) as caught:
        read_json(over, SceneError)
    assert str(caught.value) == f"{over}: more than the 2 MB a file may have"


# ------------------------------------------------------------------------------------------ schema_error
def _paper(edit):
    data = copy.deepcopy(PAPER)
    edit(data)
    return data


def _set(*path_and_value):
    *path, value = path_and_value

    def edit(data):
        node = data
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = value

    return edit


def _drop(*keys):
    def edit(data):
        for key in keys:
            del data[key]

    return edit


def test_schema_error_is_none_for_a_valid_scene():
    assert schema_error(SCENE, copy.deepcopy(PAPER)) is None


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (_drop("name"), "(top level): missing the required field name"),
        (_drop("materials", "format"), "(top level): missing the required fields format, materials"),
        (_set("name", 5), "name: must be a string, got 5"),
        (_set("conveyor", None), "conveyor: must be an object, got null"),
        (_set("conveyor", "length", True), "conveyor.length: must be a number, got true"),
        (_set("robot", "base_yaw", 10), "robot.base_yaw: must be at most 6.283185307, got 10"),
        (_set("robot", "base_yaw", -7.5), "robot.base_yaw: must be at least -6.283185307, got -7.5"),
        (
            _set("robot", "base_yaw", 12345678901234),
            "robot.base_yaw: must be at most 6.283185307, got 123456789012...",
        ),
        (_set("conveyor", "length", 1001), "conveyor.length: must be at most 1000, got 1001"),
        (_set("conveyor", "speed", 0), "conveyor.speed: must be at least 0.001, got 0"),
        (_set("bins", 0, "size_xyz", 1, 0), "bins[0].size_xyz[1]: must be more than 0, got 0"),
        (_set("conveyor", "start_xyz", [0, 0]), "conveyor.start_xyz: must hold exactly 3 items, got 2"),
        (_set("conveyor", "direction", [1, 0, 0, 0]), "conveyor.direction: must hold exactly 3 items, got 4"),
        (_set("bins", []), "bins: must hold at least 1 items, got 0"),
        (_set("bins", PAPER["bins"][:1] * 33), "bins: must hold at most 32 items, got 33"),
        (_set("materials", {}), "materials: must have at least 1 entries, got 0"),
        (
            _set("materials", {f"m{i}": {"value": 1, "color": "red"} for i in range(33)}),
            "materials: must have at most 32 entries, got 33",
        ),
        (_set("materials", "", {"value": 1, "color": "red"}), "materials: a field name must not be empty"),
        (
            _set("materials", "a\nb", {"value": 1, "color": "red"}),
            'materials: a field name must be one line of text: no control characters or line breaks, got "a\\nb"',
        ),
        (
            _set("materials", "m" * 65, {"value": 1, "color": "red"}),
            'materials: a field name must be at most 64 characters long, got "'
            + "m" * 40
            + '..." (65 characters)',
        ),
        (_set("name", ""), "name: must not be empty"),
        (
            _set("name", "x" * 201),
            'name: must be at most 200 characters long, got "' + "x" * 40 + '..." (201 characters)',
        ),
        (
            _set("name", "a\u2028b"),
            'name: must be one line of text: no control characters or line breaks, got "a\\u2028b"',
        ),
        (
            _set("format", "sortcell.scene/3"),
            'format: must be one of "sortcell.scene/1", "sortcell.scene/2", got "sortcell.scene/3"',
        ),
        (
            _set("robot", "id", "r 1"),
            'robot.id: must be the robot\'s id in its line (a single robot is r1), got "r 1"',
        ),
        (
            _set("robot", "track", {"enter_m": 0, "exit_m": 1, "extra": 2}),
            "robot.track: Additional properties are not allowed ('extra' was unexpected)",
        ),
        (
            _set("robot", "track", {"enter_m": 0, "exit_m": 1, "x" * 300: 2}),
            "robot.track: Additional properties are not allowed ('" + "x" * 160 + "...",
        ),
        # the shallowest error first, then the first field in order of its path
        (
            lambda d: (_set("conveyor", "speed", 0)(d), _set("name", 5)(d)),
            "name: must be a string, got 5",
        ),
        (
            lambda d: (_set("conveyor", "width", 0)(d), _set("conveyor", "speed", 0)(d)),
            "conveyor.speed: must be at least 0.001, got 0",
        ),
        (
            lambda d: (_set("cubes", 3, "size", 1)(d), _set("cubes", 1, "size", 1)(d)),
            "cubes[1].size: must be at most 0.5, got 1",
        ),
    ],
)
def test_schema_error_names_the_field_in_plain_words(edit, message):
    assert schema_error(SCENE, _paper(edit)) == message


@pytest.mark.parametrize(
    ("pointer", "root", "data", "message"),
    [
        ("/properties/format", ("format",), "x", 'format: must be "sortcell.program/1", got "x"'),
        (
            "/properties/robot/properties/joint_names",
            ("robot", "joint_names"),
            ["j1", "j1"],
            "robot.joint_names: must not hold the same item twice",
        ),
        (
            "/properties/planner",
            ("planner",),
            {"name": "x", "seed": 1.5, "params": {}, "plan_time_s": 0},
            "planner.seed: must be a whole number or null, got 1.5",
        ),
        ("/properties/planner", ("planner",), {"name": "x", "seed": None, "params": {}, "plan_time_s": 0}, None),
        (
            "/properties/planner",
            ("planner",),
            {"name": "x", "seed": 2**64, "params": {}, "plan_time_s": 0},
            "planner.seed: must be at most 18446744073709551615, got 184467440737...",
        ),
        ("/$defs/event/properties/bin", (), 5, "(top level): 5 is not valid under any of the given schemas"),
        ("/properties/format", (), "sortcell.program/1", None),
    ],
)
def test_schema_error_checks_one_part_of_a_schema(pointer, root, data, message):
    assert schema_error(PROGRAM, data, root=root, pointer=pointer) == message


def test_schema_error_words_a_pattern_without_a_description():
    assert schema_error(CELL, "r 1", pointer="/$defs/robot_id") == (
        '(top level): must match the pattern ^[A-Za-z0-9_-]{1,32}$, got "r 1"'
    )
    assert schema_error(CELL, "r1", pointer="/$defs/robot_id") is None


def test_schema_error_names_fields_from_root():
    assert schema_error(SCENE, _paper(_set("name", 5)), root=("scene",)) == "scene.name: must be a string, got 5"
    assert schema_error(SCENE, None, root=("scene", 2)) == "scene[2]: must be an object, got null"


@pytest.fixture(scope="module")
def small_schema(tmp_path_factory):
    """A schema of the keywords the formats do not use today, written to a file as schema_error reads them."""
    path = tmp_path_factory.mktemp("schema") / "small.schema.json"
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "type": "object",
        "properties": {
            "lt": {"type": "number", "exclusiveMaximum": 1.5},
            "step": {"multipleOf": 0.25},
            "code": {"type": "string", "minLength": 3},
            "flag": {"type": ["array", "boolean"]},
            "few": {"type": "array", "maxItems": 2},
            "keys": {"type": "object", "propertyNames": {"pattern": "^[a-z]+$"}},
        },
    }
    path.write_text(json.dumps(schema))
    return path


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"lt": 1.5}, "lt: must be less than 1.5, got 1.5"),
        ({"step": 0.3}, "step: must be a multiple of 0.25, got 0.3"),
        ({"code": "ab"}, "code: must be at least 3 characters long"),
        ({"flag": 1}, "flag: must be an array or true or false, got 1"),
        ({"few": [1, 2, 3]}, "few: must hold at most 2 items, got 3"),
        ({"keys": {"A": 1}}, 'keys: a field name must match the pattern ^[a-z]+$, got "A"'),
        ({"lt": 1.25, "step": 0.5, "code": "abc", "flag": False, "few": [], "keys": {"a": 1}}, None),
    ],
)
def test_schema_error_words_the_other_keywords(small_schema, data, message):
    assert schema_error(small_schema, data) == message
