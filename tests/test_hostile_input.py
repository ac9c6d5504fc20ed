"""Hostile files, generated: whatever scene, robot.json or program a user writes gets a result or one line.

Property-based (hypothesis): start from real files (scenes/paper.json, robots/<name>/robot.json and a
program written by the real exporter), change one field, or every number below one field, to a hostile
value (an integer of hundreds of digits, 1e308, -0.0, NaN, nesting 1,000 levels deep, a wrong type, a
giant string ...) and check the outcome: exit 2 with exactly one line `sortcell: error: <file>: ...` and
no traceback, or a valid result that keeps the limits the README states. Most examples run in-process; a
bounded sample runs the real CLI in a subprocess, whose timeout is the "no hang" check. Examples are
derandomized, so a run is reproducible.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st

from app.cli.main import main
from app.errors import RobotError, SceneError
from app.io.strict_json import read_json, schema_error
from app.paths import DEFAULT_SCENE, ROBOTS_DIR
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.programs.format import SCHEMA_PATH as PROGRAM_SCHEMA
from app.programs.format import ProgramError, load_program, write_program_json
from app.world.robot import load_robot
from app.world.scene_file import SCHEMA_PATH as SCENE_SCHEMA
from app.world.scene_file import load_scene
from tests.support.problems import paper_problem

PAPER = json.loads(DEFAULT_SCENE.read_text())
ROBOT_SPECS = {name: json.loads((ROBOTS_DIR / name / "robot.json").read_text()) for name in ("arm4", "scara4")}
PLANNER = {"name": "sequential", "seed": None, "params": {}, "plan_time_s": 0.0}
SUBPROCESS_TIMEOUT_S = 120  # a run that takes longer has hung (a refusal takes about 2 s, a plan about 5 s)


# ---------------------------------------------------------------------------------------- mutations
@dataclass(frozen=True)
class Raw:
    """JSON text that no Python value dumps to: NaN, 1e999, nesting far too deep ..."""

    text: str


@dataclass(frozen=True)
class Mutation:
    path: tuple[Any, ...]
    mode: str  # "set", "every number below", "delete" or "extra field"
    value: Any


MARK = "\u0000hostile\u0000"  # a string no real file holds: replaced by a Raw's text after dumping
RAW = [
    Raw("9" * 400),
    Raw("-" + "7" * 350),
    Raw("1" + "0" * 308),  # 1e308 written as an integer: a finite float, an absurd value
    Raw("1e999"),
    Raw("-1e999"),
    Raw("NaN"),
    Raw("Infinity"),
    Raw("-Infinity"),
    Raw("[" * 1000 + "]" * 1000),
    Raw('{"a": ' * 40 + "0" + "}" * 40),
]
EDGE = [1e308, -1e308, 1.7976931348623157e308, 1e200, -1e200, 5e-324, -0.0, 0, -1, 1e-300, 2**63, None]
EDGE += [True, False, "abc", "", "x" * 100_000, "two\nlines", "\u2028", [], {}, [1e200, 1e200, 1e200], [0, 0, 0]]
HOSTILE = st.one_of(
    st.sampled_from(RAW),
    st.sampled_from(EDGE),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=30),
)


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every field of a document; of a long list only the first two items and the last."""
    if isinstance(node, dict):
        items = list(node.items())
    elif isinstance(node, list):
        keep = sorted({0, 1, len(node) - 1} & set(range(len(node))))
        items = [(k, node[k]) for k in keep]
    else:
        return []
    out = []
    for key, value in items:
        out.append((*prefix, key))
        out += _paths(value, (*prefix, key))
    return out


def mutations(base: Any) -> st.SearchStrategy[Mutation]:
    return st.builds(
        Mutation,
        path=st.sampled_from(_paths(base)),
        mode=st.sampled_from(["set", "set", "every number below", "delete", "extra field"]),
        value=HOSTILE,
    )


def _numbers_to(node: Any, value: Any) -> Any:
    if isinstance(node, dict):
        return {k: _numbers_to(v, value) for k, v in node.items()}
    if isinstance(node, list):
        return [_numbers_to(v, value) for v in node]
    if isinstance(node, int | float) and not isinstance(node, bool):
        return value
    return node


def mutated_text(base: Any, m: Mutation) -> str:
    """The JSON text of `base` with the mutation applied."""
    doc = copy.deepcopy(base)
    value = MARK if isinstance(m.value, Raw) else m.value
    *parents, last = m.path
    parent = doc
    for key in parents:
        parent = parent[key]
    if m.mode == "set":
        parent[last] = value
    elif m.mode == "every number below":
        parent[last] = _numbers_to(parent[last], value)
    elif m.mode == "delete":
        del parent[last]
    else:
        target = parent[last] if isinstance(parent[last], dict) else parent
        if isinstance(target, dict):
            target["extra"] = value
        else:
            parent[last] = value
    text = json.dumps(doc)
    return text.replace(json.dumps(MARK), m.value.text) if isinstance(m.value, Raw) else text


# ------------------------------------------------------------------------------------------ outcome
def assert_one_plain_line(message: str, file: Path) -> None:
    """One line naming the file (and a field), no traceback, no Python repr, no giant value echoed back."""
    assert message.startswith(f"{file}: ") or message.startswith(f"{file.parent}/"), message
    assert "\n" not in message and "Traceback" not in message, message
    assert len(message) < 600, message  # long strings, numbers and field paths are cut short
    assert not re.search(r"\bNone\b|is not of type|is a required property|'\w+' is", message), message


def run_cli(*args: str) -> tuple[int, str, str]:
    """The real CLI in-process: exit code, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def assert_refused_by_the_cli(code: int, stderr: str, file: Path) -> None:
    assert code == 2, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("sortcell: error: "), stderr
    assert_one_plain_line(lines[0].removeprefix("sortcell: error: "), file)


def assert_scene_within_limits(scene) -> None:
    """The README's limits, restated: every sum and product the planner forms from the scene is finite."""
    conv = scene.conveyor
    assert 0.001 <= conv.speed <= 10 and 0.005 <= conv.length <= 1000 and 0.005 <= conv.width <= 10
    assert conv.length / conv.speed <= 3600
    assert 1 <= len(scene.cubes) <= 200 and 1 <= len(scene.bins) <= 32
    values = [scene.value_of(c) for c in scene.cubes]
    assert all(1e-6 <= v <= 1e6 for v in values) and sum(values) <= 200 * 1e6
    for i, cube in enumerate(scene.cubes):
        assert 0.005 <= cube.size <= min(0.5, conv.width)
        assert np.all(np.abs(cube.xyz) <= 1000)
        assert 0 <= scene.leave_time(i) <= 3600 + 1e-3 / conv.speed  # may start up to 1 mm before the belt
    for bn in scene.bins:
        assert np.all((bn.size_xyz > 0) & (bn.size_xyz <= 10)) and np.all(np.abs(bn.center_xyz) <= 1000)
    assert abs(scene.robot.base_yaw) <= 2 * math.pi and np.all(np.abs(scene.robot.base_xyz) <= 1000)
    assert np.all(np.isfinite(scene.p_world_cubes(3600.0)))
    assert math.isclose(float(np.linalg.norm(conv.direction)), 1.0)


SETTINGS = settings(derandomize=True, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


# -------------------------------------------------------------------------------- scenes, in-process
@pytest.mark.slow
@settings(SETTINGS, max_examples=200)
@given(m=mutations(PAPER))
def test_a_hostile_scene_loads_within_the_limits_or_the_cli_refuses_it_in_one_line(m):
    note(repr(m)[:300])
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "scene.json"
        path.write_text(mutated_text(PAPER, m))
        try:
            scene = load_scene(path)
        except SceneError as exc:
            event("refused")
            assert_one_plain_line(str(exc), path)
            code, _, stderr = run_cli("simulate", "--scene", str(path))
            assert_refused_by_the_cli(code, stderr, path)
        else:
            event("accepted")
            assert_scene_within_limits(scene)


# -------------------------------------------------------------------------------- robots, in-process
@pytest.mark.slow
@settings(SETTINGS, max_examples=100)
@given(name=st.sampled_from(sorted(ROBOT_SPECS)), data=st.data())
def test_a_hostile_robot_json_loads_within_the_limits_or_is_refused_in_one_line(name, data):
    m = data.draw(mutations(ROBOT_SPECS[name]))
    note(repr(m)[:300])
    with tempfile.TemporaryDirectory() as folder:
        shutil.copytree(ROBOTS_DIR / name, Path(folder) / name)
        spec_path = Path(folder) / name / "robot.json"
        spec_path.write_text(mutated_text(ROBOT_SPECS[name], m))
        try:
            robot = load_robot(name, robots_dir=Path(folder))
        except RobotError as exc:
            event("refused")
            assert_one_plain_line(str(exc), spec_path)
        else:
            event("accepted")
            assert np.all((robot.acceleration_limits > 0) & (robot.acceleration_limits <= 1e5))
            assert np.all((robot.velocity_limits > 0) & (robot.velocity_limits <= 1e4))
            assert np.all(np.abs(robot.home_q) <= 1000) and robot.within_limits(robot.home_q)
            assert 0 < robot.approach_height <= 1 and 0 < robot.drop_clearance <= 1
            for dwell in (robot.approach_time_s, robot.grip_dwell_s, robot.release_dwell_s):
                assert 0 < dwell <= 10


# ------------------------------------------------------------------------------ programs, in-process
@pytest.fixture(scope="module")
def exported_program(tmp_path_factory) -> dict[str, Any]:
    """A program of the paper scene as the real exporter writes it (the first three cubes in arrival order)."""
    path = tmp_path_factory.mktemp("program") / "paper.program.json"
    write_program_json(path, compile_program(simulate(paper_problem(), ["c1", "c2", "c3"]), planner=PLANNER))
    return json.loads(path.read_text())


@pytest.mark.slow
@settings(SETTINGS, max_examples=40)
@given(data=st.data())
def test_a_hostile_program_is_verified_or_refused_in_one_line(exported_program, data):
    m = data.draw(mutations(exported_program))
    note(repr(m)[:300])
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "program.json"
        path.write_text(mutated_text(exported_program, m))
        code, stdout, stderr = run_cli("verify", str(path))
        event(f"exit {code}")
        if code == 2:
            assert_refused_by_the_cli(code, stderr, path)
        else:  # a valid verdict: every check passed (0), or one line per failed check (1)
            assert code in (0, 1) and stderr == "", (code, stderr)
            assert ("valid" in stdout) if code == 0 else stdout.strip(), stdout


def test_the_exported_program_itself_verifies(exported_program, tmp_path):
    path = tmp_path / "program.json"
    path.write_text(json.dumps(exported_program))
    code, stdout, stderr = run_cli("verify", str(path))
    assert code == 0 and stdout.startswith(f"{path}: valid") and stderr == "", (code, stdout, stderr)


# ------------------------------------------------------------------------- the real CLI, subprocess
def sortcell(*args: str) -> subprocess.CompletedProcess[str]:
    """`sortcell ARGS` in a fresh process; a timeout here means the run hung."""
    return subprocess.run(
        [sys.executable, "-m", "app", *args], capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S
    )


def assert_cli_outcome(out: subprocess.CompletedProcess[str], file: Path, ok_codes: tuple[int, ...]) -> None:
    assert "Traceback" not in out.stderr, out.stderr
    if out.returncode == 2:
        assert_refused_by_the_cli(out.returncode, out.stderr, file)
    else:
        assert out.returncode in ok_codes and out.stderr == "", (out.returncode, out.stderr)


@pytest.mark.slow
@settings(SETTINGS, max_examples=5)
@given(m=mutations(PAPER), command=st.sampled_from(["plan", "simulate"]))
def test_the_real_cli_plans_or_refuses_a_hostile_scene_without_hanging(m, command):
    note(repr(m)[:300])
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "scene.json"
        path.write_text(mutated_text(PAPER, m))
        out = sortcell(command, "--scene", str(path))
        event(f"{command}: exit {out.returncode}")
        assert_cli_outcome(out, path, ok_codes=(0,))
        if out.returncode == 0:
            assert "total value" in out.stdout or "value" in out.stdout


@pytest.mark.slow
@settings(SETTINGS, max_examples=3)
@given(data=st.data())
def test_the_real_cli_verifies_or_refuses_a_hostile_program_without_hanging(exported_program, data):
    m = data.draw(mutations(exported_program))
    note(repr(m)[:300])
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "program.json"
        path.write_text(mutated_text(exported_program, m))
        out = sortcell("verify", str(path))
        event(f"exit {out.returncode}")
        assert_cli_outcome(out, path, ok_codes=(0, 1))


def _scene_at_its_limits() -> dict[str, Any]:
    """The paper cell at its limits at once: values from 0.000001 to 1e6 points, a 100 m belt ridden for 3333 s."""
    data = copy.deepcopy(PAPER)
    for name, value in (("plastic", 0.000001), ("wood", 1_000_000), ("metal", 999_999.5)):
        data["materials"][name]["value"] = value
    data["conveyor"].update(length=100, speed=0.03)
    return data


@pytest.mark.slow
def test_every_planner_plans_a_scene_at_its_limits_with_finite_totals(tmp_path):
    path = tmp_path / "limits.json"
    path.write_text(json.dumps(_scene_at_its_limits()))
    out = sortcell(
        "compare", "--scenes", str(path), "--planners", "ga,ga-paper,exact"
    )  # one process, three planners
    assert out.returncode == 0, out.stderr
    assert all(p in out.stdout for p in ("ga", "ga-paper", "exact"))
    assert not re.search(r"\binf\b|\bnan\b", out.stdout, flags=re.IGNORECASE), out.stdout


# ------------------------------------------------------------------ the reader and the messages
def _nested(levels: int) -> str:
    """A scene whose extra field holds `levels` nested arrays: the file is levels + 1 deep."""
    return DEFAULT_SCENE.read_text().replace(
        '"description"', '"extra": ' + "[" * levels + "]" * levels + ', "description"', 1
    )


@pytest.mark.parametrize("levels, refused", [(31, False), (32, True), (1000, True), (100_000, True)])
def test_nesting_up_to_32_levels_is_read_and_deeper_is_refused_naming_the_field(tmp_path, levels, refused):
    path = tmp_path / "deep.json"
    path.write_text(_nested(levels))
    if not refused:
        assert read_json(path, SceneError)["extra"] is not None
        return
    with pytest.raises(SceneError) as err:
        read_json(path, SceneError)
    assert str(err.value).startswith(f"{path}: extra[0][0]") and str(err.value).endswith(
        "...: nested more than 32 levels deep"
    ), str(err.value)


@pytest.mark.parametrize(
    "number, shown",
    [
        ("9" * 400, "999999999999..."),  # too large for any float
        ("-" + "9" * 309, "-99999999999..."),
        ("1e999", "1e999"),
        ("-1E400", "-1E400"),
        ("NaN", "NaN"),
        ("-Infinity", "-Infinity"),
    ],
)
def test_a_number_no_float_can_hold_is_refused_naming_its_field_and_shown_short(tmp_path, number, shown):
    path = tmp_path / "n.json"
    path.write_text(DEFAULT_SCENE.read_text().replace('"base_yaw": 0.0', f'"base_yaw": {number}'))
    with pytest.raises(SceneError) as err:
        read_json(path, SceneError)
    assert str(err.value) == f"{path}: robot.base_yaw: must be a finite number, got {shown}"


def test_an_integer_of_300_digits_reads_as_a_number_and_the_schema_shows_12_characters(tmp_path):
    path = tmp_path / "n.json"
    path.write_text(DEFAULT_SCENE.read_text().replace('"speed": 0.03', '"speed": 1' + "0" * 299))
    with pytest.raises(SceneError) as err:
        load_scene(path)
    assert str(err.value) == f"{path}: conveyor.speed: must be at most 10, got 100000000000..."


def test_a_key_given_twice_is_refused_naming_the_object(tmp_path):
    path = tmp_path / "twice.json"
    path.write_text(DEFAULT_SCENE.read_text().replace('"speed": 0.03', '"speed": 0.03, "speed": 0.3'))
    with pytest.raises(SceneError, match=r"twice.json: conveyor: the field speed is given twice$"):
        read_json(path, SceneError)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(robot=None), "robot: must be an object, got null"),
        (lambda d: d["conveyor"].update(speed="abc"), 'conveyor.speed: must be a number, got "abc"'),
        (lambda d: d["conveyor"].update(speed=True), "conveyor.speed: must be a number, got true"),
        (
            lambda d: d["conveyor"].update(direction={}),
            "conveyor.direction: must be an array, got an empty object",
        ),
        (lambda d: d["cubes"][0].pop("size"), "cubes[0]: missing the required field size"),
        (
            lambda d: d.update(format="sortcell.scene/3"),
            'format: must be one of "sortcell.scene/1", "sortcell.scene/2", got "sortcell.scene/3"',
        ),
        (lambda d: d["robot"].update(base_xyz=[0, 0]), "robot.base_xyz: must hold exactly 3 items, got 2"),
        (
            lambda d: d["robot"].update(model=""),
            "robot.model: must not be empty",
        ),
        (
            lambda d: d["cubes"][0].update(id="c\n1"),
            'cubes[0].id: must be one line of text: no control characters or line breaks, got "c\\n1"',
        ),
        (lambda d: d["cubes"][0].update(id=""), "cubes[0].id: must not be empty"),
        (
            lambda d: d["cubes"][0].update(id="c" * 5000),
            'cubes[0].id: must be at most 64 characters long, got "cccccccccccccccccccccccccccccccccccccccc..." '
            "(5000 characters)",
        ),
        (
            lambda d: d["materials"].update({"m" * 65: {"value": 1, "color": "red"}}),
            "materials: a field name must be at most 64 characters long",
        ),
    ],
)
def test_schema_errors_are_plain_words_with_values_as_json(edit, message):
    data = copy.deepcopy(PAPER)
    edit(data)
    assert schema_error(SCENE_SCHEMA, data).startswith(message)


def test_a_program_s_embedded_scene_is_held_to_the_scene_format_s_limits(exported_program, tmp_path):
    data = copy.deepcopy(exported_program)
    data["scene"]["materials"]["wood"]["value"] = 1e308
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ProgramError) as err:
        load_program(path)
    assert str(err.value) == f"{path}: scene.materials.wood.value: must be at most 1000000, got 1e+308"


PROGRAM_LIMITS = [
    (("trajectory", "dt"), 0.0001, None),
    (("trajectory", "dt"), 0.00009, "trajectory.dt: must be at least 0.0001, got 9e-05"),
    (("trajectory", "dt"), 1.5, "trajectory.dt: must be at most 1, got 1.5"),
    (("trajectory", "t", 1), 86400.5, "trajectory.t[1]: must be at most 86400, got 86400.5"),
    (("trajectory", "q", 1, 0), 1000.5, "trajectory.q[1][0]: must be at most 1000, got 1000.5"),
    (("instructions", 0, "duration"), 1e308, "instructions[0].duration: must be at most 86400, got 1e+308"),
    (("events", 0, "t"), -0.5, "events[0].t: must be at least 0, got -0.5"),
    (("robot", "base_yaw"), 7.0, "robot.base_yaw: must be at most 6.283185307, got 7.0"),
    (
        ("robot", "limits", "acceleration", 0),
        1e6,
        "robot.limits.acceleration[0]: must be at most 100000, got 1000000.0",
    ),
    (
        ("summary", "total_value"),
        1e11 + 1,
        "summary.total_value: must be at most 100000000000, got 100000000001...",
    ),
    (("planner", "seed"), 2**64, "planner.seed: must be at most 18446744073709551615, got 184467440737..."),
]


@pytest.mark.parametrize("where, value, message", PROGRAM_LIMITS)
def test_the_program_format_s_limits_hold_just_inside_and_refuse_just_past(
    exported_program, where, value, message
):
    data = copy.deepcopy(exported_program)
    node = data
    for key in where[:-1]:
        node = node[key]
    node[where[-1]] = value
    assert schema_error(PROGRAM_SCHEMA, data) == message


def test_a_bad_number_under_an_odd_key_is_named_on_one_line(tmp_path):
    path = tmp_path / "odd.json"
    path.write_text(
        DEFAULT_SCENE.read_text().replace('"description"', '"x\\n\\u2028y": {"a b": [1e999]}, "description"')
    )
    with pytest.raises(SceneError) as err:
        read_json(path, SceneError)
    assert str(err.value) == f'{path}: ["x\\n\\u2028y"]["a b"][0]: must be a finite number, got 1e999'


def test_a_file_past_the_size_limit_is_refused_without_reading_it_all(tmp_path, monkeypatch):
    monkeypatch.setattr("app.io.strict_json.MAX_FILE_BYTES", 2**20)  # 1 MB, so the test stays small
    big = tmp_path / "big.json"
    big.write_text(" " * 2**20 + "{}")
    with pytest.raises(SceneError, match=f"^{re.escape(str(big))}: more than the 1 MB a file may have$"):
        read_json(big, SceneError)
    inside = tmp_path / "inside.json"
    inside.write_text(" " * (2**20 - 2) + "{}")  # exactly 1 MB: read
    assert read_json(inside, SceneError) == {}


@pytest.mark.parametrize(
    "path, kind", [("/dev/zero", "a character device"), ("/dev/null", "a character device"), (".", "a folder")]
)
def test_a_device_or_a_folder_is_refused_as_not_a_regular_file_before_any_read(path, kind):
    with pytest.raises(SceneError) as err:
        read_json(Path(path), SceneError)  # /dev/zero would read forever without the size cap
    assert str(err.value) == f"{path}: is {kind}, not a regular file"


ROBOT_LIMITS = [  # (field, value, None when arm4 must still load, else the words of the refusal)
    ("grip_dwell_s", 10, None),
    ("grip_dwell_s", 10.001, "grip_dwell_s: must be a number more than 0 and at most 10, got 10.001"),
    ("grip_dwell_s", -0.0, "grip_dwell_s: must be a number more than 0 and at most 10, got -0.0"),
    ("approach_height", 1, None),
    ("approach_height", 1.5, "approach_height: must be a number more than 0 and at most 1, got 1.5"),
    ("acceleration_limits", [100_000, 10, 10, 15], None),
    (
        "acceleration_limits",
        [100_001, 10, 10, 15],
        "acceleration_limits[0]: must be more than 0 and at most 100000",
    ),
    ("acceleration_limits", [8, 10, 10], "acceleration_limits: must be 4 finite numbers, got an array of 3 items"),
    ("home_q", [0, 0.2, 0.3, True], "home_q: must be 4 finite numbers"),
    ("urdf", "../scara4/robot.urdf", "urdf: must be a path inside the robot's folder"),
    ("tool_frame", 7, "tool_frame: must be a name of 1 to 255 characters, got 7"),
]


@pytest.mark.parametrize("field, value, words", ROBOT_LIMITS)
def test_robot_json_limits_hold_just_inside_and_refuse_just_past(tmp_path, field, value, words):
    shutil.copytree(ROBOTS_DIR / "arm4", tmp_path / "arm4")
    spec_path = tmp_path / "arm4" / "robot.json"
    spec_path.write_text(json.dumps({**ROBOT_SPECS["arm4"], field: value}))
    if words is None:
        load_robot("arm4", robots_dir=tmp_path)
        return
    with pytest.raises(RobotError) as err:
        load_robot("arm4", robots_dir=tmp_path)
    assert str(err.value).startswith(f"{spec_path}: {words}"), str(err.value)


def test_a_urdf_joint_limit_no_float_holds_is_refused_naming_the_joint(tmp_path):
    shutil.copytree(ROBOTS_DIR / "arm4", tmp_path / "arm4")
    urdf = tmp_path / "arm4" / "robot.urdf"
    text = urdf.read_text()
    first = re.search(r'velocity="[^"]+"', text)
    assert first is not None
    urdf.write_text(text.replace(first.group(), 'velocity="1e999"', 1))
    with pytest.raises(RobotError, match=r"robot.urdf: joint \w+: limits must be .* velocity inf$"):
        load_robot("arm4", robots_dir=tmp_path)
