"""The controllers' rules as line policies (share, skip, pass-through, lanes, value-first), each held to its own
statement restated here from the run's cube log and the scene's numbers, never to the policy's code."""

import copy
import json

import numpy as np
import pytest

from app.line.engine import run_line
from app.line.policy import POLICIES, make_policy
from app.paths import SCENES_DIR
from app.planning.problem import HOME
from app.world.feed import stream
from app.world.scene_file import load_scene, scene_from_dict

LINE2 = json.loads((SCENES_DIR / "line-2.json").read_text())
LINE3 = json.loads((SCENES_DIR / "line-3.json").read_text())
RULES = ["share", "skip", "pass-through", "lanes", "value-first"]
W3 = 0.1 / 3  # m: one of three lanes across line-3's feed, 0.1 m wide


def _scene(data: dict, **feed) -> object:
    data = copy.deepcopy(data)
    data["feed"].update(feed)
    return scene_from_dict(data, source="rules test")


def _sighting_order(run) -> list[str]:
    """Cube ids in order of sighting (the camera's detection time), every one seen at its own time."""
    times = [c.t_detect for c in run.cubes]
    assert len(set(times)) == len(times)  # no tie to break: the order is the log's own
    return [c.id for c in sorted(run.cubes, key=lambda c: c.t_detect)]


def test_the_rules_follow_our_policies_in_the_policy_list():
    assert ("independent", "zones", "coordinated", *RULES) == POLICIES


@pytest.mark.parametrize(("data", "n"), [(LINE2, 2), (LINE3, 3)])
def test_skip_gives_robot_k_of_n_only_the_cubes_seen_k_th_modulo_n(data, n):
    run = run_line(scene_from_dict(copy.deepcopy(data), source="skip"), policy="skip", seed=4, count=36)
    seen = _sighting_order(run)
    by_id = {c.id: c for c in run.cubes}
    for k, r in enumerate(run.robots):
        assert r.order, r.id  # every robot works
        assert all(seen.index(cid) % n == k for cid in r.order), r.id
        assert all(by_id[cid].robot == r.id for cid in r.order)


def test_share_assigns_by_hand_worked_counts_and_ties_go_upstream():
    """Shares 70/30: the cube goes to the larger of 70 m - 100 a1 and 30 m - 100 a2 (m cubes seen, a_k
    assigned); worked by hand for the first ten: at the fifth both are 50, a tie, so r1."""
    scene = scene_from_dict(copy.deepcopy(LINE2) | {"shares": {"r1": 70, "r2": 30}}, source="share")
    policy = make_policy("share", scene, "ga")
    cubes = stream(scene, seed=2, count=10)
    for c in cubes:
        policy.seen(c)
    owners = [next(k for k in (0, 1) if policy.may_take(k, c)) for c in cubes]
    assert owners == [0, 1, 0, 0, 0, 1, 0, 0, 1, 0]
    assert not any(policy.may_take(0, c) and policy.may_take(1, c) for c in cubes)  # a cube is one robot's


@pytest.mark.parametrize(
    ("data", "shares"),
    [(LINE2, {"r1": 70, "r2": 30}), (LINE2, {"r1": 12.5, "r2": 87.5}), (LINE3, {"r1": 20, "r2": 45, "r3": 35})],
)
def test_share_keeps_every_robots_count_within_one_cube_of_its_percent_at_every_prefix(data, shares):
    scene = scene_from_dict(copy.deepcopy(data) | {"shares": shares}, source="share")
    policy = make_policy("share", scene, "ga")
    ids = scene.robot_ids
    counts = dict.fromkeys(ids, 0)
    for m, c in enumerate(stream(scene, seed=9, count=300), start=1):
        policy.seen(c)
        owners = [rid for k, rid in enumerate(ids) if policy.may_take(k, c)]
        assert len(owners) == 1
        counts[owners[0]] += 1
        for rid in ids:
            assert abs(counts[rid] - shares[rid] / 100 * m) < 1.0, (m, rid, counts)


def test_share_runs_sort_each_robots_cubes_by_the_shares_restated_here():
    """The run: every sorted cube is the robot's the largest-deficit count gives it (restated in a few lines)."""
    scene = scene_from_dict(copy.deepcopy(LINE2) | {"shares": {"r1": 30, "r2": 70}}, source="share")
    run = run_line(scene, policy="share", seed=6, count=40)
    owner, assigned = {}, [0, 0]
    for m, cid in enumerate(_sighting_order(run), start=1):
        deficit = [30 * m - 100 * assigned[0], 70 * m - 100 * assigned[1]]
        k = 0 if deficit[0] >= deficit[1] else 1
        assigned[k] += 1
        owner[cid] = ("r1", "r2")[k]
    sorted_cubes = [c for c in run.cubes if c.outcome == "sorted"]
    assert {c.robot for c in sorted_cubes} == {"r1", "r2"}
    assert all(c.robot == owner[c.id] for c in sorted_cubes)


def test_share_with_no_shares_set_is_equal_shares_which_with_two_robots_is_the_skip_pattern():
    scene = load_scene(SCENES_DIR / "line-2.json")
    assert scene.shares is None
    share, skip = (run_line(scene, policy=p, seed=3, count=30) for p in ("share", "skip"))
    assert [r.order for r in share.robots] == [r.order for r in skip.robots] and share.order


def _across(cube_xyz, scene_data) -> float:
    """m from the belt's centre line, to the left looking downstream: line-2's and line-3's belt runs along +x,
    so left is +y."""
    return float(cube_xyz[1] - scene_data["conveyor"]["start_xyz"][1])


@pytest.mark.parametrize(
    ("data", "lanes"),
    [
        # feed across [-0.05, 0.05] m in two lanes; both scaras stand on the right (y = 0, the belt's centre
        # line at y = 0.28), so scene order: upstream r1 the right lane
        (LINE2, {"r1": (-0.05, 0.0), "r2": (0.0, 0.05)}),
        # three lanes of 0.1 / 3 m; the gantry's base stands further right (y = -0.12) than the scaras' (y = 0):
        # the right-most lane is the gantry's, then r1's, r2's
        (LINE3, {"r3": (-0.05, -0.05 + W3), "r1": (-0.05 + W3, 0.05 - W3), "r2": (0.05 - W3, 0.05)}),
    ],
)
def test_lanes_give_each_robot_only_the_cubes_in_its_lane_across_the_belt(data, lanes):
    """A lane holds its right edge and not its left (the left-most lane both): [lo, hi), [lo, 0.05]."""
    run = run_line(scene_from_dict(copy.deepcopy(data), source="lanes"), policy="lanes", seed=2, count=40)
    xyz = {c["id"]: c["xyz"] for c in run.scene.data["cubes"]}
    checked = 0
    for r in run.robots:
        lo, hi = lanes[r.id]
        assert r.order, r.id
        for cid in r.order:
            x = _across(xyz[cid], data)
            assert lo - 1e-9 <= x and (x < hi - 1e-9 or (hi == 0.05 and x <= hi + 1e-9)), (r.id, cid, x)
            checked += 1
    assert checked > 15


def test_pass_through_on_a_slow_feed_leaves_nothing_to_the_downstream_robot():
    """At 0.3 cubes/s the upstream scara (about 64 picks a minute) can meet every cube: it takes them all,
    first in first out, and the downstream one, which could have taken some while r1 was busy, gets none."""
    run = run_line(_scene(LINE2, rate_per_s=0.3), policy="pass-through", seed=2, count=20)
    assert all(c.outcome == "sorted" for c in run.cubes)
    assert run.robot_run("r2").order == ()
    arrival = [c.id for c in sorted(run.cubes, key=lambda c: c.t_arrive)]
    assert list(run.robot_run("r1").order) == arrival
    # the same stream under independent robots in arrival order: r2 takes cubes r1 could have met
    alone = run_line(_scene(LINE2, rate_per_s=0.3), policy="independent", planner="sequential", seed=2, count=20)
    assert alone.robot_run("r2").order


def test_pass_through_hands_down_what_the_upstream_robot_misses_on_a_dense_feed():
    run = run_line(load_scene(SCENES_DIR / "line-2.json"), policy="pass-through", seed=1, count=40)
    assert run.robot_run("r1").order and run.robot_run("r2").order


def _apart(data: dict, shift_m: float) -> dict:
    """`data` with its second robot and bins moved `shift_m` downstream: far enough, no shared zone."""
    data = copy.deepcopy(data)
    second = data["robots"][1]
    second["base_xyz"][0] += shift_m
    for b in second["bins"]:
        b["center_xyz"][0] += shift_m
    return data


def test_value_first_commits_a_most_valuable_cube_within_reach_at_every_decision():
    """Restated from the log: at each pick's start (its decision: no zone delays one here), among the cubes
    seen by then and not yet claimed that the robot can still meet from where it is (its bin, or home) and
    whose reach it has entered (first feasible contact due), none is worth more than the one it took, and an
    equal one arrived no earlier; if the one it took had not entered its reach, none that can be met had."""
    run = run_line(scene_from_dict(_apart(LINE2, 0.35), source="apart"), policy="value-first", seed=8, count=40)
    assert run.zones == () and run.zone_waits == 0  # a pick's start is its decision
    by_id = {c.id: c for c in run.cubes}
    claimed = {cid: (s, n) for n, r in enumerate(run.robots) for cid, s in zip(r.order, r.starts, strict=True)}
    checked = skipped_cheaper = 0
    for n, r in enumerate(run.robots):
        pr = run.clairvoyant_problem(r.id)
        source = HOME
        for cid, t in zip(r.order, r.starts, strict=True):
            took = by_id[cid]
            i_took = pr.cube_index(cid)
            took_within = pr.pickable_interval(i_took)[0] <= t + 1e-9
            for c in run.cubes:
                if c.id == cid or c.t_detect > t + 1e-9:
                    continue
                if c.id in claimed and claimed[c.id] < (t, n):
                    continue  # claimed before this decision (an upstream robot first at the same time)
                i = pr.cube_index(c.id)
                if not np.isfinite(pr.earliest_finish_one(source, i, t)[0]):
                    continue
                if pr.pickable_interval(i)[0] > t + 1e-9:
                    continue  # still on its way to this arm
                assert took_within, (r.id, cid, c.id)
                assert c.value <= took.value, (r.id, t, cid, c.id)
                if c.value == took.value:
                    assert took.t_arrive <= c.t_arrive, (r.id, t, cid, c.id)
                elif c.t_arrive < took.t_arrive:
                    skipped_cheaper += 1
            checked += 1
            source = int(pr.cube_bin[i_took]) + 1
    assert checked == len(run.order) > 20
    assert skipped_cheaper > 0  # the rule did pass over cheaper cubes that came first: not arrival order


@pytest.mark.parametrize("policy", RULES)
def test_a_rules_programs_replay_alone_and_the_cell_check_passes(policy):
    from app.line.engine import line_programs
    from app.verify.cell import check_cell_programs
    from app.verify.program import verify_program

    run = run_line(load_scene(SCENES_DIR / "line-2.json"), policy=policy, seed=3, count=25)
    assert run.policy == policy
    programs = {rid: p.to_dict() for rid, p in line_programs(run).items()}
    for rid, prog in programs.items():
        assert verify_program(prog, source=rid, in_cell=True) == [], rid
    assert check_cell_programs(run.scene.data, programs) == []
    assert sum(p["summary"]["total_value"] for p in programs.values()) == pytest.approx(run.value)


@pytest.mark.parametrize("policy", RULES)
def test_a_rule_ignores_the_planner(policy):
    """A controller's rule is the same whatever --planner says (the rules are what controllers ship)."""
    scene = load_scene(SCENES_DIR / "line-2.json")
    a, b = (run_line(scene, policy=policy, planner=p, seed=5, count=20) for p in ("sequential", "greedy"))
    assert [r.order for r in a.robots] == [r.order for r in b.robots]
    assert a.fallbacks == b.fallbacks == 0  # a rule plans with no planner, so none can fall back


def test_upstream_is_where_the_bases_stand_along_the_belt_not_the_files_order():
    """line-2 with its robots listed downstream first: r2 is still the downstream robot."""
    from app.line.policy import upstream_order

    data = json.loads((SCENES_DIR / "line-2.json").read_text())
    assert upstream_order(scene_from_dict(data, source="line-2")) == [0, 1]
    data["robots"] = data["robots"][::-1]
    assert upstream_order(scene_from_dict(data, source="reversed")) == [1, 0]


def test_lanes_cut_the_feeds_lateral_range_or_without_one_the_belts_width():
    """line-2's feed covers -50..50 mm across its 160 mm belt: two lanes of 50 mm from -50 mm. A feed of no
    lateral width, and a batch without a feed, cut the belt's width instead: two lanes of 80 mm from -80 mm."""
    from app.line.policy import lane_bounds

    data = json.loads((SCENES_DIR / "line-2.json").read_text())
    assert lane_bounds(scene_from_dict(copy.deepcopy(data), source="s")) == pytest.approx((-0.05, 0.05))
    narrow = copy.deepcopy(data)
    narrow["feed"]["lateral_m"] = [0.0, 0.0]
    assert lane_bounds(scene_from_dict(narrow, source="s")) == pytest.approx((-0.08, 0.08))
    batch = copy.deepcopy(data)
    del batch["feed"], batch["camera"]
    start = batch["conveyor"]["start_xyz"]
    batch["cubes"] = [{"id": "c1", "material": "metal", "xyz": [start[0] + 0.5, start[1], 0.0325], "size": 0.025}]
    assert lane_bounds(scene_from_dict(batch, source="s")) == pytest.approx((-0.08, 0.08))


def test_pass_through_hands_down_by_what_each_upstream_robot_can_meet_from_its_own_state():
    """The hand-down, asked directly: an upstream robot busy until long after every cube has passed it meets
    none of them, so all pass down; one that is done passes all too; one free now, at its bin, keeps exactly
    what its own first-in-first-out plan from there meets."""
    from types import SimpleNamespace

    from app.line.policy import Turn
    from app.planning.heuristics import arrival_order
    from app.planning.problem import Problem, Start

    scene = load_scene(SCENES_DIR / "line-2.json")
    fed = stream(scene, seed=3, count=10, grid_dt=0.01)
    problems = [Problem(scene.for_robot(r.id), cubes=fed, drop_size=scene.max_cube_size) for r in scene.robots]
    ids = [c.id for c in fed]
    now = 2.0  # then r1's plan from its bin and from home differ: where it stands matters
    policy = make_policy("pass-through", scene, "ga")

    def handed_down(r1_source, r1_free, r1_done=False):
        r1 = SimpleNamespace(n=0, problem=problems[0], source=r1_source, t_free=r1_free, done=r1_done)
        r2 = SimpleNamespace(n=1, problem=problems[1], source=HOME, t_free=now, done=False)
        turn = Turn(robot=r2, robots=[r1, r2], t=now, cubes=ids, known=ids, set_aside=set(), seed=0)
        return list(policy.mine(turn))

    assert handed_down(HOME, 1000.0) == ids
    assert handed_down(HOME, now, r1_done=True) == ids
    view = problems[0].view(ids, start=Start(source=1, t_free=now))
    met = {view.cubes[p.cube].id for p in view.decode(arrival_order(view)).picks}
    home = problems[0].view(ids, start=Start(source=HOME, t_free=now))
    assert (
        met and set(ids) - met and met != {home.cubes[p.cube].id for p in home.decode(arrival_order(home)).picks}
    )
    assert handed_down(1, now) == [c for c in ids if c not in met]


def test_pass_through_hands_down_past_a_robot_that_is_done_to_the_ones_after_it():
    """line-3, asked for its most downstream robot r3: an upstream r1 that is done keeps nothing, yet the robot
    after it, r2, still keeps what its own first-in-first-out plan meets, so r3 gets only the rest. With r1 at
    work too, r1 keeps its part first and r2 plans on what r1 passed down."""
    from types import SimpleNamespace

    from app.line.policy import Turn
    from app.planning.heuristics import arrival_order
    from app.planning.problem import Problem, Start

    scene = load_scene(SCENES_DIR / "line-3.json")
    assert [r.id for r in scene.robots] == ["r1", "r2", "r3"]  # x = 0, 0.7, 1.3 m: scene order is upstream first
    fed = stream(scene, seed=3, count=10, grid_dt=0.01)
    problems = [Problem(scene.for_robot(r.id), cubes=fed, drop_size=scene.max_cube_size) for r in scene.robots]
    ids = [c.id for c in fed]
    now = 2.0
    policy = make_policy("pass-through", scene, "ga")

    def handed_down(r1_done):
        r1, r2, r3 = (
            SimpleNamespace(n=n, problem=problems[n], source=HOME, t_free=now, done=n == 0 and r1_done)
            for n in range(3)
        )
        turn = Turn(robot=r3, robots=[r1, r2, r3], t=now, cubes=ids, known=ids, set_aside=set(), seed=0)
        return list(policy.mine(turn))

    def met(n, cube_ids):
        """What robot n's first-in-first-out plan from home, free now, meets of `cube_ids`."""
        view = problems[n].view(cube_ids, start=Start(source=HOME, t_free=now))
        return {view.cubes[p.cube].id for p in view.decode(arrival_order(view)).picks}

    by_r2 = met(1, ids)
    assert by_r2 and set(ids) - by_r2
    assert handed_down(r1_done=True) == [c for c in ids if c not in by_r2]  # not every cube: r2 kept its part
    after_r1 = [c for c in ids if c not in met(0, ids)]
    after_r2 = [c for c in after_r1 if c not in met(1, after_r1)]
    assert handed_down(r1_done=False) == after_r2 != [c for c in ids if c not in by_r2]


@pytest.mark.parametrize(
    ("data", "shares", "owners"),
    [
        # 49.6 m - 100 a1 against 50.4 m - 100 a2: 49.6 < 50.4, so r2 first; then 99.2 > 0.8, r1; then
        # 48.8 < 51.2, r2; ... (whole percent points would make the first a tie, 50 = 50, and give it to r1)
        (LINE2, {"r1": 49.6, "r2": 50.4}, [1, 0, 1, 0, 1, 0]),
        # m = 1: 33.3, 33.3, 33.4: r3; m = 2: 66.6, 66.6, -33.2: a tie, r1; m = 3: -0.1, 99.9, 0.2: r2; m = 4:
        # 33.2, 33.2, 33.6: r3; and so on (whole points: 33, 33, 33 at m = 1, a tie, r1)
        (LINE3, {"r1": 33.3, "r2": 33.3, "r3": 33.4}, [2, 0, 1, 2, 0, 1, 2, 0, 1]),
    ],
)
def test_share_weighs_deficits_to_fractions_of_a_percent_point(data, shares, owners):
    scene = scene_from_dict(copy.deepcopy(data) | {"shares": shares}, source="share")
    policy = make_policy("share", scene, "ga")
    cubes = stream(scene, seed=2, count=len(owners))
    for c in cubes:
        policy.seen(c)
    robots = range(len(shares))
    assert [[k for k in robots if policy.may_take(k, c)] for c in cubes] == [[k] for k in owners]


def test_value_first_counts_a_cube_whose_window_opens_now_as_within_reach_and_every_other_once():
    """r1 of line-2 on 8 fed cubes (seed 3), free at home when f5's pickable window opens (2.88 s). Windows
    open at f1 1.8, f2 2.58, f3 2.86, f5 2.88 s (within reach: f5, wood, worth 2, then the plastic f1, f2, f3,
    worth 1, in arrival order) and f4 3.06, f6 3.5, f7 3.86, f8 3.92 s (still to come, in arrival order: f4,
    f6, f7, f8). Every cube is in the order once, f1 too although its window is still open."""
    from types import SimpleNamespace

    from app.line.policy import Turn
    from app.planning.problem import Problem, Start

    scene = load_scene(SCENES_DIR / "line-2.json")
    fed = stream(scene, seed=3, count=8, grid_dt=0.01)
    problem = Problem(scene.for_robot("r1"), cubes=fed, drop_size=scene.max_cube_size)
    ids = [c.id for c in fed]
    assert ids == [f"f{j}" for j in range(1, 9)]  # arrival order too: f1 the most downstream
    at_zero = problem.view(ids, start=Start(source=HOME, t_free=0.0))
    now = at_zero.pickable_interval(4)[0]  # f5's window opens: exactly then
    assert now == pytest.approx(2.88)
    view = at_zero.restarted(Start(source=HOME, t_free=now))
    policy = make_policy("value-first", scene, "ga")
    order = policy.order(view)
    assert [ids[i] for i in order] == ["f5", "f1", "f2", "f3", "f4", "f6", "f7", "f8"]
    me = SimpleNamespace(n=0, problem=problem, source=HOME, t_free=now, done=False)
    turn = Turn(robot=me, robots=[me], t=now, cubes=ids, known=ids, set_aside=set(), seed=0)
    decision = policy.decide(turn)
    assert decision.pick is not None and decision.view.cubes[decision.pick.cube].id == "f5"


@pytest.mark.parametrize(
    ("data", "cases"),
    [
        # line-2: lanes [-0.05, 0) r1's and [0, 0.05] r2's; the centre line is the edge between them
        (LINE2, [(-0.05, "r1"), (-0.025, "r1"), (0.0, "r2"), (0.025, "r2"), (0.05, "r2")]),
        # line-3: r3's, r1's, r2's lanes from the right; each inner edge, as a scene file writes it, is the
        # right edge of the lane to its left
        (LINE3, [(-0.05, "r3"), (-0.05 + W3, "r1"), (0.0, "r1"), (0.05 - W3, "r2"), (0.05, "r2")]),
    ],
)
def test_lanes_give_a_cube_on_the_edge_between_two_lanes_to_the_lane_on_its_left(data, cases):
    """A lane holds its right edge and not its left: a cube whose centre lies on the edge between two lanes
    is the robot's whose lane is to the left (looking downstream, +y on these belts)."""
    from app.world.scene import Cube

    scene = scene_from_dict(copy.deepcopy(data), source="lanes")
    policy = make_policy("lanes", scene, "ga")
    start = data["conveyor"]["start_xyz"]
    ids = scene.robot_ids
    for across, rid in cases:
        cube = Cube(id="c", material="metal", xyz=np.array([start[0], start[1] + across, 0.0325]), size=0.025)
        assert [r for k, r in enumerate(ids) if policy.may_take(k, cube)] == [rid], across
