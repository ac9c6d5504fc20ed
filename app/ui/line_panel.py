"""The line mode's controls and results in one browser tab: it owns their GUI handles and shows what it is told.

The setup folder describes a line (a line scene, then robots, belt, feed, camera, duration, policy,
planner, motion and what to compare with) and runs it. The results have a dashboard of their own, docked left
of the view and wider than the control panel: the KPI readout at the playback time, uPlot curves of the KPIs
up to that time, each robot's timeline with the playback's cursor, and the downloads. One colour per material
(the scene's, as the cubes are drawn), robots in colours no material has, a compared run dashed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from app.line.curves import on_clock
from app.line.hindsight import hindsight_limit
from app.line.policy import DEFAULT_POLICY, POLICIES
from app.planning import DEFAULT_PLANNER, PLANNER_NAMES
from app.ui.controls import (
    CAMERA_RANGE,
    DURATION_RANGE,
    FEED_RATE_RANGE,
    LINE_SPEED_RANGE,
    MIX_SHARE_RANGE,
    NO_COMPARISON,
    OWN_MOTION,
    ROBOTS_RANGE,
    SEED_RANGE,
    SEEDS_RANGE,
    accepted_number,
    accepted_whole,
    comparison_choices,
    mix_label,
)
from app.ui.line_board import NO_LINE_RUN
from app.ui.line_gantt import GANTT_WIDTH_PX, gantt_axis_html, gantt_html, gantt_rows
from app.ui.line_work import LineOutcome
from app.ui.widgets import StatusPanel, number_text, set_value
from app.world.motion import MOTIONS
from app.world.scene import Scene

DEFAULT_DURATION_S = 30.0  # s of feed: a two-robot line runs in about as long on this machine
ROBOT_COLORS = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f")  # r1..r4 in the curves: no material's green, blue, red
LINE_COLOR = "#222222"  # the line's total; the compared run's is the same, dashed
COMPARED_DASH = [6, 4]
PLOT_MIN_INTERVAL_S = 0.25  # wall s between two updates of the curves while playing
DASHBOARD_WIDTH_PX = 400  # the dashboard docked left of the view: at 1280 px the view keeps 43 % (drag to widen)
CHART_ASPECT = 1.6  # width / height of a chart in the dashboard


def hex_color(rgb: tuple[float, float, float]) -> str:
    """'#rrggbb' of a material's colour (the scene's own, as the 3D cubes are drawn in)."""
    return "#" + "".join(f"{round(255 * c):02x}" for c in rgb)


def mix_texts(scene: Scene) -> dict[str, str]:
    """A scene's feed mix as its Mix boxes show it: material -> its share, in the scene's material order."""
    assert scene.feed is not None
    return {m: number_text(scene.feed.mix.get(m, 0.0)) for m in scene.materials}


class LinePanel(StatusPanel):
    """GUI of the line mode: its setup folder in the control panel (made here, among the batch mode's folders:
    viser orders elements by creation) and its dashboard (`add_dashboard`)."""

    def __init__(self, client: viser.ClientHandle, *, scenes: list[str], robots: list[str]) -> None:
        gui = client.gui
        self.client = client

        def number_box(label: str, value: float, accepted: str) -> viser.GuiTextHandle:
            return gui.add_text(label, number_text(value), hint=accepted)

        self.setup = gui.add_folder("Line", visible=False)
        with self.setup:
            self.scene = gui.add_dropdown(
                "Line scene", scenes or ["(no line scenes)"], initial_value=scenes[0] if scenes else None
            )
            self.n_robots = number_box("Robots", 1, accepted_whole(*ROBOTS_RANGE))
            self.models = [
                gui.add_dropdown(f"Robot {k + 1}", robots, initial_value=robots[0], visible=k == 0)
                for k in range(ROBOTS_RANGE[1])
            ]
            self.speed = number_box("Line belt speed (m/s)", 0.03, accepted_number(*LINE_SPEED_RANGE, "m/s"))
            self.rate = number_box("Feed rate (cubes/s)", 0.8, accepted_number(*FEED_RATE_RANGE, "cubes/s"))
            self.camera = number_box(
                "Camera at (m)", 0.1, accepted_number(*CAMERA_RANGE, "m from the belt's start")
            )
            self.duration = number_box("Duration (s)", DEFAULT_DURATION_S, accepted_number(*DURATION_RANGE, "s"))
            self.seed = number_box("Stream seed", 1, accepted_whole(*SEED_RANGE))
            self.seeds = number_box(
                "Seeds", 1, f"{accepted_whole(*SEEDS_RANGE)}: the streams from Stream seed on, for the steady "
                "figures' 95 % intervals; the first one plays",
            )  # fmt: skip
            self.policy = gui.add_dropdown("Policy", list(POLICIES), initial_value=DEFAULT_POLICY)
            self.planner = gui.add_dropdown("Line planner", list(PLANNER_NAMES), initial_value=DEFAULT_PLANNER)
            self.motion = gui.add_dropdown("Motion", [OWN_MOTION, *MOTIONS], initial_value=OWN_MOTION)
            self.compare = gui.add_dropdown("Compare with", comparison_choices(1, POLICIES))
            self.hindsight = gui.add_checkbox(
                "Hindsight bound",
                False,
                hint=(
                    f"the exact clairvoyant optimum: up to {hindsight_limit(1)} cubes fed with one robot, "
                    f"{hindsight_limit(2)} with several"
                ),
            )
            self.fit_view = gui.add_button(
                "Fit view", icon=viser.Icon.FOCUS_CENTERED, hint="the whole line in view again, as after a layout"
            )
            self.save_scene = gui.add_button(
                "Save line scene",
                icon=viser.Icon.DOWNLOAD,
                hint="the line as set up, as a sortcell.scene/2 file: sortcell line --scene FILE runs it",
            )
            self.run_button = gui.add_button("Run line", color="green", icon=viser.Icon.PLAYER_PLAY)
            self.cancel_button = gui.add_button("Cancel line", color="red", visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.status = gui.add_markdown("")
            self.error = gui.add_markdown("", visible=False)
        self._n_models = 1  # model choices on show
        # One Mix box per material of the line scene on show, between Feed rate and Camera at (made when a
        # scene first needs them: the materials are the scene's).
        self.mix_boxes: dict[str, viser.GuiTextHandle] = {}
        self.materials: list[str] = []
        self._mix_callbacks: list[Callable[[Any], None]] = []
        self._same_layouts: set[str] = set()  # line scenes whose robots are the line's own
        self.plots: dict[str, viser.GuiUplotHandle] = {}
        self._span_s = 0.0  # the charts' and the timeline's time axis: [0, the later run's end]
        self._playhead: tuple[int, float] = (-1, 0.0)  # the timeline's playhead: pixel column, wall time shown
        self._x = np.zeros(0)  # s: the charts' clock
        self._columns: dict[str, list[np.ndarray]] = {}  # chart -> its curves on that clock
        self._shown: dict[str, str] = {}
        self._plotted_n, self._plotted_at = -1, 0.0

    def add_dashboard(self) -> None:
        """The line's dashboard, a panel of its own docked left of the view: readout, charts, timeline and
        downloads."""
        gui = self.client.gui
        self.dashboard = gui.add_panel(visible=False)
        with self.dashboard.add_tab("Line dashboard", viser.Icon.DASHBOARD):
            self.kpis = gui.add_markdown(NO_LINE_RUN)
            self.charts = gui.add_folder("KPIs over time", visible=False)  # shown with a run's charts
            self.timeline_folder = gui.add_folder("What each robot did", visible=False)  # shown with a run
            with self.timeline_folder:
                self.timeline = gui.add_html("")
                self.timeline_axis = gui.add_html("")
            self.download_folder = gui.add_folder("Line downloads")
            with self.download_folder:
                self.download_report = gui.add_button(
                    "Download line report (JSON)", icon=viser.Icon.DOWNLOAD, disabled=True
                )
                self.download_series = gui.add_button(
                    "Download KPI series (CSV)", icon=viser.Icon.DOWNLOAD, disabled=True
                )
                self.download_zip = gui.add_button(
                    "Download programs (zip)",
                    icon=viser.Icon.DOWNLOAD,
                    disabled=True,
                    hint="every robot's program and the cell manifest: sortcell verify cell.json checks them",
                )
        self.dashboard.dock_left()
        self.dashboard.set_width(DASHBOARD_WIDTH_PX)

    # ----------------------------------------------------------------------------------- reading
    def values(self) -> dict[str, Any]:
        return {
            "scene": self.scene.value,
            "n_robots": self.n_robots.value,
            "models": [m.value for m in self.models],
            "speed": self.speed.value,
            "rate_per_s": self.rate.value,
            "mix": {m: self.mix_boxes[m].value for m in self.materials},
            "camera_at_m": self.camera.value,
            "duration_s": self.duration.value,
            "seed": self.seed.value,
            "seeds": self.seeds.value,
            "policy": self.policy.value,
            "planner": self.planner.value,
            "motion": self.motion.value,
            "compare": self.compare.value,
            "hindsight": self.hindsight.value,
        }

    # ----------------------------------------------------------------------------------- showing
    def set_visible(self, visible: bool) -> None:
        self.setup.visible = visible
        self.dashboard.visible = visible

    def show_busy(self, busy: bool, *, progress: bool = True) -> None:
        """One job at a time per tab: buttons off while one runs; `progress`: it is this folder's job."""
        self.run_button.disabled = busy
        self.cancel_button.visible = busy
        if progress:
            self.show_progress_from_zero()

    def fill_from(self, scene: Scene) -> None:
        """The controls take a line scene's own layout, belt and feed (a new line scene was chosen)."""
        assert scene.feed is not None
        set_value(self.n_robots, str(len(scene.robots)))
        for k, r in enumerate(scene.robots):
            set_value(self.models[k], r.model)
        set_value(self.speed, number_text(scene.conveyor.speed))
        set_value(self.rate, number_text(scene.feed.rate_per_s))
        self.show_materials(list(scene.materials))
        for m, text in mix_texts(scene).items():
            set_value(self.mix_boxes[m], text)
        set_value(self.camera, number_text(scene.camera_at_m))
        self._n_models = len(scene.robots)  # the scene's own models stand: none is copied
        self._same_layouts = set()  # until this line is laid out
        self.show_robot_controls(len(scene.robots))

    def show_materials(self, materials: list[str]) -> None:
        """A Mix box for each material, in the scene's order, labelled with it; the others hidden."""
        lo, hi = self.rate.order, self.camera.order
        for m in materials:
            if m not in self.mix_boxes:
                with self.setup:
                    box = self.client.gui.add_text(
                        mix_label(m), "0", hint=f"{m}'s share of the feed: {accepted_number(*MIX_SHARE_RANGE)}; "
                        "the shares sum to 1", order=hi,
                    )  # fmt: skip
                for callback in self._mix_callbacks:
                    box.on_update(callback)
                self.mix_boxes[m] = box
        for k, m in enumerate(materials):
            self.mix_boxes[m].order = lo + (hi - lo) * (k + 1) / (len(materials) + 1)
        for m, box in self.mix_boxes.items():
            box.visible = m in materials
        self.materials = list(materials)

    def on_mix_update(self, callback: Callable[[Any], None]) -> None:
        """Call `callback` on an update of any Mix box, those to come included."""
        self._mix_callbacks.append(callback)
        for box in self.mix_boxes.values():
            box.on_update(callback)

    def show_robot_controls(self, n: int) -> None:
        """As many model choices as robots (a robot added takes the model of the one before it, which
        works on this belt); the comparisons that make sense for n robots."""
        for k, m in enumerate(self.models):
            if k >= self._n_models and k < n and k > 0:
                set_value(m, self.models[k - 1].value)
            m.visible = k < n
        self._n_models = n
        self.policy.disabled = n == 1
        self.show_compare_choices()

    def show_same_layouts(self, labels: list[str]) -> None:
        """The line scenes whose robots and bins are the line's own (found once it is laid out): no
        comparison with their layout is offered."""
        self._same_layouts = set(labels)
        self.show_compare_choices()

    def show_compare_choices(self) -> None:
        """Offer only what differs from the run: not its policy, not its own layout; a comparison no longer
        offered falls back to nothing."""
        layouts = [s for s in self.scene.options if s != self.scene.value and s not in self._same_layouts]
        choices = comparison_choices(self._n_models, POLICIES, layouts, policy=self.policy.value)
        if list(self.compare.options) != choices:
            self.compare.options = choices
        if self.compare.value not in choices:
            set_value(self.compare, NO_COMPARISON)

    def show_downloads(self, enabled: bool) -> None:
        for b in (self.download_report, self.download_series, self.download_zip):
            b.disabled = not enabled

    # ------------------------------------------------------------------------------------- curves
    def clear_curves(self) -> None:
        """No run: no charts and no timeline (a new layout is not the run they drew)."""
        for plot in self.plots.values():
            plot.remove()
        self.plots = {}
        self._plotted_n, self._plotted_at = -1, 0.0
        self.timeline.content = self.timeline_axis.content = ""
        self.charts.visible = self.timeline_folder.visible = False
        self._playhead = (-1, 0.0)

    def show_outcome(self, outcome: LineOutcome) -> None:
        """Rebuild the curves for this run's robots and the run compared with (drawn from t = 0 on), and its
        robots' timeline."""
        self.clear_curves()
        main, other = outcome.main.curves, outcome.other.curves if outcome.other is not None else None
        unit = outcome.main.report["value_unit"]
        materials = outcome.cell.scene.materials
        # One clock for both runs: every point of each; a run is read at its last point (NaN once it ended).
        x = self._x = np.unique(np.concatenate([main.t, other.t])) if other is not None else main.t
        self._span_s = float(x[-1]) if len(x) else float(outcome.main.report["sim_s"])
        self._columns = {}
        for key in ("value_per_min", "picks_per_min"):
            cols = [on_clock(main.t, getattr(main, key)[r], x) for r in main.value]
            if other is not None:
                cols.append(on_clock(other.t, getattr(other, key)["line"], x))
            self._columns[key] = cols
        per_material = [m for m in materials if m in main.recovery_per_material]
        cols = [100 * on_clock(main.t, main.recovery, x)]
        cols += [100 * on_clock(main.t, main.recovery_per_material[m], x) for m in per_material]
        if other is not None:
            cols.append(100 * on_clock(other.t, other.recovery, x))
            cols += [100 * on_clock(other.t, other.recovery_per_material[m], x) for m in per_material
                     if m in other.recovery_per_material]  # fmt: skip
        self._columns["recovery"] = cols
        compared = f"compared (dashed): {other.label}" if other is not None else ""
        rates = (
            ("value_per_min", f"value per minute ({unit}/min)", f"{unit}/min"),
            ("picks_per_min", "picks per minute (picks/min)", "picks/min"),
        )
        with self.charts:
            for key, title, y_label in rates:
                series: list[Any] = [
                    {"label": "t (s)"},
                    {"label": f"line: {main.label}", "stroke": LINE_COLOR, "width": 2},
                ]
                series += [
                    {"label": rid, "stroke": ROBOT_COLORS[k % len(ROBOT_COLORS)], "width": 1}
                    for k, rid in enumerate(r for r in main.value if r != "line")
                ]
                if other is not None:
                    series.append({"label": compared, "stroke": LINE_COLOR, "width": 2, "dash": COMPARED_DASH})
                self.plots[key] = self._chart(series, title + ", over the last minute", y_label)
            series = [{"label": "t (s)"}, {"label": "total", "stroke": LINE_COLOR, "width": 2}]
            series += [{"label": m, "stroke": hex_color(materials[m].rgb), "width": 1} for m in per_material]
            if other is not None:
                dashed = {"width": 2, "dash": COMPARED_DASH}
                series.append({"label": f"{compared}, total", "stroke": LINE_COLOR, **dashed})
                series += [
                    {"label": f"compared {m}", "stroke": hex_color(materials[m].rgb), **dashed, "width": 1}
                    for m in per_material if m in other.recovery_per_material
                ]  # fmt: skip
            self.plots["recovery"] = self._chart(
                series, "recovery: value sorted of value decided (%)", "recovery (%)", y_range=(0.0, 105.0)
            )
        self.charts.visible = self.timeline_folder.visible = True
        self.timeline.content = gantt_html(gantt_rows(outcome.main.report, self._span_s))

    def _chart(
        self, series: list[Any], title: str, y_label: str, *, y_range: tuple[float, float] | None = None
    ) -> viser.GuiUplotHandle:
        """A chart of the dashboard on the runs' time axis in s, fixed from the start so that the curves grow
        along it (`y_range`: fixed too, a little above a top value so that a curve along it is not cut); the
        legend lists the series without the values under the pointer."""
        scales: dict[str, Any] = {"x": {"time": False, "auto": False, "range": [0.0, self._span_s]}}
        if y_range is not None:
            scales["y"] = {"auto": False, "range": list(y_range)}
        return self.client.gui.add_uplot(
            data=tuple(np.zeros(1) for _ in series),
            series=tuple(series),
            title=title,
            scales=scales,
            axes=({"label": "t (s)"}, {"label": y_label, "size": 56}),
            aspect=CHART_ASPECT,
            legend={"live": False},
        )

    def show_curves(self, outcome: LineOutcome, t: float) -> None:
        """The curves up to playback time t (only when a new point has come into view) and the timeline's
        playhead at t; at the playback's end, all of both runs (the compared run may end later)."""
        if not self.plots:
            return
        self._show_playhead(t)
        x = self._x
        end = t >= outcome.playback.t_end - 1e-9
        n = len(x) if end else int(np.searchsorted(x, t + 1e-9, side="right"))
        now = time.monotonic()
        if n == self._plotted_n:
            return
        fast = 0 <= self._plotted_n < n < len(x) and now - self._plotted_at < PLOT_MIN_INTERVAL_S
        if fast:
            return  # playing fast: a few updates a second are enough (scrubbing back always redraws)
        self._plotted_n, self._plotted_at = n, now
        for key, cols in self._columns.items():
            if n == 0:  # before the first point: an empty chart (uPlot wants one point)
                self.plots[key].data = tuple(np.array([np.nan if k else 0.0]) for k in range(len(cols) + 1))
            else:
                self.plots[key].data = (x[:n], *(c[:n] for c in cols))

    def _show_playhead(self, t: float) -> None:
        """The timeline's playhead at t, when it has moved a pixel column (a few times a second while playing)."""
        span = self._span_s
        column = round(min(max(t, 0.0), span) / span * GANTT_WIDTH_PX) if span > 0 else 0
        shown, at = self._playhead
        now = time.monotonic()
        if column == shown or (shown >= 0 and abs(column - shown) < 8 and now - at < PLOT_MIN_INTERVAL_S):
            return
        self._playhead = (column, now)
        self.timeline_axis.content = gantt_axis_html(span, t)
