"""Robots at real speed: datasheet-class cycles, per-robot grids, cells per robot, users' own robot folders."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import ruckig
import yourdfpy

from app.errors import RobotError, SceneError
from app.experiments.catalog import robots_table, standard_cycle
from app.paths import ROBOTS_DIR, SCENES_DIR
from app.planning import PLANNER_NAMES, run_planner
from app.planning.problem import Problem
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.verify.program import verify_program
from app.world.grid import grid_dt_for
from app.world.random_scene import cell_for, random_scene_dict
from app.world.robot import available_robots, load_robot
from app.world.scene_file import load_scene, scene_from_dict
from tests.golden.regenerate import GOLDENS, PLANNER, arrival_order, golden_view, paper_program_dict
from tests.support.independent import assert_close_to_golden
from tests.support.problems import ROBOTS, paper_problem


def sortcell(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "app", *args], capture_output=True, text=True, cwd=cwd)


def _assert_one_line_error(out, *needles):
    assert out.returncode == 2, out.stdout
    assert "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    for n in needles:
        assert n in out.stderr, out.stderr


# ------------------------------------------------------------------------------------ the catalogue
def test_every_robot_folder_is_in_the_test_robot_list():
    assert sorted(ROBOTS) == available_robots() == ["arm4", "gantry4", "scara4"]


@pytest.mark.parametrize("name", ["arm4", "scara4", "gantry4"])
def test_every_robot_json_ends_with_its_default_motion_and_four_positive_jerk_limits(name):
    spec = json.loads((ROBOTS_DIR / name / "robot.json").read_text())
    assert list(spec)[-2:] == ["motion", "jerk_limits"]  # the contract with the jerk-profile work
    assert spec["motion"] == "trapezoid"
    assert len(spec["jerk_limits"]) == 4 and all(j > 0 for j in spec["jerk_limits"])
    assert (ROBOTS_DIR / name / "README.md").read_text().count("Standard cycle by our model") == 1


def _trapezoid_time(d, v, a):
    """Minimum time of a rest-to-rest move over distance d with speed v and acceleration a: triangular
    (2 sqrt(d / a)) when it never reaches v, else d / v + v / a. Restated here, not imported."""
    d = abs(d)
    return 2.0 * np.sqrt(d / a) if d < v * v / a else d / v + v / a


@pytest.mark.parametrize("name", ["arm4", "scara4", "gantry4"])
def test_the_standard_cycle_is_25_mm_up_300_mm_across_25_mm_down_and_back_timed_from_its_joint_path(name):
    robot = load_robot(name)
    cycle = standard_cycle(robot)
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False, build_collision_scene_graph=False)
    p, down = [], []
    for q in cycle.q:
        assert robot.within_limits(q)
        urdf.update_cfg(q)
        T = urdf.get_transform(robot.tool_frame, robot.base_link)
        p.append(T[:3, 3])
        down.append(T[:3, 2] @ np.array([0.0, 0.0, -1.0]))
    p = np.array(p)
    assert min(down) > np.cos(np.radians(0.1))
    step = np.diff(p, axis=0)
    lengths = np.linalg.norm(step, axis=1)
    np.testing.assert_allclose(lengths, [0.025, 0.300, 0.025, 0.025, 0.300, 0.025], atol=0.5e-3)
    np.testing.assert_allclose(step[[0, 3], 2], 0.025, atol=0.5e-3)  # up, up
    np.testing.assert_allclose(step[[2, 5], 2], -0.025, atol=0.5e-3)  # down, down
    np.testing.assert_allclose(step[[1, 4], :2].sum(axis=0), 0.0, atol=0.5e-3)  # across and back
    np.testing.assert_allclose(p[0], p[-1], atol=0.5e-3)
    # Synchronised MoveJs: each lasts as long as its slowest joint needs.
    moves = [
        max(
            _trapezoid_time(d, v, a)
            for d, v, a in zip(dq, robot.velocity_limits, robot.acceleration_limits, strict=True)
        )
        for dq in np.diff(cycle.q, axis=0)
    ]
    assert cycle.total_s["trapezoid"] == pytest.approx(sum(moves), abs=1e-9)
    # The jerk profile times the same joint path: ruckig called here directly, rest to rest, per move.
    otg, inp, traj = ruckig.Ruckig(4), ruckig.InputParameter(4), ruckig.Trajectory(4)
    inp.max_velocity, inp.max_acceleration = robot.velocity_limits.tolist(), robot.acceleration_limits.tolist()
    inp.max_jerk = robot.jerk_limits.tolist()
    jerk_moves = []
    for q0, q1 in zip(cycle.q[:-1], cycle.q[1:], strict=True):
        inp.current_position, inp.target_position = q0.tolist(), q1.tolist()
        assert otg.calculate(inp, traj) == ruckig.Result.Working
        jerk_moves.append(traj.duration)
    np.testing.assert_allclose(cycle.move_s["jerk"], jerk_moves, atol=1e-9)
    # Never faster than the trapezoid of the same velocity and acceleration limits, move by move.
    assert all(j >= t - 1e-9 for j, t in zip(jerk_moves, moves, strict=True))


def test_the_scara_standard_cycle_lands_in_the_400_mm_class_band_and_the_arm_stays_slow():
    assert 0.35 <= standard_cycle(load_robot("scara4")).total_s["trapezoid"] <= 0.65
    assert standard_cycle(load_robot("arm4")).total_s["trapezoid"] > 1.5  # the paper's slow desktop arm


@pytest.mark.slow
def test_the_robots_command_prints_every_robot_with_its_figures_as_json():
    out = sortcell("robots", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert list(data) == ["robots"]
    rows = {r["name"]: r for r in data["robots"]}
    assert sorted(rows) == ["arm4", "gantry4", "scara4"]
    for name, r in rows.items():
        # The shape: name, class, reach_m, and three figures keyed by motion profile.
        assert {"name", "class", "reach_m", "standard_cycle_s", "pick_s", "picks_per_min"} <= set(r)
        for figure in ("standard_cycle_s", "pick_s", "picks_per_min"):
            assert sorted(r[figure]) == ["jerk", "trapezoid"], (name, figure)
            assert all(isinstance(v, float) and v > 0 for v in r[figure].values()), (name, figure)
        assert r["class"] and r["reach_m"] > 0 and len(r["joints"]) == 4
        cycle = standard_cycle(load_robot(name))
        robot = load_robot(name)
        fixed = 2 * robot.approach_time_s + robot.grip_dwell_s + robot.release_dwell_s
        for m in ("trapezoid", "jerk"):
            assert r["picks_per_min"][m] == pytest.approx(60.0 / r["pick_s"][m], abs=0.06)
            assert r["standard_cycle_s"][m] == pytest.approx(cycle.total_s[m], abs=1e-4)
            assert r["dense_belt"]["picks"][m] >= 3, (name, m)
            # A pick is never shorter than its fixed part: descent, grip, lift and release.
            assert r["pick_s"][m] > fixed
        # A jerk-limited MoveJ is never faster than the trapezoid of the same limits: nor the cycle of six.
        # (The dense belt's picks per minute are not bound so: each profile's plan picks its own cubes.)
        assert r["standard_cycle_s"]["jerk"] >= r["standard_cycle_s"]["trapezoid"], name
    assert rows["scara4"]["reach_m"] == pytest.approx(0.4, abs=2e-3)  # 225 + 175 mm
    assert 60 <= rows["gantry4"]["picks_per_min"]["trapezoid"] <= 80  # the sorting gantries' class
    assert rows["arm4"]["picks_per_min"]["trapezoid"] < 20


@pytest.mark.slow
def test_the_robots_table_names_every_joint_with_its_units():
    from app.experiments.catalog import robot_figures

    text = robots_table([robot_figures("gantry4")])
    assert "x_travel" in text and "m/s^2" in text and "rad/s^2" in text and "picks" in text


# ------------------------------------------------------------------------------- the planning grid
def test_the_paper_arm_keeps_the_tenth_of_a_second_grid_and_fast_robots_get_a_finer_one():
    assert grid_dt_for(load_robot("arm4")) == 0.1
    assert grid_dt_for(load_robot("scara4")) == 0.02
    assert grid_dt_for(load_robot("gantry4")) == 0.02


@pytest.mark.parametrize("name", ["arm4", "scara4", "gantry4"])
def test_every_pick_of_a_robot_spans_at_least_ten_grid_steps_on_its_own_cell(name):
    pr = paper_problem(name)
    assert pr.dt == grid_dt_for(pr.robot)
    picks = pr.decode(run_planner(pr, "exact").order).picks
    assert picks
    for pk in picks:
        assert pk.t_finish - max(pk.t_start, pk.depart) >= 10 * pr.dt - 1e-9
    for x in (pr.robot.approach_time_s, pr.robot.grip_dwell_s):
        assert abs(round(x / pr.dt) * pr.dt - x) < 1e-9


def test_a_robot_whose_dwell_fits_no_grid_is_refused_naming_its_robot_json(tmp_path):
    folder = _user_copy(tmp_path, "scara4", "odd_scara", grip_dwell_s=0.033)
    with pytest.raises(SceneError, match=r"odd_scara/robot.json: approach_time_s and grip_dwell_s"):
        Problem(load_scene(cell_for("scara4")), robot=load_robot(str(folder)))


# ------------------------------------------------------------------------------- cells per robot
@pytest.mark.parametrize("name", ["arm4", "scara4", "gantry4"])
def test_a_random_scene_for_a_robot_is_laid_out_in_that_robots_cell(name):
    data = random_scene_dict(seed=3, n_cubes=12, robot=name)
    cell = load_scene(cell_for(name))
    assert data["robot"] == cell.data["robot"]
    assert data["bins"] == cell.data["bins"]
    assert data["conveyor"]["speed"] == cell.conveyor.speed
    pr = Problem(scene_from_dict(data))  # every cube within reach at some time, every bin reachable
    assert pr.valid.any(axis=1).all()


def test_the_cell_scenes_are_the_nine_cube_random_scenes_of_seed_1():
    for file in ("scara.json", "gantry.json"):
        scene = load_scene(SCENES_DIR / file)
        again = random_scene_dict(seed=1, n_cubes=9, template=scene)
        assert again["cubes"] == scene.data["cubes"], file


def test_the_gantry_cell_puts_the_belt_under_the_frame_and_the_bins_beside_the_belt():
    scene = load_scene(SCENES_DIR / "gantry.json")
    robot = load_robot("gantry4")
    assert scene.robot.model == "gantry4" and robot.kinematic_type == "cartesian"
    across = [float(scene.conveyor.across(b.center_xyz)) for b in scene.bins]
    assert all(abs(a) > scene.conveyor.width / 2 for a in across)  # beside the belt, not on it
    assert min(across) < 0 < max(across)  # on both sides
    # The whole belt width lies inside the y stroke of the frame.
    y_edges = scene.conveyor.start_xyz[1] + np.array([-1, 1]) * scene.conveyor.width / 2
    assert robot.q_lower[1] <= y_edges.min() and y_edges.max() <= robot.q_upper[1]


# ------------------------------------------------------------------------- programs of every robot
@pytest.mark.parametrize("name", ["scara4", "gantry4"])
def test_every_planners_program_of_the_new_robots_verifies(name):
    pr = paper_problem(name)
    for planner in PLANNER_NAMES:
        plan = run_planner(pr, planner, seed=1)
        record = {"name": plan.planner, "seed": plan.seed, "params": plan.params, "plan_time_s": 0.0}
        data = compile_program(simulate(pr, list(plan.order)), planner=record).to_dict()
        assert verify_program(data) == [], planner
        assert data["summary"]["picked"], planner


@pytest.mark.parametrize("scene_path", list(GOLDENS)[1:], ids=lambda p: p.name)
def test_the_program_of_each_new_robots_cell_matches_its_committed_golden_file(scene_path):
    want = json.loads(GOLDENS[scene_path].read_text())
    got = golden_view(paper_program_dict(paper_problem(load_scene(scene_path).robot.model)))
    assert_close_to_golden(got, want)
    assert want["robot"]["model"] == load_scene(scene_path).robot.model
    assert want["planner"] == {k: v for k, v in PLANNER.items() if k != "plan_time_s"}
    assert [i["cube"] for i in want["instructions"] if i.get("cube")]  # it really picks
    assert arrival_order(load_scene(scene_path))  # the order the golden was made with


# ------------------------------------------------------------------------------ users' own robots
def _user_copy(tmp_path: Path, source: str, name: str, **changes) -> Path:
    """A copy of robots/<source> as a user's folder `name` outside the repository, robot.json edited."""
    folder = tmp_path / name
    shutil.copytree(ROBOTS_DIR / source, folder)
    spec = json.loads((folder / "robot.json").read_text())
    for key, value in changes.items():
        if value is None:
            del spec[key]
        else:
            spec[key] = value
    (folder / "robot.json").write_text(json.dumps(spec))
    return folder


def _user_scene(tmp_path: Path, model: str, template: str = "scara.json") -> Path:
    data = json.loads((SCENES_DIR / template).read_text())
    data["robot"]["model"] = model
    path = tmp_path / "cells" / "my_cell.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(data))
    return path


def test_a_users_robot_folder_beside_the_scene_plans_simulates_and_exports_a_program(tmp_path):
    (tmp_path / "cells").mkdir()
    folder = _user_copy(tmp_path / "cells", "scara4", "my_scara")
    scene = load_scene(_user_scene(tmp_path, "my_scara"))  # relative to the scene file
    assert scene.robot.model == str(folder.resolve()) == scene.data["robot"]["model"]
    pr = Problem(scene)
    assert pr.robot.name == "my_scara" and pr.robot.directory == folder.resolve()
    plan = run_planner(pr, "exact")
    assert plan.value > 0
    data = compile_program(simulate(pr, list(plan.order)), planner=PLANNER).to_dict()
    assert data["robot"]["model"] == str(folder.resolve())
    assert (Path(__file__).parents[1] / data["robot"]["urdf"]).resolve() == folder.resolve() / "robot.urdf"
    # The same folder by its absolute path is the same robot, and a scene written elsewhere keeps it.
    assert load_scene(_user_scene(tmp_path, str(folder))).robot.model == scene.robot.model
    assert load_robot(scene.robot.model).model == scene.robot.model


def test_a_program_of_a_users_robot_folder_verifies(tmp_path):
    (tmp_path / "cells").mkdir()
    _user_copy(tmp_path / "cells", "gantry4", "my_gantry")
    pr = Problem(load_scene(_user_scene(tmp_path, "my_gantry", "gantry.json")))
    data = compile_program(simulate(pr, arrival_order(pr.scene)), planner=PLANNER).to_dict()
    assert data["summary"]["picked"]
    assert verify_program(data) == []
    # The user's own limits are the yardstick: a program claiming a faster joint than its robot.json is caught.
    spec = json.loads((tmp_path / "cells" / "my_gantry" / "robot.json").read_text())
    data["robot"]["limits"]["acceleration"][0] = spec["acceleration_limits"][0] * 1.5
    assert any("limits.acceleration" in line for line in verify_program(data))


@pytest.mark.slow
def test_the_robot_option_takes_a_users_folder_relative_to_the_working_directory(tmp_path):
    _user_copy(tmp_path, "scara4", "my_scara")
    out = sortcell("simulate", "--scene", str(SCENES_DIR / "scara.json"), "--robot", "my_scara", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "robot my_scara" in out.stdout or str(tmp_path / "my_scara") in out.stdout
    scene_file = tmp_path / "out" / "s.json"
    scene_file.parent.mkdir()
    out = sortcell("scene", "--seed", "2", "--robot", "my_scara", "-o", str(scene_file), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    # Written with the folder's absolute path: it still loads from another folder.
    assert json.loads(scene_file.read_text())["robot"]["model"] == str((tmp_path / "my_scara").resolve())
    assert load_scene(scene_file).robot.model == str((tmp_path / "my_scara").resolve())


THREE_JOINT_URDF = """<?xml version="1.0"?>
<robot name="three">
  <link name="base_link"/>
  <joint name="a" type="revolute"><parent link="base_link"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <link name="l1"/>
  <joint name="b" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <link name="l2"/>
  <joint name="c" type="prismatic"><parent link="l2"/><child link="tool"/><axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.1" velocity="1" effort="1"/></joint>
  <link name="tool"/>
</robot>
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    "break_it, needle",
    [
        (
            lambda f: (f / "robot.urdf").write_text(THREE_JOINT_URDF),
            "robot.urdf: expected 4 actuated joints, found 3",
        ),
        (lambda f: (f / "robot.json").unlink(), "robot.json: missing"),
        (lambda f: (f / "robot.json").write_text("{nope"), "robot.json: not valid JSON"),
        (lambda f: _edit(f, acceleration_limits=[1, 2, 3]), "robot.json: acceleration_limits: must be 4 finite"),
        (lambda f: _edit(f, grip_dwell_s=-0.1), "robot.json: grip_dwell_s: must be a number more than 0"),
        (lambda f: _edit(f, kinematic_type="delta"), "robot.json: kinematic_type: must be one of"),
        (lambda f: _edit(f, tool_frame="flange"), 'robot.json: tool_frame: "flange" is not a link'),
        (lambda f: (f / "robot.urdf").unlink(), "robot.urdf: cannot parse URDF"),
        # cut short: yourdfpy would log the parse error and read a partial model on, which placo refuses
        (lambda f: _cut(f / "robot.urdf"), "robot.urdf: cannot parse URDF: no element found: line"),
    ],
    ids=[
        "three-joints",
        "no-robot-json",
        "bad-json",
        "three-accelerations",
        "negative-dwell",
        "unknown-type",
        "no-such-tool",
        "no-urdf",
        "cut-urdf",
    ],
)
def test_a_broken_users_robot_folder_gives_one_line_naming_the_file_and_field(tmp_path, break_it, needle):
    (tmp_path / "cells").mkdir()
    folder = _user_copy(tmp_path / "cells", "scara4", "my_scara")
    break_it(folder)
    _assert_one_line_error(sortcell("simulate", "--scene", str(_user_scene(tmp_path, "my_scara"))), needle)


def _cut(urdf: Path) -> None:
    text = urdf.read_text()
    urdf.write_text(text[: text.rindex("</robot>")])


def _edit(folder: Path, **changes) -> None:
    spec = json.loads((folder / "robot.json").read_text())
    spec.update(changes)
    (folder / "robot.json").write_text(json.dumps(spec))


def test_a_robot_model_that_is_neither_a_robot_nor_a_folder_names_robot_model(tmp_path):
    with pytest.raises(SceneError, match=r"robot.model: unknown robot 'nowhere'.*arm4, gantry4, scara4"):
        load_scene(_user_scene(tmp_path, "nowhere"))
    with pytest.raises(RobotError, match="unknown robot"):
        load_robot("nowhere")


def test_the_browser_robot_list_stays_the_robots_of_the_repository(tmp_path):
    _user_copy(tmp_path, "scara4", "my_scara")
    load_scene(_user_scene(tmp_path, str(tmp_path / "my_scara")))
    assert available_robots() == ["arm4", "gantry4", "scara4"]
