"""The line's curves, hindsight rule, interlock, cell folder and layout against hand-worked cases and second
computations: the tests mutation testing asked for (docs/benchmarks.md, "Mutation testing")."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from app.errors import SceneError
from app.line.cell_folder import CellCheckFailed, cell_folder_texts, cell_folder_zip, collisions
from app.line.curves import KpiCurves, kpi_curves, on_clock, series_csv, upto
from app.line.engine import cell_manifest, line_programs, run_line
from app.line.hindsight import Hindsight, hindsight, hindsight_limit, hindsight_value
from app.line.interlock import (
    BODY_MARGIN_M,
    Hold,
    Zone,
    free_from,
    pick_poses,
    pick_sweep,
    reach_poses,
    reach_stretch,
    shared_zones,
    zones_of_pick,
)
from app.line.layout import footprint, line_layout
from app.paths import SCENES_DIR
from app.planning import run_planner
from app.programs.format import dumps_program
from app.verify.cell import check_cell_programs
from app.world.scene_file import load_scene

# ------------------------------------------------------------------------------------------ curves
# Two robots: r1 sorts m1 (3 points, metal) at 2 s and p2 (1, plastic) at 4 s; r2 sorts w3 (2, wood) at 3 s;
# p4 (1, plastic) is lost at 5 s. The span is the last outcome or free arm: 5 s, so a point a second, 1..5 s.
CUBE_LOG = [
    {"id": "m1", "material": "metal", "value": 3.0, "t_arrive": 0.0, "t_detect": 0.5, "outcome": "sorted",
     "robot": "r1", "t_grip": 1.0, "t_release": 2.0, "t_free": 2.5, "t_busy_s": 2.5, "t_outcome": 2.0,
     "lost_because": None},
    {"id": "p2", "material": "plastic", "value": 1.0, "t_arrive": 0.5, "t_detect": 1.0, "outcome": "sorted",
     "robot": "r1", "t_grip": 3.0, "t_release": 4.0, "t_free": 4.5, "t_busy_s": 2.0, "t_outcome": 4.0,
     "lost_because": None},
    {"id": "w3", "material": "wood", "value": 2.0, "t_arrive": 1.0, "t_detect": 1.5, "outcome": "sorted",
     "robot": "r2", "t_grip": 2.0, "t_release": 3.0, "t_free": 3.5, "t_busy_s": 2.5, "t_outcome": 3.0,
     "lost_because": None},
    {"id": "p4", "material": "plastic", "value": 1.0, "t_arrive": 1.5, "t_detect": 2.0, "outcome": "lost",
     "robot": None, "t_grip": None, "t_release": None, "t_free": None, "t_busy_s": 0.0, "t_outcome": 5.0,
     "lost_because": "no-time"},
]  # fmt: skip
# "glass" is a material of the scene no cube is made of: its recovery is never decided
REPORT = {
    "cubes": CUBE_LOG,
    "kpi": {"per_material": {"plastic": {}, "metal": {}, "wood": {}, "glass": {}}},
    "robots": [{"id": "r1"}, {"id": "r2"}],
}
NAN = math.nan


def _same(got: np.ndarray, want: list[float]) -> bool:
    return got.dtype == float and np.array_equal(got, np.asarray(want, dtype=float), equal_nan=True)


def test_the_curves_of_a_hand_made_report_are_the_ones_worked_out_by_hand():
    c = kpi_curves(REPORT, "run A")
    assert c.label == "run A"
    assert _same(c.t, [1, 2, 3, 4, 5])
    assert set(c.value) == set(c.sorted) == set(c.value_per_min) == set(c.picks_per_min) == {"line", "r1", "r2"}
    assert _same(c.value["line"], [0, 3, 5, 6, 6]) and _same(c.sorted["line"], [0, 1, 2, 3, 3])
    assert _same(c.value["r1"], [0, 3, 3, 4, 4]) and _same(c.sorted["r1"], [0, 1, 1, 2, 2])
    assert _same(c.value["r2"], [0, 0, 2, 2, 2]) and _same(c.sorted["r2"], [0, 0, 1, 1, 1])
    # before the first minute is full the window is (0, t]: 60 * (picks so far) / t
    assert c.picks_per_min["line"] == pytest.approx([0, 30, 40, 45, 36])
    assert c.value_per_min["line"] == pytest.approx([0, 90, 100, 90, 72])
    assert c.picks_per_min["r1"] == pytest.approx([0, 30, 20, 30, 24])
    assert c.value_per_min["r2"] == pytest.approx([0, 0, 40, 30, 24])
    # recovery: nothing decided at 1 s; the loss of p4 is decided at 5 s (6 of 7 points)
    assert _same(c.recovery[:1], [NAN]) and list(c.recovery[1:]) == pytest.approx([1, 1, 1, 6 / 7])
    assert list(c.recovery_per_material) == ["plastic", "metal", "wood", "glass"]
    assert _same(c.recovery_per_material["plastic"], [NAN, NAN, NAN, 1.0, 0.5])
    assert _same(c.recovery_per_material["metal"], [NAN, 1, 1, 1, 1])
    assert _same(c.recovery_per_material["glass"], [NAN] * 5)


def test_a_robots_curves_count_only_its_own_cubes_on_the_lines_clock():
    """A second computation: the robot's curves are the line's curves of a log where every other robot's
    cube is lost, at every point."""
    c = kpi_curves(REPORT, "A")
    for rid in ("r1", "r2"):
        alone = {**REPORT, "cubes": [x if x["robot"] == rid else {**x, "outcome": "lost"} for x in CUBE_LOG]}
        solo = kpi_curves({**alone, "robots": []}, "solo")
        assert _same(solo.t, list(c.t))
        for field in ("value", "sorted", "value_per_min", "picks_per_min"):
            assert _same(getattr(c, field)[rid], list(getattr(solo, field)["line"])), (rid, field)


def test_a_long_run_still_has_a_point_a_second_for_the_line_and_every_robot():
    """300 s is past the 200 points a report's own series would take at 1 s (it takes 2 s there)."""
    log = [dict(CUBE_LOG[0], t_free=300.0), dict(CUBE_LOG[2], t_release=250.0, t_outcome=250.0)]
    c = kpi_curves({**REPORT, "cubes": log}, "long")
    assert _same(c.t, list(range(1, 301)))
    for key in ("line", "r1", "r2"):
        assert len(c.value[key]) == len(c.sorted[key]) == len(c.value_per_min[key]) == 300, key
    assert c.sorted["r2"][248:251].tolist() == [0, 1, 1] and c.sorted["r1"][0:3].tolist() == [0, 1, 1]
    assert c.value["line"][-1] == 5.0


def test_a_report_without_robots_has_the_lines_curves_only():
    c = kpi_curves({**REPORT, "robots": []}, "A")
    assert set(c.value) == {"line"}


def _curves(label: str, t: list[float], robots: dict[str, float], materials: dict[str, list[float]]) -> KpiCurves:
    n = len(t)

    def ramp(scale: float) -> np.ndarray:
        return scale * np.arange(1, n + 1, dtype=float)

    keys = {"line": 1.0, **robots}
    return KpiCurves(
        label=label,
        t=np.asarray(t, dtype=float),
        value={k: ramp(s) for k, s in keys.items()},
        sorted={k: ramp(s) + 100 for k, s in keys.items()},
        value_per_min={k: ramp(s) / 3 for k, s in keys.items()},
        picks_per_min={k: ramp(s) + 0.5 for k, s in keys.items()},
        recovery=np.asarray([NAN] + [0.5] * (n - 1)),
        recovery_per_material={m: np.asarray(v, dtype=float) for m, v in materials.items()},
    )


def test_the_csv_of_two_runs_is_written_out_by_hand():
    a = _curves("A", [1.0, 2.5], {"r1": 2.0}, {"metal": [NAN, 1.0]})
    b = _curves("B", [1.0], {"r2": 10.0}, {"wood": [0.25]})  # no r1: its cells are empty, r2's follow
    assert series_csv([a, b]) == (
        "run,t_s,value,sorted,value_per_min,picks_per_min,recovery,recovery_metal,recovery_wood,"
        "r1_value,r1_sorted,r1_value_per_min,r1_picks_per_min,r2_value,r2_sorted,r2_value_per_min,r2_picks_per_min\n"
        "A,1,1,101,0.333333,1.5,,,,2,102,0.666667,2.5,,,,\n"
        "A,2.5,2,102,0.666667,2.5,0.5,1,,4,104,1.33333,4.5,,,,\n"
        "B,1,1,101,0.333333,1.5,,,0.25,,,,,10,110,3.33333,10.5\n"
    )


def test_the_csv_rows_line_up_with_its_head_and_restate_the_curves():
    c = kpi_curves(REPORT, "A")
    rows = list(csv.reader(io.StringIO(series_csv([c]))))
    head, body = rows[0], rows[1:]
    assert len(body) == 5 and all(len(r) == len(head) for r in body)
    assert head.count("run") == 1 and "recovery_glass" in head and "r2_picks_per_min" in head
    assert [r[head.index("r2_value")] for r in body] == ["0", "0", "2", "2", "2"]
    assert [r[head.index("recovery")] for r in body] == ["", "1", "1", "1", "0.857143"]
    assert {r[head.index("recovery_glass")] for r in body} == {""}


# playback time -> points at or before it of a curve at 1, 2 and 3 s (a nanosecond early still counts)
UPTO = {-1.0: 0, 0.5: 0, 1.0: 1, 1.0 - 1e-10: 1, 1.0 - 1e-9: 1, 1.5: 1, 2.0 - 1e-10: 2, 2.0: 2, 3.0: 3, 9.0: 3}


@pytest.mark.parametrize(("t", "points"), UPTO.items())
def test_upto_counts_the_points_at_or_before_the_playback_time(t, points):
    c = _curves("A", [1.0, 2.0, 3.0], {}, {})
    assert upto(c, t) == points
    assert type(upto(c, t)) is int


def test_a_curve_read_on_another_clock_keeps_its_last_point_within_a_nanosecond_of_its_ends():
    t, y = np.array([1.0, 2.0, 2.5]), [10, 20, 25]
    x = [1.0 - 1e-10, 1.0 - 1e-6, 2.0 - 1e-10, 2.5 + 1e-10, 2.5 + 1e-6, 0.0]
    got = on_clock(t, y, x)
    assert _same(got, [10.0, NAN, 20.0, 25.0, NAN, NAN])
    # a nanosecond before a point reads it (1.0 - 1e-9 + 1e-9 is 1.0); a nanosecond after the last still does
    assert (2.0 - 1e-9) + 1e-9 == 2.0
    assert _same(on_clock(t, y, [2.0 - 1e-9, 2.5 + 1e-9]), [20.0, 25.0])
    assert _same(on_clock(np.array([1.0]), [5.0], [0.5, 1.0, 1.0 + 1e-9, 2.0]), [NAN, 5.0, 5.0, NAN])
    assert _same(on_clock(np.array([]), np.array([]), [0.0, 1.0]), [NAN, NAN])
    assert _same(on_clock(t, y, []), [])


# ------------------------------------------------------------------------------------------ hindsight
@pytest.fixture(scope="module")
def two_robot_runs():
    line2 = load_scene(SCENES_DIR / "line-2.json")
    short = run_line(line2, planner="greedy", policy="independent", seed=1, count=3)
    long = run_line(line2, planner="greedy", policy="independent", seed=1, count=15)
    return short, long


@pytest.fixture(scope="module")
def one_robot_run():
    return run_line(load_scene(SCENES_DIR / "line.json"), planner="greedy", seed=1, count=3)


def test_the_hindsight_limit_is_forty_cubes_for_one_robot_and_fourteen_for_more():
    assert [hindsight_limit(n) for n in (1, 2, 3, 4)] == [40, 14, 14, 14]


def test_hindsight_solves_up_to_the_limit_of_cubes_fed_and_refuses_one_more(one_robot_run, two_robot_runs):
    """The rule counts the cubes fed (run.cubes); the solvers see the scene's cubes. Runs with the fed log
    padded to the limit keep their three scene cubes, so the bound is the short run's own."""
    short, long = two_robot_runs
    fed = one_robot_run.cubes * 14  # 42 entries
    bound = hindsight_value(one_robot_run)
    assert bound > 0 and type(bound) is float
    assert hindsight(replace(one_robot_run, cubes=fed[:40])) == Hindsight(value=bound)
    assert hindsight(replace(one_robot_run, cubes=fed[:41])) == Hindsight(
        refused="41 cubes fed: the exact bound of one robot stops at 40 (run a shorter one)"
    )
    two = hindsight_value(short)
    assert two > 0 and type(two) is float
    assert hindsight(replace(short, cubes=long.cubes[:14])) == Hindsight(value=two)
    assert hindsight(replace(short, cubes=long.cubes)) == Hindsight(
        refused="15 cubes fed: the exact bound of 2 robots stops at 14 (run a shorter one)"
    )
    three = replace(short, robots=(*short.robots, short.robots[0]), cubes=long.cubes)
    assert hindsight(three).refused == "15 cubes fed: the exact bound of 3 robots stops at 14 (run a shorter one)"


def test_a_solver_that_refuses_is_said_in_its_own_words(two_robot_runs):
    short, long = two_robot_runs
    h = hindsight(replace(long, cubes=long.cubes[:3]))  # 3 fed, but 15 on the belt for the cell yardstick
    assert h == Hindsight(refused="exact cell: 15 cubes is more than max_cubes (14)")


def test_a_run_with_no_cubes_has_a_bound_of_zero(two_robot_runs):
    short, _ = two_robot_runs
    empty = replace(short, scene=replace(short.scene, cubes=()), cubes=())
    assert hindsight(empty) == Hindsight(value=0.0) and type(hindsight_value(empty)) is float


def test_the_bound_of_one_robot_is_the_exact_planners_optimum_not_the_default_planners():
    """15 cubes on the SCARA line (seed 2): the exact planner sorts 17 points where the default planner (ga)
    finds 16 at the time of writing; the bound is the exact one's."""
    run = run_line(load_scene(SCENES_DIR / "line-scara.json"), planner="greedy", seed=2, count=15)
    exact = run_planner(run.clairvoyant_problem(run.robots[0].id), "exact").value
    assert exact == 17.0
    assert hindsight_value(run) == exact >= run.value


# ------------------------------------------------------------------------------------------ interlock
def test_shared_zones_are_the_widened_overlaps_of_every_pair_worked_by_hand():
    m = BODY_MARGIN_M
    assert m == 0.08
    touch = (4.0 + m) + m  # a stretch starting exactly two margins after 4.0 (in floating point too)
    assert touch - m == 4.0 + m
    stretches = [(0.0, 1.0), None, (0.9, 2.0), (2.1, 3.0), (3.15, 4.0), (touch, 5.0), (1.5, 1.6)]
    zones = shared_zones(stretches)
    assert [(z.robots, z.lo, z.hi) for z in zones] == [
        ((0, 2), pytest.approx(0.9 - m), pytest.approx(1.0 + m)),  # overlapping stretches
        ((2, 3), pytest.approx(2.1 - m), pytest.approx(2.0 + m)),  # 0.1 m apart: less than two margins
        ((2, 6), pytest.approx(1.5 - m), pytest.approx(1.6 + m)),  # one inside the other
        ((3, 4), pytest.approx(3.15 - m), pytest.approx(3.0 + m)),  # 0.15 m apart
    ]  # (4, 5): exactly two margins apart, lo == hi, is no zone
    assert shared_zones([(0.0, 1.0)]) == () and shared_zones([None, None]) == ()


def test_a_pick_uses_the_zones_of_its_robot_its_widened_sweep_meets():
    m = BODY_MARGIN_M
    zones = (Zone(robots=(0, 1), lo=1.0, hi=2.0), Zone(robots=(1, 2), lo=3.0, hi=4.0))
    assert zones_of_pick(zones, 1, (0.0, 5.0)) == frozenset({0, 1})
    assert zones_of_pick(zones, 0, (0.0, 5.0)) == frozenset({0})  # zone 1 is not robot 0's
    assert zones_of_pick(zones, 2, (0.0, 5.0)) == frozenset({1})
    assert zones_of_pick(zones, 3, (0.0, 5.0)) == frozenset()
    assert zones_of_pick(zones, 1, (2.0 + m + 0.01, 3.0 - m - 0.01)) == frozenset()  # between both zones
    assert zones_of_pick(zones, 1, (2.0 + m - 0.01, 2.5)) == frozenset({0})  # its margin reaches zone 0
    assert zones_of_pick(zones, 1, (2.5, 3.0 - m + 0.01)) == frozenset({1})  # its margin reaches zone 1
    assert zones_of_pick(zones, 1, (4.0 + m - 0.01, 9.0)) == frozenset({1})
    assert zones_of_pick(zones, 1, (-9.0, 1.0 - m + 0.01)) == frozenset({0})
    assert zones_of_pick(zones, 1, (1.4, 1.6)) == frozenset({0})  # inside the zone
    # widened edges that only touch a zone's (exactly, in floating point too) do not use it
    assert (2.0 + m) - m == 2.0 and (3.0 - m) + m == 3.0
    assert zones_of_pick(zones, 1, (2.0 + m, 3.0 - m)) == frozenset()
    assert type(zones_of_pick(zones, 1, (1.4, 1.6))) is frozenset


def test_a_hold_clashes_only_with_another_robots_hold_of_a_shared_zone_overlapping_in_time():
    holds = [
        Hold(robot=0, zones=frozenset({0}), t0=1.0, t1=3.0),
        Hold(robot=0, zones=frozenset({0, 1}), t0=5.0, t1=6.0),
        Hold(robot=2, zones=frozenset({1}), t0=2.0, t1=4.0),
    ]
    z0, z1 = frozenset({0}), frozenset({1})
    assert free_from(holds, 1, z0, 0.0, 0.5) is None  # before any hold
    assert free_from(holds, 1, z0, 0.0, 1.0) is None  # ends as the hold starts
    assert free_from(holds, 1, z0, 3.0, 4.0) is None  # starts as the hold ends
    assert free_from(holds, 1, z0, 0.0, 1.5) == 3.0
    assert free_from(holds, 1, z0, 2.9, 3.5) == 3.0
    assert free_from(holds, 0, z0, 0.0, 9.0) is None  # its own holds never clash
    assert free_from(holds, 1, frozenset({2}), 0.0, 9.0) is None  # another zone
    assert free_from(holds, 1, z1, 0.0, 9.0) == 6.0  # the latest end of every clash
    assert free_from(holds, 1, z0 | z1, 2.5, 3.5) == 4.0
    assert free_from(holds, 2, z0, 0.0, 9.0) == 6.0
    assert free_from([], 1, z0, 0.0, 9.0) is None


@pytest.fixture(scope="module")
def line2_problem(two_robot_runs):
    short, _ = two_robot_runs
    return short.clairvoyant_problem(short.robots[0].id)


def test_a_picks_poses_are_its_two_movej_sampled_end_to_end(line2_problem):
    p = line2_problem
    i = 0
    k = int(np.flatnonzero(p.valid[i])[len(np.flatnonzero(p.valid[i])) // 2])
    for source in range(len(p.q_sources)):
        q = pick_poses(p, source, i, k)
        assert q.shape == (16, 4)
        q_desc, q_lift = p.q_above_at(i, k - p.n_desc), p.q_above_at(i, k + p.n_grip + p.n_lift)
        q_bin = p.q_bins[int(p.cube_bin[i])]
        for j in range(8):
            assert q[j] == pytest.approx(p.q_sources[source] + j / 7 * (q_desc - p.q_sources[source]))
            assert q[8 + j] == pytest.approx(q_lift + j / 7 * (q_bin - q_lift))
        # the sweep: every link origin and the tool along both MoveJs, by the belt's own frame
        points = p.kin.arm_points(q).reshape(-1, 3)
        along = (points - p.scene.conveyor.start_xyz) @ p.scene.conveyor.direction
        lo, hi = pick_sweep(p, source, i, k)
        assert (lo, hi) == pytest.approx((along.min(), along.max())) and lo < hi
        assert type(lo) is float and type(hi) is float


def test_the_reach_poses_are_the_sources_then_every_tenth_feasible_pick_from_every_source(line2_problem):
    p = line2_problem
    S = len(p.q_sources)
    for every in (10, 3):
        poses = reach_poses(p, every)
        ks = [np.flatnonzero(p.valid[i])[::every] for i in range(p.n_cubes)]
        assert len(poses) == S + 16 * S * sum(len(x) for x in ks)
        assert np.array_equal(poses[:S], p.q_sources)
        assert np.array_equal(poses[S : S + 16], pick_poses(p, 0, 0, int(ks[0][0])))
        assert np.array_equal(poses[S + 16 : S + 32], pick_poses(p, 1, 0, int(ks[0][0])))
        last = p.n_cubes - 1
        assert np.array_equal(poses[-16:], pick_poses(p, S - 1, last, int(ks[last][-1])))
    assert np.array_equal(reach_poses(p), reach_poses(p, 10))  # every tenth by default
    points = p.kin.arm_points(reach_poses(p)).reshape(-1, 3)
    along = (points - p.scene.conveyor.start_xyz) @ p.scene.conveyor.direction
    assert reach_stretch(p, reach_poses(p)) == pytest.approx((along.min(), along.max()))
    assert reach_stretch(p, np.asarray(p.q_sources)) is None  # the sources alone: no feasible pick
    one_more = np.vstack([p.q_sources, p.q_sources[:1]])
    assert reach_stretch(p, one_more) is not None


# ------------------------------------------------------------------------------------------ cell folder
@pytest.fixture(scope="module")
def line2_programs(two_robot_runs):
    short, _ = two_robot_runs
    return short, line_programs(short)


def test_the_cell_folder_is_each_robots_program_and_the_manifest_as_written_out_here(line2_programs):
    run, programs = line2_programs
    texts = cell_folder_texts(run, programs)
    assert list(texts) == ["r1.json", "r2.json", "cell.json"]
    for rid, p in programs.items():
        assert texts[f"{rid}.json"] == dumps_program(p.to_dict()) + "\n"
    manifest = cell_manifest(run, programs, {"r1": "r1.json", "r2": "r2.json"})
    assert texts["cell.json"] == json.dumps(manifest, indent=2) + "\n"
    assert [r["program"] for r in json.loads(texts["cell.json"])["robots"]] == ["r1.json", "r2.json"]
    with zipfile.ZipFile(io.BytesIO(cell_folder_zip(run, programs))) as z:
        assert z.namelist() == ["r1.json", "r2.json", "cell.json"]  # the manifest last
        assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in z.infolist())
        assert {n: z.read(n).decode() for n in z.namelist()} == texts


def _turned(programs, q0: float, q1: float, z: float):
    """r2's program with its shoulder, elbow and quill held at (q0, q1, z) for the whole run."""
    q = programs["r2"].q.copy()
    q[:, 0], q[:, 1], q[:, 2] = q0, q1, z
    return {**programs, "r2": replace(programs["r2"], q=q)}


# r2's shoulder turned towards r1 and its elbow bent: r1's forearm meets r2's quill, or the two forearms meet
TURNED = [(3.464, -0.6, 0.02), (3.4, -0.6, 0.02), (3.3, -0.9, 0.02), (3.4, -0.3, 0.02)]
BREACH = (
    r"collision: r1 and r2 come (-?\d+\.\d) mm apart at t=(\d+\.\d+) s \((\S+) of r1, (\S+) of r2; min 10 mm\)"
)


@pytest.mark.parametrize("pose", TURNED)
def test_an_arm_turned_into_the_other_robot_is_refused_as_the_verifier_finds_it(line2_programs, pose):
    """The line's own check says the pair, the distance, the time and each robot's shape as the independent
    verifier (app.verify.cell, its own code) finds them."""
    run, programs = line2_programs
    turned = _turned(programs, *pose)
    lines = collisions(run, turned)
    assert len(lines) == 1
    ours = re.fullmatch(BREACH, lines[0])
    assert ours and re.search(r"t=\d+\.\d{3} s", lines[0]), lines[0]
    (theirs,) = check_cell_programs(run.scene.data, {rid: p.to_dict() for rid, p in turned.items()})
    found = re.fullmatch(BREACH, theirs)
    assert found, theirs
    assert float(ours[1]) < -10 and ours[1] == found[1]  # well inside each other: the same depth to 0.1 mm
    assert float(ours[2]) == pytest.approx(float(found[2]), abs=0.006) and float(ours[2]) > 1.0
    assert (ours[3], ours[4]) == (found[3], found[4])


def test_a_refused_cell_names_the_first_failure_and_keeps_them_all(line2_programs):
    run, programs = line2_programs
    turned = _turned(programs, *TURNED[0])
    lines = collisions(run, turned)
    assert re.fullmatch(BREACH, lines[0]).groups()[2:] == ("link2:box0", "quill:cylinder0")  # each robot's shape
    with pytest.raises(CellCheckFailed) as caught:
        cell_folder_texts(run, turned)
    assert caught.value.failures == lines
    assert str(caught.value) == f"the robots' programs fail the cell check: {lines[0]}"
    with pytest.raises(CellCheckFailed):
        cell_folder_zip(run, turned)
    assert collisions(run, {"r2": turned["r2"]}) == []  # a robot alone has no pair
    # a robot of the scene without a program, upstream of both, changes nothing
    r0 = replace(run.scene.robots[0], id="r0", base_xyz=np.asarray(run.scene.robots[0].base_xyz) - [2.0, 0.0, 0.0])
    with_r0 = replace(run, scene=replace(run.scene, robots=(r0, *run.scene.robots)))
    assert collisions(with_r0, turned) == lines


# ------------------------------------------------------------------------------------------ layout
def _scene_data(name: str) -> dict:
    return json.loads((SCENES_DIR / name).read_text())


REFUSALS = [
    ({"speed": 2.0}, "speed: must be from 0.005 to 1 m/s, got 2"),
    ({"speed": math.nan}, "speed: must be a finite number, got nan"),
    ({"rate_per_s": 11}, "rate_per_s: must be from 0.05 to 10 cubes/s, got 11"),
    ({"camera_at_m": 2.0}, "camera_at_m: must be from 0 to 1.9 m (the belt's length), got 2"),
    ({"models": "arm4"}, 'models: must be a list of robot names, got "arm4"'),
    ({"models": ["scara4"] * 5}, "models: a line has 1 to 4 robots, got 5"),
    ({"models": ["scara4", "delta9"]}, 'models[1]: unknown robot "delta9" (known: arm4, gantry4, scara4)'),
    ({"mix": ["plastic"]}, "mix: must map materials to shares, got an array of 1 items"),
    ({"mix": {}}, "mix: must map materials to shares, got an empty object"),
    ({"mix": {"glass": 1}}, 'mix: unknown material "glass" (known: plastic, wood, metal)'),
    ({"mix": {"plastic": True}}, "mix.plastic: must be a finite number, got true"),
    ({"mix": {"plastic": math.nan}}, "mix.plastic: must be a finite number, got nan"),
    ({"mix": {"plastic": -1}}, "mix.plastic: a share must be 0 or more, got -1"),
    ({"mix": {"plastic": 0}}, "mix: at least one share must be more than 0"),
    ({"models": ["scara4", "arm4"]}, "models: the arm4 reaches no part of the belt at 0.25 m/s (a slower belt, or "
     "another robot)"),
]  # fmt: skip


@pytest.mark.parametrize(("kwargs", "message"), REFUSALS, ids=[m.split(":")[0] for _, m in REFUSALS])
def test_each_refusal_of_a_layout_is_said_in_these_words(kwargs, message):
    with pytest.raises(SceneError) as caught:
        line_layout(_scene_data("line-2.json"), **kwargs)
    assert str(caught.value) == message


def test_a_base_without_a_feed_or_a_broken_base_or_result_is_refused_by_name():
    cell = _scene_data("scara.json")  # a batch cell: no feed
    for kwargs, message in [
        ({"rate_per_s": 1.0}, "rate_per_s: the base scene has no feed to change"),
        ({"mix": {"plastic": 1}}, "mix: the base scene has no feed to change"),
        ({"rate_per_s": 1.0, "mix": {"plastic": 1}}, "rate_per_s: the base scene has no feed to change"),
    ]:
        with pytest.raises(SceneError) as caught:
            line_layout(cell, **kwargs)
        assert str(caught.value) == message
    with pytest.raises(SceneError) as caught:
        line_layout([1, 2])  # type: ignore[arg-type]
    assert str(caught.value) == "base: must be a scene's data (a mapping), got an array of 2 items"
    broken = _scene_data("line-2.json")
    broken["conveyor"]["width"] = -1
    with pytest.raises(SceneError) as caught:
        line_layout(broken)
    assert str(caught.value) == "base: conveyor.width: must be at least 0.005, got -1"
    with pytest.raises(SceneError) as caught:
        line_layout(_scene_data("line.json"), rate_per_s=5.0)  # more than line.json's slow belt carries
    assert str(caught.value) == (
        "layout: feed.rate_per_s: 5 cubes/s cannot enter a 0.03 m/s belt one after another (at most 1.43 cubes/s "
        "of 0.02 m with 1 mm between them)"
    )


def test_equal_thirds_round_to_nine_digits_and_the_first_largest_share_takes_the_rest():
    out = line_layout(_scene_data("line-2.json"), mix={"plastic": 1, "wood": 1, "metal": 1})
    assert out["feed"]["mix"] == {"plastic": 0.333333334, "wood": 0.333333333, "metal": 0.333333333}
    out = line_layout(_scene_data("line-2.json"), mix={"plastic": 1, "wood": 2, "metal": 2})
    assert out["feed"]["mix"] == {"plastic": 0.2, "wood": 0.4, "metal": 0.4}


def test_the_name_and_description_list_every_change_robots_first():
    base = _scene_data("line-2.json")
    out = line_layout(
        base, speed=0.2, rate_per_s=2.0, mix={"plastic": 2, "wood": 1, "metal": 1}, camera_at_m=0.3,
        models=["scara4", "scara4", "scara4"],
    )  # fmt: skip
    said = (
        "3 robots: scara4, scara4, scara4; belt 0.2 m/s; 2 cubes/s; mix plastic 50%, wood 25%, metal 25%; "
        "camera at 0.3 m"
    )
    assert out["name"] == f"line-2 ({said})"
    assert out["description"] == f"{base['description']} Laid out from controls: {said}."
    del base["description"]
    one = line_layout(base, models=["scara4"])
    assert one["name"] == "line-2 (1 robot: scara4)"
    assert one["description"] == "Laid out from controls: 1 robot: scara4."


def test_values_equal_to_the_bases_change_neither_the_name_nor_the_description():
    base = _scene_data("line-2.json")
    out = line_layout(base, speed=0.25, rate_per_s=3.0, mix={"plastic": 5, "wood": 3, "metal": 2}, camera_at_m=0.1)
    assert (out["name"], out["description"]) == (base["name"], base["description"])
    assert out == base


def test_the_camera_moves_keeping_its_errors_and_a_line_without_a_camera_gets_one():
    vision = _scene_data("line-vision.json")
    out = line_layout(vision, camera_at_m=0.5)
    assert out["camera"] == {**vision["camera"], "at_m": 0.5}
    bare = _scene_data("line-2.json")
    del bare["camera"]
    out = line_layout(bare, camera_at_m=0.5)
    assert out["camera"] == {"at_m": 0.5} and out["name"] == "line-2 (camera at 0.5 m)"


def test_a_laid_out_line_has_its_places_to_the_micrometre_and_at_most_four_robots():
    out = line_layout(_scene_data("line.json"), models=["scara4", "gantry4", "arm4", "arm4"], speed=0.1)
    assert [r["id"] for r in out["robots"]] == ["r1", "r2", "r3", "r4"]
    assert out["format"] == "sortcell.scene/2" and "robot" not in out and "bins" not in out
    for r in out["robots"]:
        for x in [*r["base_xyz"], *(v for b in r["bins"] for v in b["center_xyz"])]:
            assert x == round(x, 6), (r["id"], x)
        assert r["base_yaw"] == round(r["base_yaw"], 9)
    assert out["conveyor"]["length"] == round(out["conveyor"]["length"], 6) > 1.0


PLACEMENTS = [
    ("line-2.json", ["gantry4", "scara4"]),  # r2's own place is too close after the gantry: it moves on
    ("line-3.json", ["arm4", "scara4", "gantry4"]),  # r2 keeps its place after a moved r1; r3 then moves on
    ("line-3.json", ["scara4", "gantry4", "gantry4"]),  # r1 kept, the gantries follow
]


@pytest.mark.parametrize(("name", "models"), PLACEMENTS)
def test_robots_keep_their_bases_places_by_the_rule_and_the_others_start_a_gap_after_the_one_before(name, models):
    """The placement rule of app.line.layout's docstring, checked on each robot's footprint."""
    base = _scene_data(name)
    out = line_layout(base, models=models, speed=0.1)
    placed = [footprint(r, out) for r in out["robots"]]
    all_kept, prev_hi = True, None
    for k, r in enumerate(out["robots"]):
        own = base["robots"][k] if k < len(base["robots"]) else None
        keep = own is not None and own["model"] == r["model"]
        if keep and not all_kept:
            keep = footprint(own, out)[0] >= prev_hi + 0.05
        assert (own is not None and r["base_xyz"] == own["base_xyz"] and r["bins"] == own["bins"]) == keep, k
        if not keep:
            all_kept = False
            if prev_hi is not None:
                assert placed[k][0] == pytest.approx(prev_hi + 0.05, abs=1e-5), k
        prev_hi = placed[k][1]
    assert out["conveyor"]["length"] == pytest.approx(max(base["conveyor"]["length"], prev_hi + 0.3), abs=1e-6)


def _turned_90(data: dict) -> dict:
    """A scene's data turned a quarter turn about the world's z axis (x, y) -> (-y, x)."""

    def turn(p):
        return [-p[1], p[0], p[2]]

    out = json.loads(json.dumps(data))
    out["conveyor"]["start_xyz"], out["conveyor"]["direction"] = (
        turn(data["conveyor"]["start_xyz"]),
        [0.0, 1.0, 0.0],
    )
    for r in out.get("robots", [out.get("robot")]):
        r["base_xyz"], r["base_yaw"] = turn(r["base_xyz"]), r["base_yaw"] + math.pi / 2
    for r in out.get("robots", [{"bins": out.get("bins")}]):
        for b in r["bins"]:
            b["center_xyz"] = turn(b["center_xyz"])
    return out


def test_a_line_laid_out_on_a_turned_belt_is_the_same_line_turned():
    """A second computation: the layout on line.json's belt turned to run along +y is the layout on the belt
    along +x, turned (bases, yaws, bins, the belt's length)."""
    plain = line_layout(_scene_data("line.json"), models=["scara4", "gantry4"], speed=0.1)
    turned = line_layout(_turned_90(_scene_data("line.json")), models=["scara4", "gantry4"], speed=0.1)
    assert turned["conveyor"]["length"] == pytest.approx(plain["conveyor"]["length"], abs=1e-6)
    for a, b in zip(plain["robots"], turned["robots"], strict=True):
        x, y, z = a["base_xyz"]
        assert b["base_xyz"] == pytest.approx([-y, x, z], abs=1e-6)
        yaw = a["base_yaw"] + math.pi / 2
        assert b["base_yaw"] == pytest.approx(math.atan2(math.sin(yaw), math.cos(yaw)), abs=1e-8)
        assert b["base_yaw"] == round(b["base_yaw"], 9) and abs(b["base_yaw"]) > 0.1
        for ba, bb in zip(a["bins"], b["bins"], strict=True):
            x, y, z = ba["center_xyz"]
            assert bb["center_xyz"] == pytest.approx([-y, x, z], abs=1e-6)
        assert footprint(b, turned) == pytest.approx(footprint(a, plain), abs=1e-6)


def test_a_footprint_computed_afresh_is_the_same_whatever_the_feeds_seed():
    """Footprints are cached by their geometry, the feed included: a seed no other call used (one from this
    process's id) computes each afresh (the probe picks, the arm's sweep and the body's shapes), and the
    seed, which draws no probe, moves no part of it."""
    data = line_layout(_scene_data("line.json"), models=["scara4", "gantry4", "arm4"], speed=0.1)
    fresh = json.loads(json.dumps(data))
    fresh["feed"]["seed"] = 1000 + os.getpid()
    for r in data["robots"]:
        lo, hi = footprint(r, fresh)
        assert (lo, hi) == pytest.approx(footprint(r, data), abs=1e-9) and lo < r["base_xyz"][0] + 0.45 < hi


def test_a_belts_direction_counts_by_its_heading_not_its_length():
    plain = line_layout(_scene_data("line.json"), models=["scara4", "gantry4"], speed=0.1)
    longer = _scene_data("line.json")
    longer["conveyor"]["direction"] = [2.0, 0.0, 0.0]
    out = line_layout(longer, models=["scara4", "gantry4"], speed=0.1)
    assert out["robots"] == plain["robots"] and out["conveyor"]["length"] == plain["conveyor"]["length"]
