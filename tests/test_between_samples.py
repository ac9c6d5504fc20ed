"""Between two samples two arms can meet though clear at both: both collision checks look there too.

The model of the motion between samples is the controller's: joints interpolated linearly from one
sample's setpoint to the next. The planner's check (app.world.collision.swept_clearance) and the
verifier's (app.verify.distance.closest_approach, and so the cell check) each bound how far a shape can
move over an interval and halve the intervals the bound cannot show clear. The oracles here are
independent: pinocchio's FK for how far points really move, dense sampling (1000 poses an interval) for
where bodies really come close, and arms whose crossing is worked out by hand.
"""

import copy
import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from app.paths import ROBOTS_DIR
from app.verify.cell import check_cell_programs
from app.verify.distance import Carried, RobotBody, closest_approach, sweep
from app.verify.distance import motion_bounds as verify_spans
from app.verify.distance import placed_shapes as verify_placed
from app.world.collision import Body, Payload, min_distance, swept_clearance
from app.world.collision import held_cubes as world_held
from app.world.collision import motion_reach as world_reach
from tests.test_verify_cell import cell_programs, cell_scene

CLEARANCE = 0.010  # m, the cell's clearance
SCARA = ROBOTS_DIR / "scara4" / "robot.urdf"
# scara4 with every joint at 0 reaches 225 + 175 mm along its base's x, plus its 30 mm tip cylinder
SCARA_REACH_AT_ZERO = 0.225 + 0.175 + 0.030
DENSE = 1000  # poses per interval for the dense oracle


def _world(x: float = 0.0, yaw: float = 0.0, *, name: str = "a") -> Body:
    return Body(SCARA, base_xyz=[x, 0.0, 0.0], base_yaw=yaw, name=name)


def _verify(x: float = 0.0, yaw: float = 0.0, *, name: str = "a") -> RobotBody:
    joints = ["shoulder_yaw", "elbow_yaw", "quill_z", "wrist_yaw"]
    return RobotBody(SCARA, base_xyz=[x, 0.0, 0.0], base_yaw=yaw, joint_names=joints, name=name)


def _dense(q: np.ndarray) -> np.ndarray:
    """(DENSE * (M - 1) + 1, n) joints interpolated linearly between the samples q (M, n)."""
    s = np.linspace(0.0, 1.0, DENSE + 1)[:-1, None]
    rows = [q[m] + s * (q[m + 1] - q[m]) for m in range(len(q) - 1)]
    return np.concatenate([*rows, q[-1:]])


def _swing(q1_from: float, q1_to: float) -> np.ndarray:
    """scara4's shoulder turning from q1_from to q1_to in one sample interval, the other joints at 0."""
    return np.array([[q1_from, 0.0, 0.0, 0.0], [q1_to, 0.0, 0.0, 0.0]])


# -------------------------------------------------------------------------------- an arm through the other
# Two scara4 face each other with their bases 0.8 m apart, b's arm pointing at a. a's arm swings from one
# side to the other in one sample: at q1 = 0 the two tip cylinders stand on each other (2 x 430 mm reach
# against 800 mm between the bases: 60 mm of overlap), while at either sample a's arm points well aside.
GAP_M = 0.8


@pytest.mark.parametrize("q1_from, q1_to", [(1.2, -1.2), (1.2, -0.4)])
def test_an_arm_that_swings_through_the_other_between_two_clear_samples_is_refused_by_both_checks(q1_from, q1_to):
    q_a, q_b = _swing(q1_from, q1_to), np.zeros((2, 4))
    crossing = q1_from / (q1_from - q1_to)  # where q1 = 0: 0.5 and 0.75 of the interval
    # the per-sample check sees nothing: both samples are far more than 10 mm apart
    d, _ = min_distance(_world(), q_a, _world(GAP_M, math.pi, name="b"), q_b)
    assert d.min() > 0.05
    for m in (0, 1):
        assert (
            closest_approach(_verify(), q_a[m : m + 1], _verify(GAP_M, math.pi), q_b[m : m + 1], below=CLEARANCE)
            is None
        )
    # dense sampling finds the overlap at q1 = 0
    dense, _ = min_distance(_world(), _dense(q_a), _world(GAP_M, math.pi, name="b"), _dense(q_b))
    assert dense.min() < -0.05 and abs(np.argmin(dense) / DENSE - crossing) < 0.01

    world = swept_clearance(_world(), q_a, _world(GAP_M, math.pi, name="b"), q_b).breach
    assert world is not None and world.proven
    assert world.distance < -0.05 and abs(world.at - crossing) < 0.02 and world.until == world.at
    assert world.shapes == ("link2:cylinder2", "link2:cylinder2")  # the tip cylinders
    near = closest_approach(_verify(), q_a, _verify(GAP_M, math.pi), q_b, below=CLEARANCE)
    assert near is not None and near.unproven_until is None
    assert near.distance < -0.05 and abs(near.sample - crossing) < 0.02
    assert (near.shape_a, near.shape_b) == ("link2:cylinder2", "link2:cylinder2")


def test_of_several_crossings_the_deepest_is_reported():
    # a's arm swings through b's twice: straight the first time (the tips stand on each other, 60 mm deep),
    # with its elbow bent by up to 0.8 rad the second (shallower): the first is the one named
    q_a = np.array([[1.2, 0.0, 0.0, 0.0], [-1.2, 0.0, 0.0, 0.0], [1.2, 0.8, 0.0, 0.0]])
    q_b = np.zeros((3, 4))
    b = _world(GAP_M, math.pi, name="b")
    dense, _ = min_distance(_world(), _dense(q_a), b, _dense(q_b))
    assert np.argmin(dense) == DENSE // 2 and dense[DENSE:].min() > dense.min() + 0.003
    world = swept_clearance(_world(), q_a, b, q_b).breach
    assert world is not None and world.at == 0.5 and world.distance == pytest.approx(dense.min(), abs=1e-9)
    near = closest_approach(_verify(), q_a, _verify(GAP_M, math.pi), q_b, below=CLEARANCE)
    assert near is not None and near.sample == 0.5 and near.distance == pytest.approx(dense.min(), abs=1e-9)


def _two_sample_cell(q_r1: list[list[float]], q_r2: list[list[float]], gap: float) -> tuple[dict, dict]:
    """The verifier's two-scara cell with r2 turned to face r1 `gap` m away, and both trajectories replaced."""
    programs, scene = cell_programs(), copy.deepcopy(cell_scene())
    for node in (scene["robots"][1], programs["r2"]["scene"]["robot"], programs["r2"]["robot"]):
        node["base_xyz"], node["base_yaw"] = [gap, 0.0, 0.0], math.pi
    for rid, q in (("r1", q_r1), ("r2", q_r2)):
        programs[rid]["trajectory"]["q"] = q
        programs[rid]["trajectory"]["t"] = [k * programs[rid]["trajectory"]["dt"] for k in range(len(q))]
    return programs, scene


def test_the_cell_check_refuses_arms_that_cross_between_samples_and_names_the_time_between_them():
    q_r1, q_r2 = _swing(1.2, -1.2).tolist(), np.zeros((2, 4)).tolist()
    for m in (0, 1):  # each sample alone: no collision (what a check of the samples only saw)
        programs, scene = _two_sample_cell(q_r1[m : m + 1], q_r2[m : m + 1], GAP_M)
        assert check_cell_programs(scene, programs) == []
    programs, scene = _two_sample_cell(q_r1, q_r2, GAP_M)
    dt = programs["r1"]["trajectory"]["dt"]
    lines = check_cell_programs(scene, programs)
    assert len(lines) == 1
    assert lines[0].startswith("collision: r1 and r2 come -")
    assert (
        f" mm apart at t={0.5 * dt:.3f} s, between samples (link2:cylinder2 of r1, link2:cylinder2 of r2; "
        in lines[0]
    )


# ------------------------------------------------------------------------------------------ shown clear
def test_a_clear_pair_moving_slowly_stays_clear_without_halving():
    # 1 m apart and facing, both turning a little: at least 1 m - 2 x 430 mm = 140 mm apart throughout
    q_a = np.linspace([0.3, 0.0, 0.0, 0.0], [0.5, 0.2, 0.1, 1.0], 50)
    q_b = np.linspace([0.0, 0.0, 0.0, 0.0], [0.2, 0.1, 0.0, 0.0], 50)
    got = swept_clearance(_world(), q_a, _world(1.0, math.pi, name="b"), q_b)
    assert got.breach is None and got.intervals == 49 and got.subdivided == 0
    found = sweep(_verify(), q_a, _verify(1.0, math.pi), q_b, below=CLEARANCE)
    assert found.approach is None and found.intervals == 49 and found.subdivided == 0


def test_two_arms_side_by_side_turning_slowly_are_shown_clear_from_their_ends_alone():
    # bases 230 mm apart side by side (their 180 mm foot plates 50 mm apart), a's arm turning away from b:
    # the bounding spheres overlap, so only the exact distances at the ends show each interval clear
    b_world = Body(SCARA, base_xyz=[0.0, 0.23, 0.0], base_yaw=0.0, name="b")
    joints = ["shoulder_yaw", "elbow_yaw", "quill_z", "wrist_yaw"]
    b_verify = RobotBody(SCARA, base_xyz=[0.0, 0.23, 0.0], base_yaw=0.0, joint_names=joints, name="b")
    q_a = np.linspace([0.0, 0.0, 0.0, 0.0], [-0.3, 0.0, 0.0, 0.0], 7)
    q_b = np.zeros((7, 4))
    dense, _ = min_distance(_world(), _dense(q_a), b_world, _dense(q_b))
    assert dense.min() == pytest.approx(0.05, abs=1e-6)
    got = swept_clearance(_world(), q_a, b_world, q_b)
    assert got.breach is None and got.subdivided == 0
    found = sweep(_verify(), q_a, b_verify, q_b, below=CLEARANCE)
    assert found.approach is None and found.subdivided == 0


def test_a_fast_swing_past_the_other_arm_is_halved_and_then_shown_clear():
    # as the crossing above, with the bases 2 x 430 + 25 mm apart: 25 mm between the tips at q1 = 0, so the
    # first bound (the arm moves about 1 m over the interval) cannot show it clear, halving can
    gap = 2 * SCARA_REACH_AT_ZERO + 0.025
    q_a, q_b = _swing(1.2, -1.2), np.zeros((2, 4))
    dense, _ = min_distance(_world(), _dense(q_a), _world(gap, math.pi, name="b"), _dense(q_b))
    assert dense.min() == pytest.approx(0.025, abs=1e-4)
    got = swept_clearance(_world(), q_a, _world(gap, math.pi, name="b"), q_b)
    assert got.breach is None and got.subdivided == 1 and got.evaluations > 1
    found = sweep(_verify(), q_a, _verify(gap, math.pi), q_b, below=CLEARANCE)
    assert found.approach is None and found.subdivided == 1 and found.evaluations > 1


# --------------------------------------------------------------------------------------- not shown clear
def test_a_pass_that_grazes_the_clearance_between_samples_is_reported_unproven_never_passed():
    # the tips pass 10 mm + 1 um apart at q1 = 0: clear, but no halving of a 1 m swing shows that to 1 um
    gap = 2 * SCARA_REACH_AT_ZERO + CLEARANCE + 1e-6
    q_a, q_b = _swing(1.2, -1.2), np.zeros((2, 4))
    world = swept_clearance(_world(), q_a, _world(gap, math.pi, name="b"), q_b).breach
    assert world is not None and not world.proven
    assert world.at < 0.5 < world.until and world.until - world.at < 0.01 and world.distance < CLEARANCE
    near = closest_approach(_verify(), q_a, _verify(gap, math.pi), q_b, below=CLEARANCE)
    assert near is not None and near.unproven_until is not None
    assert near.sample < 0.5 < near.unproven_until and near.distance < CLEARANCE
    programs, scene = _two_sample_cell(q_a.tolist(), q_b.tolist(), gap)
    lines = check_cell_programs(scene, programs)
    assert len(lines) == 1 and lines[0].startswith("collision: r1 and r2 cannot be shown 10 mm apart from t=")


def test_with_too_few_halvings_a_clear_swing_is_reported_unproven_and_with_enough_shown_clear():
    gap = 2 * SCARA_REACH_AT_ZERO + 0.025  # 25 mm at the closest (the case above)
    q_a, q_b = _swing(1.2, -1.2), np.zeros((2, 4))
    for halvings, clear in ((1, False), (12, True)):
        world = swept_clearance(_world(), q_a, _world(gap, math.pi, name="b"), q_b, max_halvings=halvings).breach
        near = closest_approach(_verify(), q_a, _verify(gap, math.pi), q_b, below=CLEARANCE, max_halvings=halvings)
        if clear:
            assert world is None and near is None
        else:
            assert world is not None and not world.proven and 0.0 <= world.at < world.until <= 1.0
            assert near is not None and near.unproven_until is not None


# ------------------------------------------------------------------------------------------- a cube held
def _block_urdf(tmp_path) -> str:
    """A 50 x 50 x 100 mm block on a joint that never moves (a body to pass over)."""
    path = tmp_path / "block.urdf"
    path.write_text(
        '<robot name="block"><link name="base"/>'
        '<joint name="slide" type="prismatic"><parent link="base"/><child link="block"/>'
        '<axis xyz="1 0 0"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>'
        '<link name="block"><visual><geometry><box size="0.05 0.05 0.1"/></geometry></visual></link></robot>'
    )
    return str(path)


# scara4 at q = 0: its tool tip is 175 mm up, 400 mm out. A block whose top is 148 mm up under that point
# clears the arm by 27 mm, but a 30 mm cube hanging from the tool (its bottom at 145 mm) goes 3 mm into it;
# a cube wrongly centred on the tool instead would clear it by 12 mm.
BLOCK_AT = [0.4, 0.0, 0.148 - 0.05]


def test_a_carried_cube_that_sweeps_through_a_body_between_samples_is_caught_by_both_checks(tmp_path):
    block = _block_urdf(tmp_path)
    q_a, q_b = _swing(0.8, -0.8), np.zeros((2, 1))
    T_tool_cube = np.eye(4)
    T_tool_cube[2, 3] = 0.015  # the tool's z points down: the cube's centre 15 mm under the tool
    edge, cubes, poses = np.full(2, 0.03), ("c1", "c1"), np.stack([T_tool_cube] * 2)
    payload = Payload(frame="tool", size=edge, T_frame_cube=poses, cube=cubes)
    carried = Carried(frame="tool", cube=cubes, edge=edge, T_frame_cube=poses)
    a, b = _world(), Body(block, base_xyz=BLOCK_AT, base_yaw=0.0, name="block")
    va = _verify()
    vb = RobotBody(block, base_xyz=BLOCK_AT, base_yaw=0.0, joint_names=["slide"], name="block")
    arm_only, _ = min_distance(a, _dense(q_a), b, _dense(q_b))
    with_cube, _ = min_distance(a, _dense(q_a), b, _dense(q_b), payload_a=Payload(
        frame="tool", size=np.full(DENSE + 1, 0.03), T_frame_cube=np.stack([T_tool_cube] * (DENSE + 1)),
        cube=("c1",) * (DENSE + 1)))  # fmt: skip
    assert arm_only.min() == pytest.approx(0.027, abs=1e-3) and with_cube.min() == pytest.approx(-0.003, abs=1e-3)
    assert swept_clearance(a, q_a, b, q_b).breach is None
    assert closest_approach(va, q_a, vb, q_b, below=CLEARANCE) is None
    world = swept_clearance(a, q_a, b, q_b, payload_a=payload).breach
    assert (
        world is not None and world.proven and world.distance < 0 and world.shapes[0].startswith("carried cube c1")
    )
    near = closest_approach(va, q_a, vb, q_b, below=CLEARANCE, carried_a=carried)
    assert near is not None and near.unproven_until is None and near.distance < 0
    assert near.shape_a.startswith("carried cube c1")


def test_a_cube_gripped_between_two_samples_counts_over_the_whole_interval(tmp_path):
    # held only from the second sample on: over the interval it is carried all the same (it may be gripped
    # at its very start), so the swing of the case above is refused
    block = _block_urdf(tmp_path)
    q_a, q_b = _swing(0.8, -0.8), np.zeros((2, 1))
    T_tool_cube = np.eye(4)
    T_tool_cube[2, 3] = 0.015
    edge, cubes, poses = np.array([0.0, 0.03]), ("", "c1"), np.stack([np.eye(4), T_tool_cube])
    world = swept_clearance(
        _world(), q_a, Body(block, base_xyz=BLOCK_AT, base_yaw=0.0, name="block"), q_b,
        payload_a=Payload(frame="tool", size=edge, T_frame_cube=poses, cube=cubes),
    ).breach  # fmt: skip
    assert world is not None and world.proven and world.shapes[0].startswith("carried cube c1")
    vb = RobotBody(block, base_xyz=BLOCK_AT, base_yaw=0.0, joint_names=["slide"], name="block")
    near = closest_approach(
        _verify(),
        q_a,
        vb,
        q_b,
        below=CLEARANCE,
        carried_a=Carried(frame="tool", cube=cubes, edge=edge, T_frame_cube=poses),
    )
    assert near is not None and near.shape_a.startswith("carried cube c1")


def test_a_cube_gripped_between_two_samples_is_measured_at_the_start_of_the_interval_too(tmp_path):
    # the block stands 5 mm beside where the cube hangs at q1 = 0 (its top 150 mm up, 5 mm over the cube's
    # bottom), the arm itself 25 mm above it; the cube is held from the second sample (q1 = -0.02 rad, 13 mm
    # from the block): it may be gripped right after the first, so 5 mm is a breach, though the bound from
    # the arm alone at the first sample would pass it, and so would a cube centred on the tool (11 mm off)
    block = _block_urdf(tmp_path)
    at = [0.4, 0.015 + 0.005 + 0.025, 0.15 - 0.05]
    q_a, q_b = _swing(0.0, -0.02), np.zeros((2, 1))
    T_tool_cube = np.eye(4)
    T_tool_cube[2, 3] = 0.015
    edge, cubes, poses = np.array([0.0, 0.03]), ("", "c1"), np.stack([np.eye(4), T_tool_cube])
    b = Body(block, base_xyz=at, base_yaw=0.0, name="block")
    held = Payload(
        frame="tool", size=np.full(2, 0.03), T_frame_cube=np.stack([T_tool_cube] * 2), cube=("c1", "c1")
    )
    with_cube, _ = min_distance(_world(), q_a, b, q_b, payload_a=held)
    arm_only, _ = min_distance(_world(), q_a, b, q_b)
    assert with_cube == pytest.approx([0.005, 0.013], abs=1e-3) and arm_only[0] > 0.015
    world = swept_clearance(
        _world(), q_a, b, q_b, payload_a=Payload(frame="tool", size=edge, T_frame_cube=poses, cube=cubes)
    )
    assert world.breach is not None and world.breach.proven and world.breach.at == 0.0
    assert world.breach.distance == pytest.approx(0.005, abs=1e-3)
    vb = RobotBody(block, base_xyz=at, base_yaw=0.0, joint_names=["slide"], name="block")
    carried = Carried(frame="tool", cube=cubes, edge=edge, T_frame_cube=poses)
    near = closest_approach(_verify(), q_a, vb, q_b, below=CLEARANCE, carried_a=carried)
    assert near is not None and near.sample == 0.0 and near.distance == pytest.approx(0.005, abs=1e-3)


# ------------------------------------------------------------------------------------ the bound is sound
def _points(element) -> np.ndarray:
    """(P, 3) points on a URDF box, cylinder or sphere element, in its own frame: its corners and rims."""
    g = element.geometry
    if g.box is not None:
        half = np.asarray(g.box.size) / 2
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    if g.cylinder is not None:
        r, h = g.cylinder.radius, g.cylinder.length / 2
        angle = np.linspace(0, 2 * math.pi, 24, endpoint=False)
        rim = np.column_stack([r * np.cos(angle), r * np.sin(angle)])
        return np.concatenate([np.column_stack([rim, np.full(24, z)]) for z in (-h, h)])
    directions = np.random.default_rng(0).normal(size=(40, 3))
    return g.sphere.radius * directions / np.linalg.norm(directions, axis=1, keepdims=True)


class _PinocchioPoints:
    """Every corner and rim point of a robot's shapes (and of a cube on its tool), by pinocchio's FK."""

    def __init__(self, path, joint_names, T_tool_cube: np.ndarray | None, edge: float) -> None:
        self.model = pin.buildModelFromUrdf(str(path))
        self.data = self.model.createData()
        self.index = [self.model.joints[self.model.getJointId(n)].idx_q for n in joint_names]
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False)
        self.parts = []  # (frame id, (P, 3) points in that link's frame)
        for link in urdf.robot.links:
            for el in link.visuals:
                origin = el.origin if el.origin is not None else np.eye(4)
                pts = _points(el) @ origin[:3, :3].T + origin[:3, 3]
                self.parts.append((self.model.getFrameId(link.name), pts))
        if T_tool_cube is not None:
            corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * edge / 2
            self.parts.append(
                (self.model.getFrameId("tool"), corners @ T_tool_cube[:3, :3].T + T_tool_cube[:3, 3])
            )

    def at(self, q: np.ndarray) -> list[np.ndarray]:
        """Each shape's points (P, 3) at joints q (n,), in the base frame."""
        full = np.zeros(self.model.nq)
        full[self.index] = q
        pin.forwardKinematics(self.model, self.data, full)
        pin.updateFramePlacements(self.model, self.data)
        out = []
        for fid, pts in self.parts:
            T = self.data.oMf[fid]
            out.append(pts @ T.rotation.T + T.translation)
        return out


def _bounds_and_fastest(
    model: str, q: np.ndarray, rng: np.random.Generator, *, gripped_inside: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per shape (the URDF's, then the carried cube) both bounds on how far its points move over the interval
    q (2, n), and how far its fastest point moves at its speed (pinocchio), all (S,) m.

    The tool carries a cube over the whole interval: held at both samples, or (gripped_inside) only at
    the second, placed on the tool as it is held there.
    """
    path = ROBOTS_DIR / model / "robot.urdf"
    names = Body(path, base_xyz=[0, 0, 0], base_yaw=0.0).joint_names
    T_tool_cube = np.eye(4)
    T_tool_cube[:3, 3] = [0.004, -0.003, 0.015]  # a little off the tool's axis, as a grip may leave it
    poses, edge, cubes = np.stack([T_tool_cube] * 2), np.full(2, 0.03), ("c", "c")
    if gripped_inside:
        T_tool_cube[:3, 3] = [0.02, -0.01, 0.015]  # farther off the axis: a centre taken from the wrong end shows
        poses, edge, cubes = np.stack([np.eye(4), T_tool_cube]), np.array([0.0, 0.03]), ("", "c")
    yaw, xyz = rng.uniform(-math.pi, math.pi), rng.uniform(-1, 1, 3)  # the bounds do not depend on the base
    world = Body(path, base_xyz=xyz, base_yaw=yaw)
    payload = Payload(frame="tool", size=edge, T_frame_cube=poses, cube=cubes)
    bound_world = world_reach(world, q, payload, world_held(payload, 2))[0]
    verify = RobotBody(path, base_xyz=xyz, base_yaw=yaw, joint_names=names, name="r")
    carried = Carried(frame="tool", cube=cubes, edge=edge, T_frame_cube=poses)
    bound_verify = verify_spans(verify, q, carried, verify_placed(verify, q, carried)).reach[0]
    points = _PinocchioPoints(path, names, T_tool_cube, 0.03)
    along = [points.at(row) for row in _dense(q)]  # per pose, per shape (P, 3), base frame
    fastest = np.array(
        [
            np.linalg.norm(np.diff([pose[k] for pose in along], axis=0), axis=2).max() * DENSE
            for k in range(len(along[0]))
        ]
    )  # m per interval
    assert len(fastest) == len(bound_world) == len(bound_verify)
    return bound_world, bound_verify, fastest


def _limits(model: str) -> tuple[np.ndarray, np.ndarray]:
    path = ROBOTS_DIR / model / "robot.urdf"
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False)
    joints = {j.name: j for j in urdf.robot.joints}
    names = Body(path, base_xyz=[0, 0, 0], base_yaw=0.0).joint_names
    return np.array([joints[n].limit.lower for n in names]), np.array([joints[n].limit.upper for n in names])


@pytest.mark.parametrize("gripped_inside", [False, True])
@pytest.mark.parametrize("model", ["scara4", "arm4", "gantry4"])
def test_no_point_of_any_shape_moves_faster_than_either_bound_over_random_intervals(model, gripped_inside):
    lower, upper = _limits(model)
    rng = np.random.default_rng(7)
    for _ in range(12):
        q0 = rng.uniform(lower, upper)
        step = rng.uniform(-1, 1, len(lower)) * (upper - lower) * rng.uniform(0.02, 0.4)
        q = np.stack([q0, np.clip(q0 + step, lower, upper)])
        bound_world, bound_verify, fastest = _bounds_and_fastest(model, q, rng, gripped_inside=gripped_inside)
        assert np.all(fastest <= bound_world + 1e-9) and np.all(fastest <= bound_verify + 1e-9)


@pytest.mark.parametrize("gripped_inside", [False, True])
@pytest.mark.parametrize("model", ["scara4", "arm4", "gantry4"])
def test_for_one_joint_moving_either_bound_is_within_a_third_of_the_fastest_point(model, gripped_inside):
    # one joint alone: the bound's only slack is the bounding spheres (several joints at once can move a
    # point in opposite directions, which a bound from |dq| alone cannot see)
    lower, upper = _limits(model)
    rng = np.random.default_rng(5)
    for joint in range(len(lower)):
        for _ in range(3):
            q0 = rng.uniform(lower, upper)
            q1 = q0.copy()
            q1[joint] = rng.uniform(lower[joint], upper[joint])
            q = np.stack([q0, q1])
            bound_world, bound_verify, fastest = _bounds_and_fastest(model, q, rng, gripped_inside=gripped_inside)
            assert np.all(fastest <= bound_world + 1e-9) and np.all(fastest <= bound_verify + 1e-9)
            # the body's bound (its shapes' largest) against its fastest point
            assert max(bound_world.max(), bound_verify.max()) <= 1.34 * fastest.max() + 1e-9, joint


def test_the_distance_anywhere_in_an_interval_is_at_least_the_bound_from_its_ends():
    rng = np.random.default_rng(3)
    a, b = _world(), _world(0.75, math.pi, name="b")
    checked = 0
    for _ in range(20):
        q = np.stack([rng.uniform([-2.0, -2.4, 0.0, -3.0], [2.0, 2.4, 0.15, 3.0]) for _ in range(2)])
        q_b = np.stack([rng.uniform([-2.0, -2.4, 0.0, -3.0], [2.0, 2.4, 0.15, 3.0]) for _ in range(2)])
        q[1] = q[0] + (q[1] - q[0]) * 0.2  # moves of realistic size
        q_b[1] = q_b[0] + (q_b[1] - q_b[0]) * 0.2
        d_ends, _ = min_distance(a, q, b, q_b)
        if d_ends.min() <= 0:
            continue
        reach = (
            world_reach(a, q, None, world_held(None, 2)).max()
            + world_reach(b, q_b, None, world_held(None, 2)).max()
        )
        dense, _ = min_distance(a, _dense(q), b, _dense(q_b))
        assert dense.min() >= (d_ends.sum() - reach) / 2 - 1e-9
        checked += 1
    assert checked >= 10


# ------------------------------------------------------------------------ against dense sampling, at random
def test_both_checks_refuse_every_random_run_dense_sampling_finds_too_close_and_pass_every_clear_one():
    """Random coarse motions of two facing scara4: each check refuses where 1000 poses an interval show
    them nearer than 9 mm, and passes where they show them 12 mm apart or more; some of the refused ones
    are clear at every sample (the case a check of samples alone missed)."""
    rng = np.random.default_rng(11)
    a, b = _world(), _world(0.75, math.pi, name="b")
    va, vb = _verify(), _verify(0.75, math.pi)
    lo, hi = np.array([-1.5, -2.4, 0.0, -3.0]), np.array([1.5, 2.4, 0.15, 3.0])
    missed_by_samples = refused = passed = 0
    for _ in range(40):
        q_a = np.stack([rng.uniform(lo, hi) for _ in range(4)])
        q_b = np.stack([rng.uniform(lo, hi) for _ in range(4)])
        dense, _ = min_distance(a, _dense(q_a), b, _dense(q_b))
        at_samples, _ = min_distance(a, q_a, b, q_b)
        world = swept_clearance(a, q_a, b, q_b).breach
        near = closest_approach(va, q_a, vb, q_b, below=CLEARANCE)
        if dense.min() < 0.009:
            assert world is not None and near is not None
            refused += 1
            missed_by_samples += bool(at_samples.min() >= CLEARANCE)
        elif dense.min() >= 0.012:
            assert world is None and near is None
            passed += 1
    assert refused >= 5 and passed >= 5 and missed_by_samples >= 2
