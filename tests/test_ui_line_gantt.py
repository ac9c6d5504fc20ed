"""The page's per-robot timeline (app/ui/line_gantt.py): its pixel columns against a brute-force reading of the
intervals, its rows against a real run's report, and its playhead on the playback clock."""

from __future__ import annotations

import re

import numpy as np
import pytest

from app.line.engine import run_line
from app.line.report import KIND_COLOURS, line_report
from app.line.timeline import KINDS
from app.paths import SCENES_DIR
from app.ui.line_gantt import (
    GANTT_WIDTH_PX,
    LABEL_PX,
    RIGHT_PX,
    GanttRow,
    gantt_axis_html,
    gantt_html,
    gantt_rows,
    pixel_runs,
)
from app.world.scene_file import load_scene

COLUMNS = GANTT_WIDTH_PX - LABEL_PX - RIGHT_PX


def random_timeline(rng: np.random.Generator, span: float, n: int) -> list[dict[str, object]]:
    """n intervals of random kinds tiling [0, span] (a neighbour may repeat a kind, as none of the report's do)."""
    cuts = np.sort(rng.uniform(0.0, span, n - 1))
    ends = [0.0, *cuts.tolist(), span]
    kinds = rng.choice(len(KINDS), n)
    return [{"kind": KINDS[k], "from_s": a, "to_s": b} for k, a, b in zip(kinds, ends[:-1], ends[1:], strict=True)]


def brute_force_column_kinds(timeline: list[dict[str, object]], span: float, columns: int) -> list[str | None]:
    """Each column's kind by sampling it at 2,000 points: the kind most of the samples fall in."""
    out: list[str | None] = []
    for col in range(columns):
        ts = (col + (np.arange(2000) + 0.5) / 2000) * span / columns
        counts: dict[str, int] = {}
        for iv in timeline:
            hit = int(np.sum((ts >= iv["from_s"]) & (ts < iv["to_s"])))  # type: ignore[operator]
            if hit:
                counts[str(iv["kind"])] = counts.get(str(iv["kind"]), 0) + hit
        if not counts:
            out.append(None)
            continue
        ranked = sorted(counts.values(), reverse=True)
        if len(ranked) > 1 and ranked[0] - ranked[1] <= 4:  # too close to call by sampling: any of the two
            out.append("tie")
            continue
        out.append(max(counts, key=lambda k: counts[k]))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_each_column_takes_the_kind_covering_most_of_it(seed: int):
    rng = np.random.default_rng(seed)
    span = float(rng.uniform(5.0, 500.0))
    timeline = random_timeline(rng, span, int(rng.integers(2, 300)))
    columns = 60
    runs = pixel_runs(timeline, span, columns)
    shown: list[str | None] = [None] * columns
    for kind, first, n in runs:
        assert n >= 1
        for col in range(first, first + n):
            assert shown[col] is None, "two runs over one column"
            shown[col] = kind
    expected = brute_force_column_kinds(timeline, span, columns)
    for col, (got, want) in enumerate(zip(shown, expected, strict=True)):
        assert want == "tie" or got == want, (col, got, want)
    assert all(a[0] != b[0] or a[1] + a[2] < b[1] for a, b in zip(runs, runs[1:], strict=False))  # joined


def test_a_timeline_that_stops_early_leaves_its_last_columns_empty_and_nothing_is_drawn_for_no_span():
    runs = pixel_runs([{"kind": "move", "from_s": 0.0, "to_s": 5.0}], 10.0, 10)
    assert runs == [("move", 0, 5)]
    assert pixel_runs([{"kind": "move", "from_s": 0.0, "to_s": 5.0}], 0.0, 10) == []


@pytest.fixture(scope="module")
def report():
    scene = load_scene(SCENES_DIR / "line-2.json")
    return line_report(run_line(scene, planner="greedy", duration_s=12.0, seed=3), scene="line-2.json")


def test_the_rows_are_the_reports_robots_and_every_long_interval_shows_its_kind(report):
    rows = gantt_rows(report, report["sim_s"])
    assert [r.robot for r in rows] == [r["id"] for r in report["robots"]]
    px_s = report["sim_s"] / COLUMNS
    for row, robot in zip(rows, report["robots"], strict=True):
        kinds = {}
        for kind, first, n in row.runs:
            kinds.update(dict.fromkeys(range(first, first + n), kind))
        assert sorted(kinds) == list(range(COLUMNS))  # the timeline tiles the run: every column has a kind
        long = [iv for iv in robot["timeline"] if iv["to_s"] - iv["from_s"] > 3 * px_s]
        assert long, "the run has no interval three columns long"
        for iv in long:
            middle = int((iv["from_s"] + iv["to_s"]) / 2 / px_s)
            assert kinds[middle] == iv["kind"], (robot["id"], iv)
        # over the row, a kind's columns are its share of the run, give or take a column per interval
        for kind in KINDS:
            columns = sum(n for k, _, n in row.runs if k == kind)
            count = sum(1 for iv in robot["timeline"] if iv["kind"] == kind)
            share = robot["time_shares"][kind] or 0.0
            assert abs(columns - share * COLUMNS) <= count + 1, (robot["id"], kind)


def test_a_longer_span_leaves_the_rows_empty_after_the_runs_end(report):
    """On the charts' axis, which a compared run may lengthen: the run's columns end at its share of it."""
    span = 2 * float(report["sim_s"])
    for row in gantt_rows(report, span):
        last = max(first + n for _, first, n in row.runs)
        assert last == pytest.approx(COLUMNS / 2, abs=1)


def test_the_playhead_stands_at_the_playback_time_on_the_axis(report):
    span = float(report["sim_s"])
    for t in (0.0, span / 3, span, span + 5):
        (x,) = re.findall(
            r'class="sortcell-gantt-cursor" data-x="([0-9.]+)" d="M ([0-9.]+) ', gantt_axis_html(span, t)
        )
        assert float(x[0]) == float(x[1]) == pytest.approx(LABEL_PX + min(t, span) / span * COLUMNS, abs=0.06)


def test_the_chart_draws_each_run_in_its_kinds_colour(report):
    rows = gantt_rows(report, report["sim_s"])
    svg = gantt_html(rows)
    rects = re.findall(
        r'<rect x="(\d+)" y="(\d+)" width="(\d+)" height="\d+" fill="(#[0-9a-f]{6})"><title>([a-z-]+)<', svg
    )
    assert len(rects) == sum(len(r.runs) for r in rows)
    for _x, _y, _w, colour, kind in rects:
        assert colour == KIND_COLOURS[kind]
    for kind in KIND_COLOURS:  # the legend names every kind
        assert f"</span>{kind}</span>" in svg
    for row in rows:
        assert f">{row.robot}</text>" in svg


def test_a_robot_id_is_escaped_in_the_chart():
    svg = gantt_html([GanttRow(robot="<r1>", runs=(("move", 0, 3),))])
    assert "&lt;r1&gt;" in svg and "<r1>" not in svg
