"""The line's KPIs and report: what a run of the sorting line recovered, computed from its cube log alone.

Why from the cube log alone: a reader of `sortcell.line-report/2` (a test, a spreadsheet, the browser)
can recompute every KPI from the report's `cubes` list, so the headline figures can never drift from
the log they summarise. A cube lands in the bin of the label it was seen as: `value` counts the right
bins only, a missorted cube costs its `penalty`, and `net_value` is the one less the other; purity is per
bin material, by count (and by value). The functions also read a `sortcell.line-report/1` log, which has
none of the camera's fields: as a perfect camera's (every binned cube in its own bin, no grip failed).

The time base of `kpi`'s rates is the run's simulated span, `sim_s`: from t = 0 until the last cube's
outcome is decided and the arm is free again (the latest `t_outcome` or `t_free` of any cube), drain
included. `steady` gives the per-hour figures an engineer asks for, over the window
from when the feed has reached the last robot to the end of feeding (warm-up and drain left out): the
log plus the window's two ends. Nothing here plans: the hindsight optimum is solved by the caller and
handed in (app.line.hindsight).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from app.line.engine import LOSS_REASONS, LineRun
from app.line.hindsight import Hindsight
from app.line.timeline import report_fields as timeline_fields
from app.paths import SCHEMAS_DIR

REPORT_FORMAT = "sortcell.line-report/2"
READ_FORMATS = ("sortcell.line-report/1", REPORT_FORMAT)  # /1: written before the camera could err
SCHEMA_PATH = SCHEMAS_DIR / "line-report.schema.json"
TIME_DECIMALS = 6  # s: the cube log's times to the microsecond (the planning grid is 5 ms at its finest)
RATE_WINDOW_S = 60.0  # picks and value per minute over the time series use a sliding minute
SERIES_STEPS_S = (1, 2, 5, 10, 20, 30, 60, 120, 300, 600, 1800, 3600)  # the time series' possible steps
SERIES_MAX_POINTS = 200  # a series step is the smallest of SERIES_STEPS_S giving at most this many points
SHORT_WINDOW_S = 60.0  # s: the summary warns that a steady window shorter than this says little


def _t(x: float | None) -> float | None:
    return None if x is None else round(float(x), TIME_DECIMALS)


def cube_log(run: LineRun) -> list[dict[str, Any]]:
    """The report's `cubes`: one record per fed cube, in order of arrival, times rounded to the microsecond.

    `t_free` is when the arm is free again after the cube's last pick (end of its release dwell, or of the
    empty release of a failed grip), so the run's span is recomputable from the log; `t_busy_s` its moving
    and gripping time as the engine counts it. `bin` is the material of the bin it landed in (a sorted
    cube's own), `failed_by` the robots whose grip on it failed, in order. Times are real: a belt stop's
    time is in them (the run itself is on the line's running time; app.line.faults).
    """
    free: dict[str, float] = {}
    for cid, finish in zip(run.order, run.finishes, strict=True):  # a failed grip's pick is in order too
        free[cid] = max(finish, free.get(cid, finish))
    real = run.faults.to_real

    def _t(x: float | None) -> float | None:
        return None if x is None else round(float(real(x)), TIME_DECIMALS)

    return [
        {
            "id": c.id,
            "material": c.material,
            "value": float(c.value),
            "t_arrive": _t(c.t_arrive),
            "t_detect": _t(c.t_detect),
            "outcome": c.outcome,
            "lost_because": c.lost_because,
            "seen_as": c.seen_as,
            "confidence": None if c.confidence is None else float(c.confidence),
            "seen_error_m": None if c.seen_error_m is None else float(c.seen_error_m),
            "robot": c.robot,
            "bin": c.material if c.outcome == "sorted" else c.bin,
            "penalty": float(c.penalty),
            "grip_attempts": int(c.grip_attempts),
            "failed_by": list(c.failed_by),
            "failed_busy_s": [round(float(b), TIME_DECIMALS) for b in c.failed_busy_s],
            "failed_t_release": [_t(x) for x in c.failed_t_release],
            "t_grip": _t(c.t_grip),
            "t_release": _t(c.t_release),
            "t_free": _t(free.get(c.id)),
            "t_busy_s": round(float(c.t_busy_s), TIME_DECIMALS),
            "t_outcome": _t(c.t_outcome),
        }
        for c in run.cubes
    ]


def span_s(cubes: Sequence[Mapping[str, Any]]) -> float:
    """s: the run's span as the log gives it: the latest outcome or end of a pick (0 with no cubes)."""
    ends = [c["t_outcome"] for c in cubes] + [c["t_free"] for c in cubes if c["t_free"] is not None]
    return float(max(ends, default=0.0))


def _ratio(num: float, den: float) -> float | None:
    return float(num / den) if den > 0 else None


def _binned(c: Mapping[str, Any]) -> bool:
    """The cube landed in a bin: its own material's (sorted) or another's (missorted)."""
    return c["outcome"] in ("sorted", "missorted")


def _bin_of(c: Mapping[str, Any]) -> str | None:
    """The material of the bin the cube landed in (None when lost); a /1 log's sorted cube: its own."""
    if "bin" in c:
        return c["bin"]
    return c["material"] if c["outcome"] == "sorted" else None


def _penalty_of(c: Mapping[str, Any]) -> float:
    """What the cube cost: its missort penalty when missorted, else 0 (a /1 log has none)."""
    return float(c.get("penalty", 0.0))


def _failed_by(c: Mapping[str, Any]) -> list[str]:
    """The robots whose grip on the cube failed, in order (a /1 log: none)."""
    return list(c.get("failed_by", ()))


def _failed_picks(c: Mapping[str, Any]) -> list[tuple[str, float, float]]:
    """The cube's failed picks: (robot, moving and gripping s, empty release s) each, in order (a /1 log: none).
    Their time is the robots' too: utilisation counts it."""
    return list(zip(_failed_by(c), c.get("failed_busy_s", ()), c.get("failed_t_release", ()), strict=True))


def _counts(cubes: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    done = [c for c in cubes if c["outcome"] == "sorted"]
    fed_value = float(sum(c["value"] for c in cubes))
    value = float(sum(c["value"] for c in done))
    lost = [c for c in cubes if c["outcome"] == "lost"]
    return {
        "fed": len(cubes),
        "fed_value": fed_value,
        "sorted": len(done),
        "value": value,
        "lost": len(lost),
        "lost_value": float(sum(c["value"] for c in lost)),
        "recovery": _ratio(value, fed_value),
    }


def bin_counts(cubes: Sequence[Mapping[str, Any]], material: str) -> dict[str, Any]:
    """`per_bin.<material>`: the cubes that landed in the line's bins of that material (every robot's
    together), the right ones (of that true material), and the bins' purity by count and by value (null
    when they got nothing)."""
    landed = [c for c in cubes if _bin_of(c) == material]
    right = [c for c in landed if c["material"] == material]
    return {
        "cubes": len(landed),
        "right": len(right),
        "purity": _ratio(len(right), len(landed)),
        "purity_by_value": _ratio(float(sum(c["value"] for c in right)), float(sum(c["value"] for c in landed))),
    }


def kpi(cubes: Sequence[Mapping[str, Any]], materials: Sequence[str] = (), robots: int = 1) -> dict[str, Any]:
    """The report's `kpi` from its `cubes` alone. `materials` (the scene's, in its order) get an entry
    in `per_material` and `per_bin` even when none was fed or binned; others that the log holds follow in
    order of first appearance.

    value = the value in right bins; recovery = that / value fed (null when nothing of value was fed);
    missorted cubes cost their penalty: net_value = value - penalty; purity = right / binned, by count
    (null when nothing was binned); failed_grips counts the failed grip attempts. Picks (binned cubes,
    right or wrong) and value per minute are over the span, utilisation (the sum of t_busy_s) over the
    span times the `robots` that share the work (null when the span is 0); `lost_because` counts the lost
    cubes per reason (every reason).
    """
    span = span_s(cubes)
    out = _counts(cubes)
    picks = [c for c in cubes if _binned(c)]
    out["missorted"] = len(picks) - out["sorted"]
    out["penalty"] = float(sum(_penalty_of(c) for c in cubes))
    out["net_value"] = out["value"] - out["penalty"]
    out["purity"] = _ratio(out["sorted"], len(picks))
    out["failed_grips"] = sum(len(_failed_by(c)) for c in cubes)
    out["picks_per_min"] = _ratio(60.0 * len(picks), span)
    out["value_per_min"] = _ratio(60.0 * out["value"], span)
    busy = float(sum(c["t_busy_s"] for c in cubes)) + float(sum(b for c in cubes for _, b, _ in _failed_picks(c)))
    out["busy_s"] = busy
    out["utilisation"] = _ratio(busy, span * robots)
    out["lost_because"] = loss_counts(cubes)
    names = list(dict.fromkeys([*materials, *(c["material"] for c in cubes)]))
    out["per_material"] = {m: _counts([c for c in cubes if c["material"] == m]) for m in names}
    bins = list(dict.fromkeys([*names, *(b for c in cubes if (b := _bin_of(c)) is not None)]))
    out["per_bin"] = {m: bin_counts(cubes, m) for m in bins}
    return out


def read_kpi(kpi_: Mapping[str, Any]) -> dict[str, Any]:
    """A report's `kpi` of either format as /2 has it: a /1 kpi (no missorts, no failed grips, none of the
    camera's fields) read as a perfect camera's, its new fields in the places kpi() gives them."""
    if "net_value" in kpi_:
        return dict(kpi_)
    out: dict[str, Any] = {}
    for key, v in kpi_.items():
        if key == "picks_per_min":
            out |= {"missorted": 0, "penalty": 0.0, "net_value": float(kpi_["value"]),
                    "purity": _ratio(kpi_["sorted"], kpi_["sorted"]), "failed_grips": 0}  # fmt: skip
        out[key] = v
    out["per_bin"] = {
        m: {"cubes": c["sorted"], "right": c["sorted"], "purity": _ratio(c["sorted"], c["sorted"]),
            "purity_by_value": _ratio(c["value"], c["value"])}
        for m, c in kpi_.get("per_material", {}).items()
    }  # fmt: skip
    return out


def read_steady(steady_: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """A report's `steady` of either format as /2 has it (a /1 one read as a perfect camera's)."""
    if steady_ is None or "net_value_per_h" in steady_:
        return None if steady_ is None else dict(steady_)
    out: dict[str, Any] = {}
    for key, v in steady_.items():
        out[key] = v
        if key == "value_per_h":
            out["net_value_per_h"] = v
        elif key == "recovery":
            out["purity"] = 1.0 if steady_["picks_per_h"] > 0 else None
    return out


def loss_counts(cubes: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """Lost cubes per `lost_because`, every reason of LOSS_REASONS (0 when none was lost for it)."""
    counts = dict.fromkeys(LOSS_REASONS, 0)
    for c in cubes:
        if c["outcome"] == "lost":
            counts[c["lost_because"]] += 1
    return counts


def steady_window(run: LineRun, cubes: Sequence[Mapping[str, Any]]) -> tuple[float, float] | None:
    """s: the steady window [from, to) of a run: from when the feed has reached the last robot (the engine's
    `warmup_s`) to the end of feeding (its duration; for a count, the last fed cube's arrival in the log).
    None for a batch or a feed no robot reaches."""
    if run.source_scene.feed is None or run.warmup_s is None:
        return None
    if run.duration_s is not None:
        to_s = float(run.faults.to_real(run.duration_s))  # the feed runs for duration_s of the belt's running
    else:
        to_s = float(max((c["t_arrive"] for c in cubes), default=0.0))
    return round(float(run.faults.to_real(run.warmup_s)), TIME_DECIMALS), to_s


def steady(
    cubes: Sequence[Mapping[str, Any]], robots: Sequence[str], window: tuple[float, float] | None
) -> dict[str, Any] | None:
    """The report's `steady`: per-hour figures over the window [from_s, to_s), from the cube log alone;
    null without a window or when it is empty (the feed stopped before it reached the last robot).

    picks per hour: the cubes binned (right or wrong) whose `t_release` falls in the window; value per hour:
    those in right bins; net value per hour: that less the penalties of the missorted ones; purity: right /
    binned among them (null when none); cubes fed per hour: those whose `t_arrive` falls in it; recovery:
    value sorted in the window / value fed in it (null when none); utilisation of a robot: the
    `t_busy_s` of its picks released in the window over the window's length (a pick released just after
    from_s may have started before it, so a short window can read above 1), the line's the mean over
    `robots` (ids, at least one).
    """
    if window is None or window[1] <= window[0]:
        return None
    from_s, to_s = window
    length = to_s - from_s
    picks = [c for c in cubes if _binned(c) and from_s <= c["t_release"] < to_s]
    done = [c for c in picks if c["outcome"] == "sorted"]
    fed = [c for c in cubes if from_s <= c["t_arrive"] < to_s]
    value = float(sum(c["value"] for c in done))
    penalty = float(sum(_penalty_of(c) for c in picks))
    per_robot = {
        rid: (
            float(sum(c["t_busy_s"] for c in picks if c["robot"] == rid))
            + float(sum(b for c in cubes for r, b, t in _failed_picks(c) if r == rid and from_s <= t < to_s))
        )
        / length
        for rid in robots
    }
    return {
        "from_s": from_s,
        "to_s": to_s,
        "picks_per_h": 3600.0 * len(picks) / length,
        "value_per_h": 3600.0 * value / length,
        "net_value_per_h": 3600.0 * (value - penalty) / length,
        "cubes_fed_per_h": 3600.0 * len(fed) / length,
        "recovery": _ratio(value, float(sum(c["value"] for c in fed))),
        "purity": _ratio(len(done), len(picks)),
        "utilisation": {"line": float(sum(per_robot.values()) / len(robots)), "robots": per_robot},
    }


def run_inputs(run: LineRun, budget_ms: float) -> dict[str, Any]:
    """The report's `inputs`: the effective scene (overrides applied) and the run's settings as asked, so the
    run can be made again from its report (the same kpi and cubes)."""
    return {
        "scene": copy.deepcopy(run.source_scene.data),
        "run": {
            "planner": run.planner,
            "policy": run.policy,
            "seed": run.seed,
            "duration_s": None if run.duration_s is None else float(run.duration_s),
            "count": run.count,
            "motion": run.settings.motion,  # null: each robot's own
            "replan_budget_ms": float(budget_ms),
            "robots": [r.id for r in run.robots],
        },
    }


def robot_kpis(
    cubes: Sequence[Mapping[str, Any]], robots: Sequence[tuple[str, str, str]], materials: Sequence[str] = ()
) -> list[dict[str, Any]]:
    """The report's `robots`: per robot (id, model, motion), what it binned, from the cube log alone.

    `sorted`, `value` and `per_material` (cubes per true material) count its right bins, `missorted` its
    wrong ones, net_value = value - their penalties, failed_grips its grips that failed (the cubes'
    `failed_by`); picks (binned cubes) and value per minute and utilisation are over the whole run's span
    (the line's clock), not the robot's own.
    """
    span = span_s(cubes)
    line_value = float(sum(c["value"] for c in cubes if c["outcome"] == "sorted"))
    out = []
    for rid, model, motion in robots:
        mine = [c for c in cubes if c["robot"] == rid and _binned(c)]
        right = [c for c in mine if c["outcome"] == "sorted"]
        value = float(sum(c["value"] for c in right))
        busy = float(sum(c["t_busy_s"] for c in mine)) + float(
            sum(b for c in cubes for r, b, _ in _failed_picks(c) if r == rid)
        )
        per_material = {m: sum(1 for c in right if c["material"] == m) for m in materials}
        for c in right:
            per_material.setdefault(c["material"], sum(1 for x in right if x["material"] == c["material"]))
        out.append(
            {
                "id": rid,
                "model": model,
                "motion": motion,
                "sorted": len(right),
                "value": value,
                "missorted": len(mine) - len(right),
                "net_value": value - float(sum(_penalty_of(c) for c in mine)),
                "failed_grips": sum(_failed_by(c).count(rid) for c in cubes),
                "share_of_value": _ratio(value, line_value),
                "picks_per_min": _ratio(60.0 * len(mine), span),
                "value_per_min": _ratio(60.0 * value, span),
                "busy_s": busy,
                "utilisation": _ratio(busy, span),
                "per_material": per_material,
            }
        )
    return out


def series_step_s(span: float) -> float:
    """s: the time series' step for a run of this span (10 s for a 10-minute run: 64 points)."""
    for step in SERIES_STEPS_S:
        if span / step <= SERIES_MAX_POINTS:
            return float(step)
    return float(SERIES_STEPS_S[-1] * math.ceil(span / SERIES_STEPS_S[-1] / SERIES_MAX_POINTS))


def kpi_series(
    cubes: Sequence[Mapping[str, Any]], materials: Sequence[str] = (), *, step_s: float | None = None
) -> dict[str, Any]:
    """KPIs over time, from the log alone, at t = step, 2 step, ... and the span's end.

    At each t: cubes fed (arrived) and their value so far; sorted (released into a right bin) and value so
    far; picks (binned cubes, right or wrong) and value per minute over the sliding minute (t - 60 s, t]
    (over (0, t] before the first minute is full); recovery so far per material and in total, over the
    cubes whose outcome is decided by t (a cube still on the belt counts for neither side; null while none
    is decided).
    """
    span = span_s(cubes)
    step = float(step_s) if step_s is not None else series_step_s(span)
    n = math.floor(span / step + 1e-9)
    t = [round(k * step, TIME_DECIMALS) for k in range(1, n + 1)]
    if span > 0 and (not t or t[-1] < span - 1e-9):
        t.append(round(span, TIME_DECIMALS))
    ts = np.asarray(t, dtype=float)
    arrive = np.asarray([c["t_arrive"] for c in cubes], dtype=float)
    value = np.asarray([c["value"] for c in cubes], dtype=float)
    ok = np.asarray([c["outcome"] == "sorted" for c in cubes], dtype=bool)
    release = np.asarray([c["t_release"] if c["outcome"] == "sorted" else np.inf for c in cubes], dtype=float)
    picked = np.asarray([c["t_release"] if _binned(c) else np.inf for c in cubes], dtype=float)
    decided = np.asarray([c["t_outcome"] for c in cubes], dtype=float)
    mats = np.asarray([c["material"] for c in cubes], dtype=object)

    def upto(times: np.ndarray, weights: np.ndarray | None = None) -> list[float]:
        w = np.ones(len(times)) if weights is None else weights
        return [float(w[times <= x].sum()) for x in ts]

    window = np.minimum(RATE_WINDOW_S, ts)
    picks_in = np.asarray([np.sum((picked > x - w) & (picked <= x)) for x, w in zip(ts, window, strict=True)])
    value_in = np.asarray(
        [value[(release > x - w) & (release <= x)].sum() for x, w in zip(ts, window, strict=True)]
    )

    def recovery(sel: np.ndarray) -> list[float | None]:
        out: list[float | None] = []
        for x in ts:
            d = sel & (decided <= x)
            out.append(_ratio(float(value[d & ok].sum()), float(value[d].sum())))
        return out

    names = list(dict.fromkeys([*materials, *(c["material"] for c in cubes)]))
    every = np.ones(len(cubes), dtype=bool)
    return {
        "step_s": step,
        "window_s": RATE_WINDOW_S,
        "t": t,
        "fed": [int(x) for x in upto(arrive)],
        "fed_value": upto(arrive, value),
        "sorted": [int(x) for x in upto(release)],
        "value": upto(release, value),
        "picks_per_min": [float(x) for x in 60.0 * picks_in / window],
        "value_per_min": [float(x) for x in 60.0 * value_in / window],
        "recovery": recovery(every),
        "recovery_per_material": {m: recovery(mats == m) for m in names},
    }


def _percentile(ms: Sequence[float], q: float) -> float | None:
    return float(np.percentile(np.asarray(ms, dtype=float), q)) if len(ms) else None


def replan_stats(replan_ms: Sequence[float], budget_ms: float, kept: int = 0) -> dict[str, Any]:
    """Wall time of the replans against the budget, and the decisions a standing plan answered without one
    (`kept`). Only measured: no result depends on the times."""
    return {
        "count": len(replan_ms),
        "kept": int(kept),
        "p50_ms": _percentile(replan_ms, 50),
        "p99_ms": _percentile(replan_ms, 99),
        "max_ms": float(max(replan_ms)) if replan_ms else None,
        "budget_ms": float(budget_ms),
        "over_budget": int(sum(1 for x in replan_ms if x > budget_ms)),
    }


def hindsight_dict(hindsight: Hindsight | None, value: float) -> dict[str, Any] | None:
    """`hindsight` of the report: null when not asked; the optimum and online / optimum; or the refusal."""
    if hindsight is None:
        return None
    if hindsight.value is None:
        return {"value": None, "ratio": None, "refused": hindsight.refused or "not solved"}
    return {"value": float(hindsight.value), "ratio": _ratio(value, hindsight.value), "refused": None}


def run_motion(run: LineRun) -> str:
    """The profile that timed the run's moves (the one asked for, or each robot's own default); robots
    whose profiles differ are named in scene order, comma-separated, as `robot` names their models."""
    motions = [r.motion for r in run.robots]
    return motions[0] if len(set(motions)) == 1 else ", ".join(motions)


def line_report(
    run: LineRun, *, scene: str, budget_ms: float = 50.0, hindsight: Hindsight | None = None
) -> dict[str, Any]:
    """The run as `sortcell.line-report/2` (plain JSON types; see docs/formats.md, "Line report")."""
    cubes = cube_log(run)
    materials = list(run.scene.materials)
    robot_ids = [r.id for r in run.robots]
    return {
        "format": REPORT_FORMAT,
        "scene": scene,
        "inputs": run_inputs(run, budget_ms),
        "value_unit": run.source_scene.value_unit,
        "robot": ", ".join(r.model for r in run.robots),
        "motion": run_motion(run),
        "planner": run.planner,
        "policy": run.policy,
        "seed": run.seed,
        "duration_s": None if run.duration_s is None else float(run.duration_s),
        "count": run.count,
        "steady": steady(cubes, robot_ids, steady_window(run, cubes)),
        "kpi": kpi(cubes, materials, robots=len(run.robots)),
        "robots": [
            kpis | timeline_fields(run, kpis["id"], decimals=TIME_DECIMALS)
            for kpis in robot_kpis(cubes, [(r.id, r.model, r.motion) for r in run.robots], materials)
        ],
        "zones": [
            {"robots": [run.robots[a].id for a in z.robots], "from_m": z.lo, "to_m": z.hi} for z in run.zones
        ],
        "zone_waits": run.zone_waits,
        "cubes": cubes,
        "replans": replan_stats(run.replan_ms, budget_ms, run.plans_kept),
        "fallbacks": run.fallbacks,
        "hindsight": hindsight_dict(hindsight, run.value),
        "series": kpi_series(cubes, materials),
        "sim_s": round(float(run.faults.to_real(run.sim_s)), TIME_DECIMALS),
        "wall_s": float(run.wall_s),
    }


def report_schema_error(report: Any) -> str | None:
    """'field: message' where a report breaks app/schemas/line-report.schema.json, or None."""
    from app.io.strict_json import schema_error

    return schema_error(SCHEMA_PATH, report)


# ------------------------------------------------------------------------------------------ terminal
def _num(x: float | None, fmt: str = ".2f") -> str:
    return "n/a" if x is None else f"{x:{fmt}}"


def _pts(x: float) -> str:
    return f"{x:g}" if float(x).is_integer() else f"{x:.2f}"


def _fed_by(report: Mapping[str, Any]) -> str:
    if report["duration_s"] is not None:
        return f"{report['duration_s']:g} s of feed"
    if report["count"] is not None:
        return f"{report['count']} cubes of feed"
    return "a batch (every cube known at t = 0)"


def _per_h(x: float) -> str:
    return f"{x:,.0f}" if abs(x) >= 100 else f"{x:,.3g}"


def steady_line(report: Mapping[str, Any]) -> str:
    """The summary's first line: the steady value per hour, in the scene's unit, or why there is none."""
    st, unit = report["steady"], report["value_unit"]
    if st is None:
        if "feed" not in report["inputs"]["scene"]:
            return "value per hour (steady): none: a batch (every cube known at t = 0) has no steady state"
        return (
            "value per hour (steady): none: the feed stopped before it had reached the last robot, or no "
            "robot reaches it (feed for longer)"
        )
    rec = _share(st["recovery"])
    short = st["to_s"] - st["from_s"] < SHORT_WINDOW_S
    return (
        f"value per hour (steady): {_per_h(st['value_per_h'])} {unit}/h over {st['from_s']:g}-{st['to_s']:g} s "
        f"(net {_per_h(st['net_value_per_h'])} {unit}/h, {_per_h(st['picks_per_h'])} picks/h of "
        f"{_per_h(st['cubes_fed_per_h'])} cubes fed/h, recovery {rec}, purity {_share(st['purity'])}, "
        f"utilisation {st['utilisation']['line'] * 100:.1f}%)"
        + ("; a window this short says little: feed for longer" if short else "")
    )


def _share(x: float | None) -> str:
    return "n/a" if x is None else f"{x * 100:.1f}%"


def sorting_lines(kpi_: Mapping[str, Any], robots: Sequence[Mapping[str, Any]], unit: str) -> list[str]:
    """What the bins hold: the net value (less the missorted cubes' penalties) and purity, overall and per
    bin material (null: nothing landed there); the failed grips per robot when any failed."""
    k, wrong = kpi_, kpi_["missorted"]
    less = (
        f"value {_pts(k['value'])} less the penalty {_pts(k['penalty'])} of {wrong} missorted"
        if wrong
        else "no cube missorted"
    )
    bins = ", ".join(
        f"{m} {_share(b['purity'])} of {b['cubes']}" if b["cubes"] else f"{m} n/a (nothing landed)"
        for m, b in k["per_bin"].items()
    )
    lines = [
        f"net value {_pts(k['net_value'])} {unit} ({less}); purity {_share(k['purity'])}"
        + (f" (bins: {bins})" if bins else "")
    ]
    if k["failed_grips"]:
        per = ", ".join(f"{r['id']} {r['failed_grips']}" for r in robots if r["failed_grips"])
        lines.append(
            f"failed grips {k['failed_grips']}: {per} (the cube stays on the belt for a robot downstream; "
            f"lost for it: {k['lost_because']['failed-grip']})"
        )
    return lines


def loss_line(kpi_: Mapping[str, Any], unit: str) -> str:
    """Why the cubes were lost, the reasons that occurred in order of LOSS_REASONS."""
    if kpi_["lost"] == 0:
        return "lost: none"
    why = ", ".join(f"{n} {reason}" for reason, n in kpi_["lost_because"].items() if n)
    return f"lost {kpi_['lost']} ({_pts(kpi_['lost_value'])} {unit}): {why}"


def summary_table(report: Mapping[str, Any]) -> str:
    """The report as the terminal shows it: the steady value per hour, a headline, recovery per material,
    rates, losses by reason, replans, robots, hindsight; values in the scene's `value_unit`."""
    from app.io.tables import columns

    k, unit = report["kpi"], report["value_unit"]
    speed = report["sim_s"] / report["wall_s"] if report["wall_s"] > 0 else math.inf
    head = (
        f"line {report['scene']}: robot {report['robot']} ({report['motion']}), planner {report['planner']}, seed "
        f"{report['seed']}, {_fed_by(report)}; {report['sim_s']:.1f} s simulated in {report['wall_s']:.1f} s "
        f"({speed:.0f}x)"
    )
    wrong = k["missorted"] > 0  # a missorted column only when a cube was: of each true material
    header = ["material", "fed", f"fed value ({unit})", "sorted", *(["missorted"] * wrong), "lost",
              f"value ({unit})", "recovery"]  # fmt: skip

    def row(name: str, m: Mapping[str, Any]) -> list[str]:
        mis = [str(m["fed"] - m["sorted"] - m["lost"])] if wrong else []
        return [name, str(m["fed"]), _pts(m["fed_value"]), str(m["sorted"]), *mis, str(m["lost"]),
                _pts(m["value"]), _share(m["recovery"])]  # fmt: skip

    rows = [row(name, m) for name, m in k["per_material"].items()] + [row("total", k)]
    util = "n/a" if k["utilisation"] is None else f"{k['utilisation'] * 100:.1f}%"
    r = report["replans"]
    lines = [
        steady_line(report),
        head,
        *columns(header, rows, "l" + "r" * (len(header) - 1)),
        f"picks per minute {_num(k['picks_per_min'])}, value per minute {_num(k['value_per_min'])} {unit}, "
        f"robot utilisation {util} (over {report['sim_s']:.1f} s, warm-up and drain included)",
        loss_line(k, unit),
        *sorting_lines(k, report["robots"], unit),
        f"replans {r['count']}: p50 {_num(r['p50_ms'])} ms, p99 {_num(r['p99_ms'])} ms, max "
        f"{_num(r['max_ms'])} ms; {r['over_budget']} over the {r['budget_ms']:g} ms budget"
        + (f"; {r['kept']} picks from a plan that still stood" if r["kept"] else "")
        + (f"; exact fell back to ga {report['fallbacks']} times" if report["fallbacks"] else ""),
    ]
    if len(report["robots"]) > 1:
        lines.append(f"policy {report['policy']}; per robot (upstream first):")
        errs = k["missorted"] > 0 or k["failed_grips"] > 0  # their columns only when a cube had either
        rrows = [
            [x["id"], x["model"], str(x["sorted"]), _pts(x["value"]),
             *([str(x["missorted"]), _pts(x["net_value"]), str(x["failed_grips"])] if errs else []),
             _num(x["picks_per_min"]), _share(x["utilisation"]), _share(x["share_of_value"])]
            for x in report["robots"]
        ]  # fmt: skip
        rhead = ["robot", "model", "sorted", f"value ({unit})",
                 *(["missorted", f"net value ({unit})", "failed grips"] if errs else []),
                 "picks/min", "utilisation", "share"]  # fmt: skip
        lines += columns(rhead, rrows, "ll" + "r" * (len(rhead) - 2))
        if report["zones"]:
            zs = "; ".join(
                f"{'+'.join(z['robots'])} over {z['from_m']:.3f}-{z['to_m']:.3f} m" for z in report["zones"]
            )
            n = report["zone_waits"]
            lines.append(f"shared zones: {zs}; {n} pick{'s' if n != 1 else ''} waited for a zone or set aside")
    h = report["hindsight"]
    if h is not None:
        if h["value"] is None:
            lines.append(f"hindsight: not solved: {h['refused']}")
        else:
            lines.append(
                f"hindsight (every cube known at t = 0, exact): value {_pts(h['value'])} {unit}; "
                f"online / hindsight {_num(h['ratio'], '.4f')}"
            )
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------ plot
def _title(report: Mapping[str, Any]) -> str:
    return (
        f"Line {Path(report['scene']).name}: planner {report['planner']}, seed {report['seed']}, "
        f"{_fed_by(report)} ({report['sim_s']:.0f} s with the drain)"
    )


# The timeline's kinds (app.line.timeline.KINDS) as the Gantt charts colour them (this report's figure and the
# page's): work in teals and olive, waiting in oranges, idle in light grey, a fault in dark grey; none is the
# green, blue or red of the built-in materials, which the page keeps for them alone.
KIND_COLOURS = {
    "move": "#17becf",
    "grip": "#bcbd22",
    "release": "#9edae5",
    "wait-zone": "#ff7f0e",
    "wait-cube": "#ffbb78",
    "idle": "#e0e0e0",
    "stopped": "#404040",  # a fault held it
}


def line_figure(report: Mapping[str, Any], colors: Mapping[str, str] | None = None):
    """The KPIs over time (cumulative value against value fed; picks and value per sliding minute) beside
    recovery per material (bars in the materials' `colors` where matplotlib knows them, with the total),
    and below them each robot's timeline as a Gantt chart (one row per robot, on the same time axis) beside
    its time shares, as a matplotlib Figure."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.colors import is_color_like
    from matplotlib.figure import Figure

    s, k = report["series"], report["kpi"]
    n_robots = len(report["robots"])
    gantt_h = 0.9 + 0.45 * n_robots  # in: a row per robot, and room for the axis
    fig = Figure(figsize=(12.0, 6.2 + gantt_h + 0.4))
    grid = fig.add_gridspec(3, 2, width_ratios=(2.2, 1.0), height_ratios=(3.1, 3.1, gantt_h))
    ax_v = fig.add_subplot(grid[0, 0])
    ax_r = fig.add_subplot(grid[1, 0], sharex=ax_v)
    ax_m = fig.add_subplot(grid[:2, 1])
    ax_g = fig.add_subplot(grid[2, 0], sharex=ax_v)
    ax_s = fig.add_subplot(grid[2, 1])
    t = [0.0, *s["t"]]
    ax_v.plot(t, [0.0, *s["fed_value"]], color="0.45", linestyle="--", label="value fed")
    ax_v.plot(t, [0.0, *s["value"]], color="tab:green", label="value sorted")
    h = report["hindsight"]
    if h is not None and h["value"] is not None:
        ax_v.axhline(h["value"], color="tab:purple", linewidth=0.8, linestyle=":", label="hindsight optimum")
    ax_v.set_ylabel(f"cumulative value ({report['value_unit']})")
    ax_v.legend(fontsize=8, loc="upper left", frameon=False)
    ax_v.grid(alpha=0.3)
    ax_r.plot(s["t"], s["value_per_min"], color="tab:green", label="value per minute")
    ax_r.plot(s["t"], s["picks_per_min"], color="tab:blue", label="picks per minute")
    ax_r.set_ylabel(f"per minute (sliding {s['window_s']:g} s)")
    ax_r.legend(fontsize=8, loc="upper left", frameon=False)
    ax_r.grid(alpha=0.3)
    _gantt(ax_g, ax_s, report)
    if report["duration_s"] is not None:
        # on real time: the steady window ends where the feed stops, a belt stop's time included
        end = report["steady"]["to_s"] if report["steady"] is not None else report["duration_s"]
        for ax in (ax_v, ax_r, ax_g):
            ax.axvline(end, color="0.6", linewidth=0.8)
        ax_v.text(end, 0, "feed stops ", fontsize=7, color="0.4", va="bottom", ha="right")
    names = [*k["per_material"], "total"]
    recs = [m["recovery"] for m in k["per_material"].values()] + [k["recovery"]]
    x = np.arange(len(names), dtype=float)
    given = colors or {}
    colours = [given[m] if is_color_like(given.get(m)) else "tab:olive" for m in k["per_material"]] + ["0.35"]
    heights = [0.0 if r is None else 100.0 * r for r in recs]
    ax_m.bar(x, heights, color=colours)
    for xi, r, m in zip(x, recs, [*k["per_material"].values(), k], strict=True):
        label = "n/a" if r is None else f"{100 * r:.1f}%\n{m['sorted']}/{m['fed']}"
        ax_m.text(xi, (0.0 if r is None else 100 * r) + 1.5, label, ha="center", va="bottom", fontsize=8)
    ax_m.set_xticks(x, names)
    ax_m.set_ylim(0, 115)
    ax_m.set_ylabel("recovery: value sorted / value fed (%)")
    ax_m.set_title("recovery per material (cubes sorted / fed)", fontsize=9)
    fig.suptitle(_title(report), fontsize=10)
    from matplotlib.patches import Patch

    kinds = [Patch(facecolor=c, label=kind) for kind, c in KIND_COLOURS.items()]
    fig.legend(handles=kinds, loc="lower center", ncol=len(kinds), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0.0, 0.03, 1.0, 1.0))  # the bottom strip holds the kinds' legend
    return fig


def _gantt(ax_g: Any, ax_s: Any, report: Mapping[str, Any]) -> None:
    """Each robot's `timeline` as one row of coloured intervals (first robot on top), and beside it the
    row's `time_shares` as one stacked bar, in the same colours and rows."""
    robots = report["robots"]
    rows = np.arange(len(robots), dtype=float)
    for y, robot in zip(rows, robots, strict=True):
        for kind, colour in KIND_COLOURS.items():
            spans = [(iv["from_s"], iv["to_s"] - iv["from_s"]) for iv in robot["timeline"] if iv["kind"] == kind]
            if spans:
                ax_g.broken_barh(spans, (y - 0.38, 0.76), facecolors=colour, linewidth=0)
        left = 0.0
        for kind, colour in KIND_COLOURS.items():
            share = robot["time_shares"][kind] or 0.0
            ax_s.barh(y, 100.0 * share, left=left, height=0.76, color=colour)
            if share >= 0.12:
                ax_s.text(left + 50.0 * share, y, f"{100 * share:.0f}%", ha="center", va="center", fontsize=7)
            left += 100.0 * share
    for ax in (ax_g, ax_s):
        ax.set_yticks(rows, [r["id"] for r in robots])
        ax.set_ylim(len(robots) - 0.5, -0.5)  # the first (upstream) robot on top
    ax_g.set_xlabel("simulated time (s)")
    ax_g.set_title("what each robot did (timeline)", fontsize=9)
    ax_g.set_xlim(0.0, max(float(report["sim_s"]), 1e-9))
    ax_s.set_xlim(0.0, 100.0)
    ax_s.set_xlabel(f"share of the {report['sim_s']:.0f} s run (%)")
    ax_s.set_title("time shares per robot", fontsize=9)


def plot_line(path: str | Path, report: Mapping[str, Any], colors: Mapping[str, str] | None = None) -> None:
    """Write line_figure as PNG, atomically."""
    from app.io.files import write_png_atomic

    write_png_atomic(path, line_figure(report, colors))


__all__ = [
    "KIND_COLOURS",
    "READ_FORMATS",
    "REPORT_FORMAT",
    "SCHEMA_PATH",
    "bin_counts",
    "cube_log",
    "kpi",
    "kpi_series",
    "line_figure",
    "line_report",
    "loss_counts",
    "read_kpi",
    "read_steady",
    "plot_line",
    "replan_stats",
    "report_schema_error",
    "robot_kpis",
    "run_motion",
    "run_inputs",
    "span_s",
    "steady",
    "steady_window",
    "summary_table",
]
