"""The line's KPI readout at playback time t, per robot and for the line, beside the run compared with."""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from typing import Any

from app.io.stats import ci95
from app.line.curves import KpiCurves, upto
from app.ui.line_work import LineRunView
from app.ui.scoreboard import fmt_value, md_cell, rgb255
from app.world.scene import Material

NO_LINE_RUN = "No line run yet: set the line up and press **Run line**."


def _at(curves: KpiCurves, t: float) -> int | None:
    """Index of the last curve point at or before t, None before the first."""
    n = upto(curves, t)
    return n - 1 if n > 0 else None


def _num(x: float, fmt: str = ".1f") -> str:
    return "—" if not math.isfinite(x) else format(x, fmt)


def _nan(x: float | None) -> float:
    return math.nan if x is None else x


def _pct(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{100 * x:.1f} %"


def swatch(material: str, mat: Material) -> str:
    """A material's name after a square of its colour (the scene's, as its cubes are drawn), for markdown."""
    r, g, b = rgb255(mat.rgb)
    square = (
        f'<span style="display:inline-block;width:0.8em;height:0.8em;margin-right:0.35em;vertical-align:-0.05em;'
        f'background:rgb({r}, {g}, {b});border:1px solid rgba(0, 0, 0, 0.35)"></span>'
    )
    return square + md_cell(material)


SeedsSteady = Sequence[tuple[int, Mapping[str, Any] | None]]  # (stream seed, its report's `steady`)


def kpi_markdown(main: LineRunView, other: LineRunView | None, t: float, seeds: SeedsSteady = ()) -> str:
    """The readout at t: first the whole run's figures (run_lines: value per hour, utilisation and purity,
    what was lost and why; the bins' net value when anything was missorted), then the run's value beside the
    hindsight bound and the compared run, then tables narrow enough for the dashboard: the line, each robot
    and the compared run's line (sorted, value, share; picks and value per minute over the last minute),
    and recovery per material and in total (the line's: a cube is lost by the line, not by one robot)
    beside the compared run's. `seeds`: the steady figures of several stream seeds (the main run's first),
    whose means and 95 % intervals lead the readout."""
    c = main.curves
    k = _at(c, t)
    k_other = _at(other.curves, t) if other is not None else None
    named = [("**line**", "**line**", c, "line", k)]  # (in the first table, in the second, ...)
    for rid in (key for key in c.value if key != "line"):
        model = next(r["model"] for r in main.report["robots"] if r["id"] == rid)
        named.append((f"{rid} ({model})", rid, c, rid, k))
    if other is not None:
        named.append(("*compared*", "*compared*", other.curves, "line", k_other))

    def share(curves: KpiCurves, key: str, k: int) -> str:
        """A robot's part of its line's value so far."""
        line = curves.value["line"][k]
        return "—" if key == "line" or line <= 0 else f"{100 * curves.value[key][k] / line:.0f} %"

    unit = main.report["value_unit"]
    counts = [f"| at t = {t:.1f} s | sorted | value ({unit}) | share |", "|---|---:|---:|---:|"]
    rates = [f"| last minute | picks/min | {unit}/min |", "|---|---:|---:|"]
    for name, short, curves, key, at in named:
        if at is None:
            counts.append(f"| {name} | 0 | 0 | — |")
            rates.append(f"| {short} | — | — |")
            continue
        value = fmt_value(curves.value[key][at])
        counts.append(f"| {name} | {curves.sorted[key][at]:.0f} | {value} | {share(curves, key, at)} |")
        rates.append(
            f"| {short} | {_num(curves.picks_per_min[key][at])} | {_num(curves.value_per_min[key][at])} |"
        )
    mats = list(c.recovery_per_material)
    runs = [(c, k)] + ([(other.curves, k_other)] if other is not None else [])
    rec = [
        "| recovery | line |" + (" *compared* |" if other is not None else ""),
        "|---|---:|" + "---:|" * (len(runs) - 1),
    ]
    for m in [*mats, None]:
        vals = [
            math.nan if at is None else (curves.recovery[at] if m is None else curves.recovery_per_material[m][at])
            for curves, at in runs
        ]
        name = swatch(m, main.run.scene.materials[m]) if m is not None else "**total**"
        rec.append(f"| {name} | " + " | ".join(_pct(v) for v in vals) + " |")
    kpi = main.report["kpi"]
    head = (
        f"**Line value {fmt_value(main.run.value)}** ({main.label}): {kpi['sorted']} of {kpi['fed']} cubes "
        f"sorted over {main.report['sim_s']:.0f} s"
    )
    hindsight = main.report.get("hindsight")
    if hindsight is not None:
        if hindsight["value"] is not None:
            ratio = hindsight["ratio"]
            head += f" · hindsight bound {fmt_value(hindsight['value'])}" + (
                f" (online / bound {ratio:.3f})" if ratio is not None else ""
            )
        else:
            head += f" · no hindsight bound: {hindsight['refused']}"
    if other is not None:
        head += f" · compared: {other.label}, value {fmt_value(other.run.value)}"
    blocks = run_lines(main, other)
    if len(seeds) > 1:  # the seeds' figures first; the run on show is the first seed's
        blocks = [seeds_line(seeds, main.report["value_unit"]), f"Seed {seeds[0][0]}: {blocks[0]}", *blocks[1:]]
    bins = _bins_line(main, other)
    if bins:
        blocks.append(bins)
    blocks.append(head)
    return "\n\n".join([*blocks, "\n".join(counts), "\n".join(rates), "\n".join(rec)])


def _unit(unit: str, x: float) -> str:
    """The value unit for an amount: "1 point", "2 points"."""
    return unit[:-1] if x == 1 and unit.endswith("s") else unit


def _per_h(x: float) -> str:
    return f"{x:,.0f}" if abs(x) >= 100 else f"{x:,.3g}"


def mean_interval(xs: Sequence[float]) -> tuple[float, float | None]:
    """The mean of `xs` and the half-width of its 95 % Student-t interval (None below two values), as
    `sortcell line --seeds` gives them."""
    return statistics.fmean(xs), ci95(xs)


def seeds_line(seeds: SeedsSteady, unit: str) -> str:
    """The steady figures over several stream seeds: each one's mean [95 % interval], over the seeds whose run
    had a steady window (a feed too short to reach the last robot has none)."""
    first, last = seeds[0][0], seeds[-1][0]
    done = [st for _, st in seeds if st is not None]
    span = f"over {len(seeds)} stream seeds ({first}–{last})"
    if not done:
        return f"**Value per hour over the seeds**: none {span} (no run's feed reached the last robot)"

    def figure(key: str, share: bool) -> str:
        xs = [float(st[key]) for st in done if st.get(key) is not None]
        if not xs:
            return "—"
        mean, half = mean_interval(xs)
        show = (lambda x: f"{100 * x:.1f} %") if share else _per_h
        return show(mean) + ("" if half is None else f" [{show(mean - half)} – {show(mean + half)}]")

    text = (
        f"**Value per hour {figure('value_per_h', False)}** {unit}/h {span}, steady, mean [95 % interval]: "
        f"{figure('picks_per_h', False)} picks/h, recovery {figure('recovery', True)}"
    )
    if len(done) < len(seeds):
        text += f" ({len(seeds) - len(done)} seeds without a steady window left out)"
    return text


def run_lines(main: LineRunView, other: LineRunView | None) -> list[str]:
    """The whole run's figures, from its report, as `sortcell line` gives them: the steady value per hour
    (`steady`: once the feed has reached every robot, until it stops), the utilisation of the line and of
    each robot and the purity of its bins over the run (`kpi`), and why cubes were lost (`kpi.lost_because`,
    the reasons that occurred)."""
    report, unit = main.report, main.report["value_unit"]
    st, kpi = report["steady"], report["kpi"]
    if st is None:
        per_h = "**Value per hour**: none (the feed stopped before it had reached the last robot: feed for longer)"
    else:
        per_h = (
            f"**Value per hour {_per_h(st['value_per_h'])}** {unit}/h (steady, {st['from_s']:g}–{st['to_s']:g} s: "
            f"{_per_h(st['picks_per_h'])} picks/h, recovery {_pct(_nan(st['recovery']))})"
        )
    if other is not None:
        ost = other.report["steady"]
        per_h += f" · compared: {_per_h(ost['value_per_h']) + f' {unit}/h' if ost is not None else 'none'}"
    robots = ", ".join(f"{r['id']} {_pct(_nan(r['utilisation']))}" for r in report["robots"])
    use = f"**Utilisation {_pct(_nan(kpi['utilisation']))}**"
    if len(report["robots"]) > 1:
        use += f" ({robots})"
    use += f" · **purity {_pct(_nan(kpi['purity']))}**"
    if kpi["lost"] == 0:
        lost = f"**Lost 0** of {kpi['fed']} cubes"
    else:
        why = ", ".join(f"{n} {reason}" for reason, n in kpi["lost_because"].items() if n)
        worth = fmt_value(kpi["lost_value"])
        lost = f"**Lost {kpi['lost']}** of {kpi['fed']} cubes ({worth} {_unit(unit, kpi['lost_value'])}): {why}"
    return [per_h, use, lost]


def _bins_line(main: LineRunView, other: LineRunView | None) -> str:
    """The run's net value and the purity of its bins, when the camera or the gripper erred (a missort or a
    failed grip): what a buyer of the bales pays for. Empty for a run where every cube landed right."""
    kpi = main.report["kpi"]
    if not kpi.get("missorted") and not kpi.get("failed_grips"):
        return ""
    per_bin = ", ".join(
        f"{m} {_pct(b['purity'])}" for m, b in kpi["per_bin"].items() if b["purity"] is not None
    )  # fmt: skip
    text = (
        f"**Net value {fmt_value(kpi['net_value'])}** (value {fmt_value(kpi['value'])} less "
        f"{fmt_value(kpi['penalty'])} for {kpi['missorted']} missorted) · purity of each bin: {per_bin} · "
        f"{kpi['failed_grips']} failed grips"
    )
    if other is not None and "net_value" in other.report["kpi"]:
        ok = other.report["kpi"]
        text += f" · compared: net value {fmt_value(ok['net_value'])}, purity {_pct(_nan(ok['purity']))}"
    return text
