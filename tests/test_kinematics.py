"""placo IK checked by yourdfpy FK on random reachable points over the belt, for every robot in its own cell."""

import numpy as np
import pytest
import yourdfpy

from app.world.kinematics import Kinematics
from app.world.random_scene import cell_for
from app.world.robot import load_robot
from app.world.scene_file import load_scene
from tests.support.problems import ROBOTS
from tests.support.tiers import slow_except


def _reachable_points_over_belt(robot_name: str, scene, n: int, rng: np.random.Generator):
    """Tool positions of random joint vectors (tool pointing down) that lie over the belt window.

    Built from FK of sampled joints, so every point is reachable by construction: IK must find all.
    """
    robot = load_robot(robot_name)
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False, build_collision_scene_graph=False)
    conv = scene.conveyor
    top = conv.top_z + 0.025
    pts = []
    while len(pts) < n:
        q = rng.uniform(robot.q_lower, robot.q_upper)
        if robot.kinematic_type == "articulated":
            q[3] = -(q[1] + q[2])  # all pitch axes parallel: this keeps the tool pointing down
            if not robot.within_limits(q):
                continue
        urdf.update_cfg(q)
        p = urdf.get_transform(robot.tool_frame, robot.base_link)[:3, 3]
        if (
            0 <= conv.along(p) <= conv.length
            and abs(conv.across(p)) <= conv.width / 2
            and top - 0.005 <= p[2] <= top + robot.approach_height + 0.01
        ):
            pts.append(p)
    return np.array(pts)


@pytest.mark.parametrize("robot_name", slow_except(ROBOTS, ["scara4"]))
def test_ik_reaches_every_reachable_point_over_the_belt_within_half_a_millimetre(robot_name):
    rng = np.random.default_rng(7)
    scene = load_scene(cell_for(robot_name))  # each cell has its robot's base at the world origin
    assert np.all(scene.robot.base_xyz == 0) and scene.robot.base_yaw == 0
    pts = _reachable_points_over_belt(robot_name, scene, 300, rng)
    robot = load_robot(robot_name)
    kin = Kinematics(robot, np.zeros(3), 0.0)
    for p in pts:
        q = kin.ik(p)
        assert q is not None, f"IK failed on reachable point {p}"
        assert robot.within_limits(q)
        T = kin.fk(q)
        assert np.linalg.norm(T[:3, 3] - p) < 0.5e-3
        assert T[:3, 2] @ np.array([0.0, 0.0, -1.0]) > np.cos(np.radians(0.1))  # tool points down


def test_ik_works_in_the_world_frame_of_a_moved_and_turned_base():
    robot = load_robot("arm4")
    base = np.array([0.3, -0.2, 0.05])
    kin = Kinematics(robot, base, 0.7)
    p = base + np.array([0.25 * np.cos(1.2), 0.25 * np.sin(1.2), -0.01])
    q = kin.ik(p)
    assert q is not None
    assert np.linalg.norm(kin.fk(q)[:3, 3] - p) < 1e-6


@pytest.mark.parametrize("robot_name", ROBOTS)
def test_ik_gives_up_on_a_point_beyond_reach(robot_name):
    kin = Kinematics(load_robot(robot_name), np.zeros(3), 0.0)
    assert kin.ik(np.array([1.6, 0.0, 0.05])) is None  # past the gantry's 1.2 m x stroke, and the arms'


def test_the_gantrys_ik_is_the_plain_cartesian_answer_in_a_moved_and_turned_cell():
    robot = load_robot("gantry4")
    base = np.array([0.5, -0.3, 0.1])
    kin = Kinematics(robot, base, np.pi / 2)
    rng = np.random.default_rng(3)
    for _ in range(200):
        q_true = rng.uniform(robot.q_lower, robot.q_upper)
        q_true[3] = 0.0
        p = kin.fk(q_true)[:3, 3]
        q = kin.ik(p)
        assert q is not None
        # x, y, z of the frame are the tool's own coordinates: 0.40 m is the tool's height at z_quill = 0.
        p_base = np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]]) @ (p - base)  # world -> base, yaw 90 deg
        np.testing.assert_allclose(q[:3], [p_base[0], p_base[1], 0.40 - p_base[2]], atol=1e-6)
        assert np.linalg.norm(kin.fk(q)[:3, 3] - p) < 0.5e-3


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_the_gantry_reaches_each_axis_end_of_travel_and_nothing_a_micrometre_past_it(axis):
    robot = load_robot("gantry4")
    kin = Kinematics(robot, np.zeros(3), 0.0)
    mid = (robot.q_lower + robot.q_upper) / 2
    mid[3] = 0.0
    for end, outward in ((robot.q_upper[axis], 1.0), (robot.q_lower[axis], -1.0)):
        q_end = mid.copy()
        q_end[axis] = end
        p_end = kin.fk(q_end)[:3, 3]
        q = kin.ik(p_end)
        assert q is not None and abs(q[axis] - end) < 1e-6
        step = kin.fk(q_end)[:3, 3] - kin.fk(q_end - outward * 1e-3 * np.eye(4)[axis])[:3, 3]
        beyond = p_end + step / np.linalg.norm(step) * 1e-6  # a micrometre further along the axis
        assert kin.ik(beyond) is None


def test_ik_along_a_path_into_an_arms_reach_limit_still_stops_where_fk_says_it_must():
    # The walk warm-starts from an extrapolated pose and gives up on a stalled solve after 8 steps:
    # along a ray out from the SCARA's base it must still reach within a millimetre of its 0.40 m.
    kin = Kinematics(load_robot("scara4"), np.zeros(3), 0.0)
    radii = np.arange(0.30, 0.45, 0.0005)
    z = float(kin.fk(np.array([0.0, 0.0, 0.1, 0.0]))[2, 3])
    q = kin.ik_path(np.stack([radii, np.zeros_like(radii), np.full_like(radii, z)], axis=1))
    reached = radii[~np.isnan(q[:, 0])]
    assert 0.399 <= reached.max() <= 0.400 + 1e-9  # 225 + 175 mm, the arm stretched out


def test_ik_rejects_a_nan_target():
    kin = Kinematics(load_robot("arm4"), np.zeros(3), 0.0)
    with pytest.raises(ValueError, match="finite"):
        kin.ik(np.array([np.nan, 0.2, 0.05]))


def _fresh_memos(monkeypatch):
    """Empty IK and path memos, so a walk is solved by placo, not answered from an earlier test."""
    from collections import OrderedDict

    import app.world.kinematics as kinematics

    monkeypatch.setattr(kinematics, "_IK_MEMO", OrderedDict())
    monkeypatch.setattr(kinematics, "_PATH_MEMO", OrderedDict())
    monkeypatch.setattr(kinematics, "_path_memo_bytes", 0)
    return kinematics


def _line_through_reach(base: np.ndarray, yaw: float, n: int = 400) -> np.ndarray:
    """A straight line in the base's own frame from y = -0.6 to 0.6 m at x = 0.25, z = 0.03, in the world."""
    y = np.linspace(-0.6, 0.6, n)
    local = np.stack([np.full(n, 0.25), y, np.full(n, 0.03)], axis=1)
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) + base


def test_a_walk_along_a_line_is_the_reachable_interval_that_fk_confirms_and_no_further(monkeypatch):
    kinematics = _fresh_memos(monkeypatch)
    kin = Kinematics(load_robot("scara4"), np.zeros(3), 0.0)
    points = _line_through_reach(np.zeros(3), 0.0)
    q = kin.ik_along(points, 200)
    ok = np.flatnonzero(~np.isnan(q[:, 0]))
    first, last = int(ok[0]), int(ok[-1])
    assert first > 0 and last < len(points) - 1 and len(ok) == last - first + 1  # one interval, ends inside
    for k in ok:
        assert np.linalg.norm(kin.fk(q[k])[:3, 3] - points[k]) < 1e-6
    fresh = Kinematics(load_robot("scara4"), np.zeros(3), 0.0)
    kinematics._IK_MEMO.clear()
    # One step past each end is out of reach from any of the geometric seeds (|p| > 0.40 m).
    assert np.linalg.norm(points[first - 1, :2]) > 0.40 and fresh.ik(points[first - 1]) is None
    assert np.linalg.norm(points[last + 1, :2]) > 0.40 and fresh.ik(points[last + 1]) is None


def test_a_second_robot_of_the_model_walking_the_same_line_in_its_frame_gets_the_same_joints(monkeypatch):
    kinematics = _fresh_memos(monkeypatch)
    robot = load_robot("scara4")
    first = Kinematics(robot, np.zeros(3), 0.0).ik_along(_line_through_reach(np.zeros(3), 0.0), 200)
    assert len(kinematics._PATH_MEMO) == 1
    base, yaw = np.array([1.3, -0.4, 0.0]), 0.9
    moved = Kinematics(robot, base, yaw)
    points = _line_through_reach(base, yaw)
    again = moved.ik_along(points, 200)
    assert len(kinematics._PATH_MEMO) == 1, "the moved robot's walk was answered from memory"
    np.testing.assert_allclose(again, first, atol=1e-9, equal_nan=True)
    for k in np.flatnonzero(~np.isnan(again[:, 0])):
        assert np.linalg.norm(moved.fk(again[k])[:3, 3] - points[k]) < 1e-6  # in the moved robot's world
    kinematics._PATH_MEMO.clear()
    kinematics._IK_MEMO.clear()
    np.testing.assert_allclose(moved.ik_along(points, 200), again, atol=1e-9, equal_nan=True)  # placo again


def test_the_path_memory_holds_no_more_joints_than_its_budget(monkeypatch):
    kinematics = _fresh_memos(monkeypatch)
    monkeypatch.setattr(kinematics, "PATH_MEMO_BYTES", 10_000)  # about three walks of 200 points
    kin = Kinematics(load_robot("scara4"), np.zeros(3), 0.0)
    for n in range(8):
        kin.ik_along(_line_through_reach(np.array([0.0, 0.0, 0.002 * n]), 0.0, n=200), 100)
        held = sum(q.nbytes for _, q in kinematics._PATH_MEMO.values())
        assert held == kinematics._path_memo_bytes <= 10_000
    assert 1 <= len(kinematics._PATH_MEMO) < 8


def test_two_threads_solving_at_once_get_the_answers_of_one_and_keep_the_memos_consistent(monkeypatch):
    import sys
    from concurrent.futures import ThreadPoolExecutor

    kinematics = _fresh_memos(monkeypatch)
    # Small memos, so that the threads also evict each other's entries while they solve.
    monkeypatch.setattr(kinematics, "PATH_MEMO_BYTES", 20_000)
    monkeypatch.setattr(kinematics, "IK_MEMO_SIZE", 300)
    robot = load_robot("scara4")
    lines = [_line_through_reach(np.array([0.0, 0.0, 0.002 * n]), 0.0, n=120) for n in range(6)]
    rng = np.random.default_rng(7)
    targets = np.column_stack([rng.uniform(0.1, 0.45, 150), rng.uniform(-0.3, 0.3, 150), np.full(150, 0.03)])

    def work(kin, order):
        """Every walk and every target (a solver per thread: it holds state), in the given order."""
        walks = {i: kin.ik_along(lines[i], 60) for i in order}
        return walks, [kin.ik(p) for p in (targets if order[0] == 0 else targets[::-1])]

    alone_walks, alone_ik = work(Kinematics(robot, np.zeros(3), 0.0), list(range(len(lines))))
    kinematics._IK_MEMO.clear()
    kinematics._PATH_MEMO.clear()
    monkeypatch.setattr(kinematics, "_path_memo_bytes", 0)
    orders = [list(range(len(lines))), list(range(len(lines)))[::-1]]
    kins = [Kinematics(robot, np.zeros(3), 0.0) for _ in orders]
    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # hand the GIL over often: the threads interleave inside every memo update
    try:
        with ThreadPoolExecutor(max_workers=2) as pool:
            results = list(pool.map(work, kins, orders))
    finally:
        sys.setswitchinterval(switch)
    for n, (walks, iks) in enumerate(results):
        for i, q in walks.items():
            np.testing.assert_allclose(q, alone_walks[i], atol=1e-9, equal_nan=True)
        for q, want in zip(iks if n == 0 else iks[::-1], alone_ik, strict=True):
            assert (q is None) == (want is None)
            if q is not None:
                np.testing.assert_allclose(q, want, atol=1e-9)
    held = sum(q.nbytes for _, q in kinematics._PATH_MEMO.values())
    assert held == kinematics._path_memo_bytes <= 20_000
    assert len(kinematics._IK_MEMO) <= 300


def test_clearing_the_memos_forgets_every_target_and_path(monkeypatch):
    kinematics = _fresh_memos(monkeypatch)
    kin = Kinematics(load_robot("scara4"), np.zeros(3), 0.0)
    kin.ik_along(_line_through_reach(np.zeros(3), 0.0, n=100), 50)
    kin.ik(np.array([0.25, 0.1, 0.05]))
    assert kinematics._PATH_MEMO and kinematics._IK_MEMO and kinematics._path_memo_bytes > 0
    kinematics.clear_memos()
    assert not kinematics._PATH_MEMO and not kinematics._IK_MEMO and kinematics._path_memo_bytes == 0
