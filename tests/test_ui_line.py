"""The line mode without a browser: line controls, the run the page makes, its playback, KPIs and downloads."""

from __future__ import annotations

import csv
import io
import json
import re
import threading
import time
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.errors import SceneError
from app.line.curves import on_clock, series_csv
from app.line.policy import POLICIES
from app.line.report import report_schema_error
from app.planning.problem import Problem
from app.ui import start
from app.ui.controls import (
    NO_COMPARISON,
    OWN_MOTION,
    InputError,
    LineSettings,
    comparison_choices,
    parse_line_settings,
    scene_files,
)
from app.ui.headless_tab import HeadlessTab
from app.ui.line_board import kpi_markdown
from app.ui.line_view import fit_view
from app.ui.line_work import (
    LineOutcome,
    build_line_scene,
    file_stem,
    line_files,
    load_line_cell,
    page_message,
    report_json_bytes,
    run_line_outcome,
    same_layouts,
)
from app.ui.playback import BELT, CARRIED, IN_BIN, UPSTREAM
from app.ui.session import LINE, Session
from app.world.motion import MOTIONS
from app.world.robot import available_robots, load_robot
from app.world.scene_file import load_scene
from tests.support.cli import sortcell

# Two SCARAs on scenes/line-2.json, 15 s of feed, the fast planner; compared with the independent policy.
LINE2 = LineSettings(
    scene="line-2.json",
    models=("scara4", "scara4"),
    speed=0.25,
    rate_per_s=3.0,
    mix=(0.5, 0.3, 0.2),
    camera_at_m=0.1,
    duration_s=15.0,
    seed=1,
    policy="coordinated",
    planner="greedy",
    motion=None,
    compare="policy: independent",
    hindsight=False,
)
GOOD = dict(
    scene="line-2.json",
    n_robots="2",
    models=["scara4", "scara4", "arm4", "arm4"],
    speed="0.25",
    rate_per_s="3",
    mix={"plastic": "0.5", "wood": "0.3", "metal": "0.2"},
    camera_at_m="0.1",
    duration_s="15",
    seed="1",
    policy="coordinated",
    planner="greedy",
    motion=OWN_MOTION,
    compare="policy: independent",
    hindsight=False,
)


def parse(**changes: object) -> LineSettings:
    return parse_line_settings(
        **{**GOOD, **changes},
        scenes=list(line_files(scene_files())),
        robots=available_robots(),
        materials=["plastic", "wood", "metal"],
        policies=POLICIES,
        motions=MOTIONS,
    )


@pytest.fixture(scope="module")
def outcome() -> LineOutcome:
    return run_line_outcome(load_line_cell(LINE2, scene_files()), lambda _text, _fraction: None, scene_files())


# ------------------------------------------------------------------------------------------ controls
def test_the_line_choices_are_the_scene_files_with_a_feed():
    files = line_files(scene_files())
    assert {"line.json", "line-2.json", "line-3.json"} <= set(files)
    assert "paper.json" not in files and "scara.json" not in files


def test_good_line_values_parse_from_text():
    assert parse() == LINE2


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("n_robots", "5", "Robots must be a whole number from 1 to 4 (got '5')"),
        ("n_robots", "0", "Robots must be a whole number from 1 to 4"),
        ("speed", "nan", "Line belt speed must be a number from 0.005 to 1 m/s (got 'nan')"),
        ("rate_per_s", "0", "Feed rate must be a number from 0.05 to 10 cubes/s (got '0')"),
        (
            "mix",
            {"plastic": "0.5", "wood": "-0.1", "metal": "0.6"},
            "Mix: wood must be a number from 0 to 1 (got '-0.1')",
        ),
        ("mix", {"plastic": "0.5", "wood": "", "metal": "0.5"}, "Mix: wood is empty: type a number from 0 to 1"),
        ("mix", {"plastic": "0.5", "wood": "0.3"}, "Mix: metal is missing"),
        ("camera_at_m", "6", "Camera at must be a number from 0 to 5 m (got '6')"),
        ("scene", "line-9.json", "Line scene must be one of"),
        ("duration_s", "0.5", "Duration must be a number from 1 to 600 s (got '0.5')"),
        ("duration_s", "", "Duration is empty"),
        ("seed", "1.5", "Stream seed must be a whole number"),
        ("compare", "policy: coordinated", "the run already uses the coordinated policy"),
        ("planner", "magic", "Line planner must be one of"),
    ],
)
def test_bad_line_values_are_refused_with_a_message_naming_the_control(field, value, message):
    with pytest.raises(InputError) as err:
        parse(**{field: value})
    assert message in str(err.value)


def test_one_robot_has_no_policy_to_compare_but_can_be_compared_with_nothing():
    assert comparison_choices(1, POLICIES) == [NO_COMPARISON]
    assert comparison_choices(3, POLICIES)[-2:] == ["robots: 1", "robots: 2"]
    with pytest.raises(InputError, match="needs more robots than the line's 1"):
        parse(n_robots="1", compare="policy: zones")
    with pytest.raises(InputError, match="needs more robots than the line's 2"):
        parse(compare="robots: 2")
    assert parse(n_robots="1", compare=NO_COMPARISON).models == ("scara4",)


# ------------------------------------------------------------------------------------------ the run
@pytest.mark.slow
def test_the_page_runs_the_line_that_sortcell_line_runs(outcome: LineOutcome, tmp_path: Path):
    out = tmp_path / "report.json"
    args = ["line", "--scene", "scenes/line-2.json", "--duration", "15", "--planner", "greedy", "--seed", "1"]
    done = sortcell(*args, "--json", str(out), timeout=300)
    assert done.returncode == 0, done.stderr
    cli = json.loads(out.read_text())
    page = outcome.main.report
    assert page["kpi"] == cli["kpi"] and page["robots"] == cli["robots"] and page["cubes"] == cli["cubes"]


def test_the_compared_run_is_the_same_stream_under_the_other_policy(outcome: LineOutcome):
    assert outcome.other is not None
    main, other = outcome.main.report, outcome.other.report
    assert (main["policy"], other["policy"]) == ("coordinated", "independent")
    fed = [(c["id"], c["material"], c["t_arrive"]) for c in main["cubes"]]
    assert fed == [(c["id"], c["material"], c["t_arrive"]) for c in other["cubes"]]


@pytest.fixture(scope="module")
def fewer() -> LineOutcome:
    """Two robots against the first one alone, on 5 s of the same stream."""
    settings = replace(LINE2, compare="robots: 1", duration_s=5.0)
    return run_line_outcome(load_line_cell(settings, scene_files()), lambda _t, _f: None, scene_files())


@pytest.mark.slow
def test_a_comparison_with_fewer_robots_runs_the_first_robots_on_the_same_stream(fewer: LineOutcome):
    assert fewer.other is not None
    assert [r["id"] for r in fewer.other.report["robots"]] == ["r1"]
    assert [c["id"] for c in fewer.other.report["cubes"]] == [c["id"] for c in fewer.main.report["cubes"]]


@pytest.mark.slow
def test_a_comparison_with_another_layout_runs_its_robots_on_the_same_belt_and_stream():
    settings = replace(LINE2, compare="layout: line-3.json", duration_s=3.0)
    result = run_line_outcome(load_line_cell(settings, scene_files()), lambda _t, _f: None, scene_files())
    assert result.other is not None
    assert [(r["id"], r["model"]) for r in result.other.report["robots"]] == [
        ("r1", "scara4"),
        ("r2", "scara4"),
        ("r3", "gantry4"),
    ]
    fed = [(c["id"], c["material"], c["t_arrive"]) for c in result.main.report["cubes"]]
    assert fed == [(c["id"], c["material"], c["t_arrive"]) for c in result.other.report["cubes"]]
    assert parse(compare="layout: line-3.json").compare == "layout: line-3.json"
    with pytest.raises(InputError, match="Compare with must be one of"):
        parse(compare="layout: line-2.json")  # the line itself is no other layout


def test_a_line_run_reports_progress_and_a_cancel_stops_it():
    cell = load_line_cell(replace(LINE2, compare=NO_COMPARISON), scene_files())
    seen: list[float] = []

    class Stop(Exception):
        pass

    def status(text: str, fraction: float) -> None:
        seen.append(fraction)
        if len(seen) == 3:
            raise Stop()

    with pytest.raises(Stop):
        run_line_outcome(cell, status, scene_files())
    assert seen == sorted(seen) and all(0.0 <= f <= 1.0 for f in seen)


# ------------------------------------------------------------------------------------------ playback
def test_fed_cubes_appear_at_the_belt_start_and_ride_it(outcome: LineOutcome):
    run, pb = outcome.main.run, outcome.playback
    conv = run.scene.conveyor
    for c in outcome.main.report["cubes"][:12]:
        i = next(k for k, cube in enumerate(run.scene.cubes) if cube.id == c["id"])
        before = pb.cube_poses(c["t_arrive"] - 0.05)
        assert before.state[i] == UPSTREAM and not before.visible[i]
        t = c["t_arrive"] + 0.1
        if c["t_grip"] is not None and t >= c["t_grip"]:
            continue
        now = pb.cube_poses(t)
        assert now.state[i] == BELT and now.visible[i]
        along = float(np.dot(now.p_world[i] - conv.start_xyz, conv.direction))
        assert along == pytest.approx(conv.speed * 0.1, abs=1e-9)


def test_a_carried_cube_hangs_under_its_own_robots_tool(outcome: LineOutcome):
    run, pb = outcome.main.run, outcome.playback
    ids = [cube.id for cube in run.scene.cubes]
    checked = set()
    for arm, r in enumerate(run.robots):
        program = outcome.programs[r.id]
        kin = Problem(run.scene.for_robot(r.id), cubes=()).kin
        mine = [c for c in outcome.main.report["cubes"] if c["robot"] == r.id]
        for c in mine[:4]:
            i = ids.index(c["id"])
            size = run.scene.cubes[i].size
            for t in np.linspace(c["t_grip"] + 0.01, c["t_release"] - 0.01, 7):
                poses = pb.cube_poses(float(t))
                assert poses.state[i] == CARRIED
                q_t = np.asarray(program.q)  # the program's own samples, not the playback's
                q = np.array([np.interp(t, program.t, q_t[:, j]) for j in range(q_t.shape[1])])
                expected = kin.fk(q)[:3, 3] - np.array([0.0, 0.0, size / 2])
                assert np.linalg.norm(poses.p_world[i] - expected) < 3e-3
            checked.add(arm)
    assert checked == {0, 1}  # both robots sorted, and both were checked


def test_sorted_cubes_rest_in_the_bin_of_their_material_at_the_robot_that_sorted_them(outcome: LineOutcome):
    run, pb = outcome.main.run, outcome.playback
    end = pb.cube_poses(pb.t_end)
    ids = [cube.id for cube in run.scene.cubes]
    bins = {(r.id, b.material): b for r in run.scene.robots for b in r.bins}
    sorted_cubes = [c for c in outcome.main.report["cubes"] if c["outcome"] == "sorted"]
    assert sorted_cubes
    for c in sorted_cubes:
        i = ids.index(c["id"])
        bn = bins[(c["robot"], c["material"])]
        assert end.state[i] == IN_BIN
        assert np.all(np.abs(end.p_world[i][:2] - bn.center_xyz[:2]) <= bn.size_xyz[:2] / 2)
        bottom = bn.center_xyz[2] - bn.size_xyz[2] / 2
        assert bottom < end.p_world[i][2] < bottom + bn.size_xyz[2]  # a full bin does not grow a tower
    lost = [ids.index(c["id"]) for c in outcome.main.report["cubes"] if c["outcome"] == "lost"]
    assert all(not end.visible[i] for i in lost)


def test_each_arm_meets_the_cubes_it_grips_on_the_moving_belt(outcome: LineOutcome):
    """At each grip, FK of that robot's arm in the playback puts its tool on the cube's top face where the
    belt has carried the cube by then (the scene's motion law, not the planner's tables)."""
    run, pb = outcome.main.run, outcome.playback
    conv = run.scene.conveyor
    cubes = {cube.id: cube for cube in run.scene.cubes}
    met = set()
    for arm, r in enumerate(run.robots):
        kin = Problem(run.scene.for_robot(r.id), cubes=()).kin
        for c in (c for c in outcome.main.report["cubes"] if c["robot"] == r.id):
            cube = cubes[c["id"]]
            p_top = np.asarray(cube.xyz) + conv.speed * c["t_grip"] * conv.direction + [0.0, 0.0, cube.size / 2]
            p_tool = kin.fk(pb.q_at(c["t_grip"], arm))[:3, 3]
            assert np.linalg.norm(p_tool - p_top) < 3e-3, (r.id, c["id"])
            met.add(r.id)
    assert met == {"r1", "r2"}


# ------------------------------------------------------------------------------------------ KPIs
def test_the_kpi_curves_restate_the_cube_log(outcome: LineOutcome):
    cubes, curves = outcome.main.report["cubes"], outcome.main.curves
    for k in range(0, len(curves.t), 3):
        t = float(curves.t[k])
        released = [c for c in cubes if c["outcome"] == "sorted" and c["t_release"] <= t]
        assert curves.sorted["line"][k] == len(released)
        assert curves.value["line"][k] == sum(c["value"] for c in released)
        window = min(60.0, t)
        recent = [c for c in released if c["t_release"] > t - window]
        assert curves.picks_per_min["line"][k] == pytest.approx(60.0 * len(recent) / window)
        for rid in ("r1", "r2"):
            mine = [c for c in released if c["robot"] == rid]
            assert curves.sorted[rid][k] == len(mine)
            assert curves.value_per_min[rid][k] == pytest.approx(
                60.0 * sum(c["value"] for c in mine if c["t_release"] > t - window) / window
            )
        decided = [c for c in cubes if c["t_outcome"] <= t]
        if decided:
            ok = sum(c["value"] for c in decided if c["outcome"] == "sorted")
            assert curves.recovery[k] == pytest.approx(ok / sum(c["value"] for c in decided))


def test_the_readout_shows_picks_per_minute_per_robot_at_the_playback_time(outcome: LineOutcome):
    t = 10.0
    md = kpi_markdown(outcome.main, outcome.other, t)
    cubes = outcome.main.report["cubes"]
    for rid in ("r1", "r2"):
        n = sum(1 for c in cubes if c["robot"] == rid and c["t_release"] is not None and c["t_release"] <= t)
        assert f"| {rid} (scara4) | {n} |" in md
    assert "picks/min" in md and "compared: independent (r1+r2)" in md
    assert "| at t = 10.0 s |" in md
    for rid in ("r1", "r2"):  # picks/min over (0, 10 s]: the minute is not full yet
        mine = [c for c in cubes if c["robot"] == rid and c["t_release"] is not None and c["t_release"] <= t]
        value = sum(c["value"] for c in mine)
        line = sum(c["value"] for c in cubes if c["t_release"] is not None and c["t_release"] <= t)
        (counts,) = (r for r in md.splitlines() if r.startswith(f"| {rid} (scara4) |"))
        (rates,) = (r for r in md.splitlines() if r.startswith(f"| {rid} |"))  # the second table's row
        assert counts == f"| {rid} (scara4) | {len(mine)} | {value:g} | {100 * value / line:.0f} % |", counts
        assert rates == f"| {rid} | {60 * len(mine) / t:.1f} | {60 * value / t:.1f} |", rates
    released = [c for c in cubes if c["t_release"] is not None and c["t_release"] <= t]
    decided = [c for c in cubes if c["t_outcome"] <= t]
    total = sum(c["value"] for c in released if c["outcome"] == "sorted") / sum(c["value"] for c in decided)
    assert re.search(rf"\| \*\*total\*\* \| {100 * total:.1f} % \| [0-9.]+ % \|", md), md  # beside the compared


def test_the_readout_gives_the_runs_value_per_hour_utilisation_purity_and_why_cubes_were_lost(
    outcome: LineOutcome,
):
    """The figures `sortcell line` summarises, from the run's report: steady value per hour, utilisation of
    the line and each robot, purity, and the lost cubes by reason."""
    report = outcome.main.report
    st, kpi = report["steady"], report["kpi"]
    md = kpi_markdown(outcome.main, outcome.other, 5.0)
    assert st is not None and f"**Value per hour {st['value_per_h']:,.0f}** points/h" in md
    assert f"{st['picks_per_h']:,.0f} picks/h" in md
    robots = ", ".join(f"{r['id']} {100 * r['utilisation']:.1f} %" for r in report["robots"])
    assert f"**Utilisation {100 * kpi['utilisation']:.1f} %** ({robots})" in md
    assert f"**purity {100 * kpi['purity']:.1f} %**" in md
    assert kpi["lost"] > 0
    why = ", ".join(f"{n} {reason}" for reason, n in kpi["lost_because"].items() if n)
    unit = "point" if kpi["lost_value"] == 1 else "points"
    assert f"**Lost {kpi['lost']}** of {kpi['fed']} cubes ({kpi['lost_value']:g} {unit}): {why}" in md
    assert outcome.other is not None and outcome.other.report["steady"] is not None
    assert f"compared: {outcome.other.report['steady']['value_per_h']:,.0f} points/h" in md
    short = replace(outcome.main, report={**report, "steady": None})
    assert "**Value per hour**: none (the feed stopped before it had reached the last robot" in kpi_markdown(
        short, None, 5.0
    )


def test_the_readout_leads_with_the_per_hour_figures_and_names_its_units_and_materials_colours(
    outcome: LineOutcome,
):
    """Value per hour first, then utilisation and purity, then what was lost; the tables' value columns
    carry the scene's value unit, and each material's row a square of the colour its cubes are drawn in."""
    md = kpi_markdown(outcome.main, outcome.other, 10.0)
    blocks = md.split("\n\n")
    assert blocks[0].startswith("**Value per hour") and blocks[1].startswith("**Utilisation")
    assert blocks[2].startswith("**Lost") and blocks[3].startswith("**Line value")
    assert "| at t = 10.0 s | sorted | value (points) | share |" in md
    assert "| last minute | picks/min | points/min |" in md
    scene = outcome.main.run.scene
    for name, mat in scene.materials.items():
        r, g, b = (round(255 * c) for c in mat.rgb)
        assert re.search(
            rf"\| <span style=\"[^\"]*background:rgb\({r}, {g}, {b}\);[^\"]*\"></span>{name} \|", md
        ), name


def test_a_material_name_is_text_in_the_readouts_table_not_markup_or_a_cell_border():
    from app.ui.line_board import swatch
    from app.world.scene import Material

    name = "glass | <b>clear</b>"
    cell = swatch(name, Material(name=name, value=1.0, color="#808080", rgb=(0.5, 0.5, 0.5))).split("</span>", 1)[
        1
    ]
    assert cell == "glass \\| &lt;b&gt;clear&lt;/b&gt;"
    row = f"| {cell} | 1 |"
    assert len(re.split(r"(?<!\\)\|", row)) == 4  # the row's own borders only: "", name, "1", ""


def test_the_hindsight_bound_is_shown_when_asked_and_bounds_the_run():
    settings = replace(LINE2, compare=NO_COMPARISON, duration_s=2.0, hindsight=True)
    result = run_line_outcome(load_line_cell(settings, scene_files()), lambda _t, _f: None, scene_files())
    bound = result.main.report["hindsight"]
    assert bound["value"] is not None and bound["value"] >= result.main.run.value
    assert f"hindsight bound {bound['value']:g}" in kpi_markdown(result.main, None, 1.0)


# ------------------------------------------------------------------------------------------ downloads
@pytest.mark.slow
def test_the_zip_holds_each_robots_program_and_a_manifest_that_verifies(outcome: LineOutcome, tmp_path: Path):
    with zipfile.ZipFile(io.BytesIO(outcome.zip_bytes)) as z:
        assert sorted(z.namelist()) == ["cell.json", "r1.json", "r2.json"]
        z.extractall(tmp_path)
    done = sortcell("verify", str(tmp_path / "cell.json"), timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    manifest = json.loads((tmp_path / "cell.json").read_text())
    assert manifest["totals"]["value"] == outcome.main.run.value


def test_the_report_download_is_a_valid_line_report(outcome: LineOutcome):
    report = json.loads(report_json_bytes(outcome.main.report))
    assert report_schema_error(report) is None
    assert report["kpi"] == outcome.main.report["kpi"]


def test_the_kpi_csv_has_a_row_per_run_and_second_restating_the_curves(outcome: LineOutcome):
    assert outcome.other is not None
    rows = list(csv.reader(io.StringIO(series_csv([outcome.main.curves, outcome.other.curves]))))
    head = rows[0]
    assert head[:3] == ["run", "t_s", "value"] and "r2_picks_per_min" in head
    body = [r for r in rows[1:] if r != head]
    main = [r for r in body if r[0] == outcome.main.curves.label]
    assert len(main) == len(outcome.main.curves.t)
    assert len(body) == len(main) + len(outcome.other.curves.t)
    col = head.index("r1_sorted")
    assert [float(r[col]) for r in main] == list(outcome.main.curves.sorted["r1"])


@pytest.mark.slow
def test_the_kpi_csv_is_one_table_when_the_runs_have_different_robots(fewer: LineOutcome):
    assert fewer.other is not None
    rows = list(csv.reader(io.StringIO(series_csv([fewer.main.curves, fewer.other.curves]))))
    head, body = rows[0], rows[1:]
    assert head.count("run") == 1 and all(r[0] != "run" for r in body) and all(len(r) == len(head) for r in body)
    r2 = head.index("r2_sorted")
    alone = [r for r in body if r[0] == fewer.other.curves.label]
    assert alone and all(r[r2] == "" for r in alone)  # the compared run has no r2
    released = sum(1 for c in fewer.other.report["cubes"] if c["outcome"] == "sorted")
    assert float(alone[-1][head.index("sorted")]) == released


def test_a_curve_read_on_another_clock_holds_its_last_point_and_ends_with_its_run():
    t, y = np.array([1.0, 2.0, 2.5]), np.array([10.0, 20.0, 25.0])
    x = np.array([0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    got = on_clock(t, y, x)
    assert np.isnan(got[0]) and np.isnan(got[-1])
    assert list(got[1:5]) == [10.0, 10.0, 20.0, 25.0]


# ------------------------------------------------------------------------------------------ session
class LineRecorder:
    """A SessionListener that records what a line-mode tab is told."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, tuple]] = []
        self.done = threading.Event()

    def __getattr__(self, name: str):
        if not name.startswith("show_"):
            raise AttributeError(name)

        def record(*args: object) -> None:
            self.calls.append((name, args))
            if name == "show_line_outcome":
                self.done.set()

        return record

    def errors(self) -> list[str]:
        return [a[0] for n, a in self.calls if n == "show_error"]


def test_a_session_in_line_mode_runs_the_line_and_plays_it():
    rec = LineRecorder()
    session = Session(files=scene_files(), listener=rec)
    session.set_mode(LINE)
    future = session.request_line(replace(LINE2, compare=NO_COMPARISON, duration_s=5.0))
    assert future is not None
    future.result(timeout=300)
    names = [n for n, _ in rec.calls]
    assert names.index("show_line_cell") < names.index("show_line_outcome")
    assert session.line_outcome is not None and session.playback is session.line_outcome.playback
    assert session.clock.playing and session.outcome is None  # the batch side is untouched
    assert session.request_line(LINE2) is not None  # not busy any more
    session.close()


def test_a_camera_past_every_reach_is_refused_when_the_line_is_laid_out_before_any_run():
    rec = LineRecorder()
    session = Session(files=scene_files(), listener=rec)
    session.request_line_cell(replace(LINE2, camera_at_m=1.8)).result(timeout=120)  # reach ends near 1.7 m
    session.close()
    # named as the page's box, not as the scene's field camera.at_m
    assert any(e.startswith("Camera at: 1.8 m is downstream of everything") for e in rec.errors()), rec.errors()
    assert session.line_cell is None


def test_a_batch_cell_and_a_line_requested_back_to_back_are_both_loaded():
    from app.ui.controls import SceneSettings

    rec = LineRecorder()
    session = Session(files=scene_files(), listener=rec)
    session.request_cell(SceneSettings(scene="paper.json", scene_seed=1, n_cubes=9, robot="arm4", speed=0.03))
    session.request_line_cell(LINE2)
    session.when_idle().result(timeout=120)
    session.close()
    assert session.cell is not None and session.line_cell is not None  # neither request skipped the other


def test_a_layout_the_line_refuses_is_reported_not_raised():
    rec = LineRecorder()
    session = Session(files=scene_files(), listener=rec)
    session.request_line(replace(LINE2, camera_at_m=4.9)).result(timeout=120)
    session.close()
    assert "Camera at must be from 0 to 1.9 m (the belt's length), got 4.9" in rec.errors(), rec.errors()
    assert session.line_outcome is None


class CancellingLineRecorder(LineRecorder):
    """Presses Cancel as soon as the line starts running."""

    session: Session | None = None

    def show_status(self, text, fraction):
        self.calls.append(("show_status", (text, fraction)))
        if text.startswith("running the line") and self.session is not None:
            self.session.cancel()


def test_cancel_stops_a_line_run_and_leaves_nothing_behind():
    rec = CancellingLineRecorder()
    session = Session(files=scene_files(), listener=rec)
    rec.session = session
    session.request_line(replace(LINE2, duration_s=600.0)).result(timeout=120)  # stopped long before its end
    assert ("show_status", ("cancelled", None)) in rec.calls
    assert session.line_outcome is None and not session.busy
    session.close()


def test_a_report_downloaded_after_edits_on_the_page_reruns_through_the_cli(tmp_path: Path):
    """The page's edits (belt speed, feed rate, mix, camera, robot models) travel in the report's inputs:
    `sortcell line --from-report` on the downloaded report runs the same line, cube for cube."""
    edited = replace(
        LINE2,
        speed=0.2,
        rate_per_s=2.0,
        mix=(0.6, 0.2, 0.2),
        camera_at_m=0.15,
        duration_s=10.0,
        compare=NO_COMPARISON,
    )
    done = run_line_outcome(load_line_cell(edited, scene_files()), lambda _text, _fraction: None, scene_files())
    page = json.loads(report_json_bytes(done.main.report))
    assert (
        page["inputs"]["scene"]["conveyor"]["speed"] == 0.2 and page["inputs"]["scene"]["feed"]["rate_per_s"] == 2
    )
    (tmp_path / "page.json").write_text(json.dumps(page))
    out = tmp_path / "cli.json"
    res = sortcell("line", "--from-report", str(tmp_path / "page.json"), "--json", str(out), timeout=300)
    assert res.returncode == 0, res.stderr
    cli = json.loads(out.read_text())
    assert cli["cubes"] == page["cubes"] and cli["kpi"] == page["kpi"] and cli["inputs"] == page["inputs"]


def test_the_readout_gives_net_value_purity_and_failed_grips_of_a_camera_that_errs():
    """A run of scenes/line-vision.json's line: the readout's net value, purity and failed grips are the report's,
    and a cube whose grip failed is never shown in a bin by the robot that failed it."""
    from dataclasses import replace

    settings = replace(LINE2, scene="line-vision.json", compare=NO_COMPARISON, duration_s=30.0, seed=8)
    result = run_line_outcome(
        load_line_cell(settings, scene_files()), lambda _text, _fraction: None, scene_files()
    )
    kpi = result.main.report["kpi"]
    assert kpi["missorted"] > 0 and kpi["failed_grips"] > 0
    md = kpi_markdown(result.main, None, 1.0)
    assert f"**Net value {kpi['net_value']:g}**" in md
    assert f"purity {100 * kpi['purity']:.1f} %" in md and f"{kpi['failed_grips']} failed grips" in md
    run = result.main.run
    ids = [c.id for c in run.scene.cubes]
    for a, r in enumerate(run.robots):
        for cid in r.failed:
            carry = result.playback.carries.get(ids.index(cid))
            assert carry is None or result.playback._carrier[ids.index(cid)] != a


# ------------------------------------------------------------------------------------------ set-up
MATERIALS = ("plastic", "wood", "metal")


@pytest.mark.parametrize(
    ("shares", "total"),
    [(("0.5", "0.5", "0.5"), "1.5"), (("0.33", "0.33", "0.33"), "0.99"), (("0", "0", "0"), "0"),
     (("1", "0.00001", "0"), "1.00001")],
)  # fmt: skip
def test_a_mix_that_does_not_sum_to_one_is_refused_naming_its_boxes_and_the_sum(shares, total):
    with pytest.raises(InputError) as err:
        parse(mix=dict(zip(MATERIALS, shares, strict=True)))
    assert str(err.value) == f"Mix: plastic, Mix: wood, Mix: metal must sum to 1 (they sum to {total})"


def test_a_mix_that_sums_to_one_is_run_as_typed_not_normalised():
    settings = parse(mix={"plastic": "0.1", "wood": "0.2", "metal": "0.7"})  # 0.1 + 0.2 + 0.7 < 1 in floats
    assert settings.mix == (0.1, 0.2, 0.7)
    feed = build_line_scene(settings, scene_files()).feed
    assert feed is not None and feed.mix == {"plastic": 0.1, "wood": 0.2, "metal": 0.7}


INTERNAL = re.compile(r"camera_at_m|camera\.at_m|rate_per_s|speed:|models|robots\[|mix\b|\(as set up")


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"camera_at_m": 3.0}, "Camera at must be from 0 to 1.9 m (the belt's length), got 3"),
        ({"camera_at_m": 1.8}, "Camera at: 1.8 m is downstream of everything any robot can reach"),
        ({"speed": 0.005, "rate_per_s": 10.0}, "Feed rate: 10 cubes/s cannot enter a 0.005 m/s belt one after"),
        (
            {"models": ("arm4", "arm4"), "speed": 1.0},
            "Robot 1, Robot 2: the arm4 reaches no part of the belt at 1 m/s",
        ),
        (
            {"models": ("scara4", "gantry4"), "speed": 1.0},
            "Robot 1: the scara4 reaches no part of the belt at 1 m/s",
        ),
    ],
    ids=["camera-past-the-belt", "camera-past-every-reach", "rate-the-belt-cannot-carry", "arm4s", "scara4"],
)
def test_a_layout_refused_before_any_run_names_the_pages_boxes_in_one_line(changes, message):
    with pytest.raises(SceneError) as err:
        load_line_cell(replace(LINE2, **changes), scene_files())
    text = str(err.value)
    assert text.startswith(message) and "\n" not in text
    assert INTERNAL.search(text) is None, text


@pytest.mark.parametrize(
    ("said", "shown"),
    [
        (
            "line-2.json (as set up on the page): robots[1] (r2): its body overlaps robot r1's at rest "
            "(both at home)",
            "Robot 2 (r2): its body overlaps robot r1's at rest (both at home)",
        ),
        (
            "line-2.json (as set up on the page): robots[2].bins[0]: robot r2's arm passes through robot r3's "
            "plastic bin on its way to the belt",
            "Robot 3: robot r2's arm passes through robot r3's plastic bin on its way to the belt",
        ),
        ("layout: feed.mix.wood: no bin for material 'wood'", "Mix: wood: no bin for material 'wood'"),
        (
            "layout: feed.mix: the shares sum to 1.5, not 1",
            "Mix: plastic, Mix: wood, Mix: metal: the shares sum to 1.5, not 1",
        ),
        ("speed: must be from 0.005 to 1 m/s, got 2", "Line belt speed must be from 0.005 to 1 m/s, got 2"),
    ],
)
def test_the_engines_refusals_of_a_layout_are_said_with_the_pages_boxes(said, shown):
    assert page_message(said, LINE2, list(MATERIALS)) == shown


def test_compare_with_offers_only_what_differs_from_the_run():
    choices = comparison_choices(2, POLICIES, ["line-3.json"], policy="coordinated")
    others = [f"policy: {p}" for p in POLICIES if p != "coordinated"]
    assert choices == [NO_COMPARISON, *others, "robots: 1", "layout: line-3.json"]
    lines = {label: load_scene(path) for label, path in line_files(scene_files()).items()}
    # line-vision.json has line-2.json's robots and bins (and a camera that errs): no other layout
    assert set(same_layouts(lines["line-2.json"], lines)) == {"line-2.json", "line-vision.json"}
    assert set(same_layouts(lines["line-3.json"], lines)) == {"line-3.json"}


def test_download_names_say_the_line_without_spaces_or_semicolons(outcome: LineOutcome):
    assert outcome.download_name("report.json") == "line-2_2-robots_scara4-scara4_seed1_report.json"
    edited = replace(LINE2, speed=0.2, rate_per_s=2.0)
    name = build_line_scene(edited, scene_files()).name  # an edited line's own name has both
    assert " " in name and ";" in name and file_stem(edited) == "line-2_2-robots_scara4-scara4_seed1"
    odd = replace(LINE2, scene="/home/me/my line; v2.json", models=("arm4",), seed=7)
    assert file_stem(odd) == "my-line-v2_1-robot_arm4_seed7"
    assert file_stem(odd, seed=False) == "my-line-v2_1-robot_arm4"


def _project(eye: np.ndarray, look: np.ndarray, points: np.ndarray, fov: float, aspect: float) -> np.ndarray:
    """Points (N, 3) on a camera's image, (N, 2) in [-1, 1] across the canvas: a pinhole with world z up."""
    f = (look - eye) / np.linalg.norm(look - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = points - eye
    z = d @ f
    assert np.all(z > 0), "a point behind the camera"
    return np.stack([(d @ r) / z / (np.tan(fov / 2) * aspect), (d @ u) / z / np.tan(fov / 2)], axis=1)


def line_landmarks(scene) -> np.ndarray:
    """What a view of a line must show, stated without the view's own spheres: the belt's top corners,
    every robot's base, every bin's corners, and each tool at home by the robot's own FK."""
    conv = scene.conveyor
    pts = [e + s * conv.lateral * conv.width / 2 for e in (conv.start_xyz, conv.end_xyz) for s in (-1, 1)]
    for r in scene.robots:
        pts.append(np.asarray(r.base_xyz))
        pts += [b.center_xyz + (np.array(c) - 0.5) * b.size_xyz for b in r.bins for c in np.ndindex(2, 2, 2)]
        kin = Problem(scene.for_robot(r.id), cubes=()).kin
        pts.append(kin.fk(load_robot(r.model).home_q)[:3, 3])
    return np.array(pts)


@pytest.mark.parametrize(("width", "height"), [(1280, 800), (1600, 1000), (800, 600)])
def test_the_fitted_view_holds_a_four_robot_line_on_the_canvas(width: int, height: int):
    from app.ui.cell import camera_view

    cell = load_line_cell(replace(LINE2, models=("scara4",) * 4), scene_files())
    fov, aspect = 0.873, width / height
    points = line_landmarks(cell.scene)
    fit = fit_view(cell.scene, cell.view_spheres, fov=fov, aspect=aspect, width_px=width)
    eye, look = (np.array(v) for v in fit)
    xy = _project(eye, look, points, fov, aspect)
    assert np.abs(xy).max() <= 1  # the panels dock beside the canvas: all of it is the view's
    # and 100 px free on the right, where the labels of the last robot's bins run (x in [-1, 1] spans `width`)
    assert (1 - xy[:, 0].max()) * width / 2 >= 100 - 1e-6
    assert xy[:, 0].max() - xy[:, 0].min() > 1.0  # and fills the view: not a speck in the distance
    old = _project(*(np.array(v) for v in camera_view(cell.scene)), points, fov, aspect)
    assert np.abs(old).max() > 1  # the view before: part of the line out of sight


# ------------------------------------------------------------------------------------------ the page
@pytest.fixture(scope="module")
def planner():
    server = start(port=0)
    yield server
    server.stop()


def _wait(condition, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


@pytest.fixture
def line_page(planner, monkeypatch):
    """A tab of the in-process server in line mode, line-2.json laid out; what it is sent to download is
    kept in `page.sent` (name, bytes)."""
    before = set(planner.pages())
    tab = HeadlessTab(planner.port)
    _wait(lambda: set(planner.pages()) - before)
    (cid,) = set(planner.pages()) - before
    page = planner.pages()[cid]
    sent: list[tuple[str, bytes]] = []
    monkeypatch.setattr(page.client, "send_file_download", lambda name, content, **_: sent.append((name, content)))
    page.sent = sent
    page.tab = tab
    page.on_mode(LINE)
    page.session.when_idle().result(timeout=60)
    _wait(lambda: page.session.line_cell is not None)
    yield page
    tab.close()


def _idle(page) -> None:
    page.session.when_idle().result(timeout=120)


def test_the_page_has_a_mix_box_per_material_and_refuses_a_mix_not_summing_to_one(line_page):
    lp = line_page.panel.line
    assert [lp.mix_boxes[m].label for m in lp.materials] == ["Mix: plastic", "Mix: wood", "Mix: metal"]
    assert [lp.mix_boxes[m].value for m in MATERIALS] == ["0.5", "0.3", "0.2"]  # line-2.json's feed
    laid_out = line_page.session.line_cell
    lp.mix_boxes["wood"].value = "0.4"
    line_page.on_line_layout_changed()
    _idle(line_page)
    assert (
        lp.error.visible
        and "Mix: plastic, Mix: wood, Mix: metal must sum to 1 (they sum to 1.1)" in lp.error.content
    )
    assert line_page.session.line_cell is laid_out  # nothing laid out: no silent normalising
    lp.mix_boxes["plastic"].value = "0.4"
    line_page.on_line_layout_changed()
    _idle(line_page)
    assert not lp.error.visible
    feed = line_page.session.line_cell.scene.feed
    assert feed is not None and feed.mix == {"plastic": 0.4, "wood": 0.4, "metal": 0.2}


def test_compare_with_falls_back_to_nothing_when_it_becomes_the_run_itself(line_page):
    lp = line_page.panel.line
    assert "policy: coordinated" not in lp.compare.options and "policy: independent" in lp.compare.options
    assert "layout: line-3.json" in lp.compare.options
    assert "layout: line-2.json" not in lp.compare.options and "layout: line-vision.json" not in lp.compare.options
    lp.compare.value = "policy: independent"
    lp.policy.value = "independent"
    line_page.on_line_policy_changed()
    assert lp.compare.value == NO_COMPARISON and "policy: independent" not in lp.compare.options
    assert "policy: coordinated" in lp.compare.options
    lp.compare.value = "layout: line-3.json"
    lp.scene.value = "line-3.json"
    line_page.on_line_scene_changed()
    _idle(line_page)
    assert lp.compare.value == NO_COMPARISON and "layout: line-3.json" not in lp.compare.options
    assert "layout: line-2.json" in lp.compare.options and "layout: line-vision.json" in lp.compare.options


def test_the_view_is_fitted_to_the_line_each_time_it_is_laid_out(line_page):
    lp, camera = line_page.panel.line, line_page.client.camera
    lp.n_robots.value = "4"
    line_page.on_line_robots_changed()
    _idle(line_page)
    cell = line_page.session.line_cell
    assert len(cell.scene.robots) == 4
    fov, aspect = camera.fov, camera.aspect  # as the tab reported them
    eye, look = fit_view(cell.scene, cell.view_spheres, fov=fov, aspect=aspect, width_px=camera.image_width)
    assert np.allclose(camera.position, eye) and np.allclose(camera.look_at, look)
    xy = _project(np.asarray(camera.position), np.asarray(camera.look_at), line_landmarks(cell.scene), fov, aspect)
    assert np.abs(xy).max() <= 1  # every robot and the whole belt on the tab's canvas
    camera.position, camera.look_at = (5.0, 5.0, 5.0), (5.0, 5.0, 0.0)  # the person looks elsewhere
    line_page.on_fit_view()  # and presses Fit view
    assert np.allclose(camera.position, eye) and np.allclose(camera.look_at, look)


def test_the_view_is_fitted_again_when_the_canvas_changes_shape_until_the_person_moves_it(line_page, monkeypatch):
    import app.ui.app as page_module

    camera, tab, cell = line_page.client.camera, line_page.tab, line_page.session.line_cell

    def fitted(width: int, height: int) -> np.ndarray:
        eye, _ = fit_view(cell.scene, cell.view_spheres, fov=camera.fov, aspect=width / height, width_px=width)
        return np.array(eye)

    assert np.allclose(camera.position, fitted(800, 600))  # the tab's first canvas
    tab.send_camera(position=camera.position, look_at=camera.look_at, width=400, height=600)  # a panel docked
    _wait(lambda: np.allclose(camera.position, fitted(400, 600)))
    monkeypatch.setattr(page_module, "FIT_ECHO_S", 0.0)  # no report is taken for the view before a fit
    tab.send_camera(position=(5.0, 5.0, 5.0), look_at=(5.0, 5.0, 0.0), width=400, height=600)  # the person moves
    _wait(lambda: camera.image_width == 400 and np.allclose(camera.position, (5.0, 5.0, 5.0)))
    tab.send_camera(position=(5.0, 5.0, 5.0), look_at=(5.0, 5.0, 0.0), width=800, height=600)  # then resizes
    _wait(lambda: camera.image_width == 800)
    time.sleep(0.3)
    assert np.allclose(camera.position, (5.0, 5.0, 5.0))  # their view is left alone
    line_page.on_fit_view()
    assert np.allclose(camera.position, fitted(800, 600))


@pytest.mark.slow
def test_the_saved_line_scene_runs_through_the_cli_to_the_pages_kpis(line_page, tmp_path: Path):
    """Edit the line, run it, save its scene and its report: `sortcell line --scene saved.json` with the
    settings the page says gives the page's KPIs, and the report embeds the very scene saved."""
    lp = line_page.panel.line
    lp.n_robots.value = "3"
    line_page.on_line_robots_changed()
    lp.models[2].value = "gantry4"
    for box, value in ((lp.speed, "0.2"), (lp.rate, "2"), (lp.camera, "0.15"), (lp.duration, "8")):
        box.value = value
    for m, share in zip(MATERIALS, ("0.6", "0.25", "0.15"), strict=True):
        lp.mix_boxes[m].value = share
    lp.planner.value = "greedy"
    lp.seed.value = "3"
    line_page.on_line_layout_changed()
    assert line_page.on_run_line()
    _wait(lambda: line_page.session.line_outcome is not None, timeout=300)
    _idle(line_page)
    name = line_page.save_line_scene()
    line_page.download_line("report")
    (scene_name, scene_bytes), (report_name, report_bytes) = line_page.sent
    assert (scene_name, report_name) == (name, "line-2_3-robots_scara4-scara4-gantry4_seed3_report.json")
    assert scene_name == "line-2_3-robots_scara4-scara4-gantry4_scene.json"
    saved, page = json.loads(scene_bytes), json.loads(report_bytes)
    assert saved["format"] == "sortcell.scene/2" and [r["model"] for r in saved["robots"]] == [
        "scara4",
        "scara4",
        "gantry4",
    ]
    assert page["inputs"]["scene"] == saved  # the report records the edits that made it
    (tmp_path / scene_name).write_text(scene_bytes.decode())
    command = re.search(r"`(sortcell line [^`]*)`", lp.status.content)
    assert command is not None, lp.status.content
    args = command[1].split()[2:]
    assert args == ["--scene", scene_name, "--duration", "8", "--seed", "3", "--policy", "coordinated",
                    "--planner", "greedy"]  # fmt: skip
    done = sortcell("line", *args, "--json", "cli.json", cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr
    cli = json.loads((tmp_path / "cli.json").read_text())
    assert cli["kpi"] == page["kpi"] and cli["steady"] == page["steady"] and cli["cubes"] == page["cubes"]


def test_a_compared_layout_the_belt_refuses_is_refused_naming_compare_with_before_any_run():
    settings = replace(LINE2, speed=0.5, rate_per_s=1.0, duration_s=2.0, compare="layout: line-3.json")
    said: list[str] = []
    with pytest.raises(SceneError) as err:
        run_line_outcome(
            load_line_cell(settings, scene_files()), lambda text, _f: said.append(text), scene_files()
        )
    assert str(err.value).startswith("Compare with (layout: line-3.json): its robot r3: the gantry4 at ")
    assert str(err.value).endswith("reaches no part of the belt") and INTERNAL.search(str(err.value)) is None
    assert said == []  # neither run started
