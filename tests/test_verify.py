"""The verifier replays programs on its own: every exported program passes, every tampered one is caught."""

import copy
import json
import subprocess
import sys

import jsonschema
import numpy as np
import pytest

from app.program import SCHEMA_PATH, compile_program, write_program_json
from app.simulate import simulate
from app.verify import EXIT_INVALID, EXIT_MALFORMED, EXIT_VALID, verify_file, verify_program
from tests.conftest import ROBOTS, paper_problem, random_problem
from tests.golden.regenerate import PLANNER, arrival_order

SCENES = [(9, seed) for seed in range(6)] + [(20, seed) for seed in range(2)]


def _arrival(problem, rng):
    return arrival_order(problem.scene), PLANNER


def _random(problem, rng):
    order = [int(i) for i in rng.permutation(problem.n_cubes)]
    return order, {"name": "random", "seed": 0, "params": {}, "plan_time_s": 0.0}


# Every way the project turns a scene into an order; planners join this table as they arrive.
ORDERINGS = {"arrival": _arrival, "random": _random}


def _problem(robot, n_cubes, seed):
    return random_problem(seed, robot=robot) if n_cubes == 9 else random_problem(seed, n_cubes, robot)


@pytest.fixture(scope="module")
def schema_validator():
    return jsonschema.Draft202012Validator(json.loads(SCHEMA_PATH.read_text()))


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("n_cubes, seed", SCENES, ids=[f"{n}cubes-seed{s}" for n, s in SCENES])
def test_every_exported_program_verifies_on_random_scenes_for_both_robots(robot, n_cubes, seed, schema_validator):
    problem = _problem(robot, n_cubes, seed)
    rng = np.random.default_rng(seed)
    for name, ordering in ORDERINGS.items():
        order, planner = ordering(problem, rng)
        data = compile_program(simulate(problem, order), planner=planner).to_dict()
        assert list(schema_validator.iter_errors(data)) == [], name
        assert verify_program(data) == [], name
        assert data["summary"]["picked"], name


PLANNER_SCENES = [("arm4", 9, 4), ("arm4", 20, 1), ("scara4", 9, 4), ("scara4", 20, 1)]


@pytest.mark.parametrize(
    "robot, n_cubes, seed", PLANNER_SCENES, ids=[f"{r}-{n}cubes-seed{s}" for r, n, s in PLANNER_SCENES]
)
def test_every_planner_exports_programs_that_verify(robot, n_cubes, seed, schema_validator):
    planning = pytest.importorskip("app.planning")
    problem = _problem(robot, n_cubes, seed)
    for name in planning.PLANNER_NAMES:
        plan = planning.run_planner(problem, name, seed=seed)
        record = {"name": plan.planner, "seed": plan.seed, "params": plan.params, "plan_time_s": plan.plan_time_s}
        data = compile_program(simulate(problem, list(plan.order)), planner=record).to_dict()
        assert list(schema_validator.iter_errors(data)) == [], name
        assert verify_program(data) == [], name
        assert data["summary"]["total_value"] == pytest.approx(plan.value), name


def test_a_program_that_sorts_nothing_is_valid():
    data = compile_program(simulate(paper_problem(), []), planner=PLANNER).to_dict()
    assert data["instructions"] == [] and data["events"] == [] and len(data["trajectory"]["t"]) == 1
    assert verify_program(data) == []


def test_the_verifier_imports_nothing_from_the_planner():
    code = (
        "import sys, app.verify; "
        "print([m for m in ('app.problem', 'app.simulate', 'app.kinematics', 'app.planning', 'placo') "
        "if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# ------------------------------------------------------------------------------------------- tampering
@pytest.fixture(scope="module")
def paper_program():
    problem = paper_problem()
    data = compile_program(simulate(problem, arrival_order(problem.scene)), planner=PLANNER).to_dict()
    assert verify_program(data) == []
    return data


def _events(data, kind):
    return [e for e in data["events"] if e["type"] == kind]


def _instructions(data, kind, cube):
    return [x for x in data["instructions"] if x["type"] == kind and x["cube"] == cube]


def shift_grip_earlier(data):
    _events(data, "grip")[0]["t"] -= 0.2  # the tool is still 1 cm above the cube


def shift_grip_later(data):
    _events(data, "grip")[0]["t"] += 0.2  # still on the cube (it tracks it), but no Grip is there


def joint_over_limit(data):
    n = len(data["trajectory"]["q"]) // 2
    data["trajectory"]["q"][n][2] = data["robot"]["limits"]["position"][2][1] + 0.01


def joint_jerk(data):
    n = len(data["trajectory"]["q"]) // 3
    data["trajectory"]["q"][n][1] += 0.003  # 0.3 mrad/ms twice: 60 rad/s^2


def release_names_another_bin(data):
    e = _events(data, "release")[0]
    (ins,) = _instructions(data, "Release", e["cube"])
    other = next(m for m in data["scene"]["materials"] if m != e["bin"])
    e["bin"] = ins["bin"] = other


def release_over_the_wrong_bin(data):
    bins = data["scene"]["bins"]
    bins[0]["center_xyz"], bins[1]["center_xyz"] = bins[1]["center_xyz"], bins[0]["center_xyz"]


def inflate_value(data):
    data["summary"]["total_value"] += 3


def claim_another_pick_list(data):
    data["summary"]["picked"] = data["summary"]["picked"][::-1]


def grip_a_cube_twice(data):
    first, second = (e["cube"] for e in _events(data, "grip")[:2])
    for node in data["events"] + data["instructions"]:
        if node.get("cube") == second:
            node["cube"] = first


def grip_after_the_cube_left_the_belt(data):
    g = _events(data, "grip")[0]
    cube = next(c for c in data["scene"]["cubes"] if c["id"] == g["cube"])
    belt = data["scene"]["conveyor"]
    along = cube["xyz"][0] - belt["start_xyz"][0]  # the paper's belt runs along +x
    belt["length"] = along + belt["speed"] * (g["t"] - 0.5)


def never_release_the_last_cube(data):
    data["events"].pop()


def move_a_movej_target(data):
    data["instructions"][0]["q"][1] += 0.01


def delay_an_instruction(data):
    data["instructions"][2]["t"] += 0.05


def drift_during_a_release(data):
    rel = next(x for x in data["instructions"] if x["type"] == "Release")
    n = round((rel["t"] + rel["duration"] / 2) / data["trajectory"]["dt"])
    data["trajectory"]["q"][n][0] += 1e-4  # 0.1 mrad: far below any limit, but the arm should hold still


def loosen_a_velocity_limit(data):
    data["robot"]["limits"]["velocity"][0] *= 2


TAMPERS = {
    shift_grip_earlier: "mm from the centre of the cube's top face",
    shift_grip_later: "has no Grip instruction",
    joint_over_limit: "limits: joint elbow: position",
    joint_jerk: "limits: joint shoulder: acceleration",
    release_names_another_bin: "names bin",
    release_over_the_wrong_bin: "the tool is over the wood bin, not the plastic bin",
    inflate_value: "summary: total_value",
    claim_another_pick_list: "summary: picked",
    grip_a_cube_twice: "is gripped a second time",
    grip_after_the_cube_left_the_belt: "the cube left the belt",
    never_release_the_last_cube: "gripped but never released",
    move_a_movej_target: "instructions[0] (MoveJ) ends at",
    delay_an_instruction: "instructions[2] (MoveL) starts at",
    drift_during_a_release: "(Release) from t=3.809 s: the arm does not hold still",
    loosen_a_velocity_limit: "robot: limits.velocity of joint base_yaw",
}


@pytest.mark.parametrize("tamper", TAMPERS, ids=[f.__name__ for f in TAMPERS])
def test_verify_catches_a_tampered_program_by_its_own_check_line(paper_program, tamper):
    data = copy.deepcopy(paper_program)
    tamper(data)
    lines = verify_program(data)
    assert any(TAMPERS[tamper] in line for line in lines), lines
    assert all("\n" not in line for line in lines)


def test_verify_file_exits_0_on_a_valid_program_and_1_with_one_line_per_failed_check(paper_program, tmp_path):
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(paper_program))
    assert verify_file(good) == (EXIT_VALID, [])
    data = copy.deepcopy(paper_program)
    inflate_value(data)
    joint_over_limit(data)
    bad.write_text(json.dumps(data))
    code, lines = verify_file(bad)
    assert code == EXIT_INVALID
    assert any(line.startswith("summary: total_value") for line in lines)
    assert any(line.startswith("limits: joint elbow: position") for line in lines)


def test_verify_file_accepts_what_write_program_json_wrote(tmp_path):
    problem = random_problem(2, robot="scara4")
    program = compile_program(simulate(problem, arrival_order(problem.scene)), planner=PLANNER)
    write_program_json(tmp_path / "p.json", program)
    assert verify_file(tmp_path / "p.json") == (EXIT_VALID, [])


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda d: d.pop("events"), "'events' is a required property"),
        (lambda d: d["trajectory"]["q"].pop(), "trajectory.q"),
        (lambda d: d["scene"]["cubes"][0].update(material="glass"), "scene: cubes[0].material"),
        (lambda d: d["robot"].update(urdf="robots/ur5/robot.urdf"), "robot.urdf: cannot load"),
        (lambda d: d["robot"]["joint_names"].reverse(), "robot.joint_names"),
        (lambda d: d["robot"].update(tool_frame="flange"), "robot.tool_frame"),
    ],
)
def test_verify_file_exits_2_with_one_line_on_a_malformed_program(paper_program, tmp_path, edit, needle):
    data = copy.deepcopy(paper_program)
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    code, lines = verify_file(path)
    assert code == EXIT_MALFORMED
    assert len(lines) == 1 and lines[0].startswith(str(path)) and needle in lines[0], lines


@pytest.mark.parametrize("text", ["{not json", '{"format": "sortcell.program/1", "x": Infinity}', ""])
def test_verify_file_exits_2_on_an_unreadable_or_broken_file(tmp_path, text):
    path = tmp_path / "broken.json"
    path.write_text(text)
    for target in (path, tmp_path / "missing.json", tmp_path):
        code, lines = verify_file(target)
        assert code == EXIT_MALFORMED and len(lines) == 1 and str(target) in lines[0]
