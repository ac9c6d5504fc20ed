"""Each robot's timeline as a Gantt chart in the page: one row per robot of what its arm was doing, over the
run, and under the rows a time axis with a playhead at the playback time.

The chart is SVG in an HTML element, drawn from the line report's `robots[].timeline` (the kinds of
app.line.timeline, the colours of the report's own Gantt figure). A long run has thousands of intervals
while the chart is a few hundred pixels wide: each pixel column takes the kind that covers most of it, and
equal neighbours are joined, so a row is at most one rectangle a pixel however long the run. The rows are sent
once a run; only the small axis follows the playback.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.line.report import KIND_COLOURS
from app.line.timeline import KINDS

GANTT_WIDTH_PX = 440  # the chart's own width (it scales to its element's width)
LABEL_PX = 36  # the robot ids' column, left of the rows
RIGHT_PX = 14  # free right of the rows, for the last tick's label
ROW_PX, ROW_GAP_PX, AXIS_PX = 18, 6, 26


@dataclass(frozen=True, kw_only=True)
class GanttRow:
    """One robot's row: (kind, first column, columns) runs on the chart's grid of one column a pixel."""

    robot: str
    runs: tuple[tuple[str, int, int], ...]


def pixel_runs(timeline: Sequence[Mapping[str, Any]], span_s: float, columns: int) -> list[tuple[str, int, int]]:
    """A timeline (intervals of `kind` from `from_s` to `to_s`) on `columns` equal columns of [0, span_s]: each
    column takes the kind covering most of it (the first in KINDS on a tie; none for a column no interval
    covers), equal neighbours joined, as (kind, first column, number of columns)."""
    if span_s <= 0 or columns <= 0:
        return []
    edges = np.linspace(0.0, span_s, columns + 1)
    cover = np.zeros((len(KINDS), columns))
    for iv in timeline:
        a, b = float(iv["from_s"]), float(iv["to_s"])
        overlap = np.clip(np.minimum(edges[1:], b) - np.maximum(edges[:-1], a), 0.0, None)
        cover[KINDS.index(iv["kind"])] += overlap
    best = np.argmax(cover, axis=0)
    covered = cover.max(axis=0) > 0
    runs: list[tuple[str, int, int]] = []
    for col in range(columns):
        if not covered[col]:
            continue
        kind = KINDS[int(best[col])]
        if runs and runs[-1][0] == kind and runs[-1][1] + runs[-1][2] == col:
            runs[-1] = (kind, runs[-1][1], runs[-1][2] + 1)
        else:
            runs.append((kind, col, 1))
    return runs


def gantt_rows(report: Mapping[str, Any], span_s: float) -> list[GanttRow]:
    """The report's robots, upstream first, each as its row of pixel runs over [0, span_s] (the charts' span:
    a compared run may end after this one)."""
    columns = GANTT_WIDTH_PX - LABEL_PX - RIGHT_PX
    return [
        GanttRow(robot=r["id"], runs=tuple(pixel_runs(r["timeline"], span_s, columns))) for r in report["robots"]
    ]


def _ticks(span_s: float) -> list[float]:
    """Round times along the axis, about five of them."""
    if span_s <= 0:
        return [0.0]
    raw = span_s / 5
    step = next(s * 10**e for e in range(-1, 6) for s in (1, 2, 5) if s * 10**e >= raw)
    return [k * step for k in range(int(span_s / step + 1e-9) + 1)]


def _svg(height: float, body: list[str], label: str) -> str:
    return (
        f'<svg viewBox="0 0 {GANTT_WIDTH_PX} {height}" width="100%" preserveAspectRatio="xMinYMin meet" '
        f'style="display:block;font:11px sans-serif" role="img" aria-label="{label}">{"".join(body)}</svg>'
    )


def gantt_html(rows: Sequence[GanttRow]) -> str:
    """The chart's title, the kinds' legend and the rows as SVG: drawn once a run (the playback moves only the
    axis's playhead, `gantt_axis_html`)."""
    body = []
    for k, row in enumerate(rows):
        y = k * (ROW_PX + ROW_GAP_PX)
        body.append(f'<text x="0" y="{y + ROW_PX * 0.72:.1f}" fill="#333">{html.escape(row.robot)}</text>')
        for kind, first, n in row.runs:
            body.append(
                f'<rect x="{LABEL_PX + first}" y="{y}" width="{n}" height="{ROW_PX}" '
                f'fill="{KIND_COLOURS[kind]}"><title>{kind}</title></rect>'
            )
    legend = "".join(
        f'<span style="white-space:nowrap;margin-right:0.8em"><span style="display:inline-block;width:0.8em;'
        f"height:0.8em;margin-right:0.3em;vertical-align:-0.05em;background:{colour};"
        f'border:1px solid rgba(0,0,0,0.3)"></span>{kind}</span> '
        for kind, colour in KIND_COLOURS.items()
    )
    height = len(rows) * (ROW_PX + ROW_GAP_PX) - ROW_GAP_PX
    return (
        "<div class='sortcell-gantt-chart'>"
        f"<div style='font-size:0.75rem;margin-bottom:0.3em'>{legend}</div>"
        f"<div class='sortcell-gantt'>{_svg(height, body, 'what each robot did, over the run')}</div></div>"
    )


def gantt_axis_html(span_s: float, t: float) -> str:
    """The rows' time axis in s, under them, with a playhead at playback time t: small, so that it can follow
    the playback several times a second."""
    columns = GANTT_WIDTH_PX - LABEL_PX - RIGHT_PX
    scale = columns / span_s if span_s > 0 else 0.0
    body = [f'<line x1="{LABEL_PX}" x2="{LABEL_PX + columns}" y1="1" y2="1" stroke="#666"/>']
    for tick in _ticks(span_s):
        x = LABEL_PX + tick * scale
        body.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="1" y2="5" stroke="#666"/>')
        anchor = "start" if tick == 0 else "middle"
        body.append(f'<text x="{x:.1f}" y="21" text-anchor="{anchor}" fill="#333">{tick:g}</text>')
    body.append('<text x="0" y="21" fill="#555">t (s)</text>')
    cursor = LABEL_PX + min(max(t, 0.0), span_s) * scale
    playhead = f"M {cursor:.1f} 0 l -5 9 l 10 0 z"  # a triangle pointing up at the rows
    body.append(f'<path class="sortcell-gantt-cursor" data-x="{cursor:.1f}" d="{playhead}" fill="#000"/>')
    return f"<div class='sortcell-gantt-axis'>{_svg(AXIS_PX, body, 'the playback time on the run')}</div>"


__all__ = ["GANTT_WIDTH_PX", "GanttRow", "gantt_axis_html", "gantt_html", "gantt_rows", "pixel_runs"]
