"""The problem tables' edges, asked directly: refusals and their numbers, a cube forbidden, a view restarted,
plans decoded and evaluated from a bin, a late time or a shared prefix, and the one-plan search's rounding.

Each case is checked against numbers restated from the scene and robot files, a fresh IK/FK, or the
vectorised search, never against the queried path itself (written to kill mutants of
app/planning/problem.py that the planners' tests let through; docs/benchmarks.md, "Mutation testing").
Problems are built here, not taken from the shared cache: several cases change them (forbid, add).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import app.planning.problem as problem_module
from app.errors import SceneError
from app.paths import ROBOTS_DIR
from app.planning.problem import HOME, Problem, ProblemSettings, Start
from app.world.kinematics import Kinematics
from app.world.random_scene import random_scene_dict
from app.world.scene_file import scene_from_dict
from app.world.timing import movej_duration

ARM4 = json.loads((ROBOTS_DIR / "arm4" / "robot.json").read_text())
ARM4_DT = 0.1  # s: arm4's planning grid (docs: the robots' own grids)


def _data(n_cubes: int = 3, seed: int = 3) -> dict:
    return random_scene_dict(seed=seed, n_cubes=n_cubes)


def _problem(data: dict, **kw) -> Problem:
    return Problem(scene_from_dict(data, source="scene.json"), **kw)


def _along0(data: dict) -> list[float]:
    """m: each cube's centre along the belt at t = 0, restated from the scene's numbers."""
    conv = data["conveyor"]
    start, direction = np.array(conv["start_xyz"]), np.array(conv["direction"], dtype=float)
    return [float((np.array(c["xyz"]) - start) @ direction) for c in data["cubes"]]


def _leave_steps(data: dict) -> int:
    """Grid steps until the last cube's centre passes the belt's end, restated from the scene's numbers."""
    conv = data["conveyor"]
    leave = max((conv["length"] - a) / conv["speed"] for a in _along0(data))
    return int(math.floor(leave / ARM4_DT + 1e-9))


# ------------------------------------------------------------------------------------------- refusals
def test_a_grid_that_does_not_divide_the_robots_times_is_refused_naming_the_time():
    with pytest.raises(SceneError, match=r"^arm4: approach_time_s \(0\.5 s\) must be a whole multiple of the "):
        _problem(_data(), settings=ProblemSettings(grid_dt=0.2))  # 2.5 steps
    # 0.5 s is one step of 0.5 s (accepted), but the 0.2 s grip is no step at all
    with pytest.raises(
        SceneError, match=r"^arm4: grip_dwell_s \(0\.2 s\) must be a whole multiple of .*\(0\.5 s\)"
    ):
        _problem(_data(), settings=ProblemSettings(grid_dt=0.5))
    pr = _problem(_data(), settings=ProblemSettings(grid_dt=0.05))
    assert pr.dt == 0.05 and (pr.n_desc, pr.n_grip) == (10, 4)


def test_the_motion_setting_chooses_the_profile_that_times_the_tables():
    data = _data()
    trap, jerk = _problem(data), _problem(data, settings=ProblemSettings(motion="jerk"))
    assert ARM4["motion"] == "trapezoid" and (trap.motion, jerk.motion) == ("trapezoid", "jerk")
    both = trap.valid & jerk.valid
    # a jerk-limited MoveJ is never faster than the trapezoid of the same limits, and here often slower
    assert np.all(jerk.approach_time[:, both] >= trap.approach_time[:, both] - 1e-9)
    assert np.any(jerk.approach_time[:, both] > trap.approach_time[:, both] + 1e-3)
    assert jerk.profile_jerk_limits().tolist() == ARM4["jerk_limits"]


def test_a_belt_too_slow_for_one_cubes_tables_is_refused_with_its_ride_and_steps(monkeypatch):
    data = _data()
    data["conveyor"]["speed"] = 0.02  # 1 m at 0.02 m/s: 50 s, 500 steps of 0.1 s
    steps = data["conveyor"]["length"] / (0.02 * ARM4_DT)
    monkeypatch.setattr(problem_module, "MAX_PATH_STEPS", math.ceil(steps))
    assert _problem(data).speed == 0.02
    monkeypatch.setattr(problem_module, "MAX_PATH_STEPS", math.floor(steps) - 1)
    with pytest.raises(SceneError) as err:
        _problem(data)
    assert str(err.value).startswith(
        "scene.json: conveyor.speed: at 0.02 m/s a cube takes 50 s to ride the belt, "
    )
    assert f"{steps:,.0f} steps of 0.1 s; more than the {math.floor(steps) - 1:,} the planner" in str(err.value)


def test_a_batch_too_big_for_the_tables_is_refused_counting_its_cubes_and_steps(monkeypatch):
    data = _data(n_cubes=3)
    n_lift = round(ARM4["approach_time_s"] / ARM4_DT)
    K = _leave_steps(data) + 1 + n_lift + 1  # contacts until the last leaves, a lift, one step more
    assert _problem(data).K == K  # the same grid the tables are laid over
    monkeypatch.setattr(problem_module, "MAX_GRID_CELLS", 3 * K)  # exactly the limit: accepted
    _problem(data)
    monkeypatch.setattr(problem_module, "MAX_GRID_CELLS", 3 * K - 1)
    with pytest.raises(SceneError) as err:
        _problem(data)
    assert f"; 3 cubes x {K} steps of 0.1 s is more than the {3 * K - 1:,} the planner tables allow" in str(
        err.value
    )
    assert str(err.value).startswith("scene.json: conveyor.speed: at 0.03 m/s the cubes take ")


def test_a_batch_without_cubes_and_a_cube_never_in_reach_are_refused_by_name():
    empty = _data()
    del empty["cubes"]
    empty["format"] = "sortcell.scene/2"
    empty["feed"] = {
        "rate_per_s": 0.5,
        "mix": {"plastic": 1.0},
        "lateral_m": [-0.05, 0.05],
        "size_m": [0.02, 0.03],
        "seed": 1,
    }
    with pytest.raises(SceneError) as err:
        _problem(empty)
    assert str(err.value) == (
        "scene.json: cubes: the scene has no fixed cubes to plan (a scene with a feed is run as a line)"
    )
    assert _problem(empty, cubes=()).held() == (0, 0)  # a line starts with none
    far = _data()
    far["cubes"][1]["xyz"][1] = far["conveyor"]["start_xyz"][1] + 0.06  # by the belt's far edge, 0.30 m out...
    far["robot"]["base_xyz"] = [0.0, -0.07, 0.0]  # ...with the arm and its bins moved back: 0.37 m away
    far["bins"] = [dict(b, center_xyz=[b["center_xyz"][0], b["center_xyz"][1] - 0.07, 0.03]) for b in far["bins"]]
    with pytest.raises(SceneError) as err:
        _problem(far)
    assert str(err.value) == "scene.json: cubes[1] (c2): never within the arm4's reach on its way along the belt"


def test_a_bin_out_of_reach_is_refused_with_its_drop_pose_and_the_drop_pose_clears_the_largest_cube():
    data = _data()
    pr = _problem(data)
    kin = Kinematics(pr.robot, pr.scene.robot.base_xyz, pr.scene.robot.base_yaw)
    size = max(c["size"] for c in data["cubes"])
    for b, bn in enumerate(data["bins"]):
        top = bn["center_xyz"][2] + bn["size_xyz"][2] / 2
        want = [bn["center_xyz"][0], bn["center_xyz"][1], top + ARM4["drop_clearance"] + size]
        assert pr.p_world_drop[b] == pytest.approx(want, abs=1e-12)
        assert kin.fk(pr.q_bins[b])[:3, 3] == pytest.approx(want, abs=1e-4)
    data["bins"][2]["center_xyz"] = [0.9, -0.3, 0.03]
    with pytest.raises(SceneError) as err:
        _problem(data)
    z = 0.06 + ARM4["drop_clearance"] + size
    assert str(err.value) == (
        f"scene.json: bins[2] (metal): the drop pose above it, (0.900, -0.300, {z:.3f}) m, "
        "is out of the arm4's reach"
    )


# ---------------------------------------------------------------------------------- a growing problem
def test_cubes_added_with_values_plan_on_those_values_and_dropping_an_unknown_cube_is_no_error():
    data = _data(n_cubes=3)
    sc = scene_from_dict(data, source="scene.json")
    pr = Problem(sc, cubes=())
    pr.add(sc.cubes[:2], values=[0.25, 2.5])
    pr.add(sc.cubes[1:])  # c2 is held already: it keeps its value; c3 gets its material's
    view = pr.view([c.id for c in sc.cubes], start=Start())
    assert view.values.tolist() == [0.25, 2.5, data["materials"][data["cubes"][2]["material"]]["value"]]
    pr.drop(["nope", sc.cubes[0].id])
    assert pr.held()[0] == 2


def test_a_forbidden_cube_can_no_longer_be_met_from_anywhere_and_the_others_are_untouched():
    data = _data(n_cubes=4)
    pr = _problem(data)
    ids = [c.id for c in pr.cubes]
    before = pr.view(ids, start=Start())
    pr.forbid(["nope", "c2"])  # an unknown id is passed over, not the end of the list
    after = pr.view(ids, start=Start())
    S, n = len(pr.q_sources), len(ids)
    src, cube = np.repeat(np.arange(S), n * 5), np.tile(np.repeat(np.arange(n), 5), S)
    t = np.tile(np.linspace(0.0, 20.0, 5), S * n)
    f0, k0 = before.earliest_finish(src, cube, t)
    f1, k1 = after.earliest_finish(src, cube, t)
    mine = cube == 1
    assert np.all(np.isinf(f1[mine])) and np.all(k1[mine] == -1)
    assert np.array_equal(f1[~mine], f0[~mine]) and np.array_equal(k1[~mine], k0[~mine])
    assert not after.valid[1].any() and before.valid[1].any()
    assert pr.last_depart_of("c2") == -1.0
    assert [pr.last_depart_from("c2", s) for s in range(S)] == [-1.0] * S
    assert pr.last_depart_from("c1", HOME) > 0
    assert pr.view(["c2"], start=Start()).latest_finish == 0.0  # no finish left to wait for
    decoded = after.decode([1, 0])
    assert decoded.skipped == ((1, "left the arm's reach before it could be met"),)
    assert [p.cube for p in decoded.picks] == [0]


def test_a_restarted_view_plans_from_its_new_start_like_a_view_built_there():
    pr = _problem(_data(n_cubes=4))
    ids = [c.id for c in pr.cubes]
    view = pr.view(ids, start=Start())
    start = Start(source=2, t_free=3.0)
    again = view.restarted(start)
    fresh = pr.view(ids, start=start)
    assert view.start == Start() and again.start == start and again.cubes == view.cubes
    order = [3, 1, 0, 2]
    assert again.decode(order) == fresh.decode(order)
    assert again.decode(order).picks[0].source == 2 and again.decode(order).picks[0].t_start == 3.0
    for bad in (Start(source=len(pr.q_sources)), Start(source=-1), Start(t_free=-0.5), Start(t_free=math.nan)):
        with pytest.raises(ValueError, match="start state out of range"):
            view.restarted(bad)


def test_a_cube_is_found_by_its_id_and_an_unknown_id_is_named():
    pr = _problem(_data(n_cubes=4))
    view = pr.view(["c3", "c1"], start=Start())
    assert [view.cube_index("c3"), view.cube_index("c1")] == [0, 1]
    with pytest.raises(SceneError, match=r"^scene.json: no cube with id 'c2'$"):
        view.cube_index("c2")


# ------------------------------------------------------------------------------------ one pick's rows
def test_each_contact_row_is_the_fk_preimage_of_the_cubes_top_face_and_nan_off_the_reach():
    data = _data(n_cubes=3)
    data["conveyor"]["length"] = 0.6  # the belt ends inside the reach: rows run past the grid's end
    pr = _problem(data)
    kin = Kinematics(pr.robot, pr.scene.robot.base_xyz, pr.scene.robot.base_yaw)
    h = np.array([0.0, 0.0, pr.robot.approach_height])
    dense, dense_up = pr.q_contact, pr.q_above
    assert dense.dtype == dense_up.dtype == float and dense.shape == dense_up.shape == (pr.n_cubes, pr.K, 4)
    for i in range(pr.n_cubes):
        met = 0
        for k in range(-3, pr.K + 3):
            q, q_up = pr.q_contact_at(i, k), pr.q_above_at(i, k)
            assert q.shape == (4,) and q.dtype == float
            if 0 <= k < pr.K:
                assert np.array_equal(q, dense[i, k], equal_nan=True)
                assert np.array_equal(q_up, dense_up[i, k], equal_nan=True)
            if np.isnan(q).any():
                assert np.isnan(q).all()
                continue
            met += 1
            top = pr.p_world_top(i, k * pr.dt)
            assert kin.fk(q)[:3, 3] == pytest.approx(top, abs=1e-4)
            assert kin.fk(q_up)[:3, 3] == pytest.approx(top + h, abs=1e-4)
        first = pr.pickable_interval(i)[0] / pr.dt
        assert met > 0 and not np.isnan(pr.q_contact_at(i, round(first))).any()


def test_the_dense_tables_hold_inf_nan_and_minus_one_exactly_where_a_pick_is_not_valid():
    pr = _problem(_data(n_cubes=4))
    v, a = pr.robot.velocity_limits, pr.robot.acceleration_limits
    valid = pr.valid
    assert valid.any() and not valid.all()
    for name in ("carry_time", "t_release", "finish"):
        table = getattr(pr, name)
        assert table.dtype == float and np.all(np.isinf(table[~valid])) and np.all(np.isfinite(table[valid]))
    assert np.all(np.isinf(pr.approach_time[:, ~valid])) and np.all(pr.depart[:, ~valid] == -1.0)
    assert np.all(pr.depart[:, valid] >= -1.0)
    span = pr.n_grip + pr.n_lift
    for i, k in np.argwhere(valid)[::7]:
        carry = movej_duration(pr.q_above[i, k + span], pr.q_bins[pr.cube_bin[i]], v, a)
        assert pr.carry_time[i, k] == pytest.approx(carry, abs=1e-9)
        t_release = k * pr.dt + (ARM4["grip_dwell_s"] + ARM4["approach_time_s"]) + carry
        assert pr.t_release[i, k] == pytest.approx(t_release, abs=1e-9) == pr.t_release_at(i, k)
        assert pr.finish[i, k] == pytest.approx(t_release + ARM4["release_dwell_s"], abs=1e-9)


def test_a_grid_index_outside_a_cubes_window_is_refused_by_name():
    pr = _problem(_data(n_cubes=3))
    lo, hi = (round(t / pr.dt) for t in pr.pickable_interval(0))
    assert pr.depart_at(HOME, 0, lo) == pr.depart[HOME, 0, lo] and pr.t_release_at(0, hi) == pr.t_release[0, hi]
    for k in (lo - 1, hi + 1):
        for ask, source in ((pr.approach_time_at, HOME), (pr.depart_at, 1)):
            with pytest.raises(IndexError, match=rf"^grid index {k} is outside cube c1's window$"):
                ask(source, 0, k)


# ----------------------------------------------------------------------------------------- decoding
def test_decoding_skips_a_repeated_cube_refuses_an_index_out_of_range_and_waits_for_not_before():
    pr = _problem(_data(n_cubes=4))
    d = pr.decode([0, 0, 2])
    assert [p.cube for p in d.picks] == [0, 2] and d.skipped == ((0, "already sorted"),)
    for bad in (4, -1):
        with pytest.raises(IndexError, match=rf"^cube index {bad} out of range$"):
            pr.decode([0, bad])
    first = pr.decode([0]).picks[0]
    late = first.t_finish + 2.0  # the second pick is decided 2 s after the arm is free
    d = pr.decode([0, 2], not_before=[0.0, late])
    assert d.picks[0] == first and d.picks[1].t_start == late
    finish, k = pr.earliest_finish(np.array(pr.cube_bin[0] + 1), np.array(2), np.array(late))  # from c1's bin
    assert (d.picks[1].t_finish, d.picks[1].k) == (float(finish), int(k))
    gone = pr.decode([1], not_before=[1e4])
    assert gone.picks == () and gone.skipped == ((1, "left the arm's reach before it could be met"),)


# ---------------------------------------------------------------------------------------- evaluation
def _walked(pr: Problem, plan) -> tuple[float, float]:
    """(value, end) of one plan by decoding it: the reference the population paths must match bit for bit."""
    d = pr.decode([c for c in plan if c >= 0])
    return d.value, (d.picks[-1].t_finish if d.picks else pr.start.t_free)


def test_a_lone_cube_of_the_last_bin_is_evaluated_with_padding_in_every_path():
    data = _data(n_cubes=3)
    pr = _problem(data)
    metal = next(c["id"] for c in data["cubes"] if c["material"] == "metal")
    view = pr.view([metal], start=Start())
    assert view.cube_bin[0] == len(pr.q_sources) - 2  # its bin is the last source: padding must stay in bounds
    plans = np.array([[0, -1], [0, -1], [-1, 0]])
    value, end = view.evaluate_with_end_time(plans)
    assert [(value[j], end[j]) for j in range(3)] == [_walked(view, p) for p in plans]
    moved_value, moved_end = view.evaluate_moves(np.array([0, -1]), plans)
    assert moved_value.tolist() == value.tolist() and moved_end.tolist() == end.tolist()


def test_moves_of_a_plan_from_a_bin_that_keep_its_first_places_are_evaluated_from_there():
    pr = _problem(_data(n_cubes=8, seed=5))
    view = pr.view([c.id for c in pr.cubes], start=Start(source=2, t_free=1.5))
    base = np.array([4, 0, 6, 2, 7, 1, 5, 3])
    rng = np.random.default_rng(2)
    plans = []
    for _ in range(30):  # only places 3.. change: every plan shares the base's first three picks
        p = base.copy()
        a, b = sorted(rng.choice(np.arange(3, 8), 2, replace=False))
        p[a], p[b] = p[b], p[a]
        if rng.random() < 0.3:
            p[rng.integers(3, 8)] = -1  # a shortened plan, the base itself unpadded
        plans.append(p)
    plans = np.array(plans)
    assert view.decode(base[:3]).value > 0  # the shared prefix is worth something
    want = [_walked(view, p) for p in plans]
    value, end = view.evaluate_moves(base, plans)
    assert list(zip(value.tolist(), end.tolist(), strict=True)) == want
    front = plans.copy()
    front[::2, [0, 5]] = front[::2, [5, 0]]  # half the plans change the first place too: from the bin itself
    assert list(zip(*view.evaluate_moves(base, front), strict=True)) == [_walked(view, p) for p in front]
    one_value, one_end = view.evaluate_moves(base, plans[:1])  # one plan: the plain walk
    assert (one_value[0], one_end[0]) == want[0]
    assert [x.shape for x in view.evaluate_moves(base, plans[:, :0])] == [(30,), (30,)]
    none = view.evaluate_move_columns(base, np.zeros((8, 0), dtype=int), np.zeros(0, dtype=int))
    assert [x.shape for x in none] == [(0,), (0,)]


def test_moves_given_as_places_of_a_padded_base_match_the_plans_they_stand_for():
    pr = _problem(_data(n_cubes=6, seed=2))
    base = np.array([3, 1, 5, 0, -1, -1])
    places = np.array([[0, 1, 2, 3, 4, 5], [1, 0, 2, 3, 4, 5], [0, 4, 2, 3, 1, 5], [5, 1, 2, 3, 4, 0]])
    first = np.array([6, 0, 1, 0])  # the first place each differs from the base (6: it is the base)
    by_first = np.argsort(first, kind="stable")
    value, end = pr.evaluate_move_columns(base, places[by_first].T, first[by_first], places=True)
    want = [_walked(pr, base[places[j]]) for j in by_first]
    assert list(zip(value.tolist(), end.tolist(), strict=True)) == want


# ----------------------------------------------------------------------------- the one-plan search
def test_one_query_rounds_a_departure_a_hair_before_the_free_time_as_the_vectorised_search_does():
    """A free time a few ulps after a departure: row keys of hundreds of seconds round the two together in the
    vectorised search, so the one-plan search must count that departure as met too (its docstring)."""
    pr = _problem(_data(n_cubes=12, seed=1))
    S, N = len(pr.q_sources), pr.n_cubes
    queries = []
    for s in range(S):
        for i in range(N):
            for d in pr.depart[s, i][pr.valid[i]]:
                queries += [(s, i, float(d) + eps, float(d)) for eps in (0.0, 1e-14, 5e-14, 2e-13, 1e-12)]
    src, cube, t, d = (np.array(x) for x in zip(*queries, strict=True))
    finish, k = pr.earliest_finish(src, cube, t)
    one = [pr.earliest_finish_one(int(a), int(b), float(c)) for a, b, c, _ in queries]
    assert one == list(zip(finish.tolist(), k.tolist(), strict=True))
    # the rounding is really met: some query after a departure gets that departure's pick
    row_key = (src * N + cube) * pr._row_offset
    rounded = (t > d) & (row_key + t == row_key + d)
    assert rounded.sum() > 100


# ------------------------------------------------------------------------ the tracking-rate estimate
CUBIC = {"height": (1.5, 6.0), "ramp_acc": 4.0}  # the docstring's cubic ramps: 1.5 h/T, 6 h/T^2, 4 v/T
QUINTIC = {"height": (15 / 8, 10 / math.sqrt(3), 60.0), "ramp": (1.512, 3.9402, 36.0)}


def _rates(line: np.ndarray, dt: float) -> tuple[np.ndarray, ...]:
    """Per sample k of one IK line (K, 4): the central first and second differences, and the worse of the two
    third differences over [k-1, k+2] and [k-2, k+1]; inf where a difference lacks a sample."""
    K = len(line)
    vel, acc, jerk = (np.full(line.shape, np.inf) for _ in range(3))
    for k in range(1, K - 1):
        vel[k] = np.abs(line[k + 1] - line[k - 1]) / (2 * dt)
        acc[k] = np.abs(line[k + 1] - 2 * line[k] + line[k - 1]) / dt**2
        windows = [w for w in (k - 1, k - 2) if w >= 0 and w + 3 < K]
        if windows:
            d3 = [np.abs(line[w + 3] - 3 * line[w + 2] + 3 * line[w + 1] - line[w]) / dt**3 for w in windows]
            jerk[k] = np.max(d3, axis=0)
    return vel, acc, jerk


def _restated_safe(pr: Problem, contact: np.ndarray, above: np.ndarray) -> tuple[np.ndarray, dict]:
    """The docstring's estimate, sample by sample: (safe (K,), which limits each sample breaks)."""
    dt, T, r = pr.dt, pr.robot.approach_time_s, pr.robot
    (vc, ac, jc), (va, aa, ja) = _rates(contact, dt), _rates(above, dt)
    vel_line, acc_line, jerk_line = np.maximum(vc, va), np.maximum(ac, aa), np.maximum(jc, ja)
    dz = np.abs(above - contact)
    if pr.motion == "trapezoid":
        h1, h2 = CUBIC["height"]
        vel = vel_line + dz * h1 / T
        acc = acc_line + dz * h2 / T**2 + vel_line * CUBIC["ramp_acc"] / T
        jerk_ok = np.ones(contact.shape, dtype=bool)
    else:
        (h1, h2, h3), (u1, u2, u3) = QUINTIC["height"], QUINTIC["ramp"]
        vel = vel_line * u1 + dz * h1 / T
        acc = acc_line * u1**2 + vel_line * u2 / T + dz * h2 / T**2
        jerk = jerk_line * u1**3 + 3 * acc_line * u1 * u2 / T + vel_line * u3 / T**2 + dz * h3 / T**3
        jerk_ok = jerk <= 0.8 * np.array(_robot_json(r.name)["jerk_limits"])
    vel_ok, acc_ok = vel <= 0.8 * r.velocity_limits, acc <= 0.8 * r.acceleration_limits
    safe = np.all(vel_ok & acc_ok & jerk_ok, axis=1)
    broken = {"vel": ~vel_ok.all(axis=1), "acc": ~acc_ok.all(axis=1), "jerk": ~jerk_ok.all(axis=1)}
    return safe, broken


def _robot_json(name: str) -> dict:
    return json.loads((ROBOTS_DIR / name / "robot.json").read_text())


@pytest.mark.parametrize(
    "robot, motion",
    [("arm4", "trapezoid"), ("arm4", "jerk"), ("scara4", "trapezoid"), ("scara4", "jerk"), ("gantry4", "jerk")],
)
def test_the_tracking_rate_estimate_is_the_documented_one_sample_by_sample(robot, motion):
    """IK lines made up here (smooth joint paths at 40 scales, with a vertical offset at 40 other scales) are
    judged by the planner's estimate as by the docstring's formulas restated: the same samples are safe."""
    data = random_scene_dict(seed=3, n_cubes=3, robot=robot)
    pr = _problem(data, settings=ProblemSettings(motion=motion))
    assert pr.profile.ramps.height_peaks[:2] == pytest.approx(
        CUBIC["height"] if motion == "trapezoid" else QUINTIC["height"][:2]
    )
    rng = np.random.default_rng(7)
    K, vlim, T = 30, pr.robot.velocity_limits, pr.robot.approach_time_s
    steps = np.arange(K)[:, None] * pr.dt
    contact, above = [], []
    for s in np.geomspace(0.05, 2.0, 60):  # one joint at a constant speed: speed and ramp-in terms alone
        for j in range(4):
            line = np.zeros((K, 4))
            line[:, j] = s * vlim[j] * steps[:, 0]
            contact.append(line)
            above.append(line)
    curve = np.cumsum(np.cumsum(rng.normal(size=(K, 4)), axis=0) * 0.2 + 1.0, axis=0) * pr.dt * vlim
    for s, h in zip(np.geomspace(1e-3, 3.0, 40), rng.permutation(np.geomspace(1e-3, 1.0, 40)), strict=True):
        contact.append(s * curve)  # curving paths with a vertical offset: every term at once
        above.append(s * curve + h * (np.abs(rng.normal(size=(K, 4))) + 0.5) * vlim * T)
    for h in np.geomspace(0.01, 1.0, 60):  # standing still, one joint's vertical offset: the height ramp's terms
        for j in range(4):
            contact.append(np.zeros((K, 4)))
            above.append(np.zeros((K, 4)))
            above[-1][:, j] = h * vlim[j] * T
    contact, above = np.stack(contact), np.stack(above)
    N = len(contact)
    got = pr._tracking_within_limits(contact, above)
    assert got.shape == (N, K)
    counts = {"safe": 0, "vel": 0, "acc": 0, "jerk": 0}
    for n in range(N):
        want, broken = _restated_safe(pr, contact[n], above[n])
        assert got[n].tolist() == want.tolist(), f"line {n}"
        inner = slice(2, K - 2)  # the ends lack neighbours: never safe
        counts["safe"] += int(want[inner].sum())
        for name, mask in broken.items():
            only = mask & ~np.any([m for other, m in broken.items() if other != name], axis=0)
            counts[name] += int(only[inner].sum())
    assert not got[:, 0].any() and not got[:, -1].any()
    # Guard: many samples safe and, for each limit, samples that only it rejects
    assert counts["safe"] > 100 and counts["acc"] > 10
    assert (counts["jerk"] > 10) is (motion == "jerk")
    # arm4's acceleration limit always binds before its velocity limit (the ramp-in adds 4 v/T, or the quintic's
    # 3.94 v/T); the SCARA's slow z axis can meet its velocity limit first
    assert (counts["vel"] > 10) is (robot == "scara4")


# ----------------------------------------------------------------------------- queries late and early
def test_earliest_finish_at_any_free_time_is_the_brute_force_over_the_dense_tables():
    """Every source, cube and free time on a fine grid from before 0 to past the last departure: the finish
    and the contact are the brute-force minimum (of equal finishes, the earliest departure)."""
    data = _data(n_cubes=5, seed=4)
    data["conveyor"]["length"] = 0.6  # the belt ends inside the reach: departures up to the grid's end
    pr = _problem(data)
    S, N = len(pr.q_sources), pr.n_cubes
    last_t = (pr.K - 1) * pr.dt
    ts = np.concatenate([np.linspace(-0.5, last_t + 3.0, 397), pr.depart[pr.depart > 0][::5]])
    src, cube, t = (a.ravel() for a in np.meshgrid(np.arange(S), np.arange(N), ts, indexing="ij"))
    finish, k = pr.earliest_finish(src, cube, t)
    for q in range(len(t)):
        s, i = src[q], cube[q]
        feasible = pr.valid[i] & (pr.depart[s, i] >= t[q])
        if not feasible.any():
            assert np.isinf(finish[q]) and k[q] == -1
            continue
        best = pr.finish[i][feasible].min()
        ks = np.flatnonzero(feasible & (pr.finish[i] == best))
        assert finish[q] == best and k[q] == ks[np.argmin(pr.depart[s, i, ks])]
    assert np.all(np.isinf(finish[t > pr.depart.max()]))


def test_the_grid_and_each_cubes_leaving_step_are_restated_from_the_scene():
    data = _data(n_cubes=3)
    pr = _problem(data)
    conv = data["conveyor"]
    for i, along in enumerate(_along0(data)):
        assert pr.k_leave[i] == math.floor((conv["length"] - along) / conv["speed"] / ARM4_DT + 1e-9)
    n_lift = round(ARM4["approach_time_s"] / ARM4_DT)
    grid_steps = _leave_steps(data) + n_lift + 2
    assert (pr.n_cubes, pr.K) == (3, grid_steps)
    assert pr.latest_finish == pytest.approx(pr.finish[np.isfinite(pr.finish)].max(), abs=0)
    empty = pr.view([], start=Start())
    assert (empty.n_cubes, empty.K, empty.latest_finish) == (0, 1, 0.0)
    with pytest.raises(ValueError, match="^a view holds each cube once$"):
        pr.view(["c1", "c2", "c1"], start=Start())


def test_an_unknown_motion_is_refused_by_name():
    from app.world.motion import MotionError

    with pytest.raises(MotionError, match=r"^motion: unknown motion 'fast' \(known: trapezoid, jerk\)$"):
        ProblemSettings(motion="fast")


def test_a_tracking_window_keeps_exactly_the_picks_whose_whole_motion_lies_inside_it():
    """With the robot's track from 0.40 to 0.55 m along the belt, a pick stays if it did without the track and
    its cube's centre is inside the track from the descent's start to the lift's end (restated from the scene)."""
    data = _data(n_cubes=4, seed=2)
    free = _problem(data)
    data["robot"]["track"] = {"enter_m": 0.40, "exit_m": 0.55}
    tracked = _problem(data)
    conv = data["conveyor"]
    span_before, span_after = free.n_desc, free.n_grip + free.n_lift
    cut = 0
    for i, along0 in enumerate(_along0(data)):
        for k in range(free.K):
            first = along0 + conv["speed"] * ARM4_DT * (k - span_before)
            last = along0 + conv["speed"] * ARM4_DT * (k + span_after)
            inside = first >= 0.40 - 1e-9 and last <= 0.55 + 1e-9
            assert tracked.valid[i, k] == (free.valid[i, k] and inside), (i, k)
            cut += free.valid[i, k] and not inside
    assert cut > 10 and tracked.valid.sum() > 10  # the track cuts windows at both ends, and leaves picks
