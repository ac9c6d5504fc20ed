"""The verifier replays programs on its own: every exported program passes, every tampered one is caught."""

import copy
import functools
import json
import math
import os
import re
import shutil

import numpy as np
import pytest
import yourdfpy

from app.paths import DATA_ROOT, ROBOTS_DIR
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.programs.format import write_program_json
from app.verify import EXIT_INVALID, EXIT_MALFORMED, EXIT_VALID, verify_file, verify_program
from app.verify.program import TOOL_DOWN_TOL
from tests.golden.regenerate import PLANNER, arrival_order
from tests.support.independence import planner_modules_loaded_by
from tests.support.problems import ROBOTS, paper_problem, random_problem
from tests.support.schemas import validator_for

SCENES = [(9, seed) for seed in range(6)] + [(20, seed) for seed in range(2)]


def _arrival(problem, rng):
    return arrival_order(problem.scene), PLANNER


def _random(problem, rng):
    order = [int(i) for i in rng.permutation(problem.n_cubes)]
    return order, {"name": "random", "seed": 0, "params": {}, "plan_time_s": 0.0}


@functools.cache
def _paper_text(robot: str, pick: bool = True) -> str:
    problem = paper_problem(robot)
    order = arrival_order(problem.scene) if pick else []
    return json.dumps(compile_program(simulate(problem, order), planner=PLANNER).to_dict())


def paper_program_of(robot: str = "arm4", pick: bool = True) -> dict:
    """A fresh copy of the paper scene's program in arrival order (or sorting nothing), built once."""
    return json.loads(_paper_text(robot, pick))


# Every way the project turns a scene into an order; planners join this table as they arrive.
ORDERINGS = {"arrival": _arrival, "random": _random}


def _problem(robot, n_cubes, seed):
    return random_problem(seed, robot=robot) if n_cubes == 9 else random_problem(seed, n_cubes, robot)


@pytest.fixture(scope="module")
def schema_validator():
    return validator_for("program")


@pytest.mark.slow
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


@pytest.mark.slow
@pytest.mark.parametrize(
    "robot, n_cubes, seed", PLANNER_SCENES, ids=[f"{r}-{n}cubes-seed{s}" for r, n, s in PLANNER_SCENES]
)
def test_every_planner_exports_programs_that_verify(robot, n_cubes, seed, schema_validator):
    from app import planning

    problem = _problem(robot, n_cubes, seed)
    for name in planning.PLANNER_NAMES:
        plan = planning.run_planner(problem, name, seed=seed)
        record = {"name": plan.planner, "seed": plan.seed, "params": plan.params, "plan_time_s": plan.plan_time_s}
        data = compile_program(simulate(problem, list(plan.order)), planner=record).to_dict()
        assert list(schema_validator.iter_errors(data)) == [], name
        assert verify_program(data) == [], name
        assert data["summary"]["total_value"] == pytest.approx(plan.value), name


def test_a_program_that_sorts_nothing_is_valid():
    data = paper_program_of(pick=False)
    assert data["instructions"] == [] and data["events"] == [] and len(data["trajectory"]["t"]) == 1
    assert verify_program(data) == []


def test_the_verifier_imports_nothing_from_the_planner_nor_its_model_of_the_world():
    assert planner_modules_loaded_by("app.verify.files", "app.verify.program") == []


# ------------------------------------------------------------------------------------------- tampering
@pytest.fixture(scope="module")
def paper_program():
    data = paper_program_of()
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


def loosen_an_acceleration_limit(data):
    data["robot"]["limits"]["acceleration"][1] *= 2


def scene_names_another_robot_model(data):
    data["scene"]["robot"]["model"] = "scara4"  # same placement, but not the robot the program drives


def use_another_link_as_the_tool(data):
    data["robot"]["tool_frame"] = "wrist"


# 1.2 deg of wrist pitch: past the 1 deg tool-down tolerance, but it moves the tool tip only ~1.6 mm
# (the tip is 76 mm from the wrist axis), inside the 2 mm grip tolerance.
TILT = math.radians(1.2)


def _sample(data, t):
    return int(np.searchsorted(np.asarray(data["trajectory"]["t"]), t - 1e-6))


def tilt_the_tool_at_a_grip(data):
    n = _sample(data, _events(data, "grip")[0]["t"])
    data["trajectory"]["q"][n][data["robot"]["joint_names"].index("wrist_pitch")] += TILT


def tilt_the_tool_while_tracking(data):
    track = next(x for x in data["instructions"] if x["type"] == "Track")
    j = data["robot"]["joint_names"].index("wrist_pitch")
    for n in range(_sample(data, track["t"]) + 1, _sample(data, track["t"] + track["duration"])):
        data["trajectory"]["q"][n][j] += TILT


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
    loosen_an_acceleration_limit: "robot: limits.acceleration of joint shoulder",
    scene_names_another_robot_model: "robot: model 'arm4' is not the scene's robot.model ('scara4')",
    use_another_link_as_the_tool: "robot: tool_frame 'wrist' is not the arm4 model's ('tool')",
    tilt_the_tool_at_a_grip: "the tool's z axis is 1.20 deg from straight down (max 1 deg)",
    tilt_the_tool_while_tracking: "(Track): at t=",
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
        (lambda d: d.pop("events"), "missing the required field events"),
        (lambda d: d["trajectory"]["q"].pop(), "trajectory.q"),
        (lambda d: d["scene"]["cubes"][0].update(material="glass"), "scene: cubes[0].material"),
        (lambda d: d["robot"].update(urdf="robots/ur5/robot.urdf"), "robot.urdf: 'robots/ur5/robot.urdf' is not"),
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


# ------------------------------------------------------------------------------------- the tool points down
def test_a_tilted_tool_gives_one_line_per_grip_and_at_most_one_per_track(paper_program):
    data = copy.deepcopy(paper_program)
    j = data["robot"]["joint_names"].index("wrist_pitch")
    grips = _events(data, "grip")
    for e in grips:
        data["trajectory"]["q"][_sample(data, e["t"])][j] += TILT
    tilt_the_tool_while_tracking(data)
    lines = verify_program(data)
    grip_lines = [x for x in lines if x.startswith("grip: ") and "z axis" in x]
    assert len(grip_lines) == len(grips), lines
    n_tracks = sum(x["type"] == "Track" for x in data["instructions"])
    track_lines = [x for x in lines if x.startswith("track: ") and "z axis" in x]
    assert 1 <= len(track_lines) <= n_tracks and len({x.split(":")[1] for x in track_lines}) == len(track_lines)
    assert not any("mm from" in x for x in lines), lines  # only the tilt gives these grips away
    assert f"(max {math.degrees(TOOL_DOWN_TOL):g} deg)" in grip_lines[0]
    assert verify_program(data) == lines  # replaying twice gives the same answer


# ------------------------------------------------------------------------------------ the robot model
def _write(tmp_path, data, name="p.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def _assert_exit_2(path, needle):
    code, lines = verify_file(path)
    assert code == EXIT_MALFORMED, lines
    assert len(lines) == 1 and lines[0].startswith(str(path)) and needle in lines[0], lines


def _faster_copy(tmp_path):
    """A copy of arm4's URDF, away from its robot.json, with 10x the velocity limits."""
    text = (ROBOTS_DIR / "arm4" / "robot.urdf").read_text()
    for v in ("2.0", "3.0"):
        text = text.replace(f'velocity="{v}"', f'velocity="{float(v) * 10}"')
    path = tmp_path / "fast" / "robot.urdf"
    path.parent.mkdir()
    path.write_text(text)
    return path


def _ten_times_faster(data):
    lim = data["robot"]["limits"]
    lim["velocity"] = [v * 10 for v in lim["velocity"]]
    lim["acceleration"] = [a * 10 for a in lim["acceleration"]]


@pytest.mark.slow
@pytest.mark.parametrize("how", ["absolute-copy", "relative-copy", "dotdot-to-another-model"])
def test_verify_exits_2_when_the_program_brings_its_own_urdf(paper_program, tmp_path, how):
    data = copy.deepcopy(paper_program)
    if how == "dotdot-to-another-model":
        data["robot"]["urdf"] = "robots/arm4/../scara4/robot.urdf"
    else:
        copy_path = _faster_copy(tmp_path)
        _ten_times_faster(data)  # within the copy's limits; no robot.json beside it for accelerations
        data["robot"]["urdf"] = str(copy_path) if how == "absolute-copy" else os.path.relpath(copy_path, DATA_ROOT)
    _assert_exit_2(_write(tmp_path, data), "robot.urdf: ")


@pytest.mark.parametrize("urdf", ["robots/arm4/../arm4/robot.urdf", "./robots/arm4/robot.urdf", "absolute"])
def test_verify_accepts_any_spelling_of_the_models_own_urdf(paper_program, urdf):
    data = copy.deepcopy(paper_program)
    data["robot"]["urdf"] = str(ROBOTS_DIR / "arm4" / "robot.urdf") if urdf == "absolute" else urdf
    assert verify_program(data) == []


@pytest.mark.slow
@pytest.mark.parametrize("model", ["../robots/arm4", "arm4/", "./arm4", "arm 4", "arm4\n", "ur5", "scenes"])
def test_verify_exits_2_on_a_robot_model_that_is_not_a_robot_folder(paper_program, tmp_path, model):
    data = copy.deepcopy(paper_program)
    data["robot"]["model"] = model
    _assert_exit_2(_write(tmp_path, data), "robot.model: ")


@pytest.fixture
def own_robots(tmp_path, monkeypatch):
    """A robots/ folder with a copy of arm4 that the verifier reads instead of the repository's."""
    robots = tmp_path / "robots"
    shutil.copytree(ROBOTS_DIR / "arm4", robots / "arm4")
    monkeypatch.setattr("app.verify.program.ROBOTS_DIR", robots, raising=False)
    return robots


def _pointing_at(paper_program, robots):
    data = copy.deepcopy(paper_program)
    data["robot"]["urdf"] = str(robots / "arm4" / "robot.urdf")
    return data


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda d: (d / "robot.json").unlink(), "robot.model: unknown robot 'arm4'"),
        (lambda d: (d / "robot.json").write_text("{not json"), "robot.model: cannot read "),
        (lambda d: (d / "robot.json").write_text("[]"), "robot.model: "),
        (lambda d: _edit_json(d / "robot.json", acceleration_limits=[8.0, 10.0]), "robot.model: acceleration"),
        (lambda d: _edit_json(d / "robot.json", acceleration_limits=None), "robot.model: acceleration"),
        (lambda d: (d / "robot.urdf").write_text("<robot"), "robot.urdf: cannot load"),
    ],
    ids=["no-robot-json", "broken-json", "not-an-object", "short-accelerations", "no-accelerations", "bad-urdf"],
)
def test_verify_exits_2_when_the_models_files_are_missing_or_unusable(
    paper_program, tmp_path, own_robots, edit, needle
):
    data = _pointing_at(paper_program, own_robots)
    edit(own_robots / "arm4")
    _assert_exit_2(_write(tmp_path, data), needle)


def _edit_json(path, **changes):
    spec = json.loads(path.read_text())
    for key, value in changes.items():
        spec.pop(key) if value is None else spec.update({key: value})
    path.write_text(json.dumps(spec))


def test_verify_reads_the_models_limits_afresh_on_every_call(paper_program, own_robots):
    data = _pointing_at(paper_program, own_robots)
    assert verify_program(data) == []
    urdf = own_robots / "arm4" / "robot.urdf"
    urdf.write_text(urdf.read_text().replace('velocity="2.0"', 'velocity="1.0"', 1))  # base_yaw
    _edit_json(own_robots / "arm4" / "robot.json", acceleration_limits=[8.0, 5.0, 10.0, 15.0])
    lines = verify_program(data)
    assert any(x.startswith("robot: limits.velocity of joint base_yaw (2) is above the URDF's (1)") for x in lines)
    assert any(
        x.startswith("robot: limits.acceleration of joint shoulder (10) is above the model's (5)") for x in lines
    )


# ------------------------------------------------------------------------------ an independent cell model
@functools.cache
def _urdf(path):
    return yourdfpy.URDF.load(str(DATA_ROOT / path), load_meshes=False, build_collision_scene_graph=False)


def _world_tool(data, rows):
    """(M, 3) m world tool positions of joint rows, by yourdfpy FK and the base placement restated here."""
    rob = data["robot"]
    urdf = _urdf(rob["urdf"])
    c, s = math.cos(rob["base_yaw"]), math.sin(rob["base_yaw"])
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = []
    for q in rows:
        urdf.update_cfg(np.asarray(q, dtype=float))
        out.append(
            R @ urdf.get_transform(rob["tool_frame"], rob["base_link"])[:3, 3] + np.asarray(rob["base_xyz"])
        )
    return np.array(out)


def _cube_top(data, cube_id, t):
    """(M, 3) m centre of a cube's top face at times t (M,): its xyz carried along the belt, restated here."""
    cube = next(c for c in data["scene"]["cubes"] if c["id"] == cube_id)
    belt = data["scene"]["conveyor"]
    d = np.asarray(belt["direction"], dtype=float) / np.linalg.norm(belt["direction"])
    return np.asarray(cube["xyz"]) + belt["speed"] * np.asarray(t)[:, None] * d + [0.0, 0.0, cube["size"] / 2]


def _plant_dip(data, depth, k=None):
    """Push the tool `depth` m below the cube's top face inside an approach, with a smooth joint bump.

    The bump is a sin^2 over the whole approach (zero at both ends, so the approach still starts and ends
    where it did), along the joint direction that lowers the tool (a weighted pseudo-inverse of a
    finite-difference Jacobian, by yourdfpy); its size is found by bisection on FK. Returns the
    approach's index and the cube.
    """
    ins_all = data["instructions"]
    k = k if k is not None else next(n for n, x in enumerate(ins_all) if x.get("phase") == "approach")
    ins, dt = ins_all[k], data["trajectory"]["dt"]
    n0, n1 = round(ins["t"] / dt), round((ins["t"] + ins["duration"]) / dt)
    w = np.sin(np.pi * np.arange(n1 - n0 + 1) / (n1 - n0)) ** 2
    q0 = np.array(data["trajectory"]["q"][n0 : n1 + 1])
    top = _cube_top(data, ins["cube"], data["trajectory"]["t"][n0 : n1 + 1])
    qm, eps = q0[len(q0) * 3 // 5], 1e-6
    p_m = _world_tool(data, [qm])[0]
    J = np.stack([(_world_tool(data, [qm + eps * e])[0] - p_m) / eps for e in np.eye(len(qm))], axis=1)
    W = np.diag(np.asarray(data["robot"]["limits"]["acceleration"]) ** 2)
    down = W @ J.T @ np.linalg.solve(J @ W @ J.T, [0.0, 0.0, -1.0])  # rad (or m) per m of drop

    def dip(drop):
        q = q0 + drop * w[:, None] * down
        p = _world_tool(data, q)
        inside = np.all(np.abs(p[:, :2] - top[:, :2]) <= 0.0125, axis=1)  # the paper's 25 mm cubes
        return q, float(np.max(np.where(inside, top[:, 2] - p[:, 2], -np.inf)))

    lo, hi = 0.0, 0.05
    for _ in range(30):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if dip(mid)[1] < depth else (lo, mid)
    q, reached = dip(hi)
    assert reached == pytest.approx(depth, abs=1e-6)
    data["trajectory"]["q"][n0 : n1 + 1] = q.tolist()
    return k, ins["cube"]


def test_the_verifiers_fk_of_every_sample_at_once_is_yourdfpys_for_both_robots():
    from app.verify.program import load_model
    from app.verify.replay import Replay
    from app.verify.scene import read_scene

    for robot in ROBOTS:
        data = paper_program_of(robot)
        data["scene"]["robot"]["base_yaw"] = data["robot"]["base_yaw"] = 0.7  # a turned base, to be sure
        data["scene"]["robot"]["base_xyz"] = data["robot"]["base_xyz"] = [0.1, -0.2, 0.05]
        rp = Replay(data, read_scene(data["scene"], "p", ValueError), *load_model(data["robot"], "p"), "p")
        rows = np.random.default_rng(3).uniform(-1.0, 1.0, (50, 4)) * [1, 1, 1, 1]
        if robot == "scara4":
            rows[:, 2] = np.abs(rows[:, 2]) * 0.15  # the quill is prismatic, 0 to 0.15 m
        rp.q = rows
        assert np.allclose(rp.tool_path(), _world_tool(data, rows), atol=1e-12, rtol=0)


# --------------------------------------------------------------------------- names, skipped, approaches
def _first(data, kind):
    return next(k for k, x in enumerate(data["instructions"]) if x["type"] == kind)


NAME_TAMPERS = {
    "movej-to-c99": (lambda d: d["instructions"][0].update(cube="c99"), "instructions[0] (MoveJ): cube 'c99'"),
    "track-of-c99": (
        lambda d: d["instructions"][_first(d, "Track")].update(cube="c99"),
        "instructions[4] (Track): cube 'c99' is not in the scene",
    ),
    "release-into-gold": (
        lambda d: d["instructions"][_first(d, "Release")].update(bin="gold"),
        "names: instructions[7] (Release): bin 'gold' is not a bin of the scene",
    ),
    "movej-to-gold": (lambda d: d["instructions"][6].update(bin="gold"), "instructions[6] (MoveJ): bin 'gold'"),
    "grip-event-of-c99": (
        lambda d: d["events"][0].update(cube="c99"),
        "events[0] (grip at t=1.800 s): cube 'c99'",
    ),
    "release-event-into-gold": (
        lambda d: d["events"][1].update(bin="gold"),
        "events[1] (release at t=3.809 s): bin",
    ),
    "skipped-c99": (
        lambda d: d["summary"]["skipped"].append({"cube": "c99", "reason": "?"}),
        "names: summary.skipped[4]: cube 'c99' is not in the scene",
    ),
}


@pytest.mark.parametrize("name", NAME_TAMPERS)
def test_every_cube_and_bin_a_program_names_must_be_in_its_scene(paper_program, name):
    tamper, needle = NAME_TAMPERS[name]
    data = copy.deepcopy(paper_program)
    tamper(data)
    lines = verify_program(data)
    assert any(line.startswith("names: ") and needle in line for line in lines), lines


def test_a_cube_listed_as_skipped_must_not_have_been_gripped(paper_program):
    data = copy.deepcopy(paper_program)
    data["summary"]["skipped"].append({"cube": "c2", "reason": "any text: reasons are free"})
    assert verify_program(data) == [
        "summary: skipped[4] says c2 was not picked, but the replay grips it at t=5.800 s"
    ]


def test_a_cube_that_is_skipped_and_never_approached_is_valid_whatever_the_reason(paper_program):
    data = copy.deepcopy(paper_program)
    assert {x["cube"] for x in data["summary"]["skipped"]} == {"c5", "c6", "c8", "c9"}
    for x in data["summary"]["skipped"]:
        x["reason"] = "the planner did not want it"
    assert verify_program(data) == []


def test_an_instruction_that_heads_for_a_cube_it_never_grips_is_reported(paper_program):
    data = copy.deepcopy(paper_program)
    data["instructions"][0]["cube"] = data["instructions"][1]["cube"] = "c9"  # the MoveJ and Wait of c1's pick
    lines = verify_program(data)
    assert lines == ["summary: instructions[0] (MoveJ) heads for c9, which is never gripped"]


# ------------------------------------------------------------------------ --scene: the real scene file
def _real_scene(tmp_path, edit=None, name="real.json"):
    scene = json.loads((DATA_ROOT / "scenes" / "paper.json").read_text())
    if edit:
        edit(scene)
    path = tmp_path / name
    path.write_text(json.dumps(scene))
    return path


def test_a_program_verifies_against_the_scene_file_it_was_planned_for(paper_program, tmp_path):
    prog = _write(tmp_path, paper_program)
    assert verify_file(prog, scene=DATA_ROOT / "scenes" / "paper.json") == (EXIT_VALID, [])


@pytest.mark.slow
def test_a_program_planned_for_another_robot_model_still_matches_the_scene_file(tmp_path):
    from app.planning.problem import Problem
    from app.world.scene_file import load_scene

    # What `sortcell plan --robot scara4 --scene scenes/paper.json` does.
    problem = Problem(load_scene(DATA_ROOT / "scenes" / "paper.json").with_robot("scara4"))
    data = compile_program(simulate(problem, arrival_order(problem.scene)), planner=PLANNER).to_dict()
    assert data["summary"]["picked"] and data["robot"]["model"] == "scara4"
    assert verify_file(_write(tmp_path, data), scene=DATA_ROOT / "scenes" / "paper.json") == (EXIT_VALID, [])


@pytest.mark.slow
def test_a_program_whose_scene_raises_wood_to_20_is_self_consistent_but_not_the_real_scene(
    paper_program, tmp_path
):
    data = copy.deepcopy(paper_program)
    data["scene"]["materials"]["wood"]["value"] = 20
    data["summary"]["total_value"] = 2 * 1 + 3 * 20  # two plastic, three wood: the matching total
    prog = _write(tmp_path, data)
    assert verify_file(prog) == (EXIT_VALID, [])  # alone, the program cannot be caught
    real = DATA_ROOT / "scenes" / "paper.json"
    assert verify_file(prog, scene=real) == (
        EXIT_INVALID,
        [f"scene: materials.wood.value: 20 in the program, 2 in {real}"],
    )


def _edit_scene(path, value):
    def edit(scene):
        node = scene
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value(node[path[-1]]) if callable(value) else value

    return edit


SCENE_DIFFERENCES = {
    "base": (["robot", "base_xyz"], [0.0, 0.01, 0.0], "robot.base_xyz: [0, 0, 0] in the program, [0, 0.01, 0] in"),
    "yaw": (["robot", "base_yaw"], 0.1, "robot.base_yaw: 0 in the program, 0.1 in"),
    "start": (["conveyor", "start_xyz"], [-0.45, 0.25, 0.02], "conveyor.start_xyz: [-0.45, 0.24, 0.02] in the"),
    "direction": (
        ["conveyor", "direction"],
        [1.0, 0.1, 0.0],
        "conveyor.direction: [1, 0, 0] in the program, [0.99",
    ),
    "length": (["conveyor", "length"], 1.2, "conveyor.length: 1 in the program, 1.2 in"),
    "width": (["conveyor", "width"], 0.2, "conveyor.width: 0.16 in the program, 0.2 in"),
    "speed": (["conveyor", "speed"], 0.0345, "conveyor.speed: 0.03 in the program, 0.0345 in"),
    "glass": (["materials", "glass"], {"value": 5, "color": "white"}, "materials: glass is in"),
    "bin": (["bins", 1, "center_xyz"], [0.11, -0.2, 0.03], "bins[wood].center_xyz: [0.11, -0.19, 0.03] in the"),
    "bin-size": (["bins", 1, "size_xyz"], [0.1, 0.1, 0.07], "bins[wood].size_xyz: [0.1, 0.1, 0.06] in the"),
    "cube-xyz": (["cubes", 2, "xyz"], [-0.2361, 0.27, 0.0325], "cubes[c3].xyz: [-0.2361, 0.27625, 0.0325] in the"),
    "cube-material": (["cubes", 2, "material"], "metal", "cubes[c3].material: wood in the program, metal in"),
    "cube-size": (["cubes", 2, "size"], 0.03, "cubes[c3].size: 0.025 in the program, 0.03 in"),
    "cube-id": (["cubes", 2, "id"], "c33", "cubes: c3 is in the program but not in"),
}


@pytest.mark.slow
@pytest.mark.parametrize("what", SCENE_DIFFERENCES)
def test_verify_names_the_first_difference_between_the_programs_scene_and_the_real_one(
    paper_program, tmp_path, what
):
    path, value, needle = SCENE_DIFFERENCES[what]
    real = _real_scene(tmp_path, _edit_scene(path, value))
    code, lines = verify_file(_write(tmp_path, paper_program), scene=real)
    assert code == EXIT_INVALID
    assert lines[0].startswith("scene: ") and needle in lines[0] and f" {real}" in lines[0], lines
    assert not any(line.startswith("scene: ") for line in lines[1:])  # the first difference only


def test_the_real_scene_may_differ_by_less_than_a_nanometre_but_not_by_two(paper_program, tmp_path):
    prog = _write(tmp_path, paper_program)
    within = _real_scene(tmp_path, _edit_scene(["conveyor", "speed"], lambda v: v + 0.5e-9), "within.json")
    past = _real_scene(tmp_path, _edit_scene(["conveyor", "speed"], lambda v: v + 2e-9), "past.json")
    assert verify_file(prog, scene=within) == (EXIT_VALID, [])
    code, lines = verify_file(prog, scene=past)
    assert code == EXIT_INVALID and lines[0].startswith("scene: conveyor.speed: 0.03 in the program, 0.030000002")


@pytest.mark.slow
@pytest.mark.parametrize(
    "text, needle",
    [
        ("{not json", "not valid JSON"),
        ('{"format": "sortcell.scene/1"}', "missing the required fields name"),
        (None, "cannot read"),
        ("zero-direction", "conveyor.direction: must be a non-zero finite vector"),
        ("second-wood-bin", "bins[3].material: a second bin for 'wood'"),
        ("huge-speed", "conveyor.speed: must be a finite number"),
        ("huge-value", "materials.wood.value: must be a finite number"),
    ],
)
def test_a_broken_scene_file_is_exit_2_with_one_line_naming_it(paper_program, tmp_path, text, needle):
    scene = tmp_path / "scene.json"
    if text == "zero-direction":
        _real_scene(tmp_path, _edit_scene(["conveyor", "direction"], [0.0, 0.0, 0.0]), "scene.json")
    elif text == "huge-speed":
        _real_scene(tmp_path, _edit_scene(["conveyor", "speed"], 10**400), "scene.json")
    elif text == "huge-value":
        _real_scene(tmp_path, _edit_scene(["materials", "wood", "value"], 10**400), "scene.json")
    elif text == "second-wood-bin":
        _real_scene(tmp_path, lambda s: s["bins"].append(dict(s["bins"][1])), "scene.json")
    elif text is not None:
        scene.write_text(text)
    code, lines = verify_file(_write(tmp_path, paper_program), scene=scene)
    assert code == EXIT_MALFORMED
    assert len(lines) == 1 and lines[0].startswith(f"{scene}: ") and needle in lines[0], lines


@pytest.mark.slow
def test_sortcell_verify_takes_the_scene_flag(paper_program, tmp_path, capsys):
    from app.cli.main import main

    prog = _write(tmp_path, paper_program)
    assert main(["verify", str(prog), "--scene", str(DATA_ROOT / "scenes" / "paper.json")]) == EXIT_VALID
    assert capsys.readouterr().out == f"{prog}: valid\n"
    real = _real_scene(tmp_path, _edit_scene(["conveyor", "speed"], 0.0345))
    assert main(["verify", str(prog), "--scene", str(real)]) == EXIT_INVALID
    assert (
        capsys.readouterr().out.splitlines()[0] == f"scene: conveyor.speed: 0.03 in the program, 0.0345 in {real}"
    )
    broken = tmp_path / "broken.json"
    broken.write_text("[")
    assert main(["verify", str(prog), "--scene", str(broken)]) == EXIT_MALFORMED
    out = capsys.readouterr()
    assert out.out == "" and len(out.err.splitlines()) == 1 and out.err.startswith(f"sortcell: error: {broken}: ")


# ----------------------------------------------------------------- a bug in the planner's world model
def test_a_belt_speed_read_1_15x_too_high_by_the_planner_is_caught(monkeypatch):
    from app.planning.problem import Problem
    from app.world.scene import Scene
    from app.world.scene_file import load_scene

    true_p_world_cube = Scene.p_world_cube_of  # the one motion law of every cube, fed ones too

    def too_fast(self, cube, t):  # the planted bug: the planner's model moves the cubes 1.15x too fast
        return true_p_world_cube(self, cube, np.asarray(t, dtype=float) * 1.15)

    monkeypatch.setattr(Scene, "p_world_cube_of", too_fast)
    problem = Problem(load_scene(DATA_ROOT / "scenes" / "paper.json"))
    data = compile_program(simulate(problem, arrival_order(problem.scene)), planner=PLANNER).to_dict()
    assert data["summary"]["picked"]  # the planner is happy with its plan
    lines = verify_program(data)  # the bug is still in place while verify runs
    grips = [x for x in lines if x.startswith("grip: ") and "mm from the centre of the cube's top face" in x]
    assert len(grips) == len(data["summary"]["picked"]), lines


def test_a_base_yaw_flipped_by_the_planner_is_caught(monkeypatch):
    import app.world.frames
    import app.world.kinematics
    from app.planning.problem import Problem
    from app.world.scene_file import load_scene

    true_T = app.world.frames.T_world_base_from

    def flipped(base_xyz, base_yaw):  # the planted bug: the planner turns the base the wrong way
        return true_T(base_xyz, -base_yaw)

    monkeypatch.setattr(app.world.frames, "T_world_base_from", flipped)
    monkeypatch.setattr(app.world.kinematics, "T_world_base_from", flipped)
    scene = load_scene(DATA_ROOT / "scenes" / "paper.json")
    data = copy.deepcopy(scene.data)
    data["robot"]["base_yaw"] = 0.2
    from app.world.scene_file import scene_from_dict

    problem = Problem(scene_from_dict(data, source="turned"))
    program = compile_program(simulate(problem, arrival_order(problem.scene)), planner=PLANNER).to_dict()
    assert program["summary"]["picked"]
    lines = verify_program(program)
    grips = [x for x in lines if x.startswith("grip: ") and "mm from the centre of the cube's top face" in x]
    assert len(grips) == len(program["summary"]["picked"]), lines


# ------------------------------------------------------------------------------ approach and retreat
def test_a_smooth_bump_that_pushes_the_tool_10_mm_into_the_cube_during_its_approach_is_reported(paper_program):
    data = copy.deepcopy(paper_program)
    k, cube = _plant_dip(data, 0.010)
    lines = verify_program(data)
    needle = (
        f"(instructions[{k}] MoveL) the tool is 10.0 mm below the top face of cube {cube}, inside its footprint"
    )
    assert any(line.startswith("clearance: at t=") and needle in line for line in lines), lines


def test_the_clearance_check_gives_the_same_lines_in_small_blocks(paper_program, monkeypatch):
    data = copy.deepcopy(paper_program)
    _plant_dip(data, 0.010)
    c9 = data["scene"]["cubes"][8]
    c9["xyz"] = [-0.0756 - 0.03 * 1.8, 0.2694, 0.045 - 0.0125 + 0.003]  # where c1's grip is, 3 mm too tall
    whole = verify_program(data)
    assert sum(x.startswith("clearance: ") for x in whole) == 2, whole
    monkeypatch.setattr("app.verify.program.CLEAR_BLOCK", 7 * len(data["scene"]["cubes"]))  # 7 samples at a time
    assert verify_program(data) == whole


@pytest.mark.parametrize("robot", ROBOTS)
def test_a_dip_just_past_half_a_millimetre_is_reported_and_one_just_inside_is_not(robot):
    """A cube made taller by its own clearance plus 0.6 mm (or 0.4 mm) meets the approach's low samples."""
    program = paper_program_of(robot)
    k = next(n for n, x in enumerate(program["instructions"]) if x.get("phase") == "approach")
    ins, dt = program["instructions"][k], program["trajectory"]["dt"]
    n0, n1 = round(ins["t"] / dt), round((ins["t"] + ins["duration"]) / dt)  # n1: the contact, exempt
    t = np.asarray(program["trajectory"]["t"][n0:n1])
    clearance = (
        _world_tool(program, program["trajectory"]["q"][n0:n1])[:, 2] - _cube_top(program, ins["cube"], t)[:, 2]
    )
    n = int(np.argmin(clearance))
    assert 0 < clearance[n] < 0.0005  # the last sample before contact comes within a hair of the cube
    for dip, expected in ((0.0006, 1), (0.0004, 0)):
        data = copy.deepcopy(program)
        cube = next(c for c in data["scene"]["cubes"] if c["id"] == ins["cube"])
        cube["xyz"][2] += clearance[n] + dip  # the cube's top face rises by as much
        line = (
            f"clearance: at t={t[n]:.2f} s (instructions[{k}] MoveL) the tool is {dip * 1e3:.1f} mm below "
            f"the top face of cube {ins['cube']}, inside its footprint (max 0.5 mm)"
        )
        assert verify_program(data) == [line][:expected]


def test_the_tool_may_pass_low_beside_a_cube_but_not_over_it(paper_program):
    """The footprint is the cube's own square: a tool 1 mm outside it, below its top face, is fine."""
    data = copy.deepcopy(paper_program)
    c9 = data["scene"]["cubes"][8]  # never picked
    grip = _events(data, "grip")[0]
    tool = _world_tool(data, [data["trajectory"]["q"][_sample(data, grip["t"])]])[0]
    belt = data["scene"]["conveyor"]
    asserted = 0
    # c9, 5 mm taller than the tool is low, rides where the tool is at c1's grip, its edge 1 mm to either side
    for offset, expect_line in ((0.0125 + 0.001, False), (0.0125 - 0.001, True)):
        c9["xyz"] = [tool[0] - belt["speed"] * grip["t"], tool[1] + offset, tool[2] + 0.005 - 0.0125]
        lines = verify_program(data)
        assert any("5.0 mm below the top face of cube c9, inside its footprint" in x for x in lines) == expect_line
        asserted += 1
    assert asserted == 2


# ------------------------------------------------------------- every tolerance: just past, just inside
def _move_cube_across(data, cube_id, d):
    cube = next(c for c in data["scene"]["cubes"] if c["id"] == cube_id)
    cube["xyz"][1] += d  # the paper's belt runs along +x: +y is across it


def grip_off_by(d):
    return lambda data: _move_cube_across(data, _events(data, "grip")[0]["cube"], d)


def tilt_everything(deg):
    """Turn the wrist by `deg` at every sample and in every instruction (no rate changes), xyz by FK."""

    def tamper(data):
        j = data["robot"]["joint_names"].index("wrist_pitch")
        for row in data["trajectory"]["q"]:
            row[j] += math.radians(deg)
        for ins in data["instructions"]:
            if "q" in ins:
                ins["q"][j] += math.radians(deg)
                if "xyz" in ins:
                    ins["xyz"] = _world_tool(data, [ins["q"]])[0].tolist()

    return tamper


def shift(path, d):
    """Add d to data[path...] (a number)."""

    def tamper(data):
        node = data
        for key in path[:-1]:
            node = node[key](data) if callable(key) else node[key]
        node[path[-1]] += d

    return tamper


def _grip_instruction(data):
    return data["instructions"][_first(data, "Grip")]


def belt_ends_before_the_last_grip_by(dt):
    def tamper(data):
        g = _events(data, "grip")[-1]  # the most upstream cube picked: the others are long gone by then
        cube = next(c for c in data["scene"]["cubes"] if c["id"] == g["cube"])
        belt = data["scene"]["conveyor"]
        belt["length"] = cube["xyz"][0] - belt["start_xyz"][0] + belt["speed"] * (g["t"] - dt)

    return tamper


def bin_edge_past_the_tool_by(d, axis):
    """Move the first release's bin so that the tool is d beyond its allowed square (or top) on `axis`."""

    def tamper(data):
        rel = next(x for x in data["instructions"] if x["type"] == "Release")
        tool = rel["xyz"]  # FK of the release pose (checked against FK by verify itself)
        bn = next(b for b in data["scene"]["bins"] if b["material"] == rel["bin"])
        size = next(c["size"] for c in data["scene"]["cubes"] if c["id"] == rel["cube"])
        if axis < 2:  # tool within half the bin less half the cube from its centre
            bn["center_xyz"][axis] = tool[axis] - (bn["size_xyz"][axis] / 2 - size / 2) - d
        else:  # the hanging cube's bottom, tool z - size, above the bin's top
            bn["center_xyz"][2] = tool[2] - size - bn["size_xyz"][2] / 2 + d

    return tamper


def trajectory_starts_at(t0):
    def tamper(data):
        data["trajectory"]["t"] = [t + t0 for t in data["trajectory"]["t"]]

    return tamper


def tighten_position_limit(d):
    """Declare the elbow's upper limit d below the highest the trajectory goes (tighter than the URDF)."""

    def tamper(data):
        j = data["robot"]["joint_names"].index("elbow")
        data["robot"]["limits"]["position"][j][1] = max(row[j] for row in data["trajectory"]["q"]) - d

    return tamper


# (past, inside, what the past case's line says); GRIP 2 mm, tool-down 1 deg, times 1 us, joints 1 urad,
# xyz 1 um, limits 1e-9 absolute, value 1e-9 points: spec numbers as literals
TOLERANCES = {
    "grip-2mm": (
        grip_off_by(0.003),
        grip_off_by(0.0015),
        "3.0 mm from the centre of the cube's top face (max 2 mm)",
    ),
    # No time in the needle: the cube is 3.0 mm off at every sample, so which one is worst is solver noise.
    "track-2mm": (
        grip_off_by(0.003),
        grip_off_by(0.0015),
        re.compile(r"\(Track\) of c1: at t=\S+ s the tool is 3\.0 mm from"),
    ),
    "tool-down-1deg": (
        tilt_everything(1.2),
        tilt_everything(0.8),
        "z axis is 1.20 deg from straight down (max 1 deg)",
    ),
    "instruction-time-1us": (
        shift(["instructions", 2, "t"], 2e-6),
        shift(["instructions", 2, "t"], 0.5e-6),
        "instructions[2] (MoveL) starts at t=1.300002 s",
    ),
    "event-time-1us": (
        shift(["events", 0, "t"], 2e-6),
        shift(["events", 0, "t"], 0.5e-6),
        "grip of c1 at t=1.800 s has no Grip instruction",
    ),
    "cycle-time-1us": (
        shift(["summary", "cycle_time_s"], 2e-6),
        shift(["summary", "cycle_time_s"], 0.5e-6),
        "summary: cycle_time_s is 19.682819 s, but the instructions end at 19.682817 s",
    ),
    "trajectory-start-1us": (
        trajectory_starts_at(2e-6),
        trajectory_starts_at(0.5e-6),
        "trajectory.t starts at 2e-06",
    ),
    "instruction-q-1urad": (
        shift(["instructions", 3, "q", 0], 2e-6),
        shift(["instructions", 3, "q", 0], 0.5e-6),
        "instructions[3] (Grip) ends at t=1.800 s with joint base_yaw",
    ),
    "instruction-xyz-1um": (
        shift(["instructions", 3, "xyz", 0], 2e-6),
        shift(["instructions", 3, "xyz", 0], 0.5e-6),
        "instructions[3] (Grip): xyz is 0.002 mm from the FK of its q",
    ),
    "base-xyz-1um": (
        shift(["robot", "base_xyz", 1], 2e-6),
        shift(["robot", "base_xyz", 1], 0.5e-6),
        "robot: base_xyz/base_yaw differ",
    ),
    "base-yaw-1urad": (
        shift(["robot", "base_yaw"], 2e-6),
        shift(["robot", "base_yaw"], 0.5e-6),
        "robot: base_xyz/base_yaw differ",
    ),
    "leave-time-1us": (
        belt_ends_before_the_last_grip_by(2e-6),
        belt_ends_before_the_last_grip_by(0.5e-6),
        ": the cube left the belt at t=",
    ),
    "bin-x": (
        bin_edge_past_the_tool_by(1e-4, 0),
        bin_edge_past_the_tool_by(-1e-4, 0),
        "is not over the plastic bin",
    ),
    "bin-y": (
        bin_edge_past_the_tool_by(1e-4, 1),
        bin_edge_past_the_tool_by(-1e-4, 1),
        "is not over the plastic bin",
    ),
    "bin-top": (
        bin_edge_past_the_tool_by(1e-4, 2),
        bin_edge_past_the_tool_by(-1e-4, 2),
        "is not over the plastic bin",
    ),
    "position-limit": (
        tighten_position_limit(1e-8),
        tighten_position_limit(0.0),
        "limits: joint elbow: position",
    ),
    "total-value-1e-9": (
        shift(["summary", "total_value"], 1e-8),
        shift(["summary", "total_value"], 1e-10),
        "summary: total_value is 8",
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", TOLERANCES)
def test_a_tamper_just_past_a_tolerance_is_caught_and_one_just_inside_is_not(paper_program, name):
    past, inside, needle = TOLERANCES[name]
    data = copy.deepcopy(paper_program)
    past(data)
    lines = verify_program(data)
    assert any(needle.search(line) if isinstance(needle, re.Pattern) else needle in line for line in lines), lines
    data = copy.deepcopy(paper_program)
    inside(data)
    assert verify_program(data) == []


# --------------------------------------------------------------- joint rates: 5 % over and 5 % under
def _one_movej(program, j, v, a):
    """The program from home: one synchronised-free MoveJ of joint j, trapezoid with cruise v and acceleration a.

    Sampled exactly from the analytic profile, so its finite-difference rates are v and a wherever a whole
    step lies in the cruise or in the ramp: the rates the test expects, computed without the verifier.
    """
    data = copy.deepcopy(program)
    dt = data["trajectory"]["dt"]
    home = data["trajectory"]["q"][0]
    t_acc, t_cruise = v / a, 0.5
    T = 2 * t_acc + t_cruise
    n = math.ceil(T / dt - 1e-9)
    T = n * dt
    t_cruise = T - 2 * t_acc
    t = np.arange(n + 1) * dt

    def s(tau):
        if tau <= t_acc:
            return 0.5 * a * tau**2
        if tau <= t_acc + t_cruise:
            return 0.5 * a * t_acc**2 + v * (tau - t_acc)
        return 0.5 * a * t_acc**2 + v * t_cruise + 0.5 * a * t_acc**2 - 0.5 * a * (T - tau) ** 2

    rows = [list(home) for _ in t]
    for row, tau in zip(rows, t, strict=True):
        row[j] += s(tau)
    data["trajectory"]["t"], data["trajectory"]["q"] = t.tolist(), rows
    data["instructions"] = [{"index": 0, "type": "MoveJ", "t": 0.0, "duration": T, "q": rows[-1]}]
    data["events"] = []
    data["summary"].update(total_value=0.0, picked=[], cycle_time_s=T, skipped=[])
    data["summary"]["per_material"] = {m: 0 for m in data["summary"]["per_material"]}
    return data


@pytest.fixture(scope="module")
def empty_program():
    data = paper_program_of(pick=False)
    assert data["robot"]["limits"]["velocity"][0] == 2.0 and data["robot"]["limits"]["acceleration"][0] == 8.0
    return data  # arm4: base_yaw 2 rad/s (URDF) and 8 rad/s^2 (robot.json)


@pytest.mark.parametrize("share, valid", [(1.05, False), (0.95, True)])
def test_a_joint_5_percent_over_its_velocity_limit_fails_and_5_percent_under_passes(empty_program, share, valid):
    data = _one_movej(empty_program, 0, v=2.0 * share, a=4.0)
    q = np.asarray(data["trajectory"]["q"])[:, 0]
    assert np.max(np.abs(np.gradient(q, 0.01))) == pytest.approx(2.0 * share)  # central differences agree
    lines = verify_program(data)
    if valid:
        assert lines == []
    else:
        assert len(lines) == 1 and lines[0].startswith("limits: joint base_yaw: velocity 2.1 rad/s at t="), lines
        assert lines[0].endswith(" exceeds its limit 2 rad/s")


@pytest.mark.parametrize("share, valid", [(1.05, False), (0.95, True)])
def test_a_joint_5_percent_over_its_acceleration_limit_fails_and_5_percent_under_passes(
    empty_program, share, valid
):
    data = _one_movej(empty_program, 0, v=1.0, a=8.0 * share)
    q = np.asarray(data["trajectory"]["q"])[:, 0]
    second = (q[2:] - 2 * q[1:-1] + q[:-2]) / 0.01**2
    assert np.max(np.abs(second)) == pytest.approx(8.0 * share)
    lines = verify_program(data)
    if valid:
        assert lines == []
    else:
        assert len(lines) == 1 and lines[0].startswith("limits: joint base_yaw: acceleration 8.4 rad/s^2 at t="), (
            lines
        )


# ------------------------------------------------------------------- tests that mutation testing asked for
def drop_the_first_release(data):
    rel = _events(data, "release")[0]
    data["events"].remove(rel)


def release_another_cube(data):
    _events(data, "release")[0]["cube"] = "c2"
    data["instructions"][_first(data, "Release")]["cube"] = "c2"


def release_after_the_end(data):
    data["events"][-1]["t"] = data["trajectory"]["t"][-1] + 0.5


def swap_the_first_two_events(data):
    data["events"][0], data["events"][1] = data["events"][1], data["events"][0]


MORE_TAMPERS = {
    drop_the_first_release: ["grip: c2 at t=5.800 s: gripped while still carrying c1"],
    release_another_cube: [
        "release: c2 at t=3.809 s: released while carrying c1",
        "summary: total_value is 8, but the cubes really sorted are worth 6",  # the replay goes on: c3, c4, c7
    ],
    release_after_the_end: [
        "release: c7 at t=20.190 s: after the end of the trajectory (t=19.690 s)",
        "summary: total_value is 8, but the cubes really sorted are worth 6",  # c7 (wood, 2) is not sorted
    ],
    swap_the_first_two_events: [
        "events: events[1] (grip: c1 at t=1.800 s) comes before the event listed ahead of it"
    ],
}


@pytest.mark.parametrize("tamper", MORE_TAMPERS, ids=[f.__name__ for f in MORE_TAMPERS])
def test_verify_catches_events_out_of_place_by_their_own_line(paper_program, tamper):
    data = copy.deepcopy(paper_program)
    tamper(data)
    lines = verify_program(data)
    assert all(needle in lines for needle in MORE_TAMPERS[tamper]), lines


def test_an_event_naming_an_unknown_cube_does_not_stop_the_replay_of_the_others(paper_program):
    data = copy.deepcopy(paper_program)
    data["events"][0]["cube"] = "c99"  # c1's grip
    lines = verify_program(data)
    assert "release: c1 at t=3.809 s: released while carrying nothing" in lines
    assert "summary: total_value is 8, but the cubes really sorted are worth 7" in lines  # c2, c3, c4, c7


FAILED_GRIPS = {
    "3-mm-off": grip_off_by(0.003),
    "tilted": tilt_everything(1.2),
    "after-the-cube-left": belt_ends_before_the_last_grip_by(0.1),
    "while-carrying": drop_the_first_release,
    "a-second-time": grip_a_cube_twice,
}


@pytest.mark.parametrize("name", FAILED_GRIPS)
def test_a_cube_whose_grip_fails_is_not_counted_as_sorted(paper_program, name):
    data = copy.deepcopy(paper_program)
    FAILED_GRIPS[name](data)
    lines = verify_program(data)
    assert any(x.startswith("summary: total_value is 8, but the cubes really sorted are worth ") for x in lines), (
        lines
    )


def _cube_under_the_tool(data, t, taller):
    """Put c9 (never picked) where the tool is at time t, its top face `taller` m above the tool."""
    c9 = next(c for c in data["scene"]["cubes"] if c["id"] == "c9")
    tool = _world_tool(data, [data["trajectory"]["q"][_sample(data, t)]])[0]
    c9["xyz"] = [tool[0] - data["scene"]["conveyor"]["speed"] * t, tool[1], tool[2] + taller - c9["size"] / 2]
    return c9


def test_a_cube_under_the_tool_of_a_program_that_does_nothing_is_reported_at_t_0(empty_program):
    data = copy.deepcopy(empty_program)
    _cube_under_the_tool(data, 0.0, 0.005)
    assert verify_program(data) == [
        "clearance: at t=0.00 s the tool is 5.0 mm below the top face of cube c9, inside its footprint "
        "(max 0.5 mm)"
    ]


def test_a_dip_during_the_first_instruction_names_it(empty_program):
    data = _one_movej(empty_program, 0, v=1.0, a=4.0)
    _cube_under_the_tool(data, 0.0, 0.005)
    (line,) = verify_program(data)
    assert line.startswith("clearance: at t=0.00 s (instructions[0] MoveJ) the tool is 5.0 mm below"), line


@pytest.mark.parametrize("left, reported", [(-0.5e-6, True), (2e-6, False)])
def test_a_cube_counts_until_it_leaves_the_belt_within_1_us(empty_program, left, reported):
    """c9 leaves the belt 0.5 us after t = 0 (still there, within 1 us) or 2 us before it (gone)."""
    data = copy.deepcopy(empty_program)
    c9 = _cube_under_the_tool(data, 0.0, 0.005)
    belt = data["scene"]["conveyor"]
    belt["length"] = c9["xyz"][0] - belt["start_xyz"][0] - belt["speed"] * left
    assert bool(verify_program(data)) == reported


# ----------------------------------------------------------------- summary.taken_elsewhere, alone
def _ghost_over_c1(data, taller):
    """A cube around c1, `taller` m taller: the tool coming down onto c1 drives that far into it."""
    c1 = next(c for c in data["scene"]["cubes"] if c["id"] == "c1")
    ghost = {"id": "ghost", "material": "metal", "xyz": list(c1["xyz"]), "size": c1["size"] + taller}
    ghost["xyz"][2] += taller / 2  # resting on the belt as c1 does
    data["scene"]["cubes"].append(ghost)


def test_a_phantom_taken_elsewhere_in_a_lone_program_exempts_nothing_and_is_refused(paper_program, tmp_path):
    """Issue 20: an entry naming a robot the scene does not have hid a 28 mm dip into a cube, even with --scene."""
    data = copy.deepcopy(paper_program)
    _ghost_over_c1(data, 0.028)
    dips = verify_program(data)
    assert len(dips) == 1 and re.match(
        r"clearance: at t=.* the tool is 28\.0 mm below the top face of cube ghost", dips[0]
    )
    data["summary"]["taken_elsewhere"] = [{"cube": "ghost", "robot": "r9", "t_grip": 0.0}]
    refused = (
        "taken: summary.taken_elsewhere: says other robots grip 1 of its cubes (ghost by r9), which a program "
        "alone cannot show, so none leaves the belt for it: verify the run's cell manifest (cell.json) instead"
    )
    assert verify_program(data) == [refused, *dips]
    scene = _write(tmp_path, data["scene"], "scene.json")  # the program's own scene is the real one
    assert verify_file(_write(tmp_path, data), scene=scene) == (EXIT_INVALID, [refused, *dips])
    assert verify_program(data, in_cell=True) == []  # in a cell the entry counts: the manifest's check holds it


def test_any_taken_elsewhere_entry_in_a_lone_program_is_one_failed_check(paper_program):
    data = copy.deepcopy(paper_program)
    entries = [{"cube": c, "robot": "r2", "t_grip": 1.0 + k} for k, c in enumerate(("c5", "c6", "c8", "c9"))]
    data["summary"]["taken_elsewhere"] = entries  # the cubes it skips: nothing else looks wrong
    assert verify_program(data, in_cell=True) == []
    assert verify_program(data) == [
        "taken: summary.taken_elsewhere: says other robots grip 4 of its cubes (c5 by r2, c6 by r2, c8 by r2 "
        "and 1 more), which a program alone cannot show, so none leaves the belt for it: verify the run's cell "
        "manifest (cell.json) instead"
    ]


# ------------------------------------------------------------------ the trajectory's samples, by numpy
SAMPLE_TAMPERS = {
    "t-text": (lambda d: d["trajectory"]["t"].__setitem__(12, "x"), 'trajectory.t[12]: must be a number, got "x"'),
    "t-bool": (lambda d: d["trajectory"]["t"].__setitem__(7, True), "trajectory.t[7]: must be a number, got true"),
    "t-null": (lambda d: d["trajectory"]["t"].__setitem__(3, None), "trajectory.t[3]: must be a number, got null"),
    "t-negative": (
        lambda d: d["trajectory"]["t"].__setitem__(40, -0.5),
        "trajectory.t[40]: must be at least 0, got -0.5",
    ),
    "t-past-a-day": (
        lambda d: d["trajectory"]["t"].__setitem__(9, 86400.5),
        "trajectory.t[9]: must be at most 86400",
    ),
    "q-row-number": (
        lambda d: d["trajectory"]["q"].__setitem__(5, 1.0),
        "trajectory.q[5]: must be an array, got 1.0",
    ),
    "q-row-empty": (
        lambda d: d["trajectory"]["q"].__setitem__(6, []),
        "trajectory.q[6]: must hold at least 1 items",
    ),
    "q-row-long": (
        lambda d: d["trajectory"]["q"].__setitem__(8, [0.0] * 33),
        "trajectory.q[8]: must hold at most 32",
    ),
    "q-text": (
        lambda d: d["trajectory"]["q"][12].__setitem__(2, "x"),
        'trajectory.q[12][2]: must be a number, got "x"',
    ),
    "q-high": (
        lambda d: d["trajectory"]["q"][30].__setitem__(1, 1000.5),
        "trajectory.q[30][1]: must be at most 1000, got",
    ),
    "q-low": (
        lambda d: d["trajectory"]["q"][31].__setitem__(0, -1001),
        "trajectory.q[31][0]: must be at least -1000, got",
    ),
    "q-bool": (
        lambda d: d["trajectory"]["q"][2].__setitem__(3, False),
        "trajectory.q[2][3]: must be a number, got false",
    ),
    "q-huge-int": (
        lambda d: d["trajectory"]["q"][4].__setitem__(0, 10**400),
        "trajectory.q[4][0]: must be at most 1000",
    ),
    # two bad samples: the schema pass names the shallower field first, then the first by path
    "value-then-time": (
        lambda d: (d["trajectory"]["q"][1].__setitem__(0, "x"), d["trajectory"]["t"].__setitem__(50, "y")),
        "trajectory.t[50]: must be a number",
    ),
    "time-then-row": (
        lambda d: (d["trajectory"]["t"].__setitem__(2, "y"), d["trajectory"]["q"].__setitem__(60, "r")),
        "trajectory.q[60]: must be an array",
    ),
    "two-values": (
        lambda d: (d["trajectory"]["q"][70].__setitem__(0, "x"), d["trajectory"]["q"][20].__setitem__(3, "z")),
        "trajectory.q[20][3]: must be a number",
    ),
    "rest-first": (  # the whole schema pass named trajectory.t[5] (shallower); the rest is checked first now
        lambda d: (d["trajectory"]["t"].__setitem__(5, "y"), d["instructions"][0]["q"].__setitem__(1, "x")),
        'instructions[0].q[1]: must be a number, got "x"',
    ),
}


@pytest.mark.parametrize("name", SAMPLE_TAMPERS)
def test_a_bad_trajectory_sample_is_named_as_the_schema_pass_names_it(paper_program, name):
    from app.io.strict_json import schema_error
    from app.programs.format import SCHEMA_PATH, ProgramError, validate_program

    tamper, expected = SAMPLE_TAMPERS[name]
    data = copy.deepcopy(paper_program)
    tamper(data)
    with pytest.raises(ProgramError) as caught:
        validate_program(data, source="p.json")
    assert str(caught.value).startswith(f"p.json: {expected}")
    if name != "rest-first":  # the samples are checked after the rest: only there may the two passes' order differ
        assert str(caught.value) == f"p.json: {schema_error(SCHEMA_PATH, data)}"  # the whole schema pass's words


def test_a_bad_sample_in_a_file_is_exit_2_in_one_line(paper_program, tmp_path):
    data = copy.deepcopy(paper_program)
    data["trajectory"]["q"][12][2] = 1000.5
    path = _write(tmp_path, data)
    assert verify_file(path) == (
        EXIT_MALFORMED,
        [f"{path}: trajectory.q[12][2]: must be at most 1000, got 1000.5"],
    )


def test_too_many_samples_are_refused_before_any_is_checked(paper_program):
    from app.programs.format import ProgramError, validate_program

    data = copy.deepcopy(paper_program)
    data["trajectory"]["t"] = [0.0] * 1_000_001
    data["trajectory"]["q"] = [data["trajectory"]["q"][0]] * 1_000_001
    with pytest.raises(ProgramError, match=r"^p: trajectory\.q: must hold at most 1000000 items, got 1000001$"):
        validate_program(data, source="p")


def test_the_schema_pass_never_sees_more_than_one_sample_of_a_valid_program(paper_program, monkeypatch):
    import app.programs.format as fmt

    seen, original = [], fmt.schema_error

    def counting(path, data, **kwargs):
        if path == fmt.SCHEMA_PATH:
            seen.append((len(data["trajectory"]["t"]), len(data["trajectory"]["q"])))
        return original(path, data, **kwargs)

    monkeypatch.setattr(fmt, "schema_error", counting)
    fmt.validate_program(copy.deepcopy(paper_program))
    assert seen == [(1, 1)] and len(paper_program["trajectory"]["t"]) > 100


@pytest.mark.parametrize("name", ["t-text", "q-row-long", "q-high", "two-values"])
def test_without_the_numpy_check_the_schema_pass_gives_the_same_line(paper_program, monkeypatch, name):
    import app.programs.format as fmt

    tamper, expected = SAMPLE_TAMPERS[name]
    data = copy.deepcopy(paper_program)
    tamper(data)
    with pytest.raises(fmt.ProgramError) as fast:
        fmt.validate_program(data)
    monkeypatch.setattr(fmt, "_sample_rules", lambda: None)  # a schema whose sample rules it does not know
    with pytest.raises(fmt.ProgramError) as slow:
        fmt.validate_program(data)
    assert str(fast.value) == str(slow.value) and expected in str(slow.value)
