"""One browser tab's line work, free of viser: the line the controls describe, its run, KPI curves and downloads.

Runs in the session's worker thread (the problems' IK solvers are not thread-safe); the playback loop
only reads the arrays built here. A line is always run through `app.line.run_line`, the engine the
command line uses, so what the page shows is what `sortcell line` reports for the same settings.
"""

from __future__ import annotations

import csv
import io
import json
import time
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.cell_folder import MANIFEST_FILE, cell_folder_texts
from app.errors import SceneError
from app.layout import line_layout
from app.line import LineRun, hindsight_value, line_programs, line_simulation, probe_cubes, run_line
from app.line_report import Hindsight, kpi_series, line_report
from app.planning import PlannerError
from app.problem import Problem, ProblemSettings
from app.program import Program
from app.robot import load_robot
from app.scene import Scene, load_scene, scene_from_dict
from app.ui.controls import NO_COMPARISON, LineSettings
from app.ui.playback import Playback

StatusCallback = Callable[[str, float], None]

CURVE_STEP_S = 1.0  # s: the KPI curves the page draws have a point a second
HINDSIGHT_MAX_CUBES = 40  # a run longer than this has no hindsight bound on the page (the exact DP's reach)


def line_files(files: Mapping[str, Path]) -> dict[str, Path]:
    """The scene choices that are lines: the files with a feed (scenes/line*.json and any other)."""
    out = {}
    for label, path in files.items():
        try:
            if load_scene(path).feed is not None:
                out[label] = path
        except SceneError:
            continue
    return out


def build_line_scene(settings: LineSettings, files: Mapping[str, Path]) -> Scene:
    """The line the controls describe: the chosen file's layout with the chosen robots, belt and feed."""
    base = load_scene(files[settings.scene])
    data = line_layout(
        base.data,
        models=settings.models,
        speed=settings.speed,
        rate_per_s=settings.rate_per_s,
        mix=dict(zip(base.materials, settings.mix, strict=True)),
        camera_at_m=settings.camera_at_m,
    )
    return scene_from_dict(data, source=f"{settings.scene} (as set up on the page)")


@dataclass(frozen=True, kw_only=True)
class LineCell:
    """A line as the page draws it before a run: the scene, each robot's reach along the belt, the idle arms."""

    settings: LineSettings
    scene: Scene
    reach_m: tuple[tuple[float, float] | None, ...]  # per robot: along-belt stretch (m) its picks can meet
    playback: Playback


def robot_reach(scene: Scene, settings: ProblemSettings) -> list[tuple[float, float] | None]:
    """Per robot, the stretch of belt (m from its start) where it can meet a cube: its probes' first and
    last contacts (the probes are the line engine's own, across the belt at the largest size)."""
    probes = probe_cubes(scene)
    out: list[tuple[float, float] | None] = []
    for r in scene.robots:
        pr = Problem(scene.for_robot(r.id), settings=settings, cubes=probes, drop_size=scene.max_cube_size)
        along = []
        for i in range(pr.n_cubes):
            if pr.last_depart[i] < 0:
                continue
            t0, t1 = pr.pickable_interval(i)
            along += [
                float(x) for x in scene.conveyor.along(scene.p_world_cube_of(pr.cubes[i], np.array([t0, t1])))
            ]
        out.append((min(along), max(along)) if along else None)
    return out


def idle_playback(scene: Scene) -> Playback:
    """Every arm at home over a belt with no cubes yet."""
    empty = scene.with_cubes([], name=scene.name)
    return Playback.at_home(empty, [load_robot(r.model).home_q for r in scene.robots])


def load_line_cell(settings: LineSettings, files: Mapping[str, Path]) -> LineCell:
    scene = build_line_scene(settings, files)
    problem_settings = ProblemSettings(motion=settings.motion)
    return LineCell(
        settings=settings,
        scene=scene,
        reach_m=tuple(robot_reach(scene, problem_settings)),
        playback=idle_playback(scene),
    )


# ------------------------------------------------------------------------------------------- curves
@dataclass(frozen=True, kw_only=True)
class KpiCurves:
    """A run's KPIs over time at CURVE_STEP_S: for the line, per robot (by id), and recovery per material.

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
    """The report's KPIs over time from its cube log (app.line_report.kpi_series), robot by robot too.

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


def series_csv_bytes(curves: Sequence[KpiCurves]) -> bytes:
    """The KPI curves as CSV: one row per run and time, one column per KPI (line, then each robot)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    header: list[str] = []
    for c in curves:
        robots = [k for k in c.value if k != "line"]
        materials = list(c.recovery_per_material)
        head = ["run", "t_s", "value", "sorted", "value_per_min", "picks_per_min", "recovery"]
        head += [f"recovery_{m}" for m in materials]
        for r in robots:
            head += [f"{r}_value", f"{r}_sorted", f"{r}_value_per_min", f"{r}_picks_per_min"]
        if head != header:  # a run with other robots starts a block of its own
            w.writerow(head)
            header = head
        for k, t in enumerate(c.t):
            row: list[object] = [c.label, f"{t:g}"]
            row += [_cell(c.value["line"][k]), _cell(c.sorted["line"][k])]
            row += [_cell(c.value_per_min["line"][k]), _cell(c.picks_per_min["line"][k]), _cell(c.recovery[k])]
            row += [_cell(c.recovery_per_material[m][k]) for m in materials]
            for r in robots:
                row += [_cell(c.value[r][k]), _cell(c.sorted[r][k])]
                row += [_cell(c.value_per_min[r][k]), _cell(c.picks_per_min[r][k])]
            w.writerow(row)
    return out.getvalue().encode()


def _cell(x: float) -> str:
    return "" if not np.isfinite(x) else f"{x:.6g}"


# ------------------------------------------------------------------------------------------- a run
@dataclass(frozen=True, kw_only=True)
class LineRunView:
    """One run as the page shows it: the run, its report and KPI curves."""

    label: str
    run: LineRun
    report: dict[str, Any]
    curves: KpiCurves


@dataclass(frozen=True, kw_only=True)
class LineOutcome:
    """A line run and everything the page shows and offers about it (a second run to compare, if asked)."""

    cell: LineCell
    main: LineRunView
    other: LineRunView | None
    playback: Playback
    programs: dict[str, Program]
    zip_bytes: bytes
    wall_s: float

    def download_name(self, suffix: str) -> str:
        return f"sortcell-{self.cell.scene.name}-{self.main.run.policy}{suffix}"


def _label(run: LineRun) -> str:
    ids = "+".join(r.id for r in run.robots)
    return f"{run.policy} ({ids})" if len(run.robots) > 1 else f"{run.planner} ({ids})"


def _one_run(
    scene: Scene, settings: LineSettings, policy: str | None, status: StatusCallback, share: tuple[float, float]
) -> LineRun:
    lo, hi = share
    duration = settings.duration_s

    def progress(decided: int, seen: int, t: float) -> None:
        status(
            f"running the line: {t:.0f} s of {duration:g} s simulated, {decided} of {seen} cubes decided",
            lo + (hi - lo) * min(t / duration, 1.0),
        )

    return run_line(
        scene,
        planner=settings.planner,
        policy=policy,
        seed=settings.seed,
        duration_s=duration,
        settings=ProblemSettings(motion=settings.motion),
        on_progress=progress,
    )


def _hindsight(run: LineRun) -> Hindsight:
    if len(run.cubes) > HINDSIGHT_MAX_CUBES:
        return Hindsight(refused=f"{len(run.cubes)} cubes fed: the exact bound stops at {HINDSIGHT_MAX_CUBES}")
    try:
        return Hindsight(value=hindsight_value(run))
    except PlannerError as exc:
        return Hindsight(refused=str(exc))


def _view(run: LineRun, settings: LineSettings, scene_label: str, hindsight: bool) -> LineRunView:
    label = _label(run)
    report = line_report(run, scene=scene_label, hindsight=_hindsight(run) if hindsight else None)
    return LineRunView(label=label, run=run, report=report, curves=kpi_curves(report, label))


def comparison_scene(cell: LineCell, compare: str) -> tuple[Scene, str | None]:
    """The scene and policy of the comparison run: 'policy: P' (same robots) or 'robots: N' (the first N)."""
    kind, _, what = compare.partition(": ")
    if kind == "robots":
        return cell.scene.with_robots(cell.scene.robot_ids[: int(what)]), cell.settings.policy
    return cell.scene, what


def run_line_outcome(cell: LineCell, status: StatusCallback) -> LineOutcome:
    """Run the line (and its comparison), then build the playback, programs and downloads."""
    wall0 = time.perf_counter()
    settings = cell.settings
    two = settings.compare != NO_COMPARISON
    main_share = (0.0, 0.45 if two else 0.75)
    run = _one_run(cell.scene, settings, settings.policy, status, main_share)
    main = _view(run, settings, settings.scene, settings.hindsight)
    other = None
    if two:
        scene, policy = comparison_scene(cell, settings.compare)
        other_run = _one_run(scene, settings, policy, status, (0.45, 0.75))
        other = _view(other_run, settings, settings.scene, settings.hindsight)
    status("simulating each robot's trajectory", 0.78)
    sims = {r.id: line_simulation(run, r.id) for r in run.robots}
    status("compiling the programs", 0.84)
    programs = line_programs(run, sims=sims)
    status("checking the programs against each other", 0.88)
    zip_bytes = programs_zip_bytes(run, programs)
    status("preparing the playback", 0.95)
    problems = {r.id: sims[r.id].problem for r in run.robots}
    playback = Playback.of_line(run.scene, [(problems[r.id], sims[r.id]) for r in run.robots])
    return LineOutcome(
        cell=cell,
        main=main,
        other=other,
        playback=playback,
        programs=programs,
        zip_bytes=zip_bytes,
        wall_s=time.perf_counter() - wall0,
    )


def programs_zip_bytes(run: LineRun, programs: dict[str, Program]) -> bytes:
    """The run's folder (one program per robot and the cell manifest, cross-checked) as a zip."""
    texts = cell_folder_texts(run, programs)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name in sorted(texts, key=lambda n: n == MANIFEST_FILE):
            z.writestr(name, texts[name])
    return buf.getvalue()


def report_json_bytes(report: Mapping[str, Any]) -> bytes:
    """The line report as `sortcell line --json` writes it."""
    return (json.dumps(report, indent=2) + "\n").encode()
