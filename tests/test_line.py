"""The line: deterministic runs, every cube an outcome, hindsight as an upper bound, programs that verify."""

import copy
import json

import numpy as np
import pytest

from app.errors import SceneError
from app.line.engine import line_program, run_line
from app.line.hindsight import hindsight_value
from app.paths import SCENES_DIR
from app.verify.program import verify_program
from app.world.scene_file import scene_from_dict
from tests.support.tiers import slow_except

LINE = json.loads((SCENES_DIR / "line.json").read_text())


def _scene(feed=None, **top):
    data = copy.deepcopy(LINE)
    data["feed"].update(feed or {})
    for key, value in top.items():
        data[key] = value
    return scene_from_dict(data, source="line-test.json")


def _facts(run):
    return ([(c.id, c.outcome, c.t_grip, c.t_release, c.t_busy_s) for c in run.cubes], run.order, run.sim_s)


@pytest.mark.parametrize("planner", slow_except(["spt", "ga"], ["ga"]))
def test_the_same_seed_gives_the_same_run(planner):
    sc = _scene()
    a, b = run_line(sc, planner=planner, seed=3, count=15), run_line(sc, planner=planner, seed=3, count=15)
    assert _facts(a) == _facts(b)
    assert _facts(run_line(sc, planner=planner, seed=4, count=15)) != _facts(a)


def test_every_fed_cube_gets_one_outcome_and_nothing_is_picked_before_the_camera_sees_it():
    run = run_line(_scene(), planner="greedy", seed=2, count=30)
    assert [c.id for c in run.cubes] == [f"f{n}" for n in range(1, 31)]
    assert {c.outcome for c in run.cubes} <= {"sorted", "lost"}
    by_id = {c.id: c for c in run.cubes}
    assert [c.id for c in run.cubes if c.outcome == "sorted"] == sorted(run.order, key=lambda i: int(i[1:]))
    for cid in run.order:
        c = by_id[cid]
        assert c.robot == "r1" and c.t_grip is not None and c.t_release is not None
        # the descent (1 s for arm4) starts after the camera saw the cube 0.1 m / 0.03 m/s after it arrived
        assert c.t_detect == pytest.approx(c.t_arrive + 0.1 / 0.03, abs=1e-9)
        assert c.t_grip - 1.0 >= c.t_detect - 1e-9
    grips = [by_id[cid].t_grip for cid in run.order]
    assert grips == sorted(grips)
    assert sum(c.t_busy_s for c in run.cubes) <= run.sim_s
    assert run.sim_s >= max(c.t_outcome for c in run.cubes)
    assert len(run.replan_ms) >= len(run.order) and all(ms >= 0 for ms in run.replan_ms)


@pytest.mark.parametrize(
    "planner",
    slow_except(["sequential", "greedy", "spt", "ga-paper", "ga", "exact"], ["sequential", "exact"]),
)
def test_no_online_run_beats_the_hindsight_optimum(planner):
    sc = _scene()
    for seed in (1, 2):
        run = run_line(sc, planner=planner, seed=seed, count=20)
        assert 0 < run.value <= hindsight_value(run) + 1e-9, (planner, seed)


def test_the_runs_program_replays_the_run_verifies_and_totals_its_value():
    run = run_line(_scene(), planner="ga", seed=5, count=25)
    data = line_program(run).to_dict()
    assert verify_program(data) == []
    assert data["summary"]["total_value"] == run.value
    assert data["summary"]["picked"] == list(run.order)
    grips = [e["t"] for e in data["events"] if e["type"] == "grip"]
    by_id = {c.id: c for c in run.cubes}
    assert grips == pytest.approx([by_id[cid].t_grip for cid in run.order], abs=1e-9)
    assert data["scene"]["format"] == "sortcell.scene/2" and "feed" not in data["scene"]
    assert len(data["scene"]["cubes"]) == 25
    # busy time of a pick: its instructions' durations, waiting at a pose left out
    for cid in run.order:
        busy = sum(i["duration"] for i in data["instructions"] if i.get("cube") == cid and i["type"] != "Wait")
        assert by_id[cid].t_busy_s == pytest.approx(busy, abs=1e-9)
    assert all(c.t_busy_s == 0 for c in run.cubes if c.outcome == "lost")
    dt = np.diff(data["trajectory"]["t"])
    assert np.allclose(dt, 0.02)


def test_a_feed_of_rate_zero_ends_cleanly():
    run = run_line(_scene({"rate_per_s": 0}), planner="ga", seed=1, duration_s=120)
    assert run.cubes == () and run.order == () and run.value == 0 and run.sim_s == 0
    assert hindsight_value(run) == 0
    assert verify_program(line_program(run).to_dict()) == []


def test_a_stream_nobody_can_reach_ends_with_every_cube_lost():
    conveyor = copy.deepcopy(LINE["conveyor"])
    conveyor["start_xyz"] = [-0.45, 0.7, 0.02]  # the belt now runs 0.7 m from the arm's base
    run = run_line(_scene(conveyor=conveyor, camera={"at_m": 0.1}), planner="exact", seed=1, count=5)
    assert [c.outcome for c in run.cubes] == ["lost"] * 5 and run.order == ()
    assert hindsight_value(run) == 0
    assert verify_program(line_program(run).to_dict()) == []


@pytest.mark.slow
def test_memory_stays_flat_over_thousands_of_cubes():
    """Tables are held only for the cubes on the belt between the camera and the end of reach; the IK
    cache holds one entry per path (here 0-2 mm across, 25 mm cubes: three paths)."""
    sc = _scene({"rate_per_s": 1.0, "lateral_m": [0.0, 0.002], "size_m": [0.025, 0.025]})
    run = run_line(sc, planner="spt", seed=1, count=3000)
    assert len(run.cubes) == 3000
    assert run.peak_rows <= 40  # a 0.9 m stretch of belt holds at most 0.9 / 0.026 = 34 cubes
    assert run.paths_cached <= 3
    assert sum(c.outcome == "sorted" for c in run.cubes) > 300


def test_a_camera_downstream_of_everything_the_arm_can_reach_is_refused_in_one_line():
    with pytest.raises(SceneError) as err:
        run_line(_scene(camera={"at_m": 0.95}), planner="spt", count=5)
    assert "\n" not in str(err.value) and "camera.at_m" in str(err.value) and "downstream" in str(err.value)


def test_a_camera_past_the_belts_end_is_refused_naming_the_field():
    with pytest.raises(SceneError, match=r"line-test.json: camera.at_m: 1.2 m is past the belt's end"):
        _scene(camera={"at_m": 1.2})


@pytest.mark.parametrize(
    ("kwargs", "what"),
    [
        (dict(duration_s=0), "duration"),
        (dict(duration_s=1e9), "duration"),
        (dict(count=0), "count"),
        (dict(count=10**9), "count"),
        ({}, "duration or a count"),
        (dict(count=5, seed=-3), "seed"),
    ],
)
def test_a_run_of_no_or_absurd_length_is_refused_in_one_line(kwargs, what):
    with pytest.raises(SceneError) as err:
        run_line(_scene(), planner="spt", **kwargs)
    assert what in str(err.value) and "\n" not in str(err.value)


def test_a_batch_of_a_feed_only_scene_is_refused_in_one_line():
    from app.planning.problem import Problem

    with pytest.raises(SceneError, match=r"line-test.json: cubes: the scene has no fixed cubes to plan"):
        Problem(_scene())


@pytest.mark.slow
def test_the_scara_line_runs_verifies_and_stays_within_its_hindsight():
    from app.world.scene_file import load_scene

    run = run_line(load_scene(SCENES_DIR / "line-scara.json"), planner="ga", seed=2, count=25)
    assert 0 < run.value <= hindsight_value(run) + 1e-9
    data = line_program(run).to_dict()
    assert verify_program(data) == [] and data["summary"]["total_value"] == run.value


def test_a_feed_whose_cubes_wait_over_a_km_upstream_runs_and_its_scene_reads_back():
    """The run's scene places each fed cube speed x arrival time upstream of the belt start: at 10 m/s a
    150 s feed puts them up to 1.5 km upstream, past the 1 km that bounds the scene's other coordinates."""
    conveyor = copy.deepcopy(LINE["conveyor"])
    conveyor["speed"] = 10.0  # too fast to track: every cube is lost, so the run is quick
    run = run_line(_scene({"rate_per_s": 0.2}, conveyor=conveyor), planner="greedy", seed=1, duration_s=150)
    start_x, v = conveyor["start_xyz"][0], conveyor["speed"]
    xs = [c["xyz"][0] for c in run.scene.data["cubes"]]
    assert min(xs) < -1000  # the case: a cube waits more than a kilometre upstream
    by_id = {c.id: c for c in run.cubes}
    for c in run.scene.data["cubes"]:  # the motion law p(t) = xyz + v t d, worked by hand along +x
        assert c["xyz"][0] == pytest.approx(start_x - v * by_id[c["id"]].t_arrive, abs=1e-9)
    again = scene_from_dict(json.loads(json.dumps(run.scene.data)), source="run scene")
    assert [c.id for c in again.cubes] == [c["id"] for c in run.scene.data["cubes"]]


def test_the_report_lists_cubes_in_order_of_arrival_with_fixed_cubes_upstream():
    """A fixed cube 2 m upstream of the belt start arrives after the feed's first cubes (0.03 m/s: at
    66.7 s); the run lists every cube by its arrival, ties (cubes already on the belt) by position."""
    start = LINE["conveyor"]["start_xyz"]
    fixed = [
        {"id": "late", "material": "metal", "size": 0.025, "xyz": [start[0] - 2.0, start[1], start[2] + 0.0125]},
        {"id": "near", "material": "wood", "size": 0.025, "xyz": [start[0] + 0.05, start[1], start[2] + 0.0125]},
        {"id": "far", "material": "wood", "size": 0.025, "xyz": [start[0] + 0.15, start[1], start[2] + 0.0125]},
    ]
    run = run_line(_scene(cubes=fixed), planner="greedy", seed=1, duration_s=120)
    arrivals = [c.t_arrive for c in run.cubes]
    assert arrivals == sorted(arrivals)
    ids = [c.id for c in run.cubes]
    assert ids[:2] == ["far", "near"]  # on the belt at t = 0: the most downstream first
    assert ids.index("late") > ids.index("f1")
    assert next(c for c in run.cubes if c.id == "late").t_arrive == pytest.approx(2.0 / 0.03)


def test_the_program_length_the_line_refuses_past_is_the_program_formats_own():
    from app.line.engine import LINE_TRAJECTORY_DT, PROGRAM_MAX_SAMPLES
    from app.paths import SCHEMAS_DIR

    trajectory = json.loads((SCHEMAS_DIR / "program.schema.json").read_text())["properties"]["trajectory"]
    assert trajectory["properties"]["t"]["maxItems"] == PROGRAM_MAX_SAMPLES
    assert trajectory["properties"]["t"]["items"]["maximum"] >= (PROGRAM_MAX_SAMPLES - 1) * LINE_TRAJECTORY_DT
