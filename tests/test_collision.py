"""Robot bodies measured by coal: hand-computed literals, a brute force over all pairs, yourdfpy's FK agree."""

import math

import coal
import numpy as np
import pytest
import trimesh
import yourdfpy

from app.paths import ROBOTS_DIR
from app.world.collision import (
    CLEARANCE_M,
    Body,
    CollisionError,
    Payload,
    bodies_overlap_at,
    distance_to_box,
    min_distance,
)

SCARA = ROBOTS_DIR / "scara4" / "robot.urdf"
# scara4's URDF, written out: link1 225 mm, link2 175 mm, its tip cylinder radius 30 mm (z 0.255 to 0.355 m
# at q = 0), so with all joints at 0 the body reaches 225 + 175 + 30 mm along its base's x axis.
SCARA_REACH_AT_ZERO = 0.225 + 0.175 + 0.030


def _scara(x: float, yaw: float = 0.0, name: str = "") -> Body:
    return Body(SCARA, base_xyz=[x, 0.0, 0.0], base_yaw=yaw, name=name)


def _box_urdf(tmp_path, name: str, geometry: str) -> str:
    path = tmp_path / f"{name}.urdf"
    path.write_text(
        f'<robot name="{name}"><link name="base"/>'
        f'<joint name="slide" type="prismatic"><parent link="base"/><child link="block"/>'
        f'<axis xyz="1 0 0"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>'
        f'<link name="block"><visual><geometry>{geometry}</geometry></visual></link></robot>'
    )
    return str(path)


def test_two_scara4_at_zero_facing_each_other_are_their_bases_gap_less_both_reaches_apart():
    zero = np.zeros((1, 4))
    for gap in (1.0, 0.95, 0.9):
        d, pair = min_distance(_scara(0.0), zero, _scara(gap, math.pi), zero)
        assert d[0] == pytest.approx(gap - 2 * SCARA_REACH_AT_ZERO, abs=1e-9)
        assert pair == ("link2:cylinder2", "link2:cylinder2")  # the two tip cylinders


def test_the_clearance_is_10_mm_and_a_pair_just_inside_or_just_past_it_is_told_apart():
    assert CLEARANCE_M == 0.010
    zero = np.zeros((1, 4))
    for extra, keeps in ((+1e-4, True), (-1e-4, False)):
        gap = 2 * SCARA_REACH_AT_ZERO + 0.010 + extra
        d, _ = min_distance(_scara(0.0), zero, _scara(gap, math.pi), zero)
        assert d[0] == pytest.approx(0.010 + extra, abs=1e-9)
        assert bool(d[0] >= CLEARANCE_M) is keeps
        near = bodies_overlap_at(_scara(0.0), zero[0], _scara(gap, math.pi), zero[0], clearance=CLEARANCE_M)
        assert near is not keeps


def test_two_boxes_overlapping_by_20_mm_are_minus_20_mm_apart_as_coal_signs_it(tmp_path):
    box = _box_urdf(tmp_path, "box", '<box size="0.1 0.1 0.1"/>')
    a = Body(box, base_xyz=[0.0, 0.0, 0.0], base_yaw=0.0)
    b = Body(box, base_xyz=[0.0, 0.0, 0.0], base_yaw=0.0)
    q_a = np.zeros((3, 1))
    q_b = np.array([[0.3], [0.1], [0.08]])  # the slide moves b's block along x: 200 mm, 0 and 20 mm overlap
    d, pair = min_distance(a, q_a, b, q_b)
    assert d == pytest.approx([0.2, 0.0, -0.02], abs=1e-6)
    assert pair == ("block:box0", "block:box0")


def test_a_cylinder_beside_a_turned_box_is_the_gap_between_them(tmp_path):
    box = Body(_box_urdf(tmp_path, "box", '<box size="0.2 0.1 0.1"/>'), base_xyz=[0, 0, 0], base_yaw=math.pi / 2)
    cyl_urdf = _box_urdf(tmp_path, "cyl", '<cylinder radius="0.03" length="0.1"/>')
    cyl = Body(cyl_urdf, base_xyz=[0, 0, 0], base_yaw=0)
    # turned a quarter turn the box spans 50 mm along x; the cylinder's axis at x = 0.05 + 0.03 + 0.07
    d, _ = min_distance(box, np.zeros((1, 1)), cyl, np.array([[0.15]]))
    assert d[0] == pytest.approx(0.07, abs=1e-6)


def test_a_mesh_link_measures_like_the_box_it_is(tmp_path):
    trimesh.creation.box(extents=[0.1, 0.1, 0.1]).export(tmp_path / "cube.stl")
    mesh = Body(_box_urdf(tmp_path, "mesh", '<mesh filename="cube.stl"/>'), base_xyz=[0, 0, 0], base_yaw=0.0)
    assert [s.name for s in mesh.link_shapes] == ["block:mesh0"]
    d = distance_to_box(mesh, np.array([[0.0], [0.15], [0.17]]), [0.3, 0.0, 0.0], [0.2, 0.2, 0.2])
    assert d == pytest.approx([0.15, 0.0, -0.02], abs=1e-6)  # 300 - 100 - 50 mm, touching, 20 mm in


def test_distance_to_a_bin_beside_the_tool_is_the_gap_and_negative_through_the_body():
    body, zero = _scara(0.0), np.zeros((1, 4))
    for gap in (0.02, 0.005):
        d = distance_to_box(body, zero, [SCARA_REACH_AT_ZERO + gap + 0.05, 0.0, 0.3], [0.1, 0.1, 0.1])
        assert d[0] == pytest.approx(gap, abs=1e-9)
    # right below the tool, whose frame is at z 0.23 + 0.045 - 0.05 - 0.05 m with the quill up (q = 0)
    d = distance_to_box(body, zero, [0.4, 0.0, 0.05], [0.1, 0.1, 0.1])
    assert d[0] == pytest.approx(0.175 - 0.1, abs=1e-9)
    d = distance_to_box(body, zero, [0.0, 0.0, 0.1], [0.1, 0.1, 0.1])  # around the base column
    assert d[0] < 0


def test_a_second_robots_base_shifted_into_the_first_is_a_collision():
    home = np.array([0.0, 1.6, 0.02, 0.0])
    assert not bodies_overlap_at(_scara(0.0), home, _scara(1.0), home)
    assert bodies_overlap_at(_scara(0.0), home, _scara(0.1), home)
    d, _ = min_distance(_scara(0.0), home[None], _scara(0.1), home[None])
    assert d[0] < 0


def _brute_force(a: Body, q_a, b: Body, q_b) -> np.ndarray:
    """Every shape pair asked of coal directly, no bounds: the statement min_distance must agree with."""
    T_a, T_b = a.poses(q_a), b.poses(q_b)
    out = np.full(len(q_a), np.inf)
    request = coal.DistanceRequest()
    for m in range(len(q_a)):
        for i, sa in enumerate(a.link_shapes):
            for j, sb in enumerate(b.link_shapes):
                result = coal.DistanceResult()
                ta = coal.Transform3s(T_a[m, i, :3, :3], T_a[m, i, :3, 3])
                tb = coal.Transform3s(T_b[m, j, :3, :3], T_b[m, j, :3, 3])
                out[m] = min(out[m], coal.distance(sa.geometry, ta, sb.geometry, tb, request, result))
    return out


def _random_q(rng, n):
    q = rng.uniform(-2.3, 2.3, (n, 4))
    q[:, 2] = rng.uniform(0.0, 0.15, n)
    return q


def test_the_bounding_sphere_prefilter_gives_the_brute_force_distance_of_every_sample():
    rng = np.random.default_rng(7)
    a, b = _scara(0.0), _scara(0.6, 0.4)
    q_a, q_b = _random_q(rng, 300), _random_q(rng, 300)
    brute = _brute_force(a, q_a, b, q_b)
    assert brute.min() < 0 < brute.max()  # the sample holds overlaps and clear poses
    d, _ = min_distance(a, q_a, b, q_b)
    assert np.allclose(d, brute, atol=1e-9, rtol=0)
    near = brute < 0.05
    assert near.any() and (~near).any()
    d_near, _ = min_distance(a, q_a, b, q_b, exact_below=0.05)
    assert np.allclose(d_near[near], brute[near], atol=1e-9, rtol=0)
    assert np.all(d_near[~near] >= 0.05) and np.all(d_near[~near] <= brute[~near] + 1e-12)


@pytest.mark.parametrize("robot", ["arm4", "scara4", "gantry4"])
def test_every_links_pose_is_yourdfpys_fk_for_a_turned_and_shifted_base(robot):
    urdf_path = ROBOTS_DIR / robot / "robot.urdf"
    body = Body(urdf_path, base_xyz=[0.1, -0.2, 0.05], base_yaw=0.7)
    urdf = yourdfpy.URDF.load(str(urdf_path), load_meshes=False)
    rng = np.random.default_rng(3)
    lo = np.array([j.limit.lower for j in (urdf.joint_map[n] for n in body.joint_names)])
    hi = np.array([j.limit.upper for j in (urdf.joint_map[n] for n in body.joint_names)])
    q = rng.uniform(lo, hi, (20, len(lo)))
    poses = body.link_poses(q)
    c, s = math.cos(0.7), math.sin(0.7)
    T_world_base = np.array([[c, -s, 0, 0.1], [s, c, 0, -0.2], [0, 0, 1, 0.05], [0, 0, 0, 1]])
    for m in range(len(q)):
        urdf.update_cfg(q[m])
        for link in urdf.link_map:
            expected = T_world_base @ urdf.get_transform(link, urdf.base_link)
            assert np.allclose(poses[link][m], expected, atol=1e-12), link


def test_bad_input_names_what_is_wrong(tmp_path):
    with pytest.raises(CollisionError, match="q: shape"):
        min_distance(_scara(0.0), np.zeros((2, 3)), _scara(1.0), np.zeros((2, 4)))
    with pytest.raises(CollisionError, match="q_b: 1 samples for the 2"):
        min_distance(_scara(0.0), np.zeros((2, 4)), _scara(1.0), np.zeros((1, 4)))
    with pytest.raises(CollisionError, match="cannot load the URDF"):
        Body(tmp_path / "none.urdf", base_xyz=[0, 0, 0], base_yaw=0.0)
    with pytest.raises(CollisionError, match="joint_names: joint slide is missing"):
        box = _box_urdf(tmp_path, "box", '<box size="0.1 0.1 0.1"/>')
        Body(box, base_xyz=[0, 0, 0], base_yaw=0, joint_names=[])
    with pytest.raises(CollisionError, match="size_xyz"):
        distance_to_box(_scara(0.0), np.zeros((1, 4)), [0, 0, 0], [0.1, 0.0, 0.1])
    with pytest.raises(CollisionError, match="not a URI"):
        Body(_box_urdf(tmp_path, "uri", '<mesh filename="package://x/cube.stl"/>'), base_xyz=[0, 0, 0], base_yaw=0)


def test_a_carried_cube_counts_only_while_it_is_carried(tmp_path):
    box = _box_urdf(tmp_path, "box", '<box size="0.1 0.1 0.1"/>')
    a = Body(box, base_xyz=[0.0, 0.0, 0.0], base_yaw=0.0)
    b = Body(box, base_xyz=[0.4, 0.0, 0.0], base_yaw=0.0)
    T_frame_cube = np.broadcast_to(np.eye(4), (2, 4, 4)).copy()
    T_frame_cube[:, 0, 3] = 0.2  # a 100 mm cube beside a's block, from x 0.15 to 0.25 m
    payload = Payload(frame="block", size=np.array([0.0, 0.1]), T_frame_cube=T_frame_cube, cube=("", "p"))
    d, pair = min_distance(a, np.zeros((2, 1)), b, np.zeros((2, 1)), payload_a=payload)
    assert d == pytest.approx([0.3, 0.1], abs=1e-9)  # block to block 400 - 100 mm; then cube to block 350 - 250
    assert pair == ("carried cube p (100 mm)", "block:box0")


@pytest.mark.parametrize(
    ("model_a", "model_b", "base_b", "yaw_b"),
    [
        ("arm4", "scara4", (0.3, 0.0), 0.4),
        ("gantry4", "scara4", (0.1, 0.1), 0.0),
        ("gantry4", "arm4", (0.0, 0.1), 0.5),
        ("arm4", "arm4", (0.25, 0.0), 3.0),
    ],
)
def test_the_prefilter_gives_the_brute_force_distance_on_every_pair_of_built_in_bodies(
    model_a, model_b, base_b, yaw_b
):
    """The scara4 pair above, again for every other built-in body: the palletiser's links and the gantry's
    frame, over random joints within each robot's limits, placed so that some samples overlap."""
    from app.world.robot import load_robot

    rng = np.random.default_rng(11)
    ra, rb = load_robot(model_a), load_robot(model_b)
    a = Body(ra.urdf_path, base_xyz=[0.0, 0.0, 0.0], base_yaw=0.0, joint_names=ra.joint_names)
    b = Body(rb.urdf_path, base_xyz=[*base_b, 0.0], base_yaw=yaw_b, joint_names=rb.joint_names)
    q_a = rng.uniform(ra.q_lower, ra.q_upper, (60, 4))
    q_b = rng.uniform(rb.q_lower, rb.q_upper, (60, 4))
    brute = _brute_force(a, q_a, b, q_b)
    assert brute.min() < 0 < brute.max()
    d, _ = min_distance(a, q_a, b, q_b)
    assert np.allclose(d, brute, atol=1e-9, rtol=0)
    d_near, _ = min_distance(a, q_a, b, q_b, exact_below=0.05)
    near = brute < 0.05
    assert np.allclose(d_near[near], brute[near], atol=1e-9, rtol=0)
    assert np.all(d_near[~near] >= 0.05) and np.all(d_near[~near] <= brute[~near] + 1e-12)


@pytest.mark.parametrize(
    ("model_a", "model_b", "base_b", "yaw_b"),
    [("arm4", "scara4", (0.3, 0.0), 0.4), ("gantry4", "arm4", (0.0, 0.1), 0.5)],
)
def test_the_verifiers_distance_at_a_pose_is_the_brute_force_one_on_built_in_bodies(
    model_a, model_b, base_b, yaw_b
):
    """The verifier's own pre-filtered distance (app.verify.distance), one pose at a time, against the brute
    force of every shape pair here: found exactly where the brute force is under the threshold."""
    from app.verify.distance import RobotBody, closest_approach
    from app.world.robot import load_robot

    rng = np.random.default_rng(12)
    ra, rb = load_robot(model_a), load_robot(model_b)
    a = Body(ra.urdf_path, base_xyz=[0.0, 0.0, 0.0], base_yaw=0.0, joint_names=ra.joint_names)
    b = Body(rb.urdf_path, base_xyz=[*base_b, 0.0], base_yaw=yaw_b, joint_names=rb.joint_names)
    va = RobotBody(ra.urdf_path, base_xyz=[0.0, 0.0, 0.0], base_yaw=0.0, joint_names=ra.joint_names, name="a")
    vb = RobotBody(rb.urdf_path, base_xyz=[*base_b, 0.0], base_yaw=yaw_b, joint_names=rb.joint_names, name="b")
    q_a = rng.uniform(ra.q_lower, ra.q_upper, (40, 4))
    q_b = rng.uniform(rb.q_lower, rb.q_upper, (40, 4))
    brute = _brute_force(a, q_a, b, q_b)
    assert (brute < 0.05).any() and (brute >= 0.05).any()
    for m in range(len(q_a)):
        found = closest_approach(va, q_a[m : m + 1], vb, q_b[m : m + 1], below=0.05)
        if brute[m] < 0.05:
            assert found is not None and found.distance == pytest.approx(brute[m], abs=1e-9), m
        else:
            assert found is None, m
