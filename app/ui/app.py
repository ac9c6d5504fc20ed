"""The planner web app: a viser server giving every browser tab its own cell, controls, session and playback."""

from __future__ import annotations

import ipaddress
import logging
import sys
import threading
import time
import webbrowser
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import viser

from app.line.curves import series_csv
from app.line.policy import POLICIES
from app.paths import DEFAULT_SCENE
from app.ui.cell import CellView
from app.ui.controls import (
    ROBOTS_RANGE,
    InputError,
    LineSettings,
    PlanSettings,
    SceneSettings,
    parse_float,
    parse_int,
    parse_line_settings,
    parse_plan_settings,
    parse_scene_settings,
    scene_files,
    scene_label,
)
from app.ui.line_board import NO_LINE_RUN, kpi_markdown
from app.ui.line_view import DEFAULT_ASPECT, DEFAULT_FOV, DEFAULT_WIDTH_PX, fit_view
from app.ui.line_work import (
    LineCell,
    LineOutcome,
    cli_command,
    file_stem,
    layout_key,
    line_files,
    report_json_bytes,
    same_layouts,
    scene_json_bytes,
)
from app.ui.listing import listing_markdown
from app.ui.panel import NO_PLAN, PLAYBACK_RATES, ControlPanel
from app.ui.scoreboard import CompareRow, compare_markdown, scoreboard_markdown
from app.ui.session import (
    BATCH,
    LINE,
    Cell,
    Outcome,
    Session,
    follow_robot,
    program_json_bytes,
    trajectory_csv_bytes,
)
from app.ui.widgets import number_text, set_value
from app.world.motion import MOTIONS
from app.world.robot import available_robots
from app.world.scene import Scene
from app.world.scene_file import load_scene

log = logging.getLogger(__name__)

FRAME_S = 0.04  # playback loop period: 25 frames a second
FIT_ECHO_S = 1.0  # s after a fit in which a camera report may still be the view before it (not a person's move)


@dataclass(frozen=True, kw_only=True)
class ServeSettings:
    """Where the planner listens and which scene every new tab starts with."""

    host: str = "127.0.0.1"  # only this machine, unless asked otherwise
    port: int = 8080  # 0 lets the OS choose a free port
    scene_path: Path = field(default=DEFAULT_SCENE)


def is_loopback_host(host: str) -> bool:
    """True if a server bound to `host` is reachable from this machine only: 127.0.0.0/8, ::1 or localhost.

    Anything else, a name included (it may resolve to a public address) and "" or 0.0.0.0 (every
    interface), counts as reachable from the network."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def network_warning(host: str) -> str | None:
    """The one-line warning `serve` prints before listening on `host`, or None for a loopback host."""
    if is_loopback_host(host):
        return None
    return (
        f"sortcell: warning: --host {host or repr(host)} is not loopback: the planner is reachable from the "
        "network, with no authentication (anyone who can reach it can run plans); use 127.0.0.1 to keep "
        "it on this machine"
    )


class ClientPage:
    """One browser tab: its 3D cell, control panel and session; it is the session's listener."""

    def __init__(
        self,
        client: viser.ClientHandle,
        *,
        files: dict[str, Path],
        start_scene: Scene,
        label: str,
        alive: Callable[[], bool] = lambda: True,
        lines: dict[str, Scene] | None = None,
    ):
        self.client = client
        self.alive = alive  # False once the tab has gone (before its disconnect callback has run)
        self._lock = threading.RLock()  # drawing and posing happen on several threads
        self.lines = lines if lines is not None else {k: load_scene(p) for k, p in line_files(files).items()}
        self.view = CellView(client)
        self.panel = ControlPanel(
            client,
            scenes=list(files),
            scene=label,
            robots=available_robots(),
            robot=start_scene.robot.model,
            speed=start_scene.conveyor.speed,
            line_scenes=list(self.lines),
        )
        if self.lines:
            self.panel.line.fill_from(next(iter(self.lines.values())))
        self.session = Session(files=files, listener=self)
        # the view last fitted: the line, the camera's position, the canvas's aspect, when (monotonic s)
        self._fitted: tuple[LineCell, tuple[float, float, float], float, float] | None = None
        self._wire()
        settings, _, error = self.validate()
        if settings is not None:
            self.session.request_cell(settings)
        else:
            self.show_error(error)

    # ------------------------------------------------------------------------------- controls
    def validate(self) -> tuple[SceneSettings | None, PlanSettings | None, str]:
        """Both groups of controls parsed; the message of the first refused value ('' when all are fine)."""
        robots = available_robots()
        scene: SceneSettings | None = None
        plan: PlanSettings | None = None
        errors = []
        try:
            scene = parse_scene_settings(
                **self.panel.scene_values(), scenes=list(self.session.files), robots=robots
            )
        except InputError as exc:
            errors.append(str(exc))
        try:
            plan = parse_plan_settings(**self.panel.plan_values())
        except InputError as exc:
            errors.append(str(exc))
        return scene, plan, "; ".join(errors)

    def validate_line(self) -> tuple[LineSettings | None, str]:
        """The line controls parsed, or the message of the first refused value."""
        values = self.panel.line.values()
        scene = self.lines.get(values["scene"])
        if scene is None:
            return None, "Line scene: there is no line scene (a scene file with a feed) to choose"
        try:
            settings = parse_line_settings(
                **values,
                scenes=list(self.lines),
                robots=available_robots(),
                materials=list(scene.materials),
                policies=POLICIES,
                motions=MOTIONS,
            )
        except InputError as exc:
            return None, str(exc)
        return settings, ""

    def _wire(self) -> None:
        """Every callback checks that a person caused it (the server's own value updates have no client)."""
        p = self.panel

        def by_user(action: Callable[[viser.GuiEvent[Any]], None]) -> Callable[[viser.GuiEvent[Any]], None]:
            def callback(event: viser.GuiEvent[Any]) -> None:
                if event.client is not None:
                    action(event)

            return callback

        for handle in (p.scene, p.scene_seed, p.n_cubes, p.speed):
            handle.on_update(by_user(lambda _: self.on_scene_changed()))
        p.robot.on_update(by_user(lambda _: self.on_robot_changed()))
        p.planner.on_update(by_user(lambda _: self.on_planner_changed()))
        for handle in (p.plan_seed, p.population, p.generations, p.mutation_rate, p.crossover_rate):
            handle.on_update(by_user(lambda _: self.on_plan_values_changed()))

        # on_plan and on_compare say whether work started (for tests); a click's callback returns nothing.
        def plan_clicked(_: viser.GuiEvent[Any]) -> None:
            self.on_plan()

        def compare_clicked(_: viser.GuiEvent[Any]) -> None:
            self.on_compare()

        p.plan_button.on_click(plan_clicked)
        p.compare_button.on_click(compare_clicked)
        p.cancel_button.on_click(lambda _: self.session.cancel())
        p.play_button.on_click(lambda _: self.on_play(True))
        p.pause_button.on_click(lambda _: self.on_play(False))
        p.time.on_update(by_user(lambda _: self.on_scrub(p.time.value)))
        p.rate.on_update(by_user(lambda _: self.on_rate(p.rate.value)))
        p.download_program.on_click(lambda _: self.download("program"))
        p.download_csv.on_click(lambda _: self.download("trajectory"))

        self.client.camera.on_update(lambda _: self.on_camera())
        line = p.line
        for mode, button in p.mode_buttons.items():
            button.on_click(self._mode_clicked(mode))
        line.scene.on_update(by_user(lambda _: self.on_line_scene_changed()))
        line.n_robots.on_update(by_user(lambda _: self.on_line_robots_changed()))
        layout: tuple[Any, ...] = (*line.models, line.speed, line.rate, line.camera, line.motion)
        for handle in layout:
            handle.on_update(by_user(lambda _: self.on_line_layout_changed()))
        line.on_mix_update(by_user(lambda _: self.on_line_layout_changed()))
        line.policy.on_update(by_user(lambda _: self.on_line_policy_changed()))
        running: tuple[Any, ...] = (
            line.duration,
            line.seed,
            line.seeds,
            line.planner,
            line.compare,
            line.hindsight,
        )
        for handle in running:
            handle.on_update(by_user(lambda _: self.show_error(self.validate_line()[1])))

        def run_line_clicked(_: viser.GuiEvent[Any]) -> None:
            self.on_run_line()

        line.run_button.on_click(run_line_clicked)
        line.cancel_button.on_click(lambda _: self.session.cancel())

        def save_scene_clicked(_: viser.GuiEvent[Any]) -> None:
            self.save_line_scene()

        line.save_scene.on_click(save_scene_clicked)
        line.fit_view.on_click(lambda _: self.on_fit_view())
        line.download_report.on_click(lambda _: self.download_line("report"))
        line.download_series.on_click(lambda _: self.download_line("series"))
        line.download_zip.on_click(lambda _: self.download_line("programs"))

    def _mode_clicked(self, mode: str) -> Callable[[viser.GuiEvent[Any]], None]:
        def clicked(_: viser.GuiEvent[Any]) -> None:
            self.on_mode(mode)

        return clicked

    # The callbacks' work, as plain methods (tests call them directly).
    def on_mode(self, mode: str) -> None:
        """Mode buttons: show that mode's folders and its cell or line (laying the line out the first time)."""
        self.session.set_mode(mode)
        with self._lock:
            self.panel.show_mode(mode)
        if mode == LINE:
            outcome, cell = self.session.line_outcome, self.session.line_cell
            if outcome is not None:
                self.show_line_outcome(outcome, fit=True)
            elif cell is not None:
                self.show_line_cell(cell)
            else:
                self.on_line_layout_changed()
        else:
            if self.session.cell is not None:
                self.show_cell(self.session.cell)
                if self.session.outcome is not None:
                    self.show_outcome(self.session.outcome)

    def on_line_scene_changed(self) -> None:
        """A line scene chosen: the controls take its layout, belt and feed, then the line is laid out."""
        scene = self.lines.get(self.panel.line.scene.value)
        if scene is not None:
            with self._lock:
                self.panel.line.fill_from(scene)
        self.on_line_layout_changed()

    def on_line_robots_changed(self) -> None:
        """Robots changed: as many model choices as robots, whatever else is refused, then lay out."""
        try:
            n = parse_int("Robots", self.panel.line.n_robots.value, *ROBOTS_RANGE)
        except InputError:
            n = None  # validate_line says why
        if n is not None:
            with self._lock:
                self.panel.line.show_robot_controls(n)
        self.on_line_layout_changed()

    def on_line_layout_changed(self) -> None:
        """Line controls changed: refuse bad values, else lay out the line they describe."""
        settings, error = self.validate_line()
        self.show_error(error)
        if settings is not None:
            self.session.request_line_cell(settings)

    def on_line_policy_changed(self) -> None:
        """Policy chosen: no comparison with the policy itself is offered (one falls back to nothing)."""
        with self._lock:
            self.panel.line.show_compare_choices()
        self.show_error(self.validate_line()[1])

    def on_run_line(self) -> bool:
        """Run line button: refuse bad values or a second job with a message; else run the line in the
        worker. True if the run was queued."""
        settings, error = self.validate_line()
        self.show_error(error)
        if settings is None:
            return False
        return self.session.request_line(settings) is not None

    def download_line(self, what: str) -> None:
        outcome = self.session.line_outcome
        if outcome is None:
            self.show_error("Nothing to download yet: press Run line first.")
            return
        if what == "report":  # its inputs.scene is the line's scene, as Save line scene writes it
            name, content = outcome.download_name("report.json"), report_json_bytes(outcome.main.report)
        elif what == "series":
            runs = [outcome.main.curves] + ([outcome.other.curves] if outcome.other is not None else [])
            name, content = outcome.download_name("kpi-series.csv"), series_csv(runs).encode()
        else:
            name, content = outcome.download_name("cell.programs.zip"), outcome.zip_bytes
        self.client.send_file_download(name, content, save_immediately=True)

    def save_line_scene(self) -> str | None:
        """Save line scene: the line as set up (the scene a run uses, as the worker lays it out) downloads as a
        sortcell.scene/2 file, and the status says the command that runs it. Laid out first if it is not yet
        (a refused layout says why instead). Returns the file name sent, None if none was (for tests)."""
        settings, error = self.validate_line()
        self.show_error(error)
        if settings is None:
            return None
        cell = self.session.line_cell
        if cell is not None and layout_key(cell.settings) == layout_key(settings):
            name = f"{file_stem(settings, seed=False)}_scene.json"
            self.client.send_file_download(name, scene_json_bytes(cell.scene), save_immediately=True)
            with self._lock:
                self.panel.line.show_status(f"saved {name}: `{cli_command(settings, name)}` runs it", None)
            return name
        self.session.request_line_cell(settings).add_done_callback(lambda _: self._saved_when_laid_out(settings))
        return None

    def _saved_when_laid_out(self, settings: LineSettings) -> None:
        cell = self.session.line_cell
        if cell is not None and layout_key(cell.settings) == layout_key(settings):
            self.save_line_scene()

    def on_scene_changed(self) -> None:
        """Scene controls changed: refuse bad values, else load the cell they describe."""
        self.panel.show_random_controls()
        scene, _, error = self.validate()
        self.show_error(error)
        if scene is not None:
            self.session.request_cell(scene)

    def on_robot_changed(self) -> None:
        """Robot chosen: a built-in cell or a random scene moves to that robot's own cell and belt speed
        (`follow_robot`), shown in the controls; then the cell loads as for any scene change."""
        scene, _, _ = self.validate()
        if scene is not None:
            moved = follow_robot(scene, self.session.files)
            with self._lock:
                set_value(self.panel.scene, moved.scene)
                set_value(self.panel.speed, number_text(moved.speed))
        self.on_scene_changed()

    def on_planner_changed(self) -> None:
        self.panel.show_ga_controls()
        self.on_plan_values_changed()

    def on_plan_values_changed(self) -> None:
        self.show_error(self.validate()[2])

    def on_plan(self) -> bool:
        """Plan button: refuse bad values, or a second plan while one is queued or running, with a message;
        else plan in the worker. True if the plan was queued."""
        scene, plan, error = self.validate()
        self.show_error(error)
        if scene is None or plan is None:
            return False
        return self.session.request_plan(scene, plan) is not None

    def on_compare(self) -> bool:
        """Compare all button: as on_plan, for every planner."""
        scene, plan, error = self.validate()
        self.show_error(error)
        if scene is None or plan is None:
            return False
        return self.session.request_compare(scene, plan) is not None

    def on_play(self, playing: bool) -> None:
        """Play or pause; the button and clock show the new state at once."""
        self.session.set_playing(playing)
        self.render(self.session.clock.t)

    def on_scrub(self, t: Any) -> None:
        try:
            value = parse_float("Time", t, 0.0, max(self.session.t_end, 0.0), unit="s")
        except InputError as exc:
            self.show_error(str(exc))
            return
        self.show_error(self._mode_error())  # a refused time before this one is no longer the matter
        self.render(self.session.seek(value))

    def on_rate(self, rate: Any) -> None:
        try:
            self.session.clock.rate = parse_float("Playback speed", rate, *PLAYBACK_RATES)
        except InputError as exc:
            self.show_error(str(exc))
            return
        self.show_error(self._mode_error())

    def _mode_error(self) -> str:
        """The refusal the current mode's controls would show now ('' when they are all fine)."""
        return self.validate_line()[1] if self.session.mode == LINE else self.validate()[2]

    def download(self, what: str) -> None:
        outcome = self.session.outcome
        if outcome is None:
            self.show_error("Nothing to download yet: press Plan first.")
            return
        if what == "program":
            name, content = outcome.download_name(".program.json"), program_json_bytes(outcome.program)
        else:
            name, content = outcome.download_name(".trajectory.csv"), trajectory_csv_bytes(outcome.program)
        self.client.send_file_download(name, content, save_immediately=True)

    # ------------------------------------------------------------------------ playback and drawing
    def tick(self, wall_dt: float) -> None:
        if self.session.advance(wall_dt):
            self.render(self.session.clock.t)

    def render(self, t: float) -> None:
        """Pose the cell at playback time t and bring the clock, scoreboard and listing up to date."""
        with self._lock:
            playback = self.session.playback
            if playback is None or not self.alive():
                return
            self.view.show(playback, t)
            self.panel.show_time(t, playback.t_end, playing=self.session.clock.playing)
            if self.session.mode == LINE:
                line = self.session.line_outcome
                if line is not None:
                    other = line.other
                    self.panel.line.set_markdown(
                        self.panel.line.kpis, "kpis", kpi_markdown(line.main, other, t, line.seeds_steady)
                    )
                    self.panel.line.show_curves(line, t)
                return
            outcome = self.session.outcome
            if outcome is not None:
                board = scoreboard_markdown(
                    outcome.cell.scene,
                    outcome.result,
                    outcome.sequential,
                    outcome.exact,
                    t,
                    exact_note=outcome.exact_note,
                )
                self.panel.set_markdown(self.panel.scoreboard, "scoreboard", board)
                self.panel.set_markdown(self.panel.listing, "listing", listing_markdown(outcome.program, t))

    def close(self) -> None:
        self.session.close()

    # ---------------------------------------------------------------------- SessionListener
    # Under the page's lock: the worker, the playback loop and viser's callback threads all write here, and
    # the panel's record of what each markdown element shows must stay true.
    # A status or error goes to the folder of the mode it belongs to (the job's, or the one on show for an
    # answer to a click); busy disables both folders' buttons (one job at a time per tab), and only the
    # job's folder shows its progress.
    def show_status(self, text: str, fraction: float | None) -> None:
        if not self.alive():
            return
        with self._lock:
            if self.session.reporting_mode == LINE:
                self.panel.line.show_status(text, fraction)
            else:
                self.panel.show_status(text, fraction)

    def show_error(self, text: str) -> None:
        if not self.alive():
            return
        with self._lock:
            if self.session.reporting_mode == LINE:
                self.panel.line.show_error(text)
            else:
                self.panel.show_error(text)

    def show_busy(self, busy: bool) -> None:
        if not self.alive():
            return
        with self._lock:
            job = self.session.job_mode
            self.panel.show_busy(busy, progress=busy and job != LINE)
            self.panel.line.show_busy(busy, progress=busy and job == LINE)

    # Each re-checks the mode under the page's lock: a switch of mode waits for a drawing under way, then
    # draws its own (on_mode sets the session's mode first, without the page's lock).
    def show_cell(self, cell: Cell) -> None:
        with self._lock:
            if not self.alive() or self.session.mode != BATCH:
                return
            self.view.draw(cell.problem)
            p = self.panel
            p.show_legend(cell.scene)
            p.set_markdown(p.scoreboard, "scoreboard", NO_PLAN)
            p.set_markdown(p.listing, "listing", "")
            p.show_downloads(False)
            p.convergence.visible = False
            p.show_time_range(cell.playback.t_end)
            self.render(0.0)

    def show_outcome(self, outcome: Outcome) -> None:
        """A plan is known: its scoreboard, convergence and downloads at once; its playback follows."""
        with self._lock:
            if not self.alive() or self.session.mode != BATCH:
                return
            self.panel.show_history(outcome.result.history)
            self.panel.show_downloads(True)
            self.show_playback(outcome)

    def show_playback(self, outcome: Outcome) -> None:
        """The plan's playback is built (until then the cell's stands in): its time range, posed at the clock."""
        with self._lock:
            playback = self.session.playback
            if not self.alive() or self.session.mode != BATCH or playback is None:
                return
            self.panel.show_time_range(playback.t_end)
            self.render(self.session.clock.t)

    def show_compare(self, rows: list[CompareRow], cell: Cell, plan: PlanSettings) -> None:
        if not self.alive():
            return
        scene = cell.scene
        caption = (
            f"Cell *{scene.name}*: {scene.robot.model}, belt {scene.conveyor.speed:g} m/s, "
            f"{len(scene.cubes)} cubes; planner seed {plan.seed}. "
            + (
                f"{plan.planner} ran with the page's GA parameters, the other GA with its defaults."
                if plan.planner in ("ga", "ga-paper")
                else "The GAs ran with their defaults."
            )
        )
        with self._lock:
            self.panel.set_markdown(self.panel.compare, "compare", compare_markdown(rows, caption))

    def show_line_cell(self, cell: LineCell) -> None:
        with self._lock:
            if not self.alive() or self.session.mode != LINE:
                return
            self.view.draw_line(cell.scene, cell.reach_m, None)
            self._fit_line_view(cell)
            line = self.panel.line
            line.show_same_layouts(same_layouts(cell.scene, self.lines))
            line.clear_curves()
            line.set_markdown(line.kpis, "kpis", NO_LINE_RUN)
            line.show_downloads(False)
            self.panel.show_time_range(cell.playback.t_end)
            self.render(0.0)

    def show_line_outcome(self, outcome: LineOutcome, *, fit: bool = False) -> None:
        """A run on show (`fit`: and the view fitted to its line, as when the tab comes back to it)."""
        with self._lock:
            if not self.alive() or self.session.mode != LINE:
                return
            self.view.draw_line(outcome.cell.scene, outcome.cell.reach_m, outcome.main.run.scene)
            if fit:
                self._fit_line_view(outcome.cell)
            self.panel.line.show_outcome(outcome)
            self.panel.line.show_downloads(True)
            self.panel.show_time_range(outcome.playback.t_end)
            self.render(self.session.clock.t)

    def _fit_line_view(self, cell: LineCell) -> None:
        """The camera set so that the whole belt and every robot are in view, for the tab's own field of
        view and canvas (as it last reported them)."""
        camera = self.client.camera
        try:
            fov, aspect, width_px = float(camera.fov), float(camera.aspect), float(camera.image_width)
        except (AssertionError, ZeroDivisionError):  # the tab has not reported its camera yet
            fov, aspect, width_px = DEFAULT_FOV, DEFAULT_ASPECT, DEFAULT_WIDTH_PX
        if not (0.0 < fov < 3.0 and 0.2 < aspect < 10.0 and width_px > 0):
            fov, aspect, width_px = DEFAULT_FOV, DEFAULT_ASPECT, DEFAULT_WIDTH_PX
        eye, look = fit_view(cell.scene, cell.view_spheres, fov=fov, aspect=aspect, width_px=width_px)
        camera.position, camera.look_at = eye, look
        self._fitted = (cell, eye, aspect, time.monotonic())

    def on_fit_view(self) -> None:
        """Fit view button: the line on show (laid out, or run) wholly in view again."""
        cell = self.session.line_cell
        with self._lock:
            if cell is not None and self.session.mode == LINE:
                self._fit_line_view(cell)

    def on_camera(self) -> None:
        """The tab reported its camera: when its canvas changed shape (the dashboard docked, the window
        resized) and the view is still the one fitted, fit it again; a view the person moved is left alone."""
        with self._lock:
            if self._fitted is None or self.session.mode != LINE:
                return
            cell, eye, aspect, fitted_at = self._fitted
            camera = self.client.camera
            try:
                moved = not np.allclose(camera.position, eye, atol=1e-3)
                reshaped = abs(float(camera.aspect) / aspect - 1.0) > 0.02
            except (AssertionError, ZeroDivisionError):
                return
            if moved and time.monotonic() - fitted_at > FIT_ECHO_S:
                self._fitted = None  # the person's view from now on
            elif reshaped:
                self._fit_line_view(cell)


class PlannerServer:
    """The running planner: the viser server, one ClientPage per connected tab, and the playback loop."""

    def __init__(self, settings: ServeSettings) -> None:
        self.settings = settings
        self.start_scene = load_scene(settings.scene_path)  # a broken scene fails here, before listening
        self.files = scene_files(Path(settings.scene_path))
        self._label = scene_label(Path(settings.scene_path), self.files)
        self.lines = {k: load_scene(p) for k, p in line_files(self.files).items()}
        self._pages: dict[int, ClientPage] = {}
        self._pages_lock = threading.Lock()
        self._stop = threading.Event()
        self.server = viser.ViserServer(
            host=settings.host, port=settings.port, label="SortCell planner", verbose=False
        )
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._loop = threading.Thread(target=self._play, name="sortcell-playback", daemon=True)
        self._loop.start()

    def pages(self) -> dict[int, ClientPage]:
        """The connected tabs' pages by client id (a copy)."""
        with self._pages_lock:
            return dict(self._pages)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.settings.host
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.port}"

    def _connect(self, client: viser.ClientHandle) -> None:
        try:
            page = ClientPage(
                client,
                files=self.files,
                start_scene=self.start_scene,
                label=self._label,
                alive=lambda: client.client_id in self.server.get_clients(),
                lines=self.lines,
            )
        except Exception:  # the tab went away while its page was being built
            if client.client_id in self.server.get_clients():
                log.exception("cannot build the planner page for client %s", client.client_id)
            return
        with self._pages_lock:
            self._pages[client.client_id] = page
        if client.client_id not in self.server.get_clients():  # disconnected meanwhile
            self._disconnect(client)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._pages_lock:
            page = self._pages.pop(client.client_id, None)
        if page is not None:
            page.close()

    def _play(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(FRAME_S):
            now = time.monotonic()
            dt, last = now - last, now
            with self._pages_lock:
                pages = list(self._pages.values())
            live = self.server.get_clients()
            for page in pages:
                if page.client.client_id not in live:
                    continue  # gone; its disconnect callback is on its way
                try:
                    page.tick(dt)
                except Exception:
                    if not page.session.closed:
                        log.exception("playback of client %s failed", page.client.client_id)

    def stop(self) -> None:
        """Stop the playback loop, every session and the server."""
        self._stop.set()
        self._loop.join(timeout=2.0)
        with self._pages_lock:
            pages, self._pages = list(self._pages.values()), {}
        for page in pages:
            page.close()
        self.server.stop()


def start(host: str = "127.0.0.1", port: int = 8080, scene_path: Path | str = DEFAULT_SCENE) -> PlannerServer:
    """Start the planner in the background and return it (call `.stop()` when done); for tests and embedding."""
    return PlannerServer(ServeSettings(host=host, port=port, scene_path=Path(scene_path)))


def serve(
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    scene_path: Path | str = DEFAULT_SCENE,
    open_browser: bool = False,
) -> None:
    """Run the planner until Ctrl-C: warn if it is reachable from the network, print its address,
    optionally open a browser on it."""
    warning = network_warning(host)
    if warning is not None:
        print(warning, file=sys.stderr, flush=True)
    planner = start(host, port, scene_path)
    try:  # from here on, Ctrl-C stops the planner quietly (a script may send it as soon as it sees the address)
        if port and planner.port != port:
            print(f"port {port} is in use; listening on {planner.port} instead", flush=True)
        print(f"SortCell planner at {planner.url}", flush=True)
        if open_browser:
            webbrowser.open(planner.url)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        planner.stop()
