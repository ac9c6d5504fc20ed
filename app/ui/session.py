"""One browser tab's planner session, free of viser: loading cells, planning and comparing in a worker thread.

The page's callbacks only validate input and call `Session` methods, which return at once; the work runs
on the session's own single worker thread, which is also the only thread that touches the session's
Problem (its IK solver is not thread-safe). Results reach the page through a `SessionListener`; a
listener that fails (a tab closed mid-plan) is logged and ignored, and a closed session cancels its plan
at the planner's next progress report.

A plan reaches the page in two steps: its scoreboard, convergence and downloads as soon as it is known
(`show_outcome`), then its playback once the worker has built it (`show_playback`): the tool's FK at every
carried sample takes most of the time after the planner, and the scoreboard need not wait for it.

A session holds at most one plan or comparison, queued or running: viser runs a tab's callbacks on a
thread pool and does not stop a client from clicking a disabled button, so the refusal has to be here.
"""

from __future__ import annotations

import logging
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

from app.errors import SceneError, SortCellError
from app.planning import PLANNER_NAMES, PlannerError, PlanResult, run_planner
from app.planning.problem import Problem
from app.planning.schedule import Simulation, simulate
from app.programs.compile import compile_program
from app.programs.format import Program, write_program_json, write_trajectory_csv
from app.ui.controls import BATCH, LINE, RANDOM_SCENE, LineSettings, PlanSettings, SceneSettings
from app.ui.line_work import LineCell, LineOutcome, cell_key, load_line_cell, outcome_status, run_line_outcome
from app.ui.playback import Playback
from app.ui.scoreboard import CompareRow, compare_rows
from app.world.random_scene import cell_for, random_scene_dict
from app.world.robot import available_robots
from app.world.scene import Scene
from app.world.scene_file import load_scene, scene_from_dict

log = logging.getLogger(__name__)

PROGRESS_INTERVAL_S = 0.1  # the page hears about planning progress at most this often
ALREADY_BUSY = "A plan, comparison or line run is already queued or running: wait for it, or press Cancel."


class Cancelled(Exception):
    """Raised inside a planner's progress callback to stop a plan nobody waits for any more."""


# Progress as the page shows it: (what is happening, fraction done in [0, 1]).
StatusCallback = Callable[[str, float], None]


@dataclass(frozen=True, kw_only=True)
class Cell:
    """A loaded cell: the scene as the controls chose it, its problem tables and the belt-only playback."""

    settings: SceneSettings
    scene: Scene
    problem: Problem
    playback: Playback


@dataclass(frozen=True, kw_only=True)
class Outcome:
    """A planned cycle and everything the page shows about it."""

    cell: Cell
    plan: PlanSettings
    result: PlanResult
    sequential: PlanResult
    exact: PlanResult | None
    exact_note: str  # why there is no exact optimum, when there is none
    sim: Simulation
    program: Program
    playback: Playback | None  # None until it is built (`with_playback`); the page plays the cell meanwhile

    def download_name(self, suffix: str) -> str:
        return f"sortcell-{self.cell.scene.name}-{self.result.planner}{suffix}"


# ------------------------------------------------------------------------------------------ pure work
def follow_robot(settings: SceneSettings, files: dict[str, Path]) -> SceneSettings:
    """The scene controls once a robot has been chosen: each robot sorts in its own cell.

    A built-in cell (scenes/paper.json, scara.json, gantry.json) gives way to the chosen robot's own
    cell, and a random scene is laid out in it; both take that cell's belt speed (a gantry's 0.4 m/s
    is not the paper arm's 0.03). A scene file of the user's own keeps its layout and speed: if the
    robot cannot work in it, loading it says why (`load_cell`).
    """
    own = cell_for(settings.robot)
    if settings.scene == RANDOM_SCENE:
        return replace(settings, speed=load_scene(own).conveyor.speed)
    path = files.get(settings.scene)
    builtin = {cell_for(name).resolve() for name in available_robots()}
    if path is None or Path(path).resolve() not in builtin:
        return settings
    label = next((k for k, p in files.items() if Path(p).resolve() == own.resolve()), None)
    if label is None:  # the robot's cell is not among the choices: leave the controls as they are
        return settings
    return replace(settings, scene=label, speed=load_scene(own).conveyor.speed)


def build_scene(settings: SceneSettings, files: dict[str, Path]) -> Scene:
    """The scene the controls describe: a file or a random scene, with the chosen robot and belt speed."""
    if settings.scene == RANDOM_SCENE:
        data = random_scene_dict(seed=settings.scene_seed, n_cubes=settings.n_cubes, robot=settings.robot)
        scene = scene_from_dict(data, source=data["name"])
    else:
        scene = load_scene(files[settings.scene])
        if len(scene.robots) > 1:
            raise SceneError(
                f"{settings.scene}: a line of {len(scene.robots)} robots; plan it with sortcell line "
                "(the browser plans one robot's cell)"
            )
    if scene.robot.model != settings.robot:
        scene = scene.with_robot(settings.robot)
    if abs(scene.conveyor.speed - settings.speed) > 1e-12:
        scene = scene.with_speed(settings.speed)
    return scene


def load_cell(settings: SceneSettings, files: dict[str, Path]) -> Cell:
    """Build the scene and its problem tables (about 0.2 s for nine cubes); SortCellError on bad input.

    A scene file made for another robot that the chosen one cannot work in is refused by one message
    naming both robots, the problem and the cell to choose instead.
    """
    scene = build_scene(settings, files)
    try:
        problem = Problem(scene)
    except SceneError as exc:
        if settings.scene == RANDOM_SCENE:
            raise
        made_for = load_scene(files[settings.scene]).robot.model
        if made_for == settings.robot:
            raise
        raise SceneError(
            f"The {settings.robot} cannot work in {settings.scene} (a cell made for the {made_for}): {exc}. "
            f"Choose its own cell, {cell_for(settings.robot).name}, or a random scene."
        ) from exc
    return Cell(settings=settings, scene=scene, problem=problem, playback=Playback(problem, None))


def plan_outcome(
    cell: Cell, plan: PlanSettings, status: StatusCallback | None = None, *, playback: bool = True
) -> Outcome:
    """Run the chosen planner, sequential and exact as references, then simulate and compile the program;
    then build its playback, unless `playback` is False (`with_playback` builds it later)."""

    def say(text: str, fraction: float) -> None:
        if status is not None:
            status(text, fraction)

    problem = cell.problem
    say(f"planning with {plan.planner}", 0.0)

    def progress(fraction: float, best: float) -> None:
        say(f"planning with {plan.planner}: best value so far {best:g}", 0.05 + 0.7 * float(fraction))

    result = run_planner(problem, plan.planner, seed=plan.seed, progress=progress, **plan.ga_kwargs())
    say("reference plans: sequential and exact", 0.75)
    sequential = result if plan.planner == "sequential" else run_planner(problem, "sequential")
    exact: PlanResult | None = result if plan.planner == "exact" else None
    exact_note = ""
    if exact is None:
        try:
            # Cancel-aware too: the status callback raises Cancelled once the tab is gone.
            exact = run_planner(problem, "exact", progress=lambda f, _best: say("exact optimum", 0.75 + 0.05 * f))
        except PlannerError as exc:
            exact_note = str(exc)
    say("simulating the cycle", 0.8)
    sim = simulate(problem, list(result.order))
    say("compiling the program", 0.9)
    program = compile_program(sim, planner=result.record())
    outcome = Outcome(
        cell=cell,
        plan=plan,
        result=result,
        sequential=sequential,
        exact=exact,
        exact_note=exact_note,
        sim=sim,
        program=program,
        playback=None,
    )
    return with_playback(outcome, status) if playback else outcome


def with_playback(outcome: Outcome, status: StatusCallback | None = None) -> Outcome:
    """The outcome with its playback built (in the thread that owns the cell's Problem: its FK is used)."""

    def progress(fraction: float) -> None:
        if status is not None:
            status("preparing the playback", 0.95 + 0.05 * fraction)

    progress(0.0)
    return replace(outcome, playback=Playback(outcome.cell.problem, outcome.sim, progress=progress))


def compare_all(cell: Cell, plan: PlanSettings, status: StatusCallback | None = None) -> list[CompareRow]:
    """Every planner on the cell, rated against exact. The chosen GA runs with the page's GA parameters,
    the other GA with its defaults; all with the page's planner seed."""
    results: dict[str, PlanResult | str] = {}
    for n, name in enumerate(PLANNER_NAMES):
        if status is not None:
            status(f"comparing: {name}", n / len(PLANNER_NAMES))
        kwargs = plan.ga_kwargs() if name == plan.planner else {}

        def progress(fraction: float, best: float, n: int = n, name: str = name) -> None:
            if status is not None:
                status(f"comparing: {name} (best {best:g})", (n + float(fraction)) / len(PLANNER_NAMES))

        try:
            results[name] = run_planner(cell.problem, name, seed=plan.seed, progress=progress, **kwargs)
        except PlannerError as exc:
            results[name] = str(exc)
    return compare_rows(results)


def program_json_bytes(program: Program) -> bytes:
    """The program file exactly as `write_program_json` writes it."""
    with tempfile.TemporaryDirectory(prefix="sortcell-ui-") as tmp:
        path = Path(tmp) / "program.json"
        write_program_json(path, program)
        return path.read_bytes()


def trajectory_csv_bytes(program: Program) -> bytes:
    """The trajectory file exactly as `write_trajectory_csv` writes it."""
    with tempfile.TemporaryDirectory(prefix="sortcell-ui-") as tmp:
        path = Path(tmp) / "trajectory.csv"
        write_trajectory_csv(path, program)
        return path.read_bytes()


# ------------------------------------------------------------------------------------------- session
class SessionListener(Protocol):
    """What a session tells its page. Called from the worker thread, except the answers to a plan, compare or
    cancel request (busy on acceptance, the refusal's error, "cancelling"), which come at once on the
    caller's; may raise if the page is gone."""

    def show_status(self, text: str, fraction: float | None) -> None: ...

    def show_error(self, text: str) -> None: ...

    def show_busy(self, busy: bool) -> None: ...

    def show_cell(self, cell: Cell) -> None: ...

    def show_outcome(self, outcome: Outcome) -> None: ...

    def show_playback(self, outcome: Outcome) -> None: ...

    def show_compare(self, markdown_rows: list[CompareRow], cell: Cell, plan: PlanSettings) -> None: ...

    def show_line_cell(self, cell: LineCell) -> None: ...

    def show_line_outcome(self, outcome: LineOutcome) -> None: ...


@dataclass(kw_only=True)
class Clock:
    """Playback time (s), whether it runs, and how many playback seconds pass per wall-clock second."""

    t: float = 0.0
    playing: bool = False
    rate: float = 1.0
    touched: bool = False  # the person played, paused or moved it since the playback on show started


class Session:
    """State and work of one client; every public method returns at once."""

    def __init__(self, *, files: dict[str, Path], listener: SessionListener) -> None:
        self.files = files
        self.listener = listener
        self.mode = BATCH
        self.cell: Cell | None = None
        self.outcome: Outcome | None = None
        self.line_cell: LineCell | None = None
        self.line_outcome: LineOutcome | None = None
        self.clock = Clock()
        self._lock = threading.RLock()
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sortcell-plan")
        self._closed = threading.Event()
        self._job: threading.Event | None = None  # the plan or comparison queued or running: its cancel flag
        self.job_mode: str | None = None  # the mode whose job that is (its folder shows its progress)
        self._load_request = {BATCH: 0, LINE: 0}  # per mode, only the latest layout request is worth loading
        self._mode_t = {BATCH: 0.0, LINE: 0.0}  # playback time each mode was left at
        self._reporting = threading.local()  # in the worker: the mode of the job it runs

    # ------------------------------------------------------------------------------- requests
    @property
    def closed(self) -> bool:
        return self._closed.is_set()

    @property
    def busy(self) -> bool:
        """True from the moment a plan or comparison is accepted until it has finished or been cancelled."""
        return self._job is not None

    def request_cell(self, settings: SceneSettings) -> Future[None]:
        """Load the cell the scene controls describe (superseded requests still waiting are skipped)."""
        with self._lock:
            self._load_request[BATCH] += 1
            request = self._load_request[BATCH]
        return self._submit(lambda: self._load_job(settings, request), BATCH)

    def request_plan(self, settings: SceneSettings, plan: PlanSettings) -> Future[None] | None:
        """Plan on the cell of `settings` (loading it first if the controls changed since). None, and the
        page told why, when a plan or comparison is already queued or running."""
        return self._submit_busy(lambda cancel: self._plan_job(settings, plan, cancel), BATCH)

    def request_compare(self, settings: SceneSettings, plan: PlanSettings) -> Future[None] | None:
        """Run every planner on the cell of `settings` and report the table (None when refused, as above)."""
        return self._submit_busy(lambda cancel: self._compare_job(settings, plan, cancel), BATCH)

    def request_line_cell(self, settings: LineSettings) -> Future[None]:
        """Lay out the line the line controls describe (superseded requests still waiting are skipped)."""
        with self._lock:
            self._load_request[LINE] += 1
            request = self._load_request[LINE]
        return self._submit(lambda: self._line_load_job(settings, request), LINE)

    def request_line(self, settings: LineSettings) -> Future[None] | None:
        """Run the line of `settings` (and its comparison); None when refused, as for a plan."""
        return self._submit_busy(lambda cancel: self._line_job(settings, cancel), LINE)

    def set_mode(self, mode: str) -> None:
        """Show the batch cell or the line: the clock stops, at the time this mode was left at."""
        with self._lock:
            self._mode_t[self.mode] = self.clock.t
            self.mode = mode
            self.clock.playing = False
            self.clock.t = min(self._mode_t[mode], self.t_end)

    @property
    def reporting_mode(self) -> str:
        """Whose folder a status or error belongs to: the mode of the job that reports it (in the worker),
        else the mode on show (an answer to a click)."""
        return getattr(self._reporting, "mode", None) or self.mode

    def _restart_clock(self, mode: str, playing: bool) -> None:
        """A new cell, line or run of `mode`: its playback starts at 0 (now, if it is on show)."""
        if self.mode == mode:
            self.clock.t, self.clock.playing, self.clock.touched = 0.0, playing, False
        else:
            self._mode_t[mode] = 0.0

    def when_idle(self) -> Future[None]:
        """A future that is done once every request made so far has been handled."""
        return self._submit(lambda: None)

    def cancel(self) -> None:
        """Cancel the plan or comparison: one still queued never starts, a running one stops at its next
        progress report."""
        with self._lock:
            if self._job is not None and not self._job.is_set():
                self._job.set()
                self._tell("show_status", "cancelling", None)  # at once: the planner may take a moment

    def close(self) -> None:
        """The tab is gone: cancel the work, drop the queue, never call the listener again."""
        self._closed.set()
        self.cancel()
        self._worker.shutdown(wait=False, cancel_futures=True)

    # --------------------------------------------------------------------------------- clock
    @property
    def t_end(self) -> float:
        playback = self.playback
        return playback.t_end if playback is not None else 0.0

    @property
    def playback(self) -> Playback | None:
        """What the tab plays in its mode: the plan or the line run, else the idle cell or line."""
        if self.mode == LINE:
            if self.line_outcome is not None:
                return self.line_outcome.playback
            return self.line_cell.playback if self.line_cell is not None else None
        if self.outcome is not None and self.outcome.playback is not None:
            return self.outcome.playback
        return self.cell.playback if self.cell is not None else None  # also while a plan's is being built

    def seek(self, t: float) -> float:
        """The person moves the clock (a plan's playback then stays where it is put)."""
        with self._lock:
            self.clock.t = min(max(0.0, float(t)), self.t_end)
            self.clock.touched = True
            return self.clock.t

    def advance(self, wall_dt: float) -> bool:
        """Move playback time on by wall_dt * rate when playing; stop at the end. True if time moved."""
        with self._lock:
            if not self.clock.playing:
                return False
            t = self.clock.t + wall_dt * self.clock.rate
            if t >= self.t_end:
                t, self.clock.playing = self.t_end, False
            moved = t != self.clock.t
            self.clock.t = t
            return moved

    def set_playing(self, playing: bool) -> None:
        """The person plays or pauses (a plan's playback, once built, then keeps that state)."""
        with self._lock:
            if playing and self.clock.t >= self.t_end:
                self.clock.t = 0.0  # play again from the start
            self.clock.playing = playing
            self.clock.touched = True

    # ------------------------------------------------------------------------------------ jobs
    def _submit_busy(self, job: Callable[[threading.Event], None], mode: str) -> Future[None] | None:
        """Queue a plan or comparison unless one is queued or running already (then say so, return None)."""
        with self._lock:  # the check and the claim are one step: callbacks arrive on several threads
            claimed = self._job is None
            if claimed:
                cancel = self._job = threading.Event()
                self.job_mode = mode
                self._tell("show_busy", True)  # at once, so that Cancel shows while the job waits its turn
        if not claimed:
            self._tell("show_error", ALREADY_BUSY)
            return None

        def release() -> None:
            with self._lock:  # under the lock, so that "not busy" cannot overtake the next job's "busy"
                if self._job is cancel:
                    self._job = None
                    self._tell("show_busy", False)
                    self.job_mode = None

        def run() -> None:
            try:
                if cancel.is_set():
                    raise Cancelled()  # cancelled while it waited its turn: it never starts
                job(cancel)
            finally:
                release()

        future = self._submit(run, mode)
        future.add_done_callback(lambda _: release())  # also when it never ran (session closed)
        return future

    def _submit(self, job: Callable[[], None], mode: str | None = None) -> Future[None]:
        """Queue `job` on the worker; what it reports belongs to `mode`'s folder (None: the one on show)."""
        if self.closed:
            future: Future[None] = Future()
            future.set_result(None)
            return future

        def run() -> None:
            if self.closed:
                return
            self._reporting.mode = mode
            try:
                job()
            except Cancelled:
                self._tell("show_status", "cancelled", None)
            except SortCellError as exc:
                self._tell("show_error", str(exc))
                self._tell("show_status", "", None)
            except Exception as exc:  # a bug, but the page must live on: say so and keep serving
                log.exception("planner session job failed")
                self._tell("show_error", f"internal error: {type(exc).__name__}: {exc}")
                self._tell("show_status", "", None)
            finally:
                self._reporting.mode = None

        try:
            return self._worker.submit(run)
        except RuntimeError:  # shut down between the check and the submit
            future = Future()
            future.set_result(None)
            return future

    def _status_callback(self, cancel: threading.Event) -> StatusCallback:
        """The job's progress for the page: the ticks of one step (the text before its first ': ') at most every
        PROGRESS_INTERVAL_S, a new step at once (else a step that starts right after a tick, such as a line's
        second run laying out its tables, would not be said until its own first tick)."""
        last = [0.0]
        said = [""]  # the step last shown

        def status(text: str, fraction: float) -> None:
            if cancel.is_set() or self.closed:
                raise Cancelled()
            now = time.monotonic()
            step = text.partition(": ")[0]
            if now - last[0] >= PROGRESS_INTERVAL_S or fraction <= 0.0 or step != said[0]:
                last[0], said[0] = now, step
                self._tell("show_status", text, fraction)

        return status

    def _ensure_cell(self, settings: SceneSettings) -> Cell:
        cell = self.cell
        if cell is None or cell.settings != settings:
            self._tell("show_status", "loading the cell", 0.0)
            cell = load_cell(settings, self.files)
            with self._lock:
                self.cell, self.outcome = cell, None
                self._restart_clock(BATCH, playing=False)
            self._tell("show_cell", cell)
        return cell

    def _load_job(self, settings: SceneSettings, request: int) -> None:
        if request != self._load_request[BATCH]:
            return  # a newer request is queued behind this one
        self._ensure_cell(settings)
        self._tell("show_status", "", None)

    def _plan_job(self, settings: SceneSettings, plan: PlanSettings, cancel: threading.Event) -> None:
        """Plan; show the scoreboard at once, paused at t = 0 on the cell; then build the playback and play it.
        Cancelled before the playback is in, the plan is dropped and the cell shown again."""
        cell = self._ensure_cell(settings)
        status = self._status_callback(cancel)
        outcome = plan_outcome(cell, plan, status, playback=False)
        if self.closed or cancel.is_set():
            raise Cancelled()  # cancelled after the last progress report: keep nothing of it
        with self._lock:
            self.outcome = outcome
            self._restart_clock(BATCH, playing=False)
        self._tell("show_outcome", outcome)
        try:
            outcome = with_playback(outcome, status)
            if self.closed or cancel.is_set():
                raise Cancelled()
        except Cancelled:
            with self._lock:
                self.outcome = None
                self._restart_clock(BATCH, playing=False)
            self._tell("show_cell", cell)
            raise
        with self._lock:
            self.outcome = outcome
            # It plays from the start, unless the person has played, paused or moved the clock meanwhile.
            if self.mode == BATCH and not self.clock.touched:
                self.clock.playing = True
        self._tell("show_playback", outcome)
        self._tell(
            "show_status", f"planned with {plan.planner} in {outcome.result.plan_time_s * 1000:.0f} ms", 1.0
        )

    def _compare_job(self, settings: SceneSettings, plan: PlanSettings, cancel: threading.Event) -> None:
        cell = self._ensure_cell(settings)
        rows = compare_all(cell, plan, self._status_callback(cancel))
        if self.closed or cancel.is_set():
            raise Cancelled()
        self._tell("show_compare", rows, cell, plan)
        self._tell("show_status", "compared every planner", 1.0)

    def _ensure_line_cell(self, settings: LineSettings) -> LineCell:
        """The line of `settings`, laid out again (and its run dropped) only when what makes it changed; a kept
        line takes the new run settings, which the downloads' names and the command line say."""
        cell = self.line_cell
        if cell is not None and cell_key(cell.settings) == cell_key(settings):
            with self._lock:
                self.line_cell = cell = replace(cell, settings=settings)
            return cell
        self._tell("show_status", "laying out the line", 0.0)
        cell = load_line_cell(settings, self.files)
        with self._lock:
            self.line_cell, self.line_outcome = cell, None
            self._restart_clock(LINE, playing=False)
        self._tell("show_line_cell", cell)
        return cell

    def _line_load_job(self, settings: LineSettings, request: int) -> None:
        if request != self._load_request[LINE]:
            return
        self._ensure_line_cell(settings)
        self._tell("show_status", "", None)

    def _line_job(self, settings: LineSettings, cancel: threading.Event) -> None:
        cell = self._ensure_line_cell(settings)
        outcome = run_line_outcome(cell, self._status_callback(cancel), self.files, previous=self.line_outcome)
        if self.closed or cancel.is_set():
            raise Cancelled()
        with self._lock:
            self.line_outcome = outcome
            if not outcome.main_kept:  # a new run plays from its start; a kept one stays where it was read
                self._restart_clock(LINE, playing=True)
        self._tell("show_line_outcome", outcome)
        self._tell("show_status", outcome_status(outcome), 1.0)

    def _tell(self, method: str, *args: object) -> None:
        """Call the listener unless the session is closed; a failing listener (page gone) is only logged."""
        if self.closed:
            return
        try:
            getattr(self.listener, method)(*args)
        except Exception:
            if not self.closed:
                log.exception("planner page update %s failed", method)
