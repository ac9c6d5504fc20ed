"""The verifier's robot-robot distance check on tiny URDFs written by hand, against distances worked out by hand:
spheres sliding on prismatic joints, boxes, cylinders and box meshes, arms turning about an axis, a cube held
on a tool; the nearest sample, the first of equals, the threshold itself, crossings between samples found by
halving, stretches that halving could not show clear, each shape's reach over an interval, and every refusal
word for word (written to kill mutants of app/verify/distance.py; docs/benchmarks.md, "Mutation testing")."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
import yourdfpy

from app.verify import distance
from app.verify.distance import (
    Approach,
    Carried,
    DistanceError,
    RobotBody,
    Sweep,
    closest_approach,
    link_shapes,
    motion_bounds,
    placed_shapes,
    sweep,
)

LIMIT = '<limit lower="-10" upper="10" effort="1" velocity="1"/>'
NONE = np.zeros((1, 0))  # one sample of a robot without joints
ROOT3 = math.sqrt(3)


def _write(folder, name, body):
    path = folder / name
    path.write_text(f'<?xml version="1.0"?>\n<robot name="{path.stem}">\n{body}\n</robot>\n')
    return path


def _element(geometry, xyz="0 0 0", rpy="0 0 0", tag="visual"):
    return f'<{tag}><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{geometry}</geometry></{tag}>'


def _link(name, *elements):
    return f'<link name="{name}">{"".join(elements)}</link>'


def _joint(name, kind, parent, child, xyz="0 0 0", axis="1 0 0"):
    axis_xml = f'<axis xyz="{axis}"/>' if axis is not None else ""
    limit = LIMIT if kind in ("revolute", "prismatic") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/>{axis_xml}{limit}</joint>'
    )


def _sphere(r):
    return f'<sphere radius="{r}"/>'


def _slider(folder, radius=0.1, axis="1 0 0", name="slider.urdf"):
    """A ball of `radius` on a prismatic joint x along `axis` from an empty base link."""
    body = (
        _link("base")
        + _link("ball", _element(_sphere(radius)))
        + _joint("x", "prismatic", "base", "ball", axis=axis)
    )
    return _write(folder, name, body)


def _fixed(folder, name, *elements):
    """A robot of one link "solid" holding `elements`, no joints."""
    return _write(folder, name, _link("solid", *elements))


def _body(path, x=0.0, y=0.0, yaw=0.0, joints=("x",), name="a", z=0.0):
    return RobotBody(path, base_xyz=[x, y, z], base_yaw=yaw, joint_names=list(joints), name=name)


def _facing(path, x=1.0, name="b"):
    """The slider's robot turned to face a from x m along world x: its joint slides it towards -x."""
    return _body(path, x=x, yaw=math.pi, name=name)


def _translations(*xyz):
    T = np.zeros((len(xyz), 4, 4))
    T[:] = np.eye(4)
    T[:, :3, 3] = xyz
    return T


def _gripper(folder, base_ball=False):
    """A tool link with no shape of its own on a prismatic joint x along world x: only what it carries counts
    (and, with `base_ball`, a ball of 0.05 m 5 m under the base, never near anything)."""
    base = _link("base", _element(_sphere(0.05), xyz="0 0 -5")) if base_ball else _link("base")
    return _write(folder, "gripper.urdf", base + _link("tool") + _joint("x", "prismatic", "base", "tool"))


def _near(found, distance_m, sample, shape_a, shape_b, unproven_until=None, tol=1e-9):
    assert found is not None
    assert found.distance == pytest.approx(distance_m, abs=tol)
    assert (found.sample, found.shape_a, found.shape_b, found.unproven_until) == (
        sample,
        shape_a,
        shape_b,
        unproven_until,
    )


# ------------------------------------------------------------------------------------------------- at samples
def test_the_nearest_sample_is_named_with_its_distance_and_of_equally_near_samples_the_first(tmp_path):
    """Balls of 0.125 m facing each other from 1 m: their centres are 1 - q_a - q_b apart, 1, 0.5, 0.5 and
    0.625 at the four samples, so 0.25 m apart at samples 1 and 2 (the first named), 0.375 at sample 3."""
    path = _slider(tmp_path, radius=0.125)
    q_a, q_b = [[0.0], [0.25], [0.375], [0.25]], [[0.0], [0.25], [0.125], [0.125]]
    found = sweep(_body(path), q_a, _facing(path), q_b, below=0.5)
    assert (found.intervals, found.subdivided, found.evaluations) == (3, 0, 0)
    _near(found.approach, 0.25, 1.0, "ball:sphere0", "ball:sphere0")
    assert isinstance(found.approach, Approach) and isinstance(found, Sweep)
    assert closest_approach(_body(path), q_a[1:2], _facing(path), q_b[1:2], below=0.25) is None  # not under


def test_overlapping_shapes_are_a_negative_distance(tmp_path):
    """Centres 1 - 0.45 - 0.4 = 0.15 m apart, radii 0.1 each: 0.05 m deep."""
    path = _slider(tmp_path)
    _near(
        closest_approach(_body(path), [[0.45]], _facing(path), [[0.4]], below=0.01),
        -0.05,
        0.0,
        *["ball:sphere0"] * 2,
    )


def test_of_two_shapes_equally_near_the_first_is_named_on_either_side(tmp_path):
    """Two balls of 0.1 m at y = +-0.3 on one link, 1 m along x from a ball of 0.1 m at the origin:
    each sqrt(1 + 0.09) - 0.2 m from it; the first of them is named whichever side of the pair it is on."""
    pair = _fixed(
        tmp_path, "pair.urdf", _element(_sphere(0.1), xyz="0 0.3 0"), _element(_sphere(0.1), xyz="0 -0.3 0")
    )
    ball = _slider(tmp_path)
    twin = RobotBody(pair, base_xyz=[1.0, 0.0, 0.0], base_yaw=0.0, joint_names=[], name="t")
    d = math.sqrt(1.09) - 0.2
    _near(closest_approach(_body(ball), [[0.0]], twin, NONE, below=1.0), d, 0.0, "ball:sphere0", "solid:sphere0")
    _near(closest_approach(twin, NONE, _body(ball), [[0.0]], below=1.0), d, 0.0, "solid:sphere0", "ball:sphere0")


def test_a_pair_exactly_at_the_threshold_is_not_reported(tmp_path):
    """A cube of 0.25 m and a ball of 0.375 m, centres 1 m apart: 1 - 0.125 - 0.375 = 0.5 m between them,
    though their bounding spheres (the cube's 0.125 sqrt 3) are nearer than that."""
    a = RobotBody(
        _fixed(tmp_path, "cube.urdf", _element('<box size="0.25 0.25 0.25"/>')),
        base_xyz=[0.0, 0.0, 0.0],
        base_yaw=0.0,
        joint_names=[],
        name="a",
    )
    b = RobotBody(
        _fixed(tmp_path, "ball.urdf", _element(_sphere(0.375))),
        base_xyz=[1.0, 0.0, 0.0],
        base_yaw=0.0,
        joint_names=[],
        name="b",
    )
    assert closest_approach(a, NONE, b, NONE, below=0.5) is None
    _near(closest_approach(a, NONE, b, NONE, below=0.5 + 1e-9), 0.5, 0.0, "solid:box0", "solid:sphere0")


def test_two_robots_that_stay_apart_are_never_measured(tmp_path):
    """Centres 0.8 m apart, still: 0.6 m between them at both ends of the interval, over 0.55 m all through."""
    path = _slider(tmp_path)
    found = sweep(_body(path), [[0.1], [0.1]], _facing(path), [[0.1], [0.1]], below=0.55)
    assert found == Sweep(approach=None, intervals=1, subdivided=0, evaluations=0)
    assert sweep(_body(path), np.zeros((0, 1)), _facing(path), np.zeros((0, 1)), below=0.5) == Sweep(
        approach=None, intervals=0, subdivided=0, evaluations=0
    )
    # a robot with no shapes at all is nowhere near anything
    empty = _body(_gripper(tmp_path))
    assert sweep(empty, [[0.9], [0.9]], _facing(path), [[0.0], [0.0]], below=0.5) == Sweep(
        approach=None, intervals=1, subdivided=0, evaluations=0
    )


def _bar(folder):
    """A bar 0.02 x 0.6 x 0.02 m on a revolute joint about z at the base: along y at q = 0, along x at pi/2."""
    body = (
        _link("base")
        + _link("bar", _element('<box size="0.02 0.6 0.02"/>'))
        + _joint("x", "revolute", "base", "bar", axis="0 0 1")
    )
    return _write(folder, "bar.urdf", body)


@pytest.mark.parametrize("batch", [None, 1, 2])
def test_the_nearest_bound_is_not_always_the_nearest_pair(tmp_path, monkeypatch, batch):
    """The bar's bounding sphere (0.3003 m) is the same at every sample, but its side (0.01 m from its centre)
    faces the ball at samples 0 and 2 and its end (0.3 m) at sample 1: the ball is 0.95 - 0.01 - 0.1 = 0.84 m
    from it at sample 0 (bound 0.5497), 1.0 - 0.3 - 0.1 = 0.6 m at sample 1 (bound 0.5997) and 1.3 - 0.01 -
    0.1 = 1.19 m at sample 2 (bound 0.8997, over the 0.84 found first)."""
    if batch is not None:
        monkeypatch.setattr(distance, "COAL_BATCH", batch)
    ball = _slider(tmp_path)
    q_bar, q_b = [[0.0], [math.pi / 2], [0.0]], [[0.05], [0.0], [-0.3]]
    found = sweep(_body(_bar(tmp_path)), q_bar, _facing(ball), q_b, below=1.0)
    _near(found.approach, 0.6, 1.0, "bar:box0", "ball:sphere0")
    assert (found.intervals, found.subdivided, found.evaluations) == (2, 0, 0)  # found at the samples alone


def test_a_pair_whose_spheres_are_near_but_whose_shapes_are_clear_at_both_ends_is_not_halved(tmp_path):
    """The bar still along y, the ball still at 0.95 m: their spheres are 0.5497 m apart, under 0.7, so
    coal measures both ends: 0.84 m, and with nothing moving ((0.84 + 0.84 - 0) / 2) the interval is clear."""
    ball = _slider(tmp_path)
    found = sweep(_body(_bar(tmp_path)), [[0.0], [0.0]], _facing(ball), [[0.05], [0.05]], below=0.7)
    assert found == Sweep(approach=None, intervals=1, subdivided=0, evaluations=2)


@pytest.mark.parametrize(("below", "subdivided", "evaluations"), [(0.25, 0, 2), (0.375, 1, 3)])
def test_a_bound_exactly_at_the_threshold_shows_the_interval_or_the_half_clear(
    tmp_path, below, subdivided, evaluations
):
    """A ball of 0.125 m slides 0.5 m along y (reach 0.5), 0.75 m in x from the centre of a bar 0.25 m thick
    and 1 m long in y: 0.75 - 0.125 - 0.125 = 0.5 m from its face all the way (its bounding sphere, 0.53 m,
    is nearer). The interval's bound (0.5 + 0.5 - 0.5) / 2 = 0.25 is not under 0.25: clear unhalved; under
    0.375 it is, but each half's (0.5 + 0.5 - 0.25) / 2 = 0.375 is not."""
    bar = RobotBody(
        _fixed(tmp_path, "bar.urdf", _element('<box size="0.25 1.0 0.25"/>')),
        base_xyz=[0.0, 0.0, 0.0],
        base_yaw=0.0,
        joint_names=[],
        name="a",
    )
    ball = _body(_slider(tmp_path, radius=0.125, axis="0 1 0"), x=0.75, name="b")
    found = sweep(bar, np.zeros((2, 0)), ball, [[-0.25], [0.25]], below=below)
    assert found == Sweep(approach=None, intervals=1, subdivided=subdivided, evaluations=evaluations)


def test_two_balls_standing_exactly_the_threshold_apart_are_not_measured_between_samples(tmp_path):
    """Balls of 0.125 m, centres 0.5 m apart, still: 0.25 m, not under 0.25, at both ends and between."""
    path = _slider(tmp_path, radius=0.125)
    found = sweep(_body(path), [[0.25], [0.25]], _facing(path), [[0.25], [0.25]], below=0.25)
    assert found == Sweep(approach=None, intervals=1, subdivided=0, evaluations=0)


def _two_balls(folder, y0, y1, name):
    """Two balls of 0.1 m at y = y0 and y1 on a link "pair" that slides along x."""
    pair = _link("pair", _element(_sphere(0.1), xyz=f"0 {y0} 0"), _element(_sphere(0.1), xyz=f"0 {y1} 0"))
    return _write(folder, name, _link("base") + pair + _joint("x", "prismatic", "base", "pair"))


def test_of_pairs_equally_near_the_first_in_slot_order_is_named_at_samples_and_between(tmp_path):
    """a's balls at y = +0.3, -0.3, b's (1 m along x) at y = -0.3, +0.3: a's first and b's second are 0.8 m
    apart, and so are a's second and b's first; of the two the first pair (a's slot 0) is named. a slid
    from 0 to 2 m passes through b: both pairs meet at the middle, -0.2 m."""
    a = _body(_two_balls(tmp_path, 0.3, -0.3, "a.urdf"))
    b = _body(_two_balls(tmp_path, -0.3, 0.3, "b.urdf"), x=1.0, name="b")
    _near(closest_approach(a, [[0.0]], b, [[0.0]], below=1.0), 0.8, 0.0, "pair:sphere0", "pair:sphere1")
    found = closest_approach(a, [[0.0], [2.0]], b, [[0.0], [0.0]], below=0.05)
    _near(found, -0.2, 0.5, "pair:sphere0", "pair:sphere1")


@pytest.mark.parametrize("block", [None, 1, 2, 3])
def test_samples_and_intervals_in_later_blocks_keep_their_own_numbers(tmp_path, monkeypatch, block):
    """At samples: the ball at 0, 0.1, 0.2, 0.5, 0.2 m against one at 1 m: 0.8, 0.7, 0.6, 0.3, 0.6 m apart.
    Between them: the ball still at 0 for four samples, then at 2 m, the other at 1.5 m: it passes through in
    the last interval, at 0.75 of it (the first halving's middle, 0.3 m away, bounds the first half clear)."""
    if block is not None:
        monkeypatch.setattr(distance, "BOUND_BLOCK", block)
        monkeypatch.setattr(distance, "COAL_BATCH", block)
    path = _slider(tmp_path)
    q_a, q_b = [[0.0], [0.1], [0.2], [0.5], [0.2]], np.zeros((5, 1))
    _near(closest_approach(_body(path), q_a, _facing(path), q_b, below=0.65), 0.3, 3.0, *["ball:sphere0"] * 2)
    found = sweep(_body(path), [[0.0]] * 4 + [[2.0]], _facing(path), [[-0.5]] * 5, below=0.05)
    assert (found.intervals, found.subdivided, found.evaluations) == (4, 1, 4)
    _near(found.approach, -0.2, 3.75, "ball:sphere0", "ball:sphere0")


# -------------------------------------------------------------------------------------------- between samples
def test_a_ball_that_passes_through_another_between_clear_samples_is_found_by_halving(tmp_path):
    """a's ball slides from 0 to 2 m (reach 2), b's stands at 1.5 m: 1.3 and 0.3 m apart at the samples. The
    bound (1.3 + 0.3 - 2) / 2 is under 0.05: halved at s = 0.5 (a at 1 m: 0.3 m apart), the first half is
    clear ((1.3 + 0.3 - 1) / 2 = 0.3), the second not ((0.3 + 0.3 - 1) / 2): halved at s = 0.75, a at 1.5 m,
    on b: -0.2 m. Measured: both ends, then two middles."""
    path = _slider(tmp_path)
    found = sweep(_body(path), [[0.0], [2.0]], _facing(path), [[-0.5], [-0.5]], below=0.05)
    assert (found.intervals, found.subdivided, found.evaluations) == (1, 1, 4)
    _near(found.approach, -0.2, 0.75, "ball:sphere0", "ball:sphere0")


@pytest.mark.parametrize(("halvings", "evaluations"), [(3, 2 + 1 + 2 + 4), (None, 2 + 4095)])
def test_two_balls_moving_together_exactly_the_threshold_apart_can_never_be_shown_clear(
    tmp_path, halvings, evaluations
):
    """Both balls (0.125 m) move 0.125 m along +x, 0.5 m apart all the way: 0.25 m between them, not under
    0.25, at every middle measured, but each piece of 1 / 2^k with reach 0.25 bounds them only 0.25 -
    0.25 / 2^(k + 1) apart. After k halvings (MAX_HALVINGS, 12, unless told) every piece is left, all one
    stretch: 2 ends and 2^k - 1 middles measured."""
    path = _slider(tmp_path, radius=0.125)
    kwargs = {} if halvings is None else {"max_halvings": halvings}
    k = 12 if halvings is None else halvings
    found = sweep(_body(path), [[0.25], [0.375]], _facing(path), [[0.25], [0.125]], below=0.25, **kwargs)
    assert (found.intervals, found.subdivided, found.evaluations) == (1, 1, evaluations)
    _near(found.approach, 0.25 - 0.25 / 2 ** (k + 1), 0.0, *["ball:sphere0"] * 2, unproven_until=1.0)


def test_of_two_crossings_equally_deep_the_first_is_named(tmp_path):
    """a's ball goes from -1 to 1 m and back, b's stands at 0: through it at the middle of both intervals."""
    path = _slider(tmp_path)
    found = sweep(_body(path), [[-1.0], [1.0], [-1.0]], _facing(path), [[1.0]] * 3, below=0.05)
    assert (found.intervals, found.subdivided, found.evaluations) == (2, 2, 6)
    _near(found.approach, -0.2, 0.5, "ball:sphere0", "ball:sphere0")


def _aside(path):
    """b's ball standing at (0, 1, 0), beside the line a's ball slides along."""
    return _body(path, y=1.0, name="b")


# a's ball at x, b's at (0, 1, 0), radii 0.1 each: sqrt(x^2 + 1) - 0.2 m apart, never under 0.8 m
def _apart(x):
    return math.sqrt(x * x + 1) - 0.2


def test_a_stretch_the_bound_cannot_show_clear_is_reported_with_its_lowest_bound(tmp_path):
    """a's ball from -1 to 1 m (reach 2) past b's: sqrt 2 - 0.2 apart at both ends, so the bound is
    (2 (sqrt 2 - 0.2) - 2) / 2 = sqrt 2 - 1.2 m, under 0.5. Not halved, the interval is unproven; halved
    once (0.8 m at the middle, each half's reach 1) both halves are clear: (sqrt 2 - 0.2 + 0.8 - 1) / 2 =
    0.507 m."""
    path = _slider(tmp_path)
    q_a, q_b = [[-1.0], [1.0]], [[0.0], [0.0]]
    found = sweep(_body(path), q_a, _aside(path), q_b, below=0.5, max_halvings=0)
    assert (found.intervals, found.subdivided, found.evaluations) == (1, 1, 2)
    _near(found.approach, math.sqrt(2) - 1.2, 0.0, "ball:sphere0", "ball:sphere0", unproven_until=1.0)
    once = sweep(_body(path), q_a, _aside(path), q_b, below=0.5, max_halvings=1)
    assert once == Sweep(approach=None, intervals=1, subdivided=1, evaluations=3)
    assert closest_approach(_body(path), q_a, _aside(path), q_b, below=0.5) is None  # MAX_HALVINGS


def test_the_pieces_left_unproven_are_merged_into_one_stretch_with_the_lowest_of_their_bounds(tmp_path):
    """a's ball from -1 to 2 m (reach 3) past b's, under 0.75 m: the ends are _apart(-1), _apart(2) m away.
    One halving (middle at 0.5 m, each half's reach 1.5): the halves' bounds are (_apart(-1) + _apart(0.5) -
    1.5) / 2 = 0.316 and (_apart(0.5) + _apart(2) - 1.5) / 2 = 0.727, both under 0.75: one stretch 0 to 1
    with the lower. Two halvings (reach 0.75 each quarter): the second half is clear at its middle (1.25 m),
    the first is not in either quarter (middle at -0.25 m): the stretch 0 to 0.5. Run backwards, 0.5 to 1."""
    path = _slider(tmp_path)
    q_a, q_b = [[-1.0], [2.0]], [[0.0], [0.0]]
    once = sweep(_body(path), q_a, _aside(path), q_b, below=0.75, max_halvings=1)
    assert (once.subdivided, once.evaluations) == (1, 3)
    _near(once.approach, (_apart(-1) + _apart(0.5) - 1.5) / 2, 0.0, *["ball:sphere0"] * 2, unproven_until=1.0)
    twice = sweep(_body(path), q_a, _aside(path), q_b, below=0.75, max_halvings=2)
    assert (twice.subdivided, twice.evaluations) == (1, 5)
    lowest = (_apart(-0.25) + _apart(0.5) - 0.75) / 2
    _near(twice.approach, lowest, 0.0, *["ball:sphere0"] * 2, unproven_until=0.5)
    back = closest_approach(_body(path), q_a[::-1], _aside(path), q_b, below=0.75, max_halvings=2)
    _near(back, lowest, 0.5, *["ball:sphere0"] * 2, unproven_until=1.0)


def test_a_stretch_runs_on_through_the_next_interval_but_not_past_a_clear_one(tmp_path):
    """a's ball -1, 1, -1, -1, 1 m: intervals 0, 1 and 3 unproven unhalved, interval 2 still and clear."""
    path = _slider(tmp_path)
    q_a = [[-1.0], [1.0], [-1.0], [-1.0], [1.0]]
    found = sweep(_body(path), q_a, _aside(path), np.zeros((5, 1)), below=0.5, max_halvings=0)
    assert (found.intervals, found.subdivided, found.evaluations) == (4, 3, 6)
    _near(found.approach, math.sqrt(2) - 1.2, 0.0, *["ball:sphere0"] * 2, unproven_until=2.0)


# ------------------------------------------------------------------------------------------------ motion bounds
def _reach(body, q, carried=None):
    q = np.asarray(q, dtype=float)
    return motion_bounds(body, q, carried, placed_shapes(body, q, carried))


def test_a_shape_turning_about_an_axis_reaches_its_distance_from_the_axis_times_the_turn(tmp_path):
    """A ball of 0.05 m at (0.3, 0, 0.4) from the joint's origin (itself at (0.1, 0.2, 0)), turning about
    z (written 0 0 3): 0.3 m from the axis, so 0.5 rad moves it at most 0.5 (0.3 + 0.05) m, wherever the
    robot stands and whichever way the joint turns."""
    body = _link("base") + _link("arm", _element(_sphere(0.05), xyz="0.3 0 0.4"))
    path = _write(
        tmp_path, "arm.urdf", body + _joint("j", "revolute", "base", "arm", xyz="0.1 0.2 0", axis="0 0 3")
    )
    robot = RobotBody(path, base_xyz=[2.0, 1.0, 0.3], base_yaw=0.7, joint_names=["j"], name="a")
    for q in ([[0.2], [0.7]], [[0.7], [0.2]]):
        assert _reach(robot, q).reach == pytest.approx(np.array([[0.5 * 0.35]]), abs=1e-12)


def test_two_joints_in_a_chain_reach_as_the_docstring_bounds_them(tmp_path):
    """j1 about z at the base, j2 about z 0.5 m out; a ball of 0.05 m 0.2 m out on link1, one 0.3 m out on
    link2. From q = (0, 0) to (0.5, pi/2): link2's ball is 0.35 m (with its radius) from j2's axis, so R_2 =
    0.35; from j1's axis 0.85 m at the start and |(0.5, 0) + 0.3 (cos pi/2, sin pi/2)| + 0.05 = sqrt 0.34 +
    0.05 at the end, so R_1 = (0.85 + sqrt 0.34 + 0.05 + pi/2 0.35) / 2 and the reach 0.5 R_1 + pi/2 0.35.
    Link1's ball only j1 moves: 0.5 x 0.25. The columns of q are in joint_names' order (j2, j1)."""
    body = (
        _link("base")
        + _link("link1", _element(_sphere(0.05), xyz="0.2 0 0"))
        + _link("link2", _element(_sphere(0.05), xyz="0.3 0 0"))
        + _joint("j1", "revolute", "base", "link1", axis="0 0 1")
        + _joint("j2", "revolute", "link1", "link2", xyz="0.5 0 0", axis="0 0 1")
    )
    robot = _body(_write(tmp_path, "chain.urdf", body), joints=("j2", "j1"))
    R1 = (0.85 + math.sqrt(0.34) + 0.05 + math.pi / 2 * 0.35) / 2
    expected = np.array([[0.5 * 0.25, 0.5 * R1 + math.pi / 2 * 0.35]])
    for q in ([[0.0, 0.0], [math.pi / 2, 0.5]], [[math.pi / 2, 0.5], [0.0, 0.0]]):
        assert _reach(robot, q).reach == pytest.approx(expected, abs=1e-12)


def test_a_sliding_joint_reaches_the_slide_times_its_axis_as_written(tmp_path):
    """Axis 0 0 2: 0.3 of the joint slides the ball 0.6 m (and puts it 0.6 m up). A slide under a turn adds
    its own: 0.2 x 2 + 0.5 x 0.35 for a ball of 0.05 m 0.3 m from the turning axis."""
    robot = _body(_slider(tmp_path, axis="0 0 2"))
    q = np.array([[0.0], [0.3]])
    assert _reach(robot, q).reach == pytest.approx(np.array([[0.6]]), abs=1e-12)
    assert placed_shapes(robot, q, None).centres[:, 0] == pytest.approx(
        np.array([[0, 0, 0], [0, 0, 0.6]]), abs=1e-12
    )
    body = (
        _link("base")
        + _link("carriage")
        + _link("arm", _element(_sphere(0.05), xyz="0.3 0 0"))
        + _joint("p", "prismatic", "base", "carriage", axis="0 0 2")
        + _joint("r", "revolute", "carriage", "arm", axis="0 0 1")
    )
    both = _body(_write(tmp_path, "both.urdf", body), joints=("p", "r"))
    assert _reach(both, [[0.0, 0.0], [0.2, 0.5]]).reach == pytest.approx(
        np.array([[0.2 * 2 + 0.5 * 0.35]]), abs=1e-12
    )


def test_a_joint_with_no_axis_moves_along_x(tmp_path):
    """No <axis>: yourdfpy writes in x; an axis of None (never from yourdfpy) is taken as x too. A slide of
    0.4 reaches 0.4; a turn of 0.5 about x of a ball of 0.05 m at (0.7, 0.3, 0) reaches 0.5 x 0.35."""
    no_axis = (
        _link("base") + _link("ball", _element(_sphere(0.1))) + _joint("x", "prismatic", "base", "ball", axis=None)
    )
    robot = _body(_write(tmp_path, "noaxis.urdf", no_axis))
    q = np.array([[0.0], [0.4]])
    assert _reach(robot, q).reach == pytest.approx(np.array([[0.4]]), abs=1e-12)
    robot.joints[0].axis = None
    assert _reach(robot, q).reach == pytest.approx(np.array([[0.4]]), abs=1e-12)
    turning = (
        _link("base")
        + _link("arm", _element(_sphere(0.05), xyz="0.7 0.3 0"))
        + _joint("x", "revolute", "base", "arm", axis=None)
    )
    arm = _body(_write(tmp_path, "turning.urdf", turning))
    arm.joints[0].axis = None
    assert _reach(arm, [[0.0], [0.5]]).reach == pytest.approx(np.array([[0.5 * 0.35]]), abs=1e-12)


# ------------------------------------------------------------------------------------------------- carried cubes
def _carrying(edges, cubes, *offsets):
    return Carried(frame="tool", cube=tuple(cubes), edge=np.array(edges), T_frame_cube=_translations(*offsets))


def test_a_carried_cube_is_there_only_while_held_and_is_named_by_its_id_and_edge(tmp_path):
    """The tool at 0.85, 0.3, 0.5 m holds nothing, then c1 (0.02 m), then c2 (0.03 m), 0.05 m ahead of it;
    b's ball of 0.1 m at 1 m. Nothing held at sample 0 (a cube would be in the ball there); c1's face is at
    0.36 m (0.54 from the ball: not under 0.5), c2's at 0.565 m: 0.335 m."""
    carried = _carrying([0.0, 0.02, 0.03], ["", "c1", "c2"], *[(0.05, 0.0, 0.0)] * 3)
    gripper, ball = _body(_gripper(tmp_path)), _slider(tmp_path)
    q, q_b = np.array([[0.85], [0.3], [0.5]]), np.zeros((3, 1))
    placed = placed_shapes(gripper, q, carried)
    assert placed.names == [["carried cube c1 (20 mm)", "carried cube c2 (30 mm)"]]
    assert placed.present.tolist() == [[False], [True], [True]]
    assert placed.radii[:, 0] == pytest.approx([0.0, 0.01 * ROOT3, 0.015 * ROOT3], abs=1e-12)
    assert placed.centres[:, 0] == pytest.approx(np.array([[0.9, 0, 0], [0.35, 0, 0], [0.55, 0, 0]]), abs=1e-12)
    found = closest_approach(gripper, q, _facing(ball), q_b, below=0.5, carried_a=carried)
    _near(found, 0.335, 2.0, "carried cube c2 (30 mm)", "ball:sphere0")
    found = closest_approach(_facing(ball), q_b, gripper, q, below=0.5, carried_b=carried)
    _near(found, 0.335, 2.0, "ball:sphere0", "carried cube c2 (30 mm)")
    assert closest_approach(gripper, q, _facing(ball), q_b, below=0.5) is None  # the tool itself has no shape


def test_a_cube_gripped_or_released_inside_an_interval_is_carried_over_all_of_it(tmp_path):
    """Gripped at sample 1 (tool at 0.8 then 0 m, the cube 0.05 m ahead as held at sample 1): over the
    interval it counts from its start, its face at 0.86 m, 0.04 m from b's ball. Released after sample 0
    (the tool at 0 then 0.8 m), it is there at the end: sample 1. Found at an end, never halved. The
    gripper's own ball, under its base, is the first slot and never moves."""
    gripper, ball = _body(_gripper(tmp_path, base_ball=True)), _facing(_slider(tmp_path))
    gripped = _carrying([0.0, 0.02], ["", "c1"], (0.07, 0.0, 0.0), (0.05, 0.0, 0.0))
    q = np.array([[0.8], [0.0]])
    spans = _reach(gripper, q, gripped)
    assert (spans.end.tolist(), spans.present.tolist(), spans.clash.tolist()) == ([1], [[True, True]], [False])
    assert spans.links == ["base", "tool"]
    assert spans.radii == pytest.approx(np.array([[0.05, 0.01 * ROOT3]]), abs=1e-12)
    assert spans.centres[0][0] == pytest.approx(np.array([[0, 0, -5], [0.85, 0, 0]]), abs=1e-12)
    assert spans.centres[1][0] == pytest.approx(np.array([[0, 0, -5], [0.05, 0, 0]]), abs=1e-12)
    assert spans.reach == pytest.approx(np.array([[0.0, 0.8]]), abs=1e-12)
    found = sweep(gripper, q, ball, np.zeros((2, 1)), below=0.05, carried_a=gripped)
    assert (found.intervals, found.subdivided, found.evaluations) == (1, 0, 2)
    _near(found.approach, 0.04, 0.0, "carried cube c1 (20 mm)", "ball:sphere0")
    mirror = sweep(ball, np.zeros((2, 1)), gripper, q, below=0.05, carried_b=gripped)  # the cube on b's side
    assert (mirror.intervals, mirror.subdivided, mirror.evaluations) == (1, 0, 2)
    _near(mirror.approach, 0.04, 0.0, "ball:sphere0", "carried cube c1 (20 mm)")
    # over three samples, a cube held at sample 0 only is in interval 0 only, at its own size
    held = _carrying([0.03, 0.0, 0.0], ["c1", "", ""], *[(0, 0, 0)] * 3)
    once = _reach(gripper, [[0.0], [0.0], [0.0]], held)
    assert once.present.tolist() == [[True, True], [True, False]] and once.end.tolist() == [0, 2]
    assert once.radii == pytest.approx(np.array([[0.05, 0.015 * ROOT3], [0.05, 0.0]]), abs=1e-12)
    released = _carrying([0.02, 0.0], ["c1", ""], (0.05, 0.0, 0.0), (0.07, 0.0, 0.0))
    assert _reach(gripper, q[::-1], released).end.tolist() == [0]
    found = closest_approach(gripper, q[::-1], ball, np.zeros((2, 1)), below=0.05, carried_a=released)
    _near(found, 0.04, 1.0, "carried cube c1 (20 mm)", "ball:sphere0")


def test_of_two_shapes_equally_near_a_cube_gripped_inside_an_interval_the_first_is_named(tmp_path):
    """As above, b's two balls of 0.1 m at (1, +-0.05, 0): the cube (centre 0.85 m, faces at x 0.86 and
    y +-0.01) is sqrt(0.14^2 + 0.04^2) - 0.1 m from each, under 0.05; the first is named."""
    gripper = _body(_gripper(tmp_path))
    pair = _fixed(
        tmp_path, "pair.urdf", _element(_sphere(0.1), xyz="0 0.05 0"), _element(_sphere(0.1), xyz="0 -0.05 0")
    )
    twin = RobotBody(pair, base_xyz=[1.0, 0.0, 0.0], base_yaw=0.0, joint_names=[], name="t")
    gripped = _carrying([0.0, 0.02], ["", "c1"], (0.07, 0.0, 0.0), (0.05, 0.0, 0.0))
    found = closest_approach(gripper, [[0.8], [0.0]], twin, np.zeros((2, 0)), below=0.05, carried_a=gripped)
    _near(found, math.hypot(0.14, 0.04) - 0.1, 0.0, "carried cube c1 (20 mm)", "solid:sphere0")


def test_an_interval_whose_ends_hold_different_cubes_is_reported_unproven(tmp_path):
    """The tool carries cubes 0.02 m on a side past b's ball at (0, 1, 0), their centres from (-1, 0, 0) to
    (1, 0, 0): 0.99 sqrt 2 - 0.1 m from it at both ends, reach 2, so the bound (2 (0.99 sqrt 2 - 0.1) - 2) / 2
    is under 0.5. c1 at one end and c2 at the other: one slot cannot stand for both, so the interval is
    reported whole, unmeasured, at no known distance (-inf). c1 at both: measured, 1 - 0.01 - 0.1 = 0.89 m
    apart at the middle, and both halves clear: (0.99 sqrt 2 - 0.1 + 0.89 - 1) / 2 = 0.595."""
    gripper, ball = _body(_gripper(tmp_path)), _aside(_slider(tmp_path))
    q, q_b = np.array([[-1.05], [0.95]]), np.zeros((2, 1))
    carried = _carrying([0.02, 0.02], ["c1", "c2"], (0.05, 0.0, 0.0), (0.05, 0.0, 0.0))
    spans = _reach(gripper, q, carried)
    assert (spans.end.tolist(), spans.clash.tolist()) == ([0], [True])
    found = sweep(gripper, q, ball, q_b, below=0.5, carried_a=carried)
    assert (found.intervals, found.subdivided, found.evaluations) == (1, 1, 0)
    _near(found.approach, -math.inf, 0.0, "carried cube c1 (20 mm)", "ball:sphere0", unproven_until=1.0)
    assert found.approach.distance == -math.inf
    found = sweep(ball, q_b, gripper, q, below=0.5, carried_b=carried)
    _near(found.approach, -math.inf, 0.0, "ball:sphere0", "carried cube c1 (20 mm)", unproven_until=1.0)
    same = _carrying([0.02, 0.02], ["c1", "c1"], (0.05, 0.0, 0.0), (0.05, 0.0, 0.0))
    assert _reach(gripper, q, same).clash.tolist() == [False]
    assert sweep(gripper, q, ball, q_b, below=0.5, carried_a=same) == Sweep(
        approach=None, intervals=1, subdivided=1, evaluations=3
    )


def test_a_cube_released_and_another_gripped_either_side_of_a_sample_are_each_measured_as_themselves(tmp_path):
    """c1 (0.02 m) held at sample 0, nothing at sample 1, c2 (0.03 m) at sample 2; the tool at 0, 0.8 and 0 m,
    the cubes 0.05 m ahead of it. At sample 1 each interval carries its own cube to the tool at 0.8 m: c1's
    face at 0.86 m, 0.04 m from b's ball (surface at 0.9 m), c2's at 0.865 m, 0.035 m: c2 is the nearer.
    A cube of 20.49 mm is named 20 mm; cubes of one id and two sizes are two cubes."""
    gripper, ball = _body(_gripper(tmp_path)), _facing(_slider(tmp_path))
    carried = _carrying([0.02, 0.0, 0.03], ["c1", "", "c2"], *[(0.05, 0.0, 0.0)] * 3)
    q = np.array([[0.0], [0.8], [0.0]])
    assert _reach(gripper, q, carried).end.tolist() == [0, 2]
    found = sweep(gripper, q, ball, np.zeros((3, 1)), below=0.05, carried_a=carried)
    assert (found.intervals, found.subdivided, found.evaluations) == (2, 0, 4)
    _near(found.approach, 0.035, 1.0, "carried cube c2 (30 mm)", "ball:sphere0")
    sizes = _carrying([0.03, 0.02049], ["c1", "c1"], *[(0.05, 0.0, 0.0)] * 2)
    placed = placed_shapes(gripper, np.zeros((2, 1)), sizes)
    assert placed.names == [["carried cube c1 (20 mm)", "carried cube c1 (30 mm)"]]
    assert _reach(gripper, np.zeros((2, 1)), sizes).clash.tolist() == [True]


def test_a_released_cube_found_at_the_end_of_its_interval_is_named_as_itself(tmp_path):
    """As above with the cubes swapped: c2 (0.03 m) released after sample 0 is the nearer, 0.035 m at sample 1,
    found at the end of interval 0; c1 gripped at sample 2 is 0.04 m there. (Until 2026-12-25 the verifier named
    the pair by the next interval's cube: c2's distance, c1's name.)"""
    gripper, ball = _body(_gripper(tmp_path)), _facing(_slider(tmp_path))
    carried = _carrying([0.03, 0.0, 0.02], ["c2", "", "c1"], *[(0.05, 0.0, 0.0)] * 3)
    found = closest_approach(gripper, [[0.0], [0.8], [0.0]], ball, np.zeros((3, 1)), below=0.05, carried_a=carried)
    _near(found, 0.035, 1.0, "carried cube c2 (30 mm)", "ball:sphere0")


def test_of_two_shapes_equally_near_between_samples_the_first_is_named(tmp_path):
    """a's ball (0.1 m) slides from 0 to 2 m between b's two balls (0.1 m) at (1, +-0.15, 0): at the middle
    it is 0.15 - 0.2 = -0.05 m from each; the first of b's (or of a's, the other way round) is named. Each
    pair measured at both ends and the middle."""
    pair = _fixed(
        tmp_path, "pair.urdf", _element(_sphere(0.1), xyz="0 0.15 0"), _element(_sphere(0.1), xyz="0 -0.15 0")
    )
    twin = RobotBody(pair, base_xyz=[1.0, 0.0, 0.0], base_yaw=0.0, joint_names=[], name="t")
    ball, none = _body(_slider(tmp_path)), np.zeros((2, 0))
    found = sweep(ball, [[0.0], [2.0]], twin, none, below=0.05)
    assert (found.intervals, found.subdivided, found.evaluations) == (1, 1, 6)
    _near(found.approach, -0.05, 0.5, "ball:sphere0", "solid:sphere0")
    _near(
        closest_approach(twin, none, ball, [[0.0], [2.0]], below=0.05), -0.05, 0.5, "solid:sphere0", "ball:sphere0"
    )


def test_a_payload_frame_that_is_not_a_link_is_refused(tmp_path):
    carried = Carried(frame="nowhere", cube=("c1",), edge=np.array([0.02]), T_frame_cube=_translations((0, 0, 0)))
    with pytest.raises(DistanceError) as caught:
        placed_shapes(_body(_gripper(tmp_path), name="r7"), np.zeros((1, 1)), carried)
    assert str(caught.value) == "r7: payload frame 'nowhere' is not a link"


# ------------------------------------------------------------------------------------------------------- refusals
@pytest.mark.parametrize(
    ("body", "joints", "message"),
    [
        (_link("a") + _link("b") + _joint("f", "floating", "a", "b"), [], "joint f (floating) is not supported"),
        (_link("a") + _link("b") + _joint("p", "planar", "a", "b"), ["p"], "joint p (planar) is not supported"),
        (
            _link("a")
            + _link("b")
            + _link("c")
            + _joint("j1", "revolute", "a", "b")
            + _joint("j2", "revolute", "b", "c").replace("</joint>", '<mimic joint="j1"/></joint>'),
            ["j1", "j2"],
            "joint j2 (revolute) is not supported",
        ),
        (_link("a") + _link("b") + _joint("x", "prismatic", "a", "b"), ["y"], "joint_names: joint x is missing"),
        (_link("a") + _link("b") + _joint("x", "continuous", "a", "b"), [], "joint_names: joint x is missing"),
        (_link("a") + _link("b"), [], "the URDF has 2 root links, not one"),
        (
            _link("a", _element('<mesh filename="package://robot/m.stl"/>')),
            [],
            "mesh 'package://robot/m.stl': use a path relative to the URDF, not a URI",
        ),
        (_link("a", _element('<mesh filename="empty.obj"/>')), [], "mesh 'empty.obj': has no triangles"),
    ],
)
def test_a_urdf_that_cannot_be_measured_is_refused_naming_the_file_and_what_in_it(tmp_path, body, joints, message):
    (tmp_path / "empty.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")  # vertices, no faces
    path = _write(tmp_path, "robot.urdf", body)
    with pytest.raises(DistanceError) as caught:
        RobotBody(path, base_xyz=[0, 0, 0], base_yaw=0.0, joint_names=joints, name="a")
    assert str(caught.value) == f"{path}: {message}"


def test_a_fixed_joint_needs_no_name_and_a_continuous_one_moves(tmp_path):
    body = (
        _link("a")
        + _link("b", _element(_sphere(0.1), xyz="0.5 0 0"))
        + _joint("c", "continuous", "a", "b", axis="0 0 1")
    )
    body += _link("c", _element(_sphere(0.1))) + _joint("f", "fixed", "b", "c", xyz="0 0 1")
    robot = _body(_write(tmp_path, "cont.urdf", body), joints=("c",))
    centres = placed_shapes(robot, np.array([[math.pi / 2]]), None).centres[0]
    assert centres == pytest.approx(np.array([[0, 0.5, 0], [0, 0, 1]]), abs=1e-12)
    # turning 0.5 rad: b's ball 0.5 + 0.1 m from the axis, c's (on the axis, past the fixed joint) 0.1 m
    assert _reach(robot, [[0.0], [0.5]]).reach == pytest.approx(np.array([[0.5 * 0.6, 0.5 * 0.1]]), abs=1e-12)


def test_a_mesh_that_is_missing_or_not_a_file_and_a_urdf_that_will_not_load_are_refused(tmp_path):
    (tmp_path / "meshes").mkdir()
    for filename, start in (
        ("gone.stl", f"mesh 'gone.stl': cannot load {tmp_path / 'gone.stl'}: "),
        ("meshes", None),
    ):
        path = _write(tmp_path, "robot.urdf", _link("a", _element(f'<mesh filename="{filename}"/>')))
        with pytest.raises(DistanceError) as caught:
            _body(path, joints=())
        if start is None:
            assert str(caught.value) == f"{tmp_path / 'meshes'}: is a folder, not a regular file"
        else:
            assert str(caught.value).startswith(f"{path}: {start}")
    garbage = tmp_path / "garbage.urdf"
    garbage.write_text("not a URDF at all")
    with pytest.raises(DistanceError) as caught:
        _body(garbage, joints=())
    assert str(caught.value).startswith(f"{garbage}: cannot load the URDF: ")
    with pytest.raises(DistanceError) as caught:
        _body(tmp_path, joints=())
    assert str(caught.value) == f"{tmp_path}: is a folder, not a regular file"


def test_a_geometry_that_is_none_of_the_four_is_refused_naming_the_link_and_the_element(tmp_path):
    path = _fixed(tmp_path, "odd.urdf", _element(_sphere(0.1)), _element(_sphere(0.2)))
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False)
    urdf.robot.links[0].visuals[1].geometry = yourdfpy.Geometry()
    with pytest.raises(DistanceError) as caught:
        link_shapes(urdf, tmp_path, "odd-source")
    assert str(caught.value) == "odd-source: link solid: geometry 1 is not a box, cylinder, sphere or mesh"


@pytest.mark.parametrize(
    ("q_a", "q_b", "below", "message"),
    [
        (np.zeros((2, 2)), np.zeros((2, 1)), 0.1, "a: q: shape (2, 2), expected (M, 1)"),
        (np.zeros(2), np.zeros((2, 1)), 0.1, "a: q: shape (2,), expected (M, 1)"),
        (np.zeros((2, 1)), np.zeros((2, 1, 1)), 0.1, "b: q: shape (2, 1, 1), expected (M, 1)"),
        (np.zeros((2, 1)), np.zeros((3, 1)), 0.1, "b: q: 3 samples for the 2 of a"),
        (
            np.zeros((2, 1)),
            np.zeros((2, 1)),
            0.0,
            "below: 0.0 m: the check between samples needs a positive threshold",
        ),
        (
            np.zeros((2, 1)),
            np.zeros((2, 1)),
            -1.0,
            "below: -1.0 m: the check between samples needs a positive threshold",
        ),
        (
            np.zeros((2, 1)),
            np.zeros((2, 1)),
            math.nan,
            "below: nan m: the check between samples needs a positive threshold",
        ),
    ],
)
def test_samples_and_thresholds_that_cannot_be_checked_are_refused(tmp_path, q_a, q_b, below, message):
    path = _slider(tmp_path)
    with pytest.raises(DistanceError) as caught:
        sweep(_body(path), q_a, _facing(path), q_b, below=below)
    assert str(caught.value) == message


# --------------------------------------------------------------------------------------------------------- meshes
def _box_mesh(path, extents, shift=(0.0, 0.0, 0.0)):
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation(shift)
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(str(path))


@pytest.mark.parametrize(
    ("filename", "scale", "half_x", "half_diagonal"),
    [
        ("meshes/box.stl", None, 0.1, math.sqrt(0.56) / 2),
        ("ABSOLUTE", None, 0.1, math.sqrt(0.56) / 2),
        ("file://ABSOLUTE", None, 0.1, math.sqrt(0.56) / 2),
        ("meshes/box.stl", "2", 0.2, math.sqrt(0.56)),
        ("meshes/box.stl", "1.5 2 3", 0.15, math.sqrt(0.09 + 0.64 + 3.24) / 2),
    ],
)
def test_a_box_mesh_is_as_far_as_the_box_and_bounded_by_half_its_diagonal(
    tmp_path, filename, scale, half_x, half_diagonal
):
    """A box mesh of 0.2 x 0.4 x 0.6 m (scaled as written), centred on its link, 1 m from a ball of 0.1 m."""
    mesh_path = tmp_path / "meshes" / "box.stl"
    _box_mesh(mesh_path, (0.2, 0.4, 0.6))
    filename = filename.replace("ABSOLUTE", str(mesh_path))
    scale_xml = f' scale="{scale}"' if scale is not None else ""
    robot = _body(_fixed(tmp_path, "mesh.urdf", _element(f'<mesh filename="{filename}"{scale_xml}/>')), joints=())
    (shape,) = robot.shapes
    assert (shape.name, shape.link) == ("solid:mesh0", "solid")
    assert shape.radius == pytest.approx(half_diagonal, abs=1e-6)  # an STL holds float32
    assert shape.centre == pytest.approx([0, 0, 0], abs=1e-6)
    found = closest_approach(robot, NONE, _facing(_slider(tmp_path)), [[0.0]], below=1.0)
    _near(found, 0.9 - half_x, 0.0, "solid:mesh0", "ball:sphere0", tol=1e-6)


def test_an_off_centre_mesh_moves_its_bounding_sphere_with_it(tmp_path):
    """The box mesh (0.2 x 0.4 x 0.6 m) shifted by (0.1, 0.2, 0) in its file, so x 0 to 0.2 and y 0 to 0.4,
    placed at z 0.5 and turned 90 deg about z on its link: x -0.4 to 0, y 0 to 0.2 there. Its sphere's
    centre is (0.1, 0.2, 0) in the shape's frame, (-0.2, 0.1, 0.5) on the link; a ball of 0.1 m at (-0.2, 1,
    0.5) is 1 - 0.2 - 0.1 = 0.7 m from its face at y = 0.2."""
    _box_mesh(tmp_path / "shifted.obj", (0.2, 0.4, 0.6), shift=(0.1, 0.2, 0.0))
    element = _element('<mesh filename="shifted.obj"/>', xyz="0 0 0.5", rpy=f"0 0 {math.pi / 2}")
    robot = _body(_fixed(tmp_path, "shifted.urdf", element), joints=())
    (shape,) = robot.shapes
    assert shape.centre == pytest.approx(np.array([0.1, 0.2, 0.0]), abs=1e-9)
    assert shape.radius == pytest.approx(math.sqrt(0.56) / 2, abs=1e-9)
    assert placed_shapes(robot, NONE, None).centres[0, 0] == pytest.approx([-0.2, 0.1, 0.5], abs=1e-9)
    ball = RobotBody(_slider(tmp_path), base_xyz=[-0.2, 1.0, 0.5], base_yaw=0.0, joint_names=["x"], name="b")
    _near(closest_approach(robot, NONE, ball, [[0.0]], below=1.0), 0.7, 0.0, "solid:mesh0", "ball:sphere0")


# ---------------------------------------------------------------------------------------------- shapes and poses
def test_each_link_is_its_collision_shapes_named_and_bounded_by_kind_and_place(tmp_path):
    """Link "arm": collision box 0.1 x 0.2 x 0.2 (half diagonal 0.15), cylinder r 0.03 long 0.08 (sphere
    hypot(0.03, 0.04) = 0.05), sphere 0.05; its visual ball of 0.5 m is not one of them. Link "hand": no
    collisions, so its visual box. The cylinder, up z at (0, 0, 0.3), is 1 - 0.03 - 0.1 m from b's ball."""
    arm = _link(
        "arm",
        _element(_sphere(0.5), tag="visual"),
        _element('<box size="0.1 0.2 0.2"/>', tag="collision"),
        _element('<cylinder radius="0.03" length="0.08"/>', xyz="0 0 0.3", tag="collision"),
        _element(_sphere(0.05), xyz="0 0 -0.3", tag="collision"),
    )
    hand = _link("hand", '<visual><geometry><box size="0.48 0.6 0.64"/></geometry></visual>')
    path = _write(tmp_path, "kinds.urdf", arm + hand + _joint("j", "fixed", "arm", "hand", xyz="0 0 5"))
    robot = _body(path, joints=())
    assert [(s.name, s.link) for s in robot.shapes] == [
        ("arm:box0", "arm"),
        ("arm:cylinder1", "arm"),
        ("arm:sphere2", "arm"),
        ("hand:box0", "hand"),
    ]
    assert [s.radius for s in robot.shapes] == pytest.approx([0.15, 0.05, 0.05, 0.5], abs=1e-12)
    assert robot.shapes[3].T_link_shape.tolist() == np.eye(4).tolist()  # no <origin>
    assert robot.shapes[1].T_link_shape[:3, 3].tolist() == [0.0, 0.0, 0.3]
    ball = RobotBody(_slider(tmp_path), base_xyz=[1.0, 0.0, 0.3], base_yaw=0.0, joint_names=["x"], name="b")
    _near(closest_approach(robot, NONE, ball, [[0.0]], below=1.0), 0.87, 0.0, "arm:cylinder1", "ball:sphere0")
    ball = RobotBody(_slider(tmp_path), base_xyz=[1.0, 0.0, 0.0], base_yaw=0.0, joint_names=["x"], name="b")
    _near(closest_approach(robot, NONE, ball, [[0.0]], below=1.0), 0.85, 0.0, "arm:box0", "ball:sphere0")


def test_a_robot_turned_about_z_puts_its_arm_along_y(tmp_path):
    """A ball of 0.1 m 0.5 m along the base link's x; the base at (1, 2, 0.5) turned 90 deg: the ball at
    (1, 2.5, 0.5), 0.8 m from a ball at (1, 3.5, 0.5) (at (1.5, 2, 0.5) unturned it would be sqrt 2.5 - 0.2)."""
    robot = RobotBody(
        _fixed(tmp_path, "fixed.urdf", _element(_sphere(0.1), xyz="0.5 0 0")),
        base_xyz=[1.0, 2.0, 0.5],
        base_yaw=math.pi / 2,
        joint_names=[],
        name="a",
    )
    assert placed_shapes(robot, NONE, None).centres[0, 0] == pytest.approx([1.0, 2.5, 0.5], abs=1e-12)
    ball = _body(_slider(tmp_path), x=1.0, y=3.5, z=0.5, name="b")
    _near(closest_approach(robot, NONE, ball, [[0.0]], below=1.0), 0.8, 0.0, "solid:sphere0", "ball:sphere0")
    # the slider turned 90 deg slides its ball along +y
    slid = placed_shapes(_body(_slider(tmp_path), x=1.0, yaw=math.pi / 2), np.array([[0.3]]), None)
    assert slid.centres[0, 0] == pytest.approx([1.0, 0.3, 0.0], abs=1e-12)


def test_joints_written_child_first_are_posed_from_the_root_out_by_joint_names_columns(tmp_path):
    """j2 (along y, link1 to link2) is written before j1 (along x, base to link1), link2 before its parent;
    q's columns are (j2, j1): (0.3, 0.7) puts link2's ball at (0.7, 0.3, 0), its fixed child's 0.1 m above."""
    body = (
        _link("link2", _element(_sphere(0.1)))
        + _joint("j2", "prismatic", "link1", "link2", axis="0 1 0")
        + _link("base")
        + _joint("j1", "prismatic", "base", "link1", axis="1 0 0")
        + _link("link1")
        + _link("tip", _element(_sphere(0.05)))
        + _joint("f", "fixed", "link2", "tip", xyz="0 0 0.1")
    )
    robot = _body(_write(tmp_path, "backwards.urdf", body), joints=("j2", "j1"))
    assert robot.root == "base"
    poses = robot.link_poses(np.array([[0.3, 0.7]]))
    assert poses["link2"][0, :3, 3] == pytest.approx([0.7, 0.3, 0.0], abs=1e-12)
    assert poses["tip"][0, :3, 3] == pytest.approx([0.7, 0.3, 0.1], abs=1e-12)
    centres = placed_shapes(robot, np.array([[0.3, 0.7]]), None).centres[0]
    assert centres == pytest.approx(np.array([[0.7, 0.3, 0.0], [0.7, 0.3, 0.1]]), abs=1e-12)
