"""A line report's KPIs as curves over time, for the line and robot by robot, and as one CSV.

The curves are app.line.report.kpi_series at one point a second, from the report's cube log alone; the
browser draws them up to its playback time and offers them as a download. Two runs compared (another
policy or layout on the same stream) end at different times: `on_clock` puts a run on any time grid.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.line.report import kpi_series

CURVE_STEP_S = 1.0  # s: a point a second


@dataclass(frozen=True, kw_only=True)
class KpiCurves:
    """A run's KPIs over time at CURVE_STEP_S: for the line, per robot (by id), and recovery per material
    (recovery is the line's: a cube is lost by the line, not by one robot).

    Every array is aligned with `t` (s); recovery is NaN while no cube's outcome is decided.
    """

    label: str
    t: np.ndarray
    value: dict[str, np.ndarray]  # "line" and robot ids -> value sorted so far
    sorted: dict[str, np.ndarray]  # cubes sorted so far
    value_per_min: dict[str, np.ndarray]
    picks_per_min: dict[str, np.ndarray]
    recovery: np.ndarray
    recovery_per_material: dict[str, np.ndarray]


def _floats(xs: Sequence[float | None]) -> np.ndarray:
    return np.asarray([np.nan if x is None else x for x in xs], dtype=float)


def kpi_curves(report: Mapping[str, Any], label: str) -> KpiCurves:
    """The report's KPIs over time from its cube log (app.line.report.kpi_series), robot by robot too.

    A robot's curves count the cubes it sorted, over the same clock as the line's (every cube's span)."""
    cubes = list(report["cubes"])
    materials = list(report["kpi"]["per_material"])
    line = kpi_series(cubes, materials, step_s=CURVE_STEP_S)
    t = np.asarray(line["t"], dtype=float)
    keys = {"line": cubes}
    for r in report["robots"]:
        # Lost cubes keep the robot's clock running to the line's end; they count for no robot's value.
        keys[r["id"]] = [c if c["robot"] == r["id"] else {**c, "outcome": "lost"} for c in cubes]
    value, done, vpm, ppm = {}, {}, {}, {}
    for key, log in keys.items():
        s = line if key == "line" else kpi_series(log, materials, step_s=CURVE_STEP_S)
        value[key] = _floats(s["value"])
        done[key] = _floats(s["sorted"])
        vpm[key] = _floats(s["value_per_min"])
        ppm[key] = _floats(s["picks_per_min"])
    return KpiCurves(
        label=label,
        t=t,
        value=value,
        sorted=done,
        value_per_min=vpm,
        picks_per_min=ppm,
        recovery=_floats(line["recovery"]),
        recovery_per_material={m: _floats(v) for m, v in line["recovery_per_material"].items()},
    )


def upto(curves: KpiCurves, t: float) -> int:
    """How many points of the curves lie at or before playback time t (s)."""
    return int(np.searchsorted(curves.t, t + 1e-9, side="right"))


def series_csv(curves: Sequence[KpiCurves]) -> str:
    """The KPI curves as CSV: one row per run and time; the line's columns, recovery per material, then
    each robot's (every robot of any run; a run without that robot leaves its cells empty)."""
    materials = list(dict.fromkeys(m for c in curves for m in c.recovery_per_material))
    robots = list(dict.fromkeys(k for c in curves for k in c.value if k != "line"))
    head = ["run", "t_s", "value", "sorted", "value_per_min", "picks_per_min", "recovery"]
    head += [f"recovery_{m}" for m in materials]
    for r in robots:
        head += [f"{r}_value", f"{r}_sorted", f"{r}_value_per_min", f"{r}_picks_per_min"]
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(head)
    for c in curves:
        for k, t in enumerate(c.t):
            row: list[object] = [c.label, f"{t:g}"]
            row += [_cell(c.value["line"][k]), _cell(c.sorted["line"][k])]
            row += [_cell(c.value_per_min["line"][k]), _cell(c.picks_per_min["line"][k]), _cell(c.recovery[k])]
            row += [
                _cell(c.recovery_per_material[m][k]) if m in c.recovery_per_material else "" for m in materials
            ]
            for r in robots:
                if r not in c.value:
                    row += [""] * 4
                    continue
                row += [_cell(c.value[r][k]), _cell(c.sorted[r][k])]
                row += [_cell(c.value_per_min[r][k]), _cell(c.picks_per_min[r][k])]
            w.writerow(row)
    return out.getvalue()


def _cell(x: float) -> str:
    return "" if not np.isfinite(x) else f"{x:.6g}"


def on_clock(t: np.ndarray, y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A curve (t, y) read on times x: its last point at or before each x; NaN before its first point
    and after its last (a run that had ended has no value to show)."""
    x = np.asarray(x, dtype=float)
    if len(t) == 0:
        return np.full(len(x), np.nan)
    k = np.searchsorted(t, x + 1e-9, side="right") - 1
    out = np.where(k >= 0, np.asarray(y, dtype=float)[np.clip(k, 0, None)], np.nan)
    return np.where(x > t[-1] + 1e-9, np.nan, out)
