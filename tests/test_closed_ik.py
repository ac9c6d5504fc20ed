"""The closed-form IK against placo, its solver of record: reachability, joints and FK on random targets and on
every walk of a line; placo answering at full stretch; robot.json's "ik" field; programs that verify; the
vectorised arm points."""

import dataclasses
import json
import shutil
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

import app.world.kinematics as kinematics
from app.errors import RobotError
from app.line.engine import run_line
from app.paths import ROBOTS_DIR, SCENES_DIR
from app.planning.problem import Problem
from app.planning.registry import run_planner
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.programs.format import write_program_json
from app.verify import verify_file
from app.world.closed_form import ELBOW_BAND_RAD, ChainFK, PathSolutions, closed_form_solver
from app.world.kinematics import Kinematics
from app.world.random_scene import cell_for
from app.world.robot import load_robot
from app.world.scene_file import load_scene
from tests.support.cli import sortcell
from tests.support.problems import ROBOTS
from tests.support.tiers import slow_except

SOLVERS = {"arm4": "palletiser", "scara4": "scara", "gantry4": "cartesian"}
JOINTS_TOL = 1e-6  # rad or m: the closed form against placo
FK_TOL = 1e-9  # m


@pytest.fixture(autouse=True)
def _fresh_memos(monkeypatch):
    """Empty IK and path memos: every walk here is solved, not answered from an earlier test."""
    monkeypatch.setattr(kinematics, "_IK_MEMO", OrderedDict())
    monkeypatch.setattr(kinematics, "_PATH_MEMO", OrderedDict())
    monkeypatch.setattr(kinematics, "_path_memo_bytes", 0)


def _pair(name: str, base: np.ndarray | None = None, yaw: float = 0.0) -> tuple[Kinematics, Kinematics]:
    """The robot's Kinematics with its closed form, and the same robot walked by placo."""
    robot = load_robot(name)
    base = np.zeros(3) if base is None else base
    return Kinematics(robot, base, yaw), Kinematics(dataclasses.replace(robot, ik="placo"), base, yaw)


class _FK:
    """yourdfpy FK of the tool, base frame. yourdfpy's scene graph keeps a joint's old transform when the new
    one is numpy-allclose to it (a change under about 1e-8): every pose is posed from one far away first."""

    def __init__(self, robot):
        self.robot = robot
        self.urdf = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False, build_collision_scene_graph=False)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        self.urdf.update_cfg(np.asarray(q, dtype=float) + 1.0)
        self.urdf.update_cfg(np.asarray(q, dtype=float))
        return self.urdf.get_transform(self.robot.tool_frame, self.robot.base_link)[:3, 3]


def _targets(robot, n: int, rng: np.random.Generator) -> np.ndarray:
    """n targets (base frame): half the tool positions of random joints with the tool down (reachable), half
    uniform over a box around them (many out of reach)."""
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False, build_collision_scene_graph=False)
    qs = rng.uniform(robot.q_lower, robot.q_upper, (n // 2, 4))
    if robot.ik == "palletiser":
        qs[:, 3] = -(qs[:, 1] + qs[:, 2])  # three parallel pitch axes: the tool points down
    reached = ChainFK(urdf, robot.joint_names, [robot.tool_frame]).origins(qs)[:, 0]
    lo, hi = reached.min(axis=0) - 0.05, reached.max(axis=0) + 0.05
    return np.vstack([reached, rng.uniform(lo, hi, (n - n // 2, 3))])


# ------------------------------------------------------------------------------------------ robot.json
@pytest.mark.parametrize("name", ROBOTS)
def test_each_built_in_robot_names_its_closed_form_and_its_readme_says_which_and_why(name):
    robot = load_robot(name)
    assert robot.ik == SOLVERS[name]
    readme = (ROBOTS_DIR / name / "README.md").read_text()
    assert f'"ik": "{SOLVERS[name]}"' in readme


# ----------------------------------------------------------------------------------- random targets
def _agree_on_targets(name: str, n: int) -> None:
    robot = load_robot(name)
    closed, placo = _pair(name)
    P = _targets(robot, n, np.random.default_rng(11))
    solver = closed_form_solver(
        robot.ik, yourdfpy.URDF.load(str(robot.urdf_path)), robot.tool_frame, robot.joint_names
    )
    answered = []

    def by_placo(k, seed):
        answered.append(k)
        return placo.ik(P[k], seed)

    solutions = PathSolutions(
        solver, P, robot.home_q, robot.q_lower, robot.q_upper, by_placo, lambda k: closed.geometric_seeds(P[k])
    )
    fk = _FK(robot)
    reachable = 0
    for k, p in enumerate(P):
        want = placo.ik(p)  # no seed: the solution nearest home, as a walk starts
        got = solutions.point(k, None)
        assert (got is None) == (want is None), f"target {k} {p}: placo {want}, closed form {got}"
        if got is None:
            continue
        reachable += 1
        assert robot.within_limits(got)
        np.testing.assert_allclose(got, want, rtol=0, atol=JOINTS_TOL, err_msg=f"target {k} {p}")
        if k not in answered:
            assert np.linalg.norm(fk(got) - p) < FK_TOL  # exact
        assert np.linalg.norm(fk(got) - fk(want)) < FK_TOL
    assert reachable > n // 3
    assert len(answered) < n // 100  # placo answers only next to a singular boundary or a limit


@pytest.mark.parametrize("name", ROBOTS)
def test_on_500_random_targets_the_closed_form_and_placo_agree(name):
    _agree_on_targets(name, 500)


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_on_10000_random_targets_the_closed_form_and_placo_agree(name):
    _agree_on_targets(name, 10_000)


# ------------------------------------------------------------------------------------------------ walks
def _assert_same_walk(closed: Kinematics, placo: Kinematics, points: np.ndarray, k_start: int) -> int:
    """Both walks of `points` from k_start: same reachable run, joints, FK (numpy's at every point, yourdfpy's
    at every tenth); the points reached."""
    got, want = closed.ik_along(points, k_start), placo.ik_along(points, k_start)
    reach = ~np.isnan(got[:, 0])
    np.testing.assert_array_equal(reach, ~np.isnan(want[:, 0]))
    np.testing.assert_allclose(got[reach], want[reach], rtol=0, atol=JOINTS_TOL)
    p_base = (points - closed.T_world_base[:3, 3]) @ closed.T_world_base[:3, :3]
    robot = closed.robot
    fk = _FK(robot)
    chain = ChainFK(fk.urdf, robot.joint_names, [robot.tool_frame])
    at_got, at_want = chain.origins(got[reach])[:, 0], chain.origins(want[reach])[:, 0]
    assert np.linalg.norm(at_got - at_want, axis=1).max(initial=0) < FK_TOL
    assert (
        np.linalg.norm(at_got - p_base[reach], axis=1).max(initial=0) < 1e-7
    )  # placo's tolerance where it answered
    for k in np.flatnonzero(reach)[::10]:
        assert np.linalg.norm(fk(got[k]) - fk(want[k])) < FK_TOL
        assert np.linalg.norm(fk(got[k]) - at_got[np.flatnonzero(reach) == k][0]) < FK_TOL
    return int(reach.sum())


@pytest.mark.parametrize("name", slow_except(ROBOTS, ["scara4"]))
def test_every_walk_of_the_robots_own_cell_is_the_walk_placo_makes(name, monkeypatch):
    walks = []
    record = Kinematics.ik_along

    def recorded(self, points, k_start):
        walks.append((np.array(points), k_start))
        return record(self, points, k_start)

    monkeypatch.setattr(Kinematics, "ik_along", recorded)
    scene = load_scene(cell_for(name))
    Problem(scene)
    monkeypatch.setattr(Kinematics, "ik_along", record)
    closed, placo = _pair(name, scene.robot.base_xyz, scene.robot.base_yaw)
    assert len(walks) >= 10
    assert sum(_assert_same_walk(closed, placo, points, k) for points, k in walks) > 100


@pytest.mark.slow
def test_every_walk_of_a_line_2_run_is_the_walk_placo_makes(monkeypatch):
    scene = load_scene(SCENES_DIR / "line-2.json")
    walks = []
    record = Kinematics.ik_along

    def recorded(self, points, k_start):
        walks.append((self.T_world_base.copy(), np.array(points), k_start))
        return record(self, points, k_start)

    monkeypatch.setattr(Kinematics, "ik_along", recorded)
    run_line(scene, duration_s=30.0)
    monkeypatch.setattr(Kinematics, "ik_along", record)
    pairs = {}
    reached = 0
    for T, points, k in walks:
        key = tuple(T[:3, 3])
        if key not in pairs:
            pairs[key] = _pair("scara4", T[:3, 3], 0.0)
        reached += _assert_same_walk(*pairs[key], points, k)
    assert len(walks) > 300 and reached > 30_000


def _random_lines(robot_name: str, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, int]]:
    """Straight lines of 150 points through and past the workspace, at random heights, from random starts."""
    robot = load_robot(robot_name)
    P = _targets(robot, 400, rng)
    lo, hi = P.min(axis=0), P.max(axis=0)
    out = []
    for _ in range(n):
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        b[2] = a[2] + rng.uniform(-0.02, 0.02)
        s = np.linspace(-0.3, 1.3, 150)[:, None]
        out.append((a + s * (b - a), int(rng.integers(0, 150))))
    return out


@pytest.mark.parametrize("name", ROBOTS)
def test_on_random_lines_through_the_workspace_the_walks_are_placos(name):
    closed, placo = _pair(name)
    lines = _random_lines(name, 15, np.random.default_rng(5))
    assert sum(_assert_same_walk(closed, placo, points, k) for points, k in lines) > 200


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_on_400_random_lines_through_the_workspace_the_walks_are_placos(name):
    closed, placo = _pair(name)
    lines = _random_lines(name, 400, np.random.default_rng(6))
    assert sum(_assert_same_walk(closed, placo, points, k) for points, k in lines) > 6000


def test_a_scara_walk_into_its_shoulder_limit_changes_elbow_where_placo_does():
    closed, placo = _pair("scara4")
    # clockwise round the back of the base at 0.3 m: the elbow-left branch meets q1's -2.3 rad limit first
    angles = np.linspace(-1.2, -3.0, 300)
    points = np.stack([0.3 * np.cos(angles), 0.3 * np.sin(angles), np.full(300, 0.05)], axis=1)
    _assert_same_walk(closed, placo, points, 0)
    q = closed.ik_along(points, 0)
    reach = np.flatnonzero(~np.isnan(q[:, 0]))
    assert len(reach) > 100 and np.abs(np.diff(np.sign(q[reach, 1]))).max() == 2  # the elbow flipped


def test_at_full_stretch_placo_answers_the_walk_and_the_exact_answer_is_what_placo_stops_short_of():
    closed, placo = _pair("scara4")
    robot = closed.robot
    reach = 0.225 + 0.175
    # a ray out from the base whose samples land on, just inside and just past full stretch
    radii = np.concatenate(
        [np.linspace(0.35, reach - 1e-4, 50), reach + np.array([-1e-6, -1e-7, 0.0, 5e-8, 2e-7])]
    )
    points = np.stack([radii, np.zeros_like(radii), np.full_like(radii, 0.05)], axis=1)
    assert _assert_same_walk(closed, placo, points, 0) == len(radii) - 1  # 5e-8 m past is within placo's 1e-7
    q = closed.ik_along(points, 0)
    np.testing.assert_allclose(q[50:-1], placo.ik_along(points, 0)[50:-1], rtol=0, atol=1e-9)  # placo's there
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False, build_collision_scene_graph=False)
    solver = closed_form_solver("scara", urdf, robot.tool_frame, robot.joint_names)
    exact, far, near = solver.solve(points, 0.0)
    assert near[-5:].all() and not near[:50].any() and not far.any()
    fk = _FK(robot)
    # the exact answer at full stretch is the stretched arm; placo stops up to 1e-7 m short, 1e-3 rad off
    assert abs(exact[-3, 0, 1]) < 1e-7 and np.linalg.norm(fk(exact[-3, 0]) - points[-3]) < 1e-12
    assert 1e-9 < np.linalg.norm(fk(q[-3]) - points[-3]) < 1e-7 and 1e-5 < abs(q[-3, 1]) < 1e-2
    assert ELBOW_BAND_RAD >= 0.02


def test_a_walk_in_a_moved_and_turned_base_is_placos():
    closed, placo = _pair("arm4", np.array([0.3, -0.2, 0.05]), 0.7)
    for points, k in _random_lines("arm4", 10, np.random.default_rng(9)):
        c, s = np.cos(0.7), np.sin(0.7)
        world = points @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) + np.array([0.3, -0.2, 0.05])
        _assert_same_walk(closed, placo, world, k)


# ------------------------------------------------------------------------------------- programs verify
@pytest.mark.parametrize("name", slow_except(ROBOTS, ["scara4"]))
@pytest.mark.parametrize("solver", ["closed", "placo"])
def test_programs_planned_on_either_solvers_tables_pass_verify(name, solver, tmp_path):
    scene = load_scene(cell_for(name))
    robot = load_robot(scene.robot.model)
    if solver == "placo":
        robot = dataclasses.replace(robot, ik="placo")
    problem = Problem(scene, robot=robot)
    plan = run_planner(problem, "greedy")
    program = compile_program(simulate(problem, list(plan.order)), planner=plan.record())
    path = tmp_path / "p.program.json"
    write_program_json(path, program)
    assert verify_file(path) == (0, [])


# ----------------------------------------------------------------------------------- bad robot folders
SCARA_ELBOW_AXIS = '<origin xyz="0.225 0 0.045"/><axis xyz="0 0 1"/>'


def _folder(tmp_path: Path, source: str, urdf_edit: tuple[str, str] | None = None, **changes) -> Path:
    folder = tmp_path / f"my_{source}"
    shutil.copytree(ROBOTS_DIR / source, folder)
    spec = json.loads((folder / "robot.json").read_text())
    for key, value in changes.items():
        if value is None:
            del spec[key]
        else:
            spec[key] = value
    (folder / "robot.json").write_text(json.dumps(spec))
    if urdf_edit is not None:
        text = (folder / "robot.urdf").read_text()
        assert urdf_edit[0] in text
        (folder / "robot.urdf").write_text(text.replace(urdf_edit[0], urdf_edit[1]))
    return folder


@pytest.mark.parametrize(
    "source, edit, changes, needle",
    [
        ("scara4", None, {"ik": "delta"}, 'ik: must be one of scara, cartesian, palletiser, placo, got "delta"'),
        ("scara4", None, {"ik": 3}, "ik: must be one of scara, cartesian, palletiser, placo, got 3"),
        (
            "scara4",
            None,
            {"ik": "cartesian"},
            'ik: "cartesian" does not fit robot.urdf: needs prismatic, prismatic, prismatic, revolute joints; '
            "found revolute, revolute, prismatic, revolute",
        ),
        ("gantry4", None, {"ik": "scara"}, 'ik: "scara" does not fit robot.urdf: needs revolute, revolute'),
        (
            "arm4",
            None,
            {"ik": "scara"},
            'ik: "scara" does not fit robot.urdf: needs revolute, revolute, prismatic',
        ),
        (
            "scara4",
            (SCARA_ELBOW_AXIS, '<origin xyz="0.225 0 0.045"/><axis xyz="0 1 0"/>'),
            {},
            'ik: "scara" does not fit robot.urdf: joint elbow_yaw does not turn about z',
        ),
        (
            "scara4",
            (
                '<origin xyz="0 0 -0.05" rpy="3.14159265358979 0 0"/>',
                '<origin xyz="0.01 0 -0.05" rpy="3.14159265358979 0 0"/>',
            ),
            {},
            "the tool is off joint wrist_yaw's axis",
        ),
        (
            "arm4",
            ('<origin xyz="0.18 0 0"/><axis xyz="0 1 0"/>', '<origin xyz="0.18 0 0"/><axis xyz="1 0 0"/>'),
            {},
            'ik: "palletiser" does not fit robot.urdf: joint wrist_pitch is not parallel to joint shoulder',
        ),
        (
            "arm4",
            (
                '<origin xyz="0.03 0 -0.07" rpy="3.14159265358979 0 0"/>',
                '<origin xyz="0.03 0.02 -0.07" rpy="3.14159265358979 0 0"/>',
            ),
            {},
            "the arm's plane does not pass through the base axis",
        ),
        (
            "gantry4",
            ('<origin xyz="0 0 -0.22"/><axis xyz="0 0 -1"/>', '<origin xyz="0 0 -0.22"/><axis xyz="1 0 0"/>'),
            {},
            'ik: "cartesian" does not fit robot.urdf: its three prismatic axes are not independent',
        ),
    ],
    ids=[
        "unknown",
        "not-a-name",
        "scara-as-gantry",
        "gantry-as-scara",
        "arm-as-scara",
        "scara-elbow-not-vertical",
        "scara-tool-off-axis",
        "arm-wrist-not-parallel",
        "arm-tool-off-its-plane",
        "gantry-axes-dependent",
    ],
)
def test_a_robot_whose_ik_is_unknown_or_does_not_fit_its_urdf_names_the_file_and_field(
    tmp_path, source, edit, changes, needle
):
    folder = _folder(tmp_path, source, edit, **changes)
    with pytest.raises(RobotError) as err:
        load_robot(str(folder))
    assert str(err.value).startswith(f"{folder / 'robot.json'}: ik: ")
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_the_same_urdf_under_placo_loads_and_a_folder_without_the_field_keeps_placo(tmp_path):
    bent = _folder(tmp_path, "arm4", None, ik="placo")
    assert load_robot(str(bent)).ik == "placo"
    plain = load_robot(str(_folder(tmp_path / "b", "scara4", None, ik=None)))
    assert plain.ik == "placo"


def test_the_command_line_refuses_a_robot_whose_solver_does_not_fit_in_one_line_exit_2(tmp_path):
    folder = _folder(tmp_path, "scara4", None, ik="palletiser")
    scene = json.loads((SCENES_DIR / "scara.json").read_text())
    scene["robot"]["model"] = str(folder)
    (tmp_path / "cell.json").write_text(json.dumps(scene))
    out = sortcell("simulate", "--scene", str(tmp_path / "cell.json"))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert (
        f'{folder / "robot.json"}: ik: "palletiser" does not fit robot.urdf: needs four revolute joints'
        in out.stderr
    )


# ------------------------------------------------------------------------------------------- arm points
def _placo_points(robot, frames, qs):
    import placo

    wrapper = placo.RobotWrapper(str(robot.urdf_path), placo.Flags.ignore_collisions)
    out = np.empty((len(qs), len(frames), 3))
    for n, q in enumerate(qs):
        for name, value in zip(robot.joint_names, q, strict=True):
            wrapper.set_joint(name, float(value))
        wrapper.update_kinematics()
        for m, frame in enumerate(frames):
            out[n, m] = wrapper.get_T_world_frame(frame)[:3, 3]
    return out


@pytest.mark.parametrize("name", ROBOTS)
def test_the_vectorised_arm_points_are_placos_and_yourdfpys_link_origins(name):
    robot = load_robot(name)
    base, yaw = np.array([0.4, -0.3, 0.02]), 0.8
    kin = Kinematics(robot, base, yaw)
    rng = np.random.default_rng(2)
    qs = rng.uniform(robot.q_lower, robot.q_upper, (200, 4))
    got = kin.arm_points(qs)
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False, build_collision_scene_graph=False)
    frames = [*urdf.link_map, robot.tool_frame]
    assert got.shape == (200, len(frames), 3)
    want = _placo_points(robot, frames, qs) @ kin.T_world_base[:3, :3].T + base
    np.testing.assert_allclose(got, want, rtol=0, atol=FK_TOL)
    for q, points in zip(qs[:50], got[:50], strict=True):
        urdf.update_cfg(q)
        for frame, point in zip(frames, points, strict=True):
            T = kin.T_world_base @ urdf.get_transform(frame, robot.base_link)
            assert np.linalg.norm(T[:3, 3] - point) < FK_TOL
    np.testing.assert_allclose(kin.arm_points(qs[3]), got[3:4], rtol=0, atol=0)  # one pose: (1, L, 3)
