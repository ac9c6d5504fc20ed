"""The planner page's logic without a browser: control validation, playback poses, scoreboard, sessions."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from app.errors import SceneError
from app.planning import PLANNER_NAMES, run_planner
from app.ui.controls import (
    InputError,
    PlanSettings,
    SceneSettings,
    parse_float,
    parse_int,
    parse_plan_settings,
    parse_scene_settings,
    scene_files,
    scene_label,
)
from app.ui.listing import current_instruction, listing_markdown
from app.ui.playback import BELT, CARRIED, FALLING, GONE, IN_BIN
from app.ui.scoreboard import compare_markdown, optimality_gap, scoreboard_markdown, tally_at
from app.ui.session import (
    Outcome,
    Session,
    compare_all,
    load_cell,
    plan_outcome,
    program_json_bytes,
    trajectory_csv_bytes,
)

PAPER = SceneSettings(scene="paper.json", scene_seed=1, n_cubes=9, robot="arm4", speed=0.03)
GA = PlanSettings(planner="ga", seed=0, population=24, generations=60, mutation_rate=0.4, crossover_rate=0.9)
GOOD_PLAN = dict(planner="ga", seed=0, population=24, generations=60, mutation_rate=0.4, crossover_rate=0.9)
GOOD_SCENE = dict(scene="paper.json", scene_seed=1, n_cubes=9, robot="arm4", speed=0.03)


@pytest.fixture(scope="module")
def outcome() -> Outcome:
    return plan_outcome(load_cell(PAPER, scene_files()), GA)


def scene_settings(**changes: object) -> SceneSettings:
    return parse_scene_settings(**{**GOOD_SCENE, **changes}, scenes=list(scene_files()), robots=["arm4", "scara4"])


# ------------------------------------------------------------------------------------------ controls
@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("population", 0, "Population must be a whole number from 2 to 5000 (got 0)"),
        ("population", 2.5, "Population must be a whole number"),
        ("generations", -3, "Generations must be a whole number from 1 to"),
        ("mutation_rate", 1.5, "Mutation rate must be a number from 0 to 1 (got 1.5)"),
        ("crossover_rate", float("nan"), "Crossover rate must be a number from 0 to 1"),
        ("seed", "abc", "Planner seed must be a whole number from 0 to 2147483647 (got 'abc')"),
        ("planner", "simulated-annealing", "Planner must be one of sequential, greedy"),
    ],
)
def test_bad_planner_values_are_refused_with_a_message_naming_the_control(field, value, words):
    with pytest.raises(InputError) as err:
        parse_plan_settings(**{**GOOD_PLAN, field: value})
    assert words in str(err.value)


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("speed", -1, "Belt speed must be a number from 0.001 to 0.5 m/s (got -1)"),
        ("speed", 0, "Belt speed must be a number"),
        ("speed", "fast", "Belt speed must be a number"),
        ("scene_seed", "seed", "Scene seed must be a whole number"),
        ("n_cubes", 0, "Cubes must be a whole number from 1 to 60 (got 0)"),
        ("robot", "ur5", "Robot must be one of arm4, scara4"),
        ("scene", "missing.json", "Scene must be one of"),
    ],
)
def test_bad_scene_values_are_refused_with_a_message_naming_the_control(field, value, words):
    with pytest.raises(InputError) as err:
        scene_settings(**{field: value})
    assert words in str(err.value)


def test_good_values_parse_from_numbers_and_text():
    assert parse_int("n", "7", 0, 10) == 7
    assert parse_int("n", 7.0, 0, 10) == 7
    assert parse_float("x", " 0.25 ", 0, 1) == 0.25
    assert scene_settings(speed="0.05").speed == 0.05
    with pytest.raises(InputError):
        parse_int("n", True, 0, 10)


def test_ga_parameters_are_ignored_for_planners_that_are_not_gas():
    plan = parse_plan_settings(**{**GOOD_PLAN, "planner": "greedy", "population": 0})
    assert plan.population is None and plan.ga_kwargs() == {}
    assert parse_plan_settings(**GOOD_PLAN).ga_kwargs()["population"] == 24


def test_scene_choices_are_the_files_in_scenes_plus_an_outside_start_scene(tmp_path: Path):
    files = scene_files()
    assert "paper.json" in files
    outside = tmp_path / "mine.json"
    with_outside = scene_files(outside)
    assert scene_label(outside, with_outside) == str(outside)
    assert scene_label(files["paper.json"], scene_files(files["paper.json"])) == "paper.json"


# ------------------------------------------------------------------------------------------ playback
def test_cubes_ride_the_belt_until_they_are_gripped(outcome: Outcome):
    pb, scene = outcome.playback, outcome.cell.scene
    first = outcome.result.decoded.picks[0]
    t = first.t_contact - 0.3
    poses = pb.cube_poses(t)
    for i in range(len(scene.cubes)):
        assert poses.state[i] == BELT
        np.testing.assert_allclose(poses.p_world[i], scene.p_world_cube(i, t), atol=1e-12)


def test_a_gripped_cube_hangs_under_the_tool_until_release(outcome: Outcome):
    pb, problem = outcome.playback, outcome.cell.problem
    for pk in outcome.result.decoded.picks:
        size = problem.scene.cubes[pk.cube].size
        for t in np.linspace(pk.t_contact, pk.t_release - 1e-3, 17):
            poses = pb.cube_poses(float(t))
            assert poses.state[pk.cube] == CARRIED
            p_tool = problem.kin.fk(pb.q_at(float(t)))[:3, 3]
            expected = p_tool - np.array([0.0, 0.0, size / 2])
            assert np.linalg.norm(poses.p_world[pk.cube] - expected) < 2e-3


def test_a_released_cube_falls_into_its_bin_and_stays_there(outcome: Outcome):
    pb, scene = outcome.playback, outcome.cell.scene
    for pk in outcome.result.decoded.picks:
        cube = scene.cubes[pk.cube]
        bn = scene.bins[scene.bin_index(cube.material)]
        states = set()
        for t in np.linspace(pk.t_release, pb.t_end, 40):
            poses = pb.cube_poses(float(t))
            states.add(poses.state[pk.cube])
            p = poses.p_world[pk.cube]
            assert np.all(np.abs(p[:2] - bn.center_xyz[:2]) <= bn.size_xyz[:2] / 2 - cube.size / 2 + 1e-9)
        assert states <= {FALLING, IN_BIN} and IN_BIN in states
        rest = pb.cube_poses(pb.t_end).p_world[pk.cube]
        bottom = bn.center_xyz[2] - bn.size_xyz[2] / 2
        assert bottom < rest[2] - cube.size / 2 + 1e-9 < bottom + bn.size_xyz[2]


def test_cubes_in_one_bin_rest_in_different_slots(outcome: Outcome):
    pb = outcome.playback
    rest = pb.cube_poses(pb.t_end)
    picked = [pk.cube for pk in outcome.result.decoded.picks]
    centres = rest.p_world[picked]
    gaps = np.linalg.norm(centres[:, None] - centres[None], axis=2) + np.eye(len(picked))
    assert gaps.min() >= 0.02


def test_unpicked_cubes_ride_off_the_end_of_the_belt(outcome: Outcome):
    pb, scene = outcome.playback, outcome.cell.scene
    picked = set(outcome.result.order)
    unpicked = [i for i in range(len(scene.cubes)) if i not in picked]
    assert unpicked
    for i in unpicked:
        leave = scene.leave_time(i)
        assert pb.cube_poses(leave - 0.05).state[i] == BELT
        assert pb.cube_poses(leave + 0.05).state[i] == GONE
        assert not pb.cube_poses(leave + 0.05).visible[i]
    assert pb.t_end > max(scene.leave_time(i) for i in unpicked)


def test_the_arm_follows_the_sampled_trajectory(outcome: Outcome):
    pb, sim = outcome.playback, outcome.sim
    np.testing.assert_allclose(pb.q_at(0.0), sim.q[0])
    np.testing.assert_allclose(pb.q_at(1.0), sim.q[100], atol=1e-9)
    np.testing.assert_allclose(pb.q_at(1.005), (sim.q[100] + sim.q[101]) / 2, atol=1e-9)
    np.testing.assert_allclose(pb.q_at(1e6), sim.q[-1])


def test_before_any_plan_the_cell_plays_the_belt_alone():
    cell = load_cell(PAPER, scene_files())
    poses = cell.playback.cube_poses(5.0)
    assert set(poses.state) == {BELT}
    assert cell.playback.t_end > max(cell.scene.leave_time(i) for i in range(len(cell.scene.cubes)))
    assert set(cell.playback.cube_poses(cell.playback.t_end).state) == {GONE}


# ---------------------------------------------------------------------------------------- scoreboard
def test_scoreboard_counts_only_cubes_released_by_time_t(outcome: Outcome):
    scene, result = outcome.cell.scene, outcome.result
    picks = result.decoded.picks
    before = tally_at(scene, result, picks[0].t_release - 0.01)
    assert before.total == 0 and before.picks_done == 0 and before.picks_total == len(picks)
    after = tally_at(scene, result, picks[0].t_release)
    first = scene.cubes[picks[0].cube]
    assert after.picks_done == 1 and after.total == scene.value_of(first)
    assert after.per_material[first.material] == scene.value_of(first)
    end = tally_at(scene, result, outcome.playback.t_end)
    assert end.total == result.value == end.final_value
    assert sum(end.per_material.values()) == end.total


def test_scoreboard_shows_planned_value_beside_sequential_and_exact(outcome: Outcome):
    md = scoreboard_markdown(
        outcome.cell.scene, outcome.result, outcome.sequential, outcome.exact, outcome.playback.t_end
    )
    assert f"**Planned value: {outcome.result.value:g}**" in md
    assert f"exact optimum {outcome.exact.value:g}" in md
    assert "sequential" in md and "| picks |" in md and "cycle time" in md
    assert outcome.sequential.value == run_planner(outcome.cell.problem, "sequential").value
    assert optimality_gap(8, 10) == pytest.approx(20.0)


def test_compare_table_lists_every_planner_with_exact_at_ratio_one(outcome: Outcome):
    rows = compare_all(outcome.cell, GA)
    assert [r.planner for r in rows] == list(PLANNER_NAMES)
    by_name = {r.planner: r for r in rows}
    assert by_name["exact"].ratio == 1.0
    assert all(r.ratio is not None and 0 <= r.ratio <= 1 + 1e-12 for r in rows)
    md = compare_markdown(rows)
    for name in PLANNER_NAMES:
        assert f"| {name} |" in md


def test_instruction_list_marks_the_running_instruction(outcome: Outcome):
    program = outcome.program
    assert current_instruction(program, -1.0) == -1
    k = current_instruction(program, 3.0)
    assert program.instructions[k].t <= 3.0 < program.instructions[k + 1].t
    md = listing_markdown(program, 3.0)
    assert md.count("▶") == 1 and md.count("\n") == len(program.instructions) + 1


def test_downloads_are_the_program_and_trajectory_files(outcome: Outcome, tmp_path: Path):
    from app.verify import verify_file

    path = tmp_path / "p.json"
    path.write_bytes(program_json_bytes(outcome.program))
    assert json.loads(path.read_text())["summary"]["total_value"] == outcome.result.value
    assert verify_file(path) == (0, [])
    csv = trajectory_csv_bytes(outcome.program).decode().splitlines()
    assert csv[0] == "t,base_yaw,shoulder,elbow,wrist_pitch"
    assert len(csv) == len(outcome.sim.t) + 1


# ------------------------------------------------------------------------------------------- session
class Recorder:
    """A SessionListener that records calls, with the thread each came from."""

    def __init__(self, *, fail: bool = False) -> None:
        self.calls: list[tuple[str, tuple, str]] = []
        self.fail = fail
        self.outcome = threading.Event()

    def _note(self, name: str, *args: object) -> None:
        self.calls.append((name, args, threading.current_thread().name))
        if self.fail:
            raise RuntimeError("the page is gone")

    def show_status(self, text, fraction):
        self._note("show_status", text, fraction)

    def show_error(self, text):
        self._note("show_error", text)

    def show_busy(self, busy):
        self._note("show_busy", busy)

    def show_cell(self, cell):
        self._note("show_cell", cell)

    def show_outcome(self, outcome):
        self.outcome.set()
        self._note("show_outcome", outcome)

    def show_compare(self, rows, cell, plan):
        self._note("show_compare", rows, cell, plan)

    def names(self) -> list[str]:
        return [c[0] for c in self.calls]


def test_planning_runs_in_the_sessions_worker_with_progress():
    rec = Recorder()
    session = Session(files=scene_files(), listener=rec)
    t0 = time.perf_counter()
    future = session.request_plan(PAPER, GA)
    assert time.perf_counter() - t0 < 0.05  # the callback returns at once
    future.result(timeout=30)
    session.close()
    names = rec.names()
    assert names.index("show_cell") < names.index("show_outcome")
    assert all(thread.startswith("sortcell-plan") for _, _, thread in rec.calls)
    fractions = [args[1] for name, args, _ in rec.calls if name == "show_status" and args[1] is not None]
    assert fractions and fractions[-1] == 1.0
    assert [args[0] for name, args, _ in rec.calls if name == "show_busy"] == [True, False]
    assert session.outcome is not None and session.clock.playing


def test_two_sessions_plan_independently():
    a, b = Recorder(), Recorder()
    sa, sb = Session(files=scene_files(), listener=a), Session(files=scene_files(), listener=b)
    fa = sa.request_plan(PAPER, GA)
    fb = sb.request_plan(PAPER, PlanSettings(planner="exact", seed=0))
    fa.result(timeout=30)
    fb.result(timeout=30)
    assert sa.outcome.result.planner == "ga" and sb.outcome.result.planner == "exact"
    assert sa.cell.problem is not sb.cell.problem  # no solver is shared between threads
    sa.close()
    sb.close()


class ClosingRecorder(Recorder):
    """Closes the tab as soon as planning starts, and notes how much it had been told by then."""

    session: Session | None = None
    calls_at_close: int | None = None

    def show_status(self, text, fraction):
        super().show_status(text, fraction)
        if text.startswith("planning with") and self.session is not None and self.calls_at_close is None:
            self.calls_at_close = len(self.calls)
            self.session.close()


def test_closing_a_session_mid_plan_cancels_quietly():
    rec = ClosingRecorder()
    session = Session(files=scene_files(), listener=rec)
    session.request_cell(PAPER).result(timeout=30)
    rec.session = session
    slow = PlanSettings(
        planner="ga-paper", seed=0, population=2000, generations=10_000, mutation_rate=0.15, crossover_rate=1.0
    )
    session.request_plan(PAPER, slow).result(timeout=20)  # cancelled at the first progress report, never raises
    assert rec.calls_at_close is not None
    assert len(rec.calls) == rec.calls_at_close  # nothing is told to a closed page
    assert session.outcome is None and not rec.outcome.is_set()


class CancellingRecorder(Recorder):
    """Presses Cancel as soon as planning starts: the planner's first progress report then stops it,
    however fast the planner runs."""

    session: Session | None = None

    def show_status(self, text, fraction):
        super().show_status(text, fraction)
        if text.startswith("planning with") and self.session is not None:
            self.session.cancel()


def test_cancel_stops_a_plan_and_the_session_keeps_working():
    rec = CancellingRecorder()
    session = Session(files=scene_files(), listener=rec)
    rec.session = session
    session.request_cell(PAPER).result(timeout=30)
    slow = PlanSettings(
        planner="ga-paper", seed=0, population=200, generations=10_000, mutation_rate=0.4, crossover_rate=0.9
    )
    session.request_plan(PAPER, slow).result(timeout=30)
    assert ("show_status", ("cancelled", None)) in [(n, a) for n, a, _ in rec.calls]
    assert session.outcome is None  # the cancelled plan left nothing behind
    rec.session = None
    session.request_plan(PAPER, GA).result(timeout=30)
    assert session.outcome is not None and session.outcome.result.planner == "ga"
    session.close()


def test_a_failing_page_never_breaks_the_worker():
    rec = Recorder(fail=True)
    session = Session(files=scene_files(), listener=rec)
    session.request_plan(PAPER, GA).result(timeout=30)  # every listener call raised; the job did not
    assert session.outcome is not None
    session.close()


def test_a_scene_that_cannot_load_is_reported_not_raised(tmp_path: Path):
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    rec = Recorder()
    session = Session(files={"broken.json": broken}, listener=rec)
    settings = SceneSettings(scene="broken.json", scene_seed=1, n_cubes=9, robot="arm4", speed=0.03)
    session.request_plan(settings, GA).result(timeout=30)
    errors = [a[0] for n, a, _ in rec.calls if n == "show_error"]
    assert errors and "not valid JSON" in errors[0]
    assert session.outcome is None
    session.close()
    with pytest.raises(SceneError):
        load_cell(settings, {"broken.json": broken})


def test_random_scenes_and_other_robots_load():
    cell = load_cell(SceneSettings(scene="random", scene_seed=4, n_cubes=6, robot="scara4", speed=0.04), {})
    assert len(cell.scene.cubes) == 6
    assert cell.scene.robot.model == "scara4" and cell.scene.conveyor.speed == 0.04


def test_playback_clock_runs_to_the_end_and_stops():
    session = Session(files=scene_files(), listener=Recorder())
    session.request_cell(PAPER).result(timeout=30)
    assert not session.advance(1.0)  # paused
    session.set_playing(True)
    session.clock.rate = 2.0
    assert session.advance(1.0) and session.clock.t == pytest.approx(2.0)
    assert session.seek(-5) == 0.0 and session.seek(1e9) == session.t_end
    session.set_playing(True)  # at the end: play again from the start
    assert session.clock.t == 0.0
    session.seek(session.t_end - 0.5)
    session.advance(10.0)
    assert session.clock.t == session.t_end and not session.clock.playing
    session.close()
