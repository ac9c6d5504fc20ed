"""The scoreboard: value sorted per material by playback time t, for the chosen plan, sequential and exact.

Also the Compare-all table and the legend of materials (each one's colour, as the cubes and bins are drawn,
and value). Everything here is numbers and text (markdown, the legend's HTML); nothing draws.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

from app.planning import PlanResult
from app.world.scene import Scene


def fmt_value(x: float) -> str:
    """A value as the scoreboard shows it: whole numbers without decimals."""
    return f"{x:g}" if float(x).is_integer() else f"{x:.2f}"


def md_cell(text: str) -> str:
    """A scene's name (a material's, a robot's) as text in a markdown table cell: the page renders raw HTML in
    markdown, and a `|` would end the cell."""
    return html.escape(text).replace("|", "\\|")


def rgb255(rgb: tuple[float, float, float]) -> tuple[int, int, int]:
    """A material's colour (0-1 per channel) as the cubes, bins and legend are drawn in it (0-255)."""
    return (round(255 * rgb[0]), round(255 * rgb[1]), round(255 * rgb[2]))


def material_text(name: str, value: float, unit: str = "points") -> str:
    """A material and what one cube of it is worth: "plastic · 1 point", "metal · 3 points"."""
    if value == 1 and unit == "points":
        unit = "point"
    return f"{name} · {fmt_value(value)} {unit}"


def legend_html(scene: Scene) -> str:
    """The legend of the scene's materials, in their order: a swatch of each one's colour, its name and value."""
    rows = []
    for name, mat in scene.materials.items():
        r, g, b = rgb255(mat.rgb)
        swatch = (
            f'<span class="sortcell-swatch" style="display:inline-block;width:0.9em;height:0.9em;'
            f"margin-right:0.45em;vertical-align:-0.1em;border-radius:2px;background:rgb({r}, {g}, {b});"
            f'border:1px solid rgba(0, 0, 0, 0.35)"></span>'
        )
        text = html.escape(material_text(name, mat.value, scene.value_unit))
        rows.append(f'<div class="sortcell-legend-entry" data-material="{html.escape(name)}">{swatch}{text}</div>')
    head = '<div class="sortcell-legend" style="font-size:0.875rem;line-height:1.6">'
    return head + '<div style="font-weight:600">Materials</div>' + "".join(rows) + "</div>"


@dataclass(frozen=True, kw_only=True)
class Tally:
    """One plan's score at time t: value released into bins so far, per material and in total."""

    label: str
    per_material: dict[str, float]
    total: float
    picks_done: int
    picks_total: int
    final_value: float
    cycle_time: float  # s, of the whole plan


def tally_at(scene: Scene, result: PlanResult, t: float, label: str | None = None) -> Tally:
    """Count the picks of `result` whose cube has been released by time t (release time <= t)."""
    per_material = dict.fromkeys(scene.materials, 0.0)
    done = 0
    for pk in result.decoded.picks:
        if pk.t_release <= t + 1e-9:
            cube = scene.cubes[pk.cube]
            per_material[cube.material] += scene.value_of(cube)
            done += 1
    return Tally(
        label=label or result.planner,
        per_material=per_material,
        total=sum(per_material.values()),
        picks_done=done,
        picks_total=len(result.decoded.picks),
        final_value=result.value,
        cycle_time=result.decoded.cycle_time,
    )


def optimality_gap(value: float, optimum: float) -> float:
    """How far below the optimum a value is, in % of the optimum (0 when the optimum is 0)."""
    return 0.0 if optimum <= 0 else 100.0 * (optimum - value) / optimum


def scoreboard_markdown(
    scene: Scene,
    planned: PlanResult,
    sequential: PlanResult,
    exact: PlanResult | None,
    t: float,
    *,
    exact_note: str = "",
) -> str:
    """The scoreboard at playback time t: headline (planned value, optimum, gap) and the per-material table."""
    seed = f", seed {planned.seed}" if planned.seed is not None else ""
    head = f"**Planned value: {fmt_value(planned.value)}** ({planned.planner}{seed})"
    if exact is not None:
        gap = optimality_gap(planned.value, exact.value)
        head += f" · exact optimum {fmt_value(exact.value)} · gap {gap:.1f} %"
    else:
        head += f" · exact optimum not available{': ' + exact_note if exact_note else ''}"
    columns = [tally_at(scene, planned, t, f"{planned.planner} (plan)"), tally_at(scene, sequential, t)]
    if exact is not None:
        columns.append(tally_at(scene, exact, t))
    rows = [
        f"| at t = {t:.1f} s | " + " | ".join(c.label for c in columns) + " |",
        "|---|" + "---:|" * len(columns),
    ]
    for name, mat in scene.materials.items():
        cells = " | ".join(fmt_value(c.per_material[name]) for c in columns)
        rows.append(f"| {md_cell(name)} ({fmt_value(mat.value)}) | {cells} |")
    rows.append("| **total** | " + " | ".join(f"**{fmt_value(c.total)}**" for c in columns) + " |")
    rows.append("| picks | " + " | ".join(f"{c.picks_done} / {c.picks_total}" for c in columns) + " |")
    rows.append("| final value | " + " | ".join(fmt_value(c.final_value) for c in columns) + " |")
    rows.append("| cycle time | " + " | ".join(f"{c.cycle_time:.2f} s" for c in columns) + " |")
    return head + "\n\n" + "\n".join(rows)


@dataclass(frozen=True, kw_only=True)
class CompareRow:
    """One planner in the Compare-all table; `ratio` is value / exact optimum (None without an optimum)."""

    planner: str
    value: float | None
    ratio: float | None
    picks: int
    cycle_time: float
    plan_time_s: float
    note: str = ""


def compare_rows(results: dict[str, PlanResult | str]) -> list[CompareRow]:
    """Rows for every planner's result (or the message of its failure), rated against exact's value."""
    exact = results.get("exact")
    optimum = exact.value if isinstance(exact, PlanResult) else None
    rows = []
    for name, res in results.items():
        if isinstance(res, str):
            rows.append(
                CompareRow(
                    planner=name, value=None, ratio=None, picks=0, cycle_time=0.0, plan_time_s=0.0, note=res
                )
            )
            continue
        ratio = None if optimum is None else (1.0 if optimum == 0 else res.value / optimum)
        rows.append(
            CompareRow(
                planner=name,
                value=res.value,
                ratio=ratio,
                picks=len(res.decoded.picks),
                cycle_time=res.decoded.cycle_time,
                plan_time_s=res.plan_time_s,
            )
        )
    return rows


def compare_markdown(rows: list[CompareRow], caption: str = "") -> str:
    lines = [
        "| planner | value | / exact | picks | cycle time | plan time |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if r.value is None:
            lines.append(f"| {r.planner} | — | — | — | — | {r.note} |")
            continue
        ratio = "—" if r.ratio is None else f"{r.ratio:.3f}"
        lines.append(
            f"| {r.planner} | {fmt_value(r.value)} | {ratio} | {r.picks} | {r.cycle_time:.2f} s "
            f"| {1000 * r.plan_time_s:.0f} ms |"
        )
    return "\n".join(lines) + (f"\n\n{caption}" if caption else "")
