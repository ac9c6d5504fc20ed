"""Work is kept: Run line again makes only the runs whose settings changed, and its progress says which run."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import pytest

import app.ui.line_work as line_work
from app.line.engine import LineRun, run_line
from app.line.hindsight import hindsight
from app.line.report import line_report
from app.planning.problem import ProblemSettings
from app.ui.controls import NO_COMPARISON, LineSettings, scene_files
from app.ui.line_work import LineOutcome, build_line_scene
from app.ui.session import LINE, Session
from app.world.scene import Scene
from tests.test_ui_line import LINE2, LineRecorder

# Two SCARAs on line-2.json, 5 s of feed (a run takes well under a second), no comparison to start with.
PLAIN = replace(LINE2, duration_s=5.0, compare=NO_COMPARISON)
DRAIN = re.compile(r"draining: (\d+) of (\d+) cubes left$")


@pytest.fixture
def engine_runs(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str | None, tuple[str, ...], int]]:
    """Every engine run the page makes, as (policy, robot ids, seed): the engine itself runs as ever."""
    runs: list[tuple[str | None, tuple[str, ...], int]] = []

    def counted(scene: Scene, **kwargs: Any) -> LineRun:
        runs.append((kwargs["policy"], tuple(scene.robot_ids), kwargs["seed"]))
        return run_line(scene, **kwargs)

    monkeypatch.setattr(line_work, "run_line", counted)
    return runs


@pytest.fixture
def tab() -> Iterator[tuple[Session, LineRecorder]]:
    rec = LineRecorder()
    session = Session(files=scene_files(), listener=rec)
    session.set_mode(LINE)
    yield session, rec
    session.close()


def press_run_line(tab: tuple[Session, LineRecorder], settings: LineSettings) -> tuple[LineOutcome, list[tuple]]:
    """Run line with `settings`: the outcome, and what the tab was told during that job."""
    session, rec = tab
    start = len(rec.calls)
    future = session.request_line(settings)
    assert future is not None
    future.result(timeout=120)
    assert rec.errors() == [], rec.errors()
    assert session.line_outcome is not None
    return session.line_outcome, rec.calls[start:]


def statuses(calls: list[tuple]) -> list[tuple[str, float | None]]:
    return [(args[0], args[1]) for name, args in calls if name == "show_status"]


def fresh_report(scene: Scene, settings: LineSettings, policy: str) -> dict[str, Any]:
    """The run of `scene` made afresh, straight through the engine, as `sortcell line` would report it."""
    run = run_line(
        scene,
        planner=settings.planner,
        policy=policy,
        seed=settings.seed,
        duration_s=settings.duration_s,
        settings=ProblemSettings(motion=settings.motion),
    )
    return line_report(run, scene=settings.scene)


def assert_same_kpis(page: dict[str, Any], fresh: dict[str, Any]) -> None:
    assert (page["policy"], page["seed"]) == (fresh["policy"], fresh["seed"])
    assert page["kpi"] == fresh["kpi"] and page["robots"] == fresh["robots"] and page["cubes"] == fresh["cubes"]


def test_choosing_a_comparison_runs_only_the_compared_run_and_keeps_the_first(tab, engine_runs):
    first, _ = press_run_line(tab, PLAIN)
    assert engine_runs == [("coordinated", ("r1", "r2"), 1)] and first.other is None
    scene = build_line_scene(PLAIN, scene_files())

    session, _ = tab
    session.seek(4.0)
    session.set_playing(False)  # the person paused to read t = 4 s
    versus = replace(PLAIN, compare="policy: independent")
    second, _ = press_run_line(tab, versus)
    assert session.clock.t == 4.0 and not session.clock.playing  # the kept run stays where it was read
    assert engine_runs[1:] == [("independent", ("r1", "r2"), 1)]  # the compared run, and only it
    assert second.main.run is first.main.run and second.main is first.main
    assert second.playback is first.playback and second.zip_bytes is first.zip_bytes
    assert second.other is not None
    assert_same_kpis(second.other.report, fresh_report(scene, versus, "independent"))

    fewer = replace(PLAIN, compare="robots: 1")
    third, _ = press_run_line(tab, fewer)
    assert engine_runs[2:] == [("coordinated", ("r1",), 1)]
    assert third.main.run is first.main.run and third.other is not None
    assert_same_kpis(third.other.report, fresh_report(scene.with_robots(["r1"]), fewer, "coordinated"))

    again, _ = press_run_line(tab, fewer)  # nothing changed: nothing runs, both runs kept
    assert engine_runs[3:] == []
    assert again.main is first.main and again.other is third.other

    alone, calls = press_run_line(tab, PLAIN)  # no comparison any more: instant
    assert engine_runs[3:] == [] and alone.main is first.main and alone.other is None
    assert alone.playback is first.playback
    assert statuses(calls)[-1][0].startswith("kept the run (coordinated (r1+r2)): ")


def test_a_run_after_a_seed_change_is_a_new_run_of_that_seed_on_the_kept_line(tab, engine_runs):
    session, rec = tab
    first, _ = press_run_line(tab, PLAIN)
    line = session.line_cell
    assert line is not None
    session.seek(4.0)
    session.set_playing(False)
    reseeded = replace(PLAIN, seed=2)
    second, calls = press_run_line(tab, reseeded)
    assert session.clock.t == 0.0 and session.clock.playing  # a new run plays from its start
    assert engine_runs == [("coordinated", ("r1", "r2"), 1), ("coordinated", ("r1", "r2"), 2)]
    assert second.main.run is not first.main.run and second.playback is not first.playback
    fresh = fresh_report(build_line_scene(PLAIN, scene_files()), reseeded, "coordinated")
    assert_same_kpis(second.main.report, fresh)
    assert second.main.report["cubes"] != first.main.report["cubes"]  # the seed made another stream
    # the line itself is kept (not laid out again), with the new settings: the downloads name the new seed
    assert "show_line_cell" not in [name for name, _ in calls]
    assert session.line_cell is not None and session.line_cell.scene is line.scene
    assert session.line_cell.settings == reseeded and second.download_name("report.json").endswith(
        "_seed2_report.json"
    )
    assert statuses(calls)[-1][0].startswith("ran ")


def test_a_layout_change_drops_the_kept_run(tab, engine_runs):
    session, rec = tab
    first, _ = press_run_line(tab, replace(PLAIN, compare="policy: independent"))
    slower = replace(PLAIN, speed=0.2, compare="policy: independent")
    session.request_line_cell(slower).result(timeout=60)
    assert session.line_outcome is None  # laid out anew: the run on the old belt is gone at once
    assert session.line_cell is not None and session.line_cell.scene is not first.cell.scene
    second, _ = press_run_line(tab, slower)
    assert engine_runs[2:] == [("coordinated", ("r1", "r2"), 1), ("independent", ("r1", "r2"), 1)]
    assert second.main.run is not first.main.run and not second.main_kept and not second.other_kept
    assert second.main.run.scene.conveyor.speed == 0.2


def test_progress_says_which_run_and_the_drain_and_never_moves_back(tab, engine_runs):
    versus = replace(PLAIN, compare="policy: independent")
    outcome, calls = press_run_line(tab, versus)
    said = statuses(calls)
    texts = [text for text, _ in said]
    runs = (outcome.main.run, outcome.other.run if outcome.other is not None else None)
    for k, label, run in ((1, "coordinated (r1+r2)", runs[0]), (2, "independent (r1+r2)", runs[1])):
        assert run is not None
        step = f"running the line, run {k} of 2 ({label})"
        ours = [t for t in texts if t.startswith(step)]
        assert ours and ours[0] == f"{step}: laying out the problem tables"  # said before the engine starts
        kinds = ["drain" if t.startswith(f"{step}, draining: ") else "feed" for t in ours[1:]]
        assert "drain" in kinds and kinds == sorted(kinds, key=["feed", "drain"].index)  # the feed, then the drain
        for t in ours[1:]:
            if (fed := re.search(r": (\d+) s of 5 s simulated, (\d+) of (\d+) cubes decided$", t)) is not None:
                assert int(fed[1]) < 5 and int(fed[2]) <= int(fed[3])
            else:
                drained = DRAIN.search(t)
                assert drained is not None, t
                assert 0 <= int(drained[1]) <= int(drained[2]) <= len(run.cubes)
    fractions = [f for _, f in said if f is not None]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    assert texts[-1].startswith("ran ") and "and run 2 (independent (r1+r2))" in texts[-1]

    _, calls = press_run_line(tab, replace(PLAIN, compare="robots: 1"))
    said = statuses(calls)
    texts = [text for text, _ in said]
    kept = "kept run 1 (coordinated (r1+r2)); running the line, run 2 of 2 (greedy (r1))"
    assert f"{kept}: laying out the problem tables" in texts
    assert any(t.startswith(f"{kept}, draining: ") for t in texts)
    fractions = [f for _, f in said if f is not None]
    assert fractions == sorted(fractions)
    assert (
        texts[-1].startswith("kept run 1 (coordinated (r1+r2)): ") and "; ran run 2 (greedy (r1)) in " in texts[-1]
    )


def test_asking_for_the_hindsight_bound_keeps_both_runs_and_bounds_each(tab, engine_runs):
    short = replace(PLAIN, duration_s=2.0, compare="robots: 1")  # few cubes: the exact bound is solved
    first, _ = press_run_line(tab, short)
    assert first.main.report["hindsight"] is None and first.other is not None
    second, calls = press_run_line(tab, replace(short, hindsight=True))
    assert len(engine_runs) == 2  # no run made again
    assert second.main.run is first.main.run and second.other is not None and second.other.run is first.other.run
    assert second.playback is first.playback
    for view in (second.main, second.other):
        bound = view.report["hindsight"]["value"]
        assert bound is not None and bound >= view.run.value
        assert bound == hindsight(view.run).value
    assert "kept run 1 (coordinated (r1+r2)): solving the hindsight bound" in [t for t, _ in statuses(calls)]
    third, _ = press_run_line(tab, short)  # and dropped again, still without a run
    assert len(engine_runs) == 2 and third.main.run is first.main.run and third.main.report["hindsight"] is None


def test_the_drain_counts_the_cubes_left_down_to_none():
    said: list[tuple[str, float]] = []
    cell = line_work.load_line_cell(PLAIN, scene_files())
    outcome = line_work.run_line_outcome(cell, lambda text, fraction: said.append((text, fraction)), scene_files())
    left = [(int(m[1]), int(m[2])) for t, _ in said if (m := DRAIN.search(t)) is not None]
    assert len(left) >= 2 and all(0 <= n <= seen for n, seen in left)
    assert left[0][0] > 0  # the feed stopped with cubes still on the belt
    assert left[-1] == (0, len(outcome.main.run.cubes))  # the line is drained: every fed cube decided
    fractions = [f for _, f in said]
    assert fractions == sorted(fractions)


def test_the_bar_never_moves_back_though_cubes_are_still_seen_during_the_drain(monkeypatch: pytest.MonkeyPatch):
    """Draining, 3 of 8 seen cubes left, then 6 of 12 (four more came past the camera): fewer done of those
    seen, and yet the bar holds where it was."""

    class Stop(Exception):
        pass

    def engine(scene: Scene, *, on_progress: Any, **kwargs: Any) -> LineRun:
        for decided, seen, t in [(0, 0, 0.0), (2, 4, 3.0), (5, 8, 5.5), (6, 12, 6.0), (12, 12, 8.0)]:
            on_progress(decided, seen, t)
        raise Stop()

    said: list[tuple[str, float]] = []
    monkeypatch.setattr(line_work, "run_line", engine)
    with pytest.raises(Stop):
        line_work.run_line_outcome(
            line_work.load_line_cell(PLAIN, scene_files()), lambda t, f: said.append((t, f)), scene_files()
        )
    assert [t for t, _ in said] == [
        "running the line: laying out the problem tables",
        "running the line: 0 s of 5 s simulated, 0 of 0 cubes decided",
        "running the line: 3 s of 5 s simulated, 2 of 4 cubes decided",
        "running the line, draining: 3 of 8 cubes left",
        "running the line, draining: 6 of 12 cubes left",
        "running the line, draining: 0 of 12 cubes left",
    ]
    fractions = [f for _, f in said]
    assert fractions[4] == fractions[3] and fractions == sorted(fractions)
    assert fractions[-1] == pytest.approx(0.75)  # the run's share of the bar: the programs and playback follow
