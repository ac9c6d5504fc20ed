"""One browser tab's line work, free of viser: the line the controls describe, its run, KPI curves and downloads.

Runs in the session's worker thread (the problems' IK solvers are not thread-safe); the playback loop
only reads the arrays built here. A line is always run through `app.line.engine.run_line`, the engine the
command line uses, so what the page shows is what `sortcell line` reports for the same settings. Pressing
Run line again makes only the runs whose settings changed (`run_key`, `compared_key`); the rest is kept.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import SceneError
from app.line.cell_folder import cell_folder_zip
from app.line.curves import KpiCurves, kpi_curves
from app.line.engine import LineRun, check_layout, line_programs, line_simulation, run_line
from app.line.hindsight import hindsight as line_hindsight
from app.line.layout import line_layout
from app.line.report import line_report
from app.planning.problem import Problem, ProblemSettings
from app.programs.format import Program
from app.ui.controls import NO_COMPARISON, LineSettings, mix_label
from app.ui.line_view import line_view_spheres
from app.ui.playback import Playback
from app.world.robot import load_robot
from app.world.scene import Scene
from app.world.scene_file import load_scene, scene_from_dict

StatusCallback = Callable[[str, float], None]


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


# ---------------------------------------------------------------------------------- refusals, named
# The layout (app.line.layout) and the engine's check (check_layout) name what they refuse by its field:
# an argument of line_layout (`camera_at_m`, `models`) or a scene field (`camera.at_m`, `robots[1] (r2)`).
# The page names the box a person changes instead, as its own refusals do (its label without the unit).
_BOXES = {
    "speed": "Line belt speed",
    "conveyor.speed": "Line belt speed",
    "rate_per_s": "Feed rate",
    "feed.rate_per_s": "Feed rate",
    "camera_at_m": "Camera at",
    "camera.at_m": "Camera at",
}
_FIELD = re.compile(r"(?P<field>[a-z_]+(?:\[\d+\])?(?:\.[a-z_]+(?:\[\d+\])?)*)(?: \((?P<id>[^)]*)\))?: ")
_ROBOT_FIELD = re.compile(r"(?:robots|models)\[(\d+)\](?:\.bins\[\d+\])?")


def page_message(message: str, settings: LineSettings, materials: Sequence[str]) -> str:
    """A layout's refusal in one line, naming the page's box for its field: `camera_at_m: ...` becomes
    `Camera at: ...`, `robots[1] (r2): ...` `Robot 2 (r2): ...`, `models: the arm4 reaches ...` every
    Robot box that chose an arm4. A field no box sets is left as it was said."""
    text = " ".join(message.split())
    for source in (f"{settings.scene} (as set up on the page): ", "layout: "):
        text = text.removeprefix(source)
    m = _FIELD.match(text)
    if m is None:
        return text
    field, rid, rest = m["field"], m["id"], text[m.end() :]
    box = _BOXES.get(field)
    if field in ("mix", "feed.mix"):
        box = ", ".join(mix_label(x) for x in materials)
    elif field.startswith(("mix.", "feed.mix.")):
        box = mix_label(field.rsplit(".", 1)[1])
    elif (robot := _ROBOT_FIELD.fullmatch(field)) is not None:
        box = f"Robot {int(robot[1]) + 1}"
    elif field == "models":  # a model that reaches no part of the belt: every box that chose it
        said = re.match(r"the (\S+) ", rest)
        chose = [k for k, model in enumerate(settings.models) if said is not None and model == said[1]]
        box = ", ".join(f"Robot {k + 1}" for k in chose) or "Robots"
    if box is None:
        return text
    if rid is not None:
        box += f" ({rid})"
    return f"{box} {rest}" if rest.startswith("must ") else f"{box}: {rest}"


@dataclass(frozen=True, kw_only=True)
class LineCell:
    """A line as the page draws it before a run: the scene, each robot's reach along the belt, the idle arms,
    and what a view of the whole line must hold."""

    settings: LineSettings
    scene: Scene
    reach_m: tuple[tuple[float, float] | None, ...]  # per robot: along-belt stretch (m) its picks can meet
    playback: Playback
    view_spheres: tuple[np.ndarray, np.ndarray]  # centres (N, 3), radii (N,) m: see line_view_spheres


def robot_reach(scene: Scene, probed: Sequence[Problem]) -> list[tuple[float, float] | None]:
    """Per robot, the stretch of belt (m from its start) where it can meet a cube: the first and last
    contacts of its problem over the engine's probe cubes (`app.line.engine.check_layout` builds them)."""
    out: list[tuple[float, float] | None] = []
    for pr in probed:
        along = []
        for i in range(pr.n_cubes):
            if pr.last_depart[i] < 0:
                continue
            t0, t1 = pr.pickable_interval(i)
            p_world = scene.p_world_cube_of(pr.cubes[i], np.array([t0, t1]))
            along += [float(x) for x in scene.conveyor.along(p_world)]
        out.append((min(along), max(along)) if along else None)
    return out


def idle_playback(scene: Scene) -> Playback:
    """Every arm at home over a belt with no cubes yet."""
    empty = scene.with_cubes([], name=scene.name)
    return Playback.at_home(empty, [load_robot(r.model).home_q for r in scene.robots])


def load_line_cell(settings: LineSettings, files: Mapping[str, Path]) -> LineCell:
    """The line the controls describe, checked as the engine checks it before a run (a layout it would
    refuse is refused now, with the engine's one line), with each robot's reach for drawing."""
    materials = list(load_scene(files[settings.scene]).materials)
    try:
        scene = build_line_scene(settings, files)
        probed = check_layout(scene, ProblemSettings(motion=settings.motion))
    except SceneError as exc:
        raise SceneError(page_message(str(exc), settings, materials)) from None
    return LineCell(
        settings=settings,
        scene=scene,
        reach_m=tuple(robot_reach(scene, probed)),
        playback=idle_playback(scene),
        view_spheres=line_view_spheres(scene),
    )


def layout_key(settings: LineSettings) -> tuple[Any, ...]:
    """What of the settings makes the line's scene (the rest says how the line is run on it)."""
    s = settings
    return (s.scene, s.models, s.speed, s.rate_per_s, s.mix, s.camera_at_m)


def cell_key(settings: LineSettings) -> tuple[Any, ...]:
    """What of the settings makes the line's cell: its layout, and the motion its layout check probes with."""
    return (*layout_key(settings), settings.motion)


def _robots_of(scene: Scene) -> list[tuple[Any, ...]]:
    """The robots and bins of a scene, to the micrometre, as a comparison of layouts sees them."""

    def um(v: np.ndarray) -> tuple[float, ...]:
        return tuple(float(x) for x in np.round(np.asarray(v, float), 6))

    return [
        (r.model, um(r.base_xyz), round(r.base_yaw, 9), r.track,
         tuple((b.material, um(b.center_xyz), um(b.size_xyz)) for b in r.bins))
        for r in scene.robots
    ]  # fmt: skip


def same_layouts(scene: Scene, lines: Mapping[str, Scene]) -> list[str]:
    """The line scenes (of `lines`, by label) whose own robots and bins are those of `scene`: a comparison
    with their layout would compare the line with itself."""
    own = _robots_of(scene)
    return [label for label, other in lines.items() if _robots_of(other) == own]


# ------------------------------------------------------------------------------------------ downloads
def file_stem(settings: LineSettings, *, seed: bool = True) -> str:
    """The downloads' common name, with no spaces or semicolons: the line scene, the robots, the stream
    seed (e.g. `line-2_2-robots_scara4-scara4_seed1`); `seed=False` for the scene, which has none."""
    n = len(settings.models)
    parts = [Path(settings.scene).stem, f"{n}-robot{'s' * (n > 1)}", "-".join(settings.models)]
    if seed:
        parts.append(f"seed{settings.seed}")
    return "_".join(re.sub(r"[^A-Za-z0-9.-]+", "-", p).strip("-.") or "line" for p in parts)


def scene_json_bytes(scene: Scene) -> bytes:
    """The line's scene as a sortcell.scene/2 file: what `sortcell line --scene` reads."""
    return (json.dumps(scene.data, indent=2) + "\n").encode()


def cli_command(settings: LineSettings, scene_file: str) -> str:
    """The `sortcell line` command that runs the page's line on its saved scene: the same report (with several
    seeds, `--seeds`: the same steady figures and intervals)."""
    last = settings.seed + settings.seeds - 1
    seeds = f"--seed {settings.seed}" if settings.seeds == 1 else f"--seeds {settings.seed}-{last}"
    args = [
        "sortcell line", f"--scene {scene_file}", f"--duration {settings.duration_s:g}", seeds,
        f"--policy {settings.policy}", f"--planner {settings.planner}",
    ]  # fmt: skip
    if settings.motion is not None:
        args.append(f"--motion {settings.motion}")
    return " ".join(args)


# ------------------------------------------------------------------------------------------- a run
# Pressing Run line again keeps what is the same. Beside the laid-out line (the cell's scene: the same object
# while the layout stands), a run depends only on the settings of `run_key`, and the compared run also on the
# comparison chosen; the hindsight bound is worked out on a run, so asking for it makes no run again.
FEED_SHARE = 0.85  # of a run's share of the progress bar: the feed; the rest is the drain


def run_key(settings: LineSettings) -> tuple[Any, ...]:
    """What of the settings a run on the laid-out line depends on (the comparison's: `compared_key`)."""
    s = settings
    return (s.duration_s, s.seed, s.policy, s.planner, s.motion)


def seeds_key(settings: LineSettings) -> tuple[Any, ...]:
    """What a run of another stream seed depends on: `run_key` but the seed (the seeds' runs are kept by seed)."""
    s = settings
    return (s.duration_s, s.policy, s.planner, s.motion)


def compared_key(settings: LineSettings) -> tuple[Any, ...]:
    """What of the settings the compared run depends on: the comparison chosen and how both runs are run."""
    return (settings.compare, *run_key(settings))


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
    main_kept: bool = False  # the main run (and its programs, zip, playback) kept from the outcome before
    other_kept: bool = False  # the compared run kept from the outcome before
    # with several stream seeds: each one's (seed, the report's `steady`), the main run's first; else empty
    seeds_steady: tuple[tuple[int, dict[str, Any] | None], ...] = ()
    seeds_made: int = 0  # of those, the seeds' runs made for this outcome (the others were kept)

    def download_name(self, kind: str) -> str:
        """A download's file name: the line's stem and what it is (`report.json`, `kpi-series.csv`, ...)."""
        return f"{file_stem(self.cell.settings)}_{kind}"


def _run_label(policy: str | None, planner: str, robot_ids: Sequence[str]) -> str:
    """A run's name on the page: its policy and robots; one robot has no policy, so its planner instead."""
    ids = "+".join(robot_ids)
    return f"{policy} ({ids})" if len(robot_ids) > 1 else f"{planner} ({ids})"


def _one_run(
    scene: Scene,
    settings: LineSettings,
    policy: str | None,
    status: StatusCallback,
    *,
    step: str,
    share: tuple[float, float],
) -> LineRun:
    """One engine run, said as `step`: before it starts (its tables take a moment), the simulated time while
    the feed runs, then the cubes left while the line drains; the bar moves on within `share` only."""
    lo, hi = share
    duration = settings.duration_s
    done = [lo]  # the bar never moves back, whatever the engine's measures do

    def progress(decided: int, seen: int, t: float) -> None:
        if t < duration:
            text = f"{step}: {int(t)} s of {duration:g} s simulated, {decided} of {seen} cubes decided"
            part = FEED_SHARE * t / duration
        else:  # the feed has stopped: what is left is the cubes still on their way
            left = max(seen - decided, 0)  # a blind camera's cubes are decided (lost) without being seen
            text = f"{step}, draining: {left} of {seen} cubes left"
            part = FEED_SHARE + (1.0 - FEED_SHARE) * (1.0 - left / seen if seen else 1.0)
        done[0] = max(done[0], lo + (hi - lo) * part)
        status(text, done[0])

    status(f"{step}: laying out the problem tables", lo)
    return run_line(
        scene,
        planner=settings.planner,
        policy=policy,
        seed=settings.seed,
        duration_s=duration,
        settings=ProblemSettings(motion=settings.motion),
        on_progress=progress,
    )


def _view(run: LineRun, scene_label: str, hindsight: bool) -> LineRunView:
    label = _run_label(run.policy, run.planner, [r.id for r in run.robots])
    report = line_report(run, scene=scene_label, hindsight=line_hindsight(run) if hindsight else None)
    return LineRunView(label=label, run=run, report=report, curves=kpi_curves(report, label))


def compared_message(compare: str, message: str) -> str:
    """A refusal of the compared run (another line scene's robots on this belt), in one line that names the
    Compare with box and its choice, not the fields of that scene's file."""
    text = " ".join(message.split())
    text = re.sub(r"^(layout: |\S+ \(as set up on the page\): )", "", text)
    text = re.sub(r"^(?:models|robots\[\d+\] \((\S+)\)): ", lambda m: f"its robot {m[1]}: " if m[1] else "", text)
    return f"Compare with ({compare}): {text}"


def comparison_scene(cell: LineCell, compare: str, files: Mapping[str, Path]) -> tuple[Scene, str | None]:
    """The scene and policy of the comparison run, on the same belt and feed (so the same stream):
    'policy: P' (same robots), 'robots: N' (the first N) or 'layout: F' (line scene F's own robots)."""
    kind, _, what = compare.partition(": ")
    if kind == "robots":
        return cell.scene.with_robots(cell.scene.robot_ids[: int(what)]), cell.settings.policy
    if kind == "layout":
        models = tuple(r.model for r in load_scene(files[what]).robots)
        other = replace(cell.settings, scene=what, models=models, compare=NO_COMPARISON)
        try:
            scene = build_line_scene(other, files)
        except SceneError as exc:  # its robots on this belt: the comparison is what is refused
            raise SceneError(compared_message(compare, str(exc))) from None
        return scene, cell.settings.policy if len(models) > 1 else None
    return cell.scene, what


def run_line_outcome(
    cell: LineCell, status: StatusCallback, files: Mapping[str, Path], *, previous: LineOutcome | None = None
) -> LineOutcome:
    """Run the line (and its comparison), then build the playback, programs and downloads. `status` is
    called often all along (a Cancel raises from it); `files` are the line scenes a layout may name.

    `previous`, the outcome before it, lends what is the same on the same cell: a run whose key is unchanged
    is kept (its report made again if the hindsight bound is newly asked or dropped), and with the main run its
    programs, zip and playback; so choosing a comparison adds the second run without making the first again."""
    wall0 = time.perf_counter()
    settings = cell.settings
    kept = previous if previous is not None and previous.cell.scene is cell.scene else None
    kept_main = kept.main if kept is not None and run_key(kept.cell.settings) == run_key(settings) else None
    kept_other = (
        kept.other if kept is not None and compared_key(kept.cell.settings) == compared_key(settings) else None
    )
    hindsight_changed = kept is not None and kept.cell.settings.hindsight != settings.hindsight
    two = settings.compare != NO_COMPARISON
    compared: tuple[Scene, str | None] | None = None
    if two and kept_other is None:  # another layout the engine refuses on this belt is refused before either run
        compared = comparison_scene(cell, settings.compare, files)
        if settings.compare.startswith("layout: "):
            try:
                check_layout(compared[0], ProblemSettings(motion=settings.motion))
            except SceneError as exc:
                raise SceneError(compared_message(settings.compare, str(exc))) from None
    seeds = range(settings.seed, settings.seed + settings.seeds) if settings.seeds > 1 else range(0)
    lent = (
        dict(kept.seeds_steady)
        if kept is not None and seeds_key(kept.cell.settings) == seeds_key(settings)
        else {}
    )
    more = [s for s in seeds if s != settings.seed and s not in lent]  # the other seeds' runs to make
    n_made = sum((kept_main is None, compared is not None)) + len(more)
    made_to = 0.95 if kept_main is not None else 0.75  # the main run's programs and playback take the rest
    shares = iter([(made_to * k / n_made, made_to * (k + 1) / n_made) for k in range(n_made)])
    kept_note = "".join(
        f"kept run {k} ({v.label}); " for k, v in ((1, kept_main), (2, kept_other)) if v is not None
    )

    def step(k: int, label: str) -> str:
        return f"{kept_note}running the line" + (f", run {k} of 2 ({label})" if two else "")

    def view(run: LineRun, said: str, fraction: float) -> LineRunView:
        if settings.hindsight:  # the exact optimum over the run's cubes: it can take a few seconds
            status(f"{said}: solving the hindsight bound", fraction)
        return _view(run, settings.scene, settings.hindsight)

    if kept_main is not None:
        main = view(kept_main.run, f"kept run 1 ({kept_main.label})", 0.0) if hindsight_changed else kept_main
        run = main.run
    else:
        said = step(1, _run_label(settings.policy, settings.planner, cell.scene.robot_ids))
        main_share = next(shares)
        try:
            run = _one_run(cell.scene, settings, settings.policy, status, step=said, share=main_share)
        except SceneError as exc:  # what the engine refuses of the line itself, named by the page's boxes
            raise SceneError(page_message(str(exc), settings, list(cell.scene.materials))) from None
        main = view(run, said, main_share[1])
    other = None
    if kept_other is not None:
        other = (
            view(kept_other.run, f"kept run 2 ({kept_other.label})", made_to) if hindsight_changed else kept_other
        )
    elif compared is not None:
        scene, policy = compared
        said = step(2, _run_label(policy, settings.planner, scene.robot_ids))
        other_share = next(shares)
        try:
            other_run = _one_run(scene, settings, policy, status, step=said, share=other_share)
        except SceneError as exc:  # a layout of another line scene the engine refuses on this belt
            raise SceneError(compared_message(settings.compare, str(exc))) from None
        other = view(other_run, said, other_share[1])
    steady = {s: lent[s] for s in seeds if s in lent} | ({settings.seed: main.report["steady"]} if seeds else {})
    for s in more:  # only their steady figures are kept: the page plays and offers the first seed's run
        said = f"{kept_note}running seed {s} (seeds {seeds[0]}-{seeds[-1]}) for the steady figures' intervals"
        try:
            seed_run = _one_run(
                cell.scene, replace(settings, seed=s), settings.policy, status, step=said, share=next(shares)
            )
        except SceneError as exc:
            raise SceneError(page_message(str(exc), settings, list(cell.scene.materials))) from None
        steady[s] = line_report(seed_run, scene=settings.scene)["steady"]
    if kept is not None and kept_main is not None:
        playback, programs, zip_bytes = kept.playback, kept.programs, kept.zip_bytes
    else:
        playback, programs, zip_bytes = _run_products(run, status)
    return LineOutcome(
        cell=cell,
        main=main,
        other=other,
        playback=playback,
        programs=programs,
        zip_bytes=zip_bytes,
        wall_s=time.perf_counter() - wall0,
        main_kept=kept_main is not None,
        other_kept=kept_other is not None,
        seeds_steady=tuple((s, steady[s]) for s in seeds),
        seeds_made=len(more),
    )


def _run_products(run: LineRun, status: StatusCallback) -> tuple[Playback, dict[str, Program], bytes]:
    """The main run's playback, programs and cell folder zip: what a kept run keeps (seconds a robot)."""
    sims = {}
    for k, r in enumerate(run.robots):  # a few seconds a robot: the status between them is where Cancel acts
        status(f"simulating robot {r.id}'s trajectory", 0.76 + 0.1 * k / len(run.robots))
        sims[r.id] = line_simulation(run, r.id)
    status("compiling the programs", 0.86)
    programs = line_programs(run, sims=sims)
    status("checking the programs against each other", 0.9)
    zip_bytes = cell_folder_zip(run, programs)
    status("preparing the playback", 0.95)
    problems = {r.id: sims[r.id].problem for r in run.robots}
    playback = Playback.of_line(
        run.scene, [(problems[r.id], sims[r.id]) for r in run.robots], failed=[r.failed for r in run.robots]
    )
    return playback, programs, zip_bytes


def outcome_status(outcome: LineOutcome) -> str:
    """The status once a run is in: what the engine ran, in how long, and what was kept from the run before."""
    run, other = outcome.main.run, outcome.other
    line, fed, took = f"{run.sim_s:.0f} s of the line", f"{len(run.cubes)} cubes fed", f"in {outcome.wall_s:.1f} s"
    ran_other = f"run 2 ({other.label})" if other is not None and not outcome.other_kept else None
    if not outcome.main_kept:
        said = f"ran {line}{f' and {ran_other}' if ran_other else ''} {took}: {fed}"
    else:
        said = f"kept {'run 1' if other is not None else 'the run'} ({outcome.main.label}): {line}, {fed}"
        said += f"; ran {ran_other} {took}" if ran_other else ""
    if other is not None and outcome.other_kept:
        said += f"; kept run 2 ({other.label})"
    if outcome.seeds_steady:
        n, made = len(outcome.seeds_steady), outcome.seeds_made
        said += f"; {n} stream seeds for the steady figures ({made} run now, {n - 1 - made} kept)"
    return said


def report_json_bytes(report: Mapping[str, Any]) -> bytes:
    """The line report as `sortcell line --json` writes it."""
    return (json.dumps(report, indent=2) + "\n").encode()
