"""Programs as a post-processor meets them: instructions, plain JSON, the schema, CSV, atomic files, golden."""

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from app.paths import DATA_ROOT, DEFAULT_SCENE
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.programs.format import ProgramError, load_program, write_program_json, write_trajectory_csv
from tests.golden.regenerate import GOLDEN, PLANNER, arrival_order, golden_view, paper_program_dict
from tests.support.independent import assert_close_to_golden
from tests.support.schemas import check_schema, validator_for


@pytest.fixture(scope="module")
def paper_program(paper_problem):
    problem = paper_problem()
    return compile_program(simulate(problem, arrival_order(problem.scene)), planner=PLANNER)


@pytest.fixture(scope="module")
def schema_validator():
    check_schema("program")
    return validator_for("program")


def test_the_committed_schema_is_valid_and_accepts_the_paper_program(paper_program, schema_validator):
    errors = list(schema_validator.iter_errors(paper_program.to_dict()))
    assert errors == []


@pytest.mark.parametrize("robot", ["arm4", "scara4", "gantry4"])
def test_programs_of_random_orders_validate_against_the_schema(robot, schema_validator, random_problem):
    problem = random_problem(1, robot=robot)
    order = list(np.random.default_rng(7).permutation(problem.n_cubes))
    data = compile_program(simulate(problem, order), planner=PLANNER).to_dict()
    assert list(schema_validator.iter_errors(data)) == []


def test_each_pick_reads_movej_wait_movel_grip_track_movel_movej_release(paper_program):
    types = [ins.type for ins in paper_program.instructions]
    picks, k = [], 0
    while k < len(types):
        n = types.index("Release", k) + 1
        picks.append([t for t in types[k:n] if t != "Wait"])
        k = n
    assert len(picks) == len(paper_program.summary["picked"])
    assert all(p == ["MoveJ", "MoveL", "Grip", "Track", "MoveL", "MoveJ", "Release"] for p in picks)
    phases = [ins.phase for ins in paper_program.instructions if ins.type == "MoveL"]
    assert phases == ["approach", "retreat"] * len(picks)
    assert all(ins.tracking for ins in paper_program.instructions if ins.type == "MoveL")


def test_grip_and_release_instructions_name_the_cube_and_bin_of_their_events(paper_program, paper_problem):
    scene = paper_problem().scene
    grips = [ins for ins in paper_program.instructions if ins.type == "Grip"]
    releases = [ins for ins in paper_program.instructions if ins.type == "Release"]
    events = paper_program.events
    assert [(e.cube, e.t) for e in events if e.type == "grip"] == [(g.cube, g.t) for g in grips]
    assert [(e.cube, e.bin, e.t) for e in events if e.type == "release"] == [
        (r.cube, r.bin, r.t) for r in releases
    ]
    assert all(g.duration == 0.0 for g in grips)
    for r in releases:
        assert r.bin == scene.cubes[scene.cube_index(r.cube)].material
        assert r.duration == pytest.approx(paper_problem().robot.release_dwell_s)


def test_instructions_are_contiguous_from_zero_to_the_cycle_time(paper_program):
    t_end = 0.0
    for ins in paper_program.instructions:
        assert ins.t == pytest.approx(t_end, abs=1e-9)
        t_end = ins.t + ins.duration
    assert paper_program.summary["cycle_time_s"] == pytest.approx(t_end, abs=1e-9)


def test_to_dict_holds_only_plain_json_types_with_the_required_fields(paper_program):
    data = paper_program.to_dict()

    def walk(node):
        if isinstance(node, dict):
            assert all(type(k) is str for k in node)
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
        else:
            assert node is None or type(node) in (str, float, int, bool), type(node)

    walk(data)
    json.dumps(data, allow_nan=False)
    assert data["format"] == "sortcell.program/1"
    assert set(data) >= {"robot", "scene", "planner", "summary", "instructions", "events", "trajectory"}
    assert data["planner"] == PLANNER


def test_the_program_carries_the_scene_exactly_as_its_file_has_it(paper_program):
    assert paper_program.to_dict()["scene"] == json.loads(DEFAULT_SCENE.read_text())


def test_the_robot_record_names_a_urdf_relative_to_the_repository_root(paper_program):
    robot = paper_program.to_dict()["robot"]
    assert not Path(robot["urdf"]).is_absolute()
    assert (DATA_ROOT / robot["urdf"]).is_file()
    assert robot["tool_frame"] == "tool"
    assert len(robot["joint_names"]) == len(robot["limits"]["position"]) == 4


def test_the_summary_counts_every_material_and_says_why_cubes_were_skipped(paper_program, paper_problem):
    s = paper_program.summary
    scene = paper_problem().scene
    assert set(s["per_material"]) == set(scene.materials)
    assert sum(s["per_material"].values()) == len(s["picked"])
    assert s["total_value"] == sum(scene.value_of(scene.cubes[scene.cube_index(c)]) for c in s["picked"])
    skipped = {x["cube"] for x in s["skipped"]}
    assert skipped | set(s["picked"]) == {c.id for c in scene.cubes}
    assert all(x["reason"] for x in s["skipped"])


def test_written_json_loads_back_to_the_same_program(paper_program, tmp_path):
    path = tmp_path / "program.json"
    write_program_json(path, paper_program)
    assert load_program(path) == paper_program.to_dict()  # floats survive exactly


def test_the_csv_has_a_header_and_one_row_per_sample_that_parse_back(paper_program, tmp_path):
    path = tmp_path / "traj.csv"
    write_trajectory_csv(path, paper_program)
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["t", "base_yaw", "shoulder", "elbow", "wrist_pitch"]
    assert len(rows) == 1 + len(paper_program.t)
    values = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(values[:, 0], paper_program.t, rtol=0, atol=1e-12)  # t: exact multiples of dt
    np.testing.assert_allclose(values[:, 1:], paper_program.q, rtol=0, atol=0.5e-9 + 1e-15)  # 9 decimals


def test_writing_into_a_missing_folder_fails_and_creates_nothing(paper_program, tmp_path):
    for write in (write_program_json, write_trajectory_csv):
        with pytest.raises(FileNotFoundError):
            write(tmp_path / "missing" / "out", paper_program)
    assert list(tmp_path.iterdir()) == []


def test_a_write_that_fails_halfway_keeps_the_old_file_and_leaves_no_temporary(paper_program, tmp_path):
    old = "old contents\n"
    csv_path, json_path = tmp_path / "traj.csv", tmp_path / "program.json"
    csv_path.write_text(old)
    json_path.write_text(old)
    short = dataclasses.replace(paper_program, q=paper_program.q[:-1])  # rows run out on the last sample
    with pytest.raises(ValueError):
        write_trajectory_csv(csv_path, short)
    broken = dataclasses.replace(paper_program, planner={**PLANNER, "params": {"x": math.nan}})
    with pytest.raises(ValueError):
        write_program_json(json_path, broken)
    assert csv_path.read_text() == old and json_path.read_text() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["program.json", "traj.csv"]


@pytest.mark.parametrize(
    "planner, field",
    [
        ({"name": "ga", "seed": 1, "params": {}}, "plan_time_s"),
        ({"name": "", "seed": 1, "params": {}, "plan_time_s": 0.0}, "planner.name"),
        ({"name": "ga", "seed": 1.5, "params": {}, "plan_time_s": 0.0}, "planner.seed"),
        ({"name": "ga", "seed": 1, "params": [], "plan_time_s": 0.0}, "planner.params"),
        ({"name": "ga", "seed": 1, "params": {}, "plan_time_s": -1.0}, "planner.plan_time_s"),
        ({"name": "ga", "seed": 1, "params": {"w": object()}, "plan_time_s": 0.0}, "planner.params.w"),
    ],
)
def test_compiling_refuses_a_planner_record_naming_the_bad_field(planner, field, paper_problem):
    problem = paper_problem()
    sim = simulate(problem, ["c1"])
    with pytest.raises(ProgramError, match=field):
        compile_program(sim, planner=planner)


def test_planner_params_from_numpy_become_plain_json(paper_problem):
    problem = paper_problem()
    planner = {"name": "ga", "seed": np.int64(3), "params": {"pop": np.int32(40), "pm": np.float64(0.1)}}
    program = compile_program(simulate(problem, ["c1"]), planner={**planner, "plan_time_s": 0.5})
    assert program.to_dict()["planner"] == {
        "name": "ga",
        "seed": 3,
        "params": {"pop": 40, "pm": 0.1},
        "plan_time_s": 0.5,
    }
    assert type(program.to_dict()["planner"]["params"]["pop"]) is int


def _edit(data, where, value):
    node = data
    for key in where[:-1]:
        node = node[key]
    if value is KeyError:
        del node[where[-1]]
    else:
        node[where[-1]] = value


@pytest.mark.parametrize(
    "where, value, field",
    [
        (("trajectory",), KeyError, "(top level)"),
        (("format",), "sortcell.program/2", "format"),
        (("instructions", 0, "type"), "MoveC", "instructions[0].type"),
        (("instructions", 3, "cube"), KeyError, "instructions[3]"),
        (("events", 1, "bin"), KeyError, "events[1]"),
        (("trajectory", "dt"), 0.0, "trajectory.dt"),
        (("trajectory", "q", 5), [0.0, 0.1], "trajectory.q[5]"),
        (("trajectory", "t"), [0.0, 0.01], "trajectory.q"),
        (("robot", "limits", "velocity"), [1.0, 2.0], "robot.limits.velocity"),
        (("summary", "total_value"), "8", "summary.total_value"),
    ],
)
def test_loading_a_malformed_program_raises_one_error_naming_the_file_and_field(
    paper_program, tmp_path, where, value, field
):
    data = paper_program.to_dict()
    _edit(data, where, value)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ProgramError) as err:
        load_program(path)
    message = str(err.value)
    assert message.startswith(f"{path}: {field}")
    assert "\n" not in message


@pytest.mark.parametrize(
    "text, needle",
    [("{not json", "not valid JSON"), ('{"a": NaN}', "NaN"), ('{"a": 1e999}', "a: must be a finite number")],
)
def test_loading_broken_json_raises_one_clear_error(tmp_path, text, needle):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(ProgramError, match=needle):
        load_program(path)
    with pytest.raises(ProgramError, match="cannot read"):
        load_program(tmp_path / "nope.json")


def test_the_paper_program_matches_the_committed_golden_file_within_tolerances(paper_problem):
    want = json.loads(GOLDEN.read_text())
    got = golden_view(paper_program_dict(paper_problem()))
    assert_close_to_golden(got, want)


def test_a_cube_named_twice_in_the_order_is_picked_once_and_not_listed_as_skipped(paper_problem):
    from app.verify.program import verify_program

    problem = paper_problem()
    order = arrival_order(problem.scene)
    first = order[0]
    data = compile_program(simulate(problem, [first, *order]), planner=PLANNER).to_dict()
    first_id = problem.scene.cubes[first].id if isinstance(first, int) else first
    assert data["summary"]["picked"].count(first_id) == 1
    assert first_id not in [s["cube"] for s in data["summary"]["skipped"]]
    assert verify_program(data) == []
