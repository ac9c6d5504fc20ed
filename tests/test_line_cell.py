"""Several robots on one line: claims, policies, the shared-zone interlock, the yardstick, programs per robot."""

import copy
import json

import numpy as np
import pytest

from app.errors import SceneError
from app.line import run_line
from app.paths import ROBOTS_DIR, SCENES_DIR
from app.scene import load_scene, scene_from_dict

LINE2 = json.loads((SCENES_DIR / "line-2.json").read_text())
SCARA = json.loads((ROBOTS_DIR / "scara4" / "robot.json").read_text())
BODY_MARGIN_M = 0.08  # the interlock's widening of each pick's sweep along the belt, restated


@pytest.fixture(scope="module")
def line2():
    return load_scene(SCENES_DIR / "line-2.json")


@pytest.fixture(scope="module", params=["independent", "zones"])
def run(request, line2):
    return run_line(line2, planner="greedy", policy=request.param, seed=5, count=40)


def test_no_cube_is_picked_by_two_robots_and_each_sorted_cube_names_its_robot(run):
    orders = [set(r.order) for r in run.robots]
    assert not orders[0] & orders[1]
    assert sum(len(o) for o in orders) == len(run.order) > 10
    by_id = {c.id: c for c in run.cubes}
    for r in run.robots:
        assert all(by_id[cid].robot == r.id and by_id[cid].outcome == "sorted" for cid in r.order)
    assert {c.id for c in run.cubes if c.outcome == "sorted"} == orders[0] | orders[1]
    assert {c.robot for c in run.cubes if c.outcome == "sorted"} == {"r1", "r2"}  # both robots work


def test_a_cube_is_claimed_before_its_descent_starts_and_after_the_camera_saw_it(run):
    approach = SCARA["approach_time_s"]
    by_id = {c.id: c for c in run.cubes}
    checked = 0
    for r in run.robots:
        for cid, start in zip(r.order, r.starts, strict=True):
            c = by_id[cid]
            assert c.t_detect - 1e-9 <= start <= c.t_grip - approach + 1e-9
            checked += 1
    assert checked == len(run.order)


def test_each_robot_is_busy_with_one_pick_at_a_time(run):
    for r in run.robots:
        assert all(a <= b + 1e-9 for a, b in zip(r.finishes, r.starts[1:], strict=False))


def test_zones_split_the_materials_by_their_share_of_the_stream(line2):
    # mix 0.5 plastic, 0.3 wood, 0.2 metal: plastic to r1, then wood and metal to r2 (0.5 each)
    run = run_line(line2, planner="ga", policy="zones", seed=5, count=40)
    took = {r.id: {c.material for c in run.cubes if c.robot == r.id} for r in run.robots}
    assert took["r1"] == {"plastic"} and took["r2"] <= {"wood", "metal"} and took["r2"]


def _pick_stretch(scene, cube, t_grip, dt_desc, dt_after):
    """m along the belt the cube's top moves over from the descent start to the lift end (restated)."""
    along0 = float(np.dot(np.asarray(cube["xyz"]) - scene["conveyor"]["start_xyz"], [1.0, 0.0, 0.0]))
    v = scene["conveyor"]["speed"]
    return along0 + v * (t_grip - dt_desc), along0 + v * (t_grip + dt_after)


def test_no_two_robots_hold_a_shared_zone_at_once(run):
    # A pick's sweep holds at least the stretch its tool tracks the cube over: picks whose tracked stretch
    # meets the zone must never overlap in time (from leaving the bin to the end of the release dwell).
    assert run.zones, "line-2's robots share a stretch of belt"
    data = run.scene.data
    cubes = {c["id"]: c for c in data["cubes"]}
    by_id = {c.id: c for c in run.cubes}
    after = SCARA["grip_dwell_s"] + SCARA["approach_time_s"]
    holds = []
    for r in run.robots:
        for cid, start in zip(r.order, r.starts, strict=True):
            c = by_id[cid]
            lo, hi = _pick_stretch(data, cubes[cid], c.t_grip, SCARA["approach_time_s"], after)
            for z in run.zones:
                if lo - BODY_MARGIN_M < z.hi and hi + BODY_MARGIN_M > z.lo:
                    holds.append((r.id, start, c.t_release + SCARA["release_dwell_s"]))
    assert len({h[0] for h in holds}) == 2  # both robots worked in the zone
    clashes = [(a, b) for a in holds for b in holds if a[0] < b[0] and a[1] < b[2] - 1e-9 and b[1] < a[2] - 1e-9]
    assert clashes == []


def test_the_same_seed_gives_the_same_several_robot_run(line2):
    a = run_line(line2, planner="ga", policy="independent", seed=2, count=15)
    b = run_line(line2, planner="ga", policy="independent", seed=2, count=15)
    assert [r.order for r in a.robots] == [r.order for r in b.robots] and a.starts == b.starts


def test_a_robot_that_reaches_no_part_of_the_belt_is_refused():
    data = copy.deepcopy(LINE2)
    data["robots"][1]["base_xyz"] = [0.6, -1.5, 0.0]
    for b in data["robots"][1]["bins"]:
        b["center_xyz"][1] -= 1.5
    with pytest.raises(SceneError, match=r"robots\[1\] \(r2\): the scara4 .* reaches no part of the belt"):
        run_line(scene_from_dict(data, source="far.json"), planner="greedy", count=3)


def test_an_unknown_policy_is_refused(line2):
    from app.planning import PlannerError

    with pytest.raises(PlannerError, match="unknown policy 'fastest'"):
        run_line(line2, policy="fastest", count=3)
