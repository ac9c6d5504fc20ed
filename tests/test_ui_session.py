"""The planner page's logic without a browser: control validation, playback poses, scoreboard, sessions."""

from __future__ import annotations

import json
import threading
import time
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from app.errors import SceneError
from app.paths import SCENES_DIR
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
from app.ui.scoreboard import (
    compare_markdown,
    legend_html,
    material_text,
    optimality_gap,
    rgb255,
    scoreboard_markdown,
    tally_at,
)
from app.ui.session import (
    Outcome,
    Session,
    compare_all,
    follow_robot,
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
    assert parse_int("n", "+7", 0, 10) == 7
    assert parse_int("n", "1e3", 0, 1000) == 1000
    assert parse_float("x", " 0.25 ", 0, 1) == 0.25
    assert parse_float("x", ".5", 0, 1) == 0.5
    assert parse_float("x", "1.", 0, 1) == 1.0
    assert parse_float("x", "5e-1", 0, 1) == 0.5
    assert scene_settings(speed="0.05").speed == 0.05
    with pytest.raises(InputError):
        parse_int("n", True, 0, 10)


# What a number box holds reaches these parsers as text (the boxes are text inputs; see panel.py), so each
# case is given as text, the way the page hands it over, and once as the number a hostile client may send.
@pytest.mark.parametrize(
    ("field", "raw", "message"),
    [
        ("population", "", "Population is empty: type a whole number from 2 to 5000"),
        ("population", "   ", "Population is empty: type a whole number from 2 to 5000"),
        ("mutation_rate", "", "Mutation rate is empty: type a number from 0 to 1"),
        ("mutation_rate", "nan", "Mutation rate must be a number from 0 to 1 (got 'nan')"),
        ("mutation_rate", "NaN", "Mutation rate must be a number from 0 to 1 (got 'NaN')"),
        ("mutation_rate", float("nan"), "Mutation rate must be a number from 0 to 1 (got nan)"),
        ("crossover_rate", "inf", "Crossover rate must be a number from 0 to 1 (got 'inf')"),
        ("crossover_rate", "-Infinity", "Crossover rate must be a number from 0 to 1 (got '-Infinity')"),
        ("crossover_rate", float("inf"), "Crossover rate must be a number from 0 to 1 (got inf)"),
        ("mutation_rate", "0.5.5", "Mutation rate must be a number from 0 to 1 (got '0.5.5')"),
        ("mutation_rate", "0.5_5", "Mutation rate must be a number from 0 to 1 (got '0.5_5')"),
        ("mutation_rate", "0,5", "Mutation rate must be a number from 0 to 1 (got '0,5')"),
        ("mutation_rate", "1e999", "Mutation rate must be a number from 0 to 1 (got '1e999')"),
        ("generations", "1e999", "Generations must be a whole number from 1 to 10000 (got '1e999')"),
        ("population", "1_000", "Population must be a whole number from 2 to 5000 (got '1_000')"),
        ("population", "\u0663\u0663", "Population must be a whole number from 2 to 5000 (got '\u0663\u0663')"),
        ("population", "2.7", "Population must be a whole number from 2 to 5000 (got '2.7')"),
        ("population", "5001", "Population must be a whole number from 2 to 5000 (got '5001')"),
        ("population", "1", "Population must be a whole number from 2 to 5000 (got '1')"),
        ("crossover_rate", "1.01", "Crossover rate must be a number from 0 to 1 (got '1.01')"),
        ("mutation_rate", "-0.01", "Mutation rate must be a number from 0 to 1 (got '-0.01')"),
        ("seed", "9" * 300, "Planner seed must be a whole number from 0 to 2147483647 (got 300 characters)"),
        ("seed", "2147483648", "Planner seed must be a whole number from 0 to 2147483647 (got '2147483648')"),
    ],
)
def test_a_number_box_that_is_empty_not_finite_malformed_or_out_of_range_is_refused_by_name(field, raw, message):
    with pytest.raises(InputError) as err:
        parse_plan_settings(**{**GOOD_PLAN, field: raw})
    assert str(err.value) == message


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ("", "Belt speed is empty: type a number from 0.001 to 0.5 m/s"),
        ("nan", "Belt speed must be a number from 0.001 to 0.5 m/s (got 'nan')"),
        ("inf", "Belt speed must be a number from 0.001 to 0.5 m/s (got 'inf')"),
        ("0.0.3", "Belt speed must be a number from 0.001 to 0.5 m/s (got '0.0.3')"),
        ("1e999", "Belt speed must be a number from 0.001 to 0.5 m/s (got '1e999')"),
        ("0.0009", "Belt speed must be a number from 0.001 to 0.5 m/s (got '0.0009')"),
        ("0.51", "Belt speed must be a number from 0.001 to 0.5 m/s (got '0.51')"),
    ],
)
def test_a_belt_speed_box_that_is_not_a_speed_in_range_is_refused(raw, message):
    with pytest.raises(InputError) as err:
        scene_settings(speed=raw)
    assert str(err.value) == message


def test_the_ends_of_every_range_are_accepted_as_typed():
    plan = parse_plan_settings(
        **{**GOOD_PLAN, "population": "2", "generations": "10000", "mutation_rate": "0", "crossover_rate": "1"}
    )
    assert (plan.population, plan.generations, plan.mutation_rate, plan.crossover_rate) == (2, 10000, 0.0, 1.0)
    assert parse_plan_settings(**{**GOOD_PLAN, "population": "5000", "seed": "2147483647"}).seed == 2147483647
    assert scene_settings(speed="0.001").speed == 0.001 and scene_settings(speed="0.5").speed == 0.5
    assert scene_settings(n_cubes="60", scene_seed="0").n_cubes == 60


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


# ------------------------------------------------------------------------------------- robot choice
# Each robot's own cell and its belt speed, restated from scenes/*.json.
OWN_CELLS = {"arm4": ("paper.json", 0.03), "scara4": ("scara.json", 0.25), "gantry4": ("gantry.json", 0.4)}


@pytest.mark.parametrize("start", ["paper.json", "scara.json", "gantry.json"])
@pytest.mark.parametrize("robot", ["arm4", "scara4", "gantry4"])
def test_choosing_a_robot_in_a_built_in_cell_moves_to_that_robots_own_cell_and_belt_speed(start, robot):
    files = scene_files()
    chosen = SceneSettings(scene=start, scene_seed=1, n_cubes=9, robot=robot, speed=0.05)
    moved = follow_robot(chosen, files)
    assert (moved.scene, moved.speed) == OWN_CELLS[robot]
    assert (moved.robot, moved.scene_seed, moved.n_cubes) == (robot, 1, 9)


def test_the_gantry_chosen_over_the_paper_cell_loads_its_own_cell_and_every_bin_is_within_reach():
    files = scene_files()
    with pytest.raises(SceneError, match=r"bins\[0\].*out of the gantry4's reach"):
        load_cell(replace(PAPER, robot="gantry4"), files)  # what the page did before: refused
    cell = load_cell(follow_robot(replace(PAPER, robot="gantry4"), files), files)
    assert cell.scene.robot.model == "gantry4" and cell.scene.conveyor.speed == 0.4
    assert cell.scene.source == str(SCENES_DIR / "gantry.json")
    assert cell.problem.valid.any(axis=1).all()  # every cube can be met


def test_a_random_scene_follows_the_robot_to_its_cells_belt_speed():
    random = SceneSettings(scene="random", scene_seed=4, n_cubes=6, robot="gantry4", speed=0.03)
    moved = follow_robot(random, scene_files())
    assert (moved.scene, moved.speed) == ("random", 0.4)
    cell = load_cell(moved, {})
    assert cell.scene.robot.model == "gantry4" and len(cell.scene.cubes) == 6


def test_a_users_scene_keeps_its_layout_and_a_robot_that_cannot_work_in_it_is_refused_by_one_message(
    tmp_path: Path,
):
    mine = tmp_path / "mine.json"
    mine.write_text((SCENES_DIR / "paper.json").read_text())
    files = scene_files(mine)
    chosen = SceneSettings(scene=str(mine), scene_seed=1, n_cubes=9, robot="gantry4", speed=0.03)
    assert follow_robot(chosen, files) == chosen
    with pytest.raises(SceneError) as refused:
        load_cell(chosen, files)
    message = str(refused.value)
    assert len(message.splitlines()) == 1
    assert f"The gantry4 cannot work in {mine} (a cell made for the arm4)" in message
    assert "bins[0]" in message and "out of the gantry4's reach" in message
    assert message.endswith("Choose its own cell, gantry.json, or a random scene.")
    # The page shows it: the session reports it instead of raising.
    rec = Recorder()
    session = Session(files=files, listener=rec)
    session.request_cell(chosen).result(timeout=30)
    assert [a[0] for n, a, _ in rec.calls if n == "show_error"] == [message]
    session.close()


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


class LegendParser(HTMLParser):
    """The legend's entries: material (its data attribute), the swatch's style and the entry's text."""

    def __init__(self) -> None:
        super().__init__()
        self.entries: list[dict[str, str]] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "data-material" in a:
            self.entries.append({"material": a["data-material"] or "", "style": "", "text": ""})
        elif a.get("class") == "sortcell-swatch" and self.entries:
            self.entries[-1]["style"] = a.get("style") or ""

    def handle_data(self, data):
        if self.entries:
            self.entries[-1]["text"] += data


def legend_entries(markup: str) -> list[dict[str, str]]:
    parser = LegendParser()
    parser.feed(markup)
    return parser.entries


def test_the_legend_names_every_material_with_its_value_in_the_colour_its_cubes_are_drawn_in():
    scene = load_cell(PAPER, scene_files()).scene
    entries = legend_entries(legend_html(scene))
    # README: plastic = 1 point, green; wood = 2, blue; metal = 3, red (the scene file's colour names)
    expected = [("plastic", "1 point", 1), ("wood", "2 points", 2), ("metal", "3 points", 0)]
    assert [e["material"] for e in entries] == [name for name, _, _ in expected]
    for entry, (name, value, channel) in zip(entries, expected, strict=True):
        assert entry["text"] == f"{name} · {value}"
        rgb = tuple(int(v) for v in entry["style"].split("background:rgb(")[1].split(")")[0].split(","))
        assert max(range(3), key=lambda k: rgb[k]) == channel
        assert rgb == rgb255(scene.materials[name].rgb)  # the cubes' and bins' colour (app.ui.cell draws it)
    assert material_text("glass", 2.5) == "glass · 2.50 points"


def test_the_legend_shows_a_material_name_as_text_not_markup(tmp_path: Path):
    data = json.loads((SCENES_DIR / "paper.json").read_text())
    odd = "<b>metal</b> & co"
    data["materials"][odd] = data["materials"].pop("metal")
    for item in [*data["bins"], *data["cubes"]]:
        if item["material"] == "metal":
            item["material"] = odd
    path = tmp_path / "odd.json"
    path.write_text(json.dumps(data))
    scene = load_cell(replace(PAPER, scene="odd.json"), {"odd.json": path}).scene
    markup = legend_html(scene)
    assert "<b>" not in markup and [e["material"] for e in legend_entries(markup)][-1] == odd
    assert legend_entries(markup)[-1]["text"] == f"{odd} · 3 points"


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

    def show_playback(self, outcome):
        self._note("show_playback", outcome)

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
    assert future is not None
    future.result(timeout=30)
    session.close()
    names = rec.names()
    assert names.index("show_cell") < names.index("show_outcome")
    # Only the acceptance (busy, so that Cancel shows at once) comes on the caller's thread.
    assert rec.calls[0][:2] == ("show_busy", (True,)) and rec.calls[0][2] == threading.current_thread().name
    assert all(thread.startswith("sortcell-plan") for _, _, thread in rec.calls[1:])
    fractions = [args[1] for name, args, _ in rec.calls if name == "show_status" and args[1] is not None]
    assert fractions and fractions[-1] == 1.0
    assert [args[0] for name, args, _ in rec.calls if name == "show_busy"] == [True, False]
    assert session.outcome is not None and session.clock.playing


@pytest.mark.slow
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


class SnapshotRecorder(Recorder):
    """Notes what the session holds at the moment the page hears of the plan, and of its playback."""

    session: Session

    def _snapshot(self) -> dict[str, object]:
        s = self.session
        assert s.cell is not None
        return {
            "outcome": s.outcome,
            "on_show": s.playback,
            "cell": s.cell.playback,
            "t": s.clock.t,
            "playing": s.clock.playing,
            "busy": s.busy,
        }

    def show_outcome(self, outcome):
        self.at_outcome = self._snapshot()
        super().show_outcome(outcome)

    def show_playback(self, outcome):
        self.at_playback = self._snapshot()
        super().show_playback(outcome)


def test_a_plan_shows_its_scoreboard_before_its_playback_is_built_then_plays_the_same_playback(outcome: Outcome):
    rec = SnapshotRecorder()
    rec.session = session = Session(files=scene_files(), listener=rec)
    session.request_plan(PAPER, GA).result(timeout=30)
    session.close()
    names = rec.names()
    assert names.index("show_outcome") < names.index("show_playback")
    told = rec.calls[names.index("show_outcome")][1][0]
    # Told of the plan: everything the scoreboard and the downloads show, but no playback yet; the page
    # shows the cell, paused at t = 0, and the job (Cancel) still runs.
    assert told.playback is None and told.result.value == outcome.result.value
    assert told.program.summary == outcome.program.summary
    first = rec.at_outcome
    assert first["outcome"] is told and first["on_show"] is first["cell"]
    assert first["t"] == 0.0 and not first["playing"] and first["busy"]
    # Then its playback: on show, playing from t = 0, and the same as the one plan_outcome builds at once.
    then = rec.at_playback
    built = session.outcome
    assert built is not None and built.playback is not None and then["on_show"] is built.playback
    assert then["t"] == 0.0 and then["playing"] and then["busy"]
    statuses = [args[0] for name, args, _ in rec.calls if name == "show_status"]
    assert statuses[-1] == f"planned with ga in {built.result.plan_time_s * 1000:.0f} ms"
    ref = outcome.playback
    assert ref is not None and built.playback.t_end == ref.t_end
    for t in np.linspace(0.0, ref.t_end, 97):
        a, b = built.playback.cube_poses(t), ref.cube_poses(t)
        assert a.state == b.state
        assert np.array_equal(a.p_world, b.p_world) and np.array_equal(a.wxyz, b.wxyz)
        assert np.array_equal(built.playback.q_at(t), ref.q_at(t))


class PauseOnPlanRecorder(Recorder):
    """Presses Pause the moment the page hears of the plan, while its playback is being built."""

    session: Session

    def show_outcome(self, outcome):
        self.session.set_playing(False)
        super().show_outcome(outcome)


def test_a_pause_pressed_before_the_playback_is_built_keeps_it_paused_when_it_comes():
    """The plan plays from t = 0 once its playback is built, unless the person paused (or played, or moved the
    clock) meanwhile: Pause pressed as the scoreboard appears must not be undone by the playback's arrival."""
    rec = PauseOnPlanRecorder()
    rec.session = session = Session(files=scene_files(), listener=rec)
    session.request_plan(PAPER, GA).result(timeout=30)
    assert session.outcome is not None and session.outcome.playback is not None
    assert session.clock.t == 0.0 and not session.clock.playing
    session.close()
    plain = Recorder()
    again = Session(files=scene_files(), listener=plain)  # nobody touched the clock: it plays
    again.request_plan(PAPER, GA).result(timeout=30)
    assert again.clock.playing
    again.close()


class CancelOnPlanRecorder(Recorder):
    """Presses Cancel the moment the page hears of the plan, while its playback is being built."""

    session: Session

    def show_outcome(self, outcome):
        super().show_outcome(outcome)
        self.session.cancel()


def test_cancel_while_the_playback_is_built_drops_the_plan_and_shows_the_cell_again():
    rec = CancelOnPlanRecorder()
    rec.session = session = Session(files=scene_files(), listener=rec)
    session.request_cell(PAPER).result(timeout=30)
    session.request_plan(PAPER, GA).result(timeout=30)
    names = rec.names()
    assert "show_playback" not in names
    assert "show_cell" in names[names.index("show_outcome") :]  # the scoreboard goes back to "No plan yet"
    assert ("show_status", ("cancelled", None)) in [(n, a) for n, a, _ in rec.calls]
    assert session.outcome is None and not session.busy
    assert session.cell is not None and session.playback is session.cell.playback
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


class HoldingRecorder(Recorder):
    """Holds the worker at the first status whose text starts with `hold_at` until `release` is set, so that
    a test knows exactly what is running and what waits while it sends more requests."""

    def __init__(self, hold_at: str | tuple[str, ...]) -> None:
        super().__init__()
        self.hold_at = hold_at
        self.held = threading.Event()
        self.release = threading.Event()

    def show_status(self, text, fraction):
        super().show_status(text, fraction)
        if text.startswith(self.hold_at) and not self.held.is_set():
            self.held.set()
            assert self.release.wait(timeout=60)

    def statuses(self) -> list[str]:
        return [a[0] for n, a, _ in self.calls if n == "show_status"]


BUSY_MESSAGE = "A plan, comparison or line run is already queued or running: wait for it, or press Cancel."


def test_a_session_runs_one_plan_however_many_times_plan_and_compare_are_pressed():
    rec = HoldingRecorder("planning with")
    session = Session(files=scene_files(), listener=rec)
    first = session.request_plan(PAPER, GA)
    assert first is not None
    assert rec.held.wait(timeout=30)  # the plan is running, held at its first progress report
    refused = [session.request_plan(PAPER, GA) for _ in range(50)]
    refused += [session.request_compare(PAPER, GA) for _ in range(50)]
    assert refused == [None] * 100
    assert session.busy
    rec.release.set()
    first.result(timeout=30)
    session.when_idle().result(timeout=30)
    names = rec.names()
    assert names.count("show_outcome") == 1 and names.count("show_compare") == 0
    assert rec.statuses().count("planning with ga") == 1  # the one plan that started
    assert [a[0] for n, a, _ in rec.calls if n == "show_error"] == [BUSY_MESSAGE] * 100
    assert [a[0] for n, a, _ in rec.calls if n == "show_busy"] == [True, False]
    assert not session.busy
    again = session.request_compare(PAPER, GA)  # once it is done, the next request is taken
    assert again is not None
    again.result(timeout=60)
    assert rec.names().count("show_compare") == 1
    session.close()


def test_requests_racing_from_many_threads_queue_one_job():
    rec = HoldingRecorder(("planning with", "comparing"))  # whichever wins is held until every thread pressed
    session = Session(files=scene_files(), listener=rec)
    session.request_cell(PAPER).result(timeout=30)
    n_threads = 16
    start = threading.Barrier(n_threads)
    accepted: list[object] = []

    def press(k: int) -> None:
        start.wait(timeout=30)
        request = session.request_plan if k % 2 else session.request_compare
        future = request(PAPER, GA)
        if future is not None:
            accepted.append(future)

    threads = [threading.Thread(target=press, args=(k,)) for k in range(n_threads)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=30)
    assert rec.held.wait(timeout=30)  # the one accepted job reached its first progress report, held there
    rec.release.set()
    session.when_idle().result(timeout=60)
    assert len(accepted) == 1
    names = rec.names()
    assert names.count("show_outcome") + names.count("show_compare") == 1
    assert [a[0] for n, a, _ in rec.calls if n == "show_error"] == [BUSY_MESSAGE] * (n_threads - 1)
    session.close()


def test_cancel_drops_a_plan_that_is_still_queued():
    rec = HoldingRecorder("loading the cell")
    session = Session(files=scene_files(), listener=rec)
    session.request_cell(PAPER)
    assert rec.held.wait(timeout=30)  # the worker is busy loading; a plan now waits behind it
    faster_belt = SceneSettings(scene="paper.json", scene_seed=1, n_cubes=9, robot="arm4", speed=0.04)
    queued = session.request_plan(faster_belt, GA)
    assert queued is not None and session.busy
    assert rec.calls[-1][:2] == ("show_busy", (True,))  # Cancel shows while the plan waits
    session.cancel()
    rec.release.set()
    queued.result(timeout=30)
    assert not any(text.startswith("planning with") for text in rec.statuses())  # it never started,
    assert rec.names().count("show_cell") == 1 and session.cell.settings == PAPER  # nor loaded its cell
    assert "cancelled" in rec.statuses()
    assert session.outcome is None and not session.busy
    assert [a[0] for n, a, _ in rec.calls if n == "show_busy"] == [True, False]
    after = session.request_plan(PAPER, GA)  # a cancel does not stick to the next plan
    assert after is not None
    after.result(timeout=30)
    assert session.outcome is not None and rec.names().count("show_outcome") == 1
    session.close()


@pytest.mark.slow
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
