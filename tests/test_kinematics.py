"""placo IK checked by yourdfpy FK on random reachable points over the belt, for both arms."""

import numpy as np
import pytest
import yourdfpy

from app.kinematics import Kinematics
from app.robot import load_robot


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


@pytest.mark.parametrize("robot_name", ["arm4", "scara4"])
def test_ik_reaches_every_reachable_point_over_the_belt_within_half_a_millimetre(robot_name, paper_scene):
    rng = np.random.default_rng(7)
    pts = _reachable_points_over_belt(robot_name, paper_scene, 300, rng)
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


@pytest.mark.parametrize("robot_name", ["arm4", "scara4"])
def test_ik_gives_up_on_a_point_beyond_reach(robot_name):
    kin = Kinematics(load_robot(robot_name), np.zeros(3), 0.0)
    assert kin.ik(np.array([0.8, 0.0, 0.05])) is None


def test_ik_rejects_a_nan_target():
    kin = Kinematics(load_robot("arm4"), np.zeros(3), 0.0)
    with pytest.raises(ValueError, match="finite"):
        kin.ik(np.array([np.nan, 0.2, 0.05]))
