"""The planner page's control panel for one browser tab: it owns every GUI handle and shows what it is told."""

from __future__ import annotations

from typing import Any, Final, Literal

import numpy as np
import viser

from app.planning import DEFAULT_PLANNER, GA_PLANNERS, PLANNER_NAMES, ga_defaults
from app.ui.controls import (
    BATCH,
    CUBES_RANGE,
    GENERATIONS_RANGE,
    LINE,
    POPULATION_RANGE,
    RANDOM_SCENE,
    RATE_RANGE,
    SEED_RANGE,
    SPEED_RANGE,
    accepted_number,
    accepted_whole,
)
from app.ui.line_panel import LinePanel
from app.ui.scoreboard import legend_html
from app.ui.widgets import StatusPanel, number_text, set_value
from app.world.scene import Scene

PLAYBACK_RATES = (0.1, 10.0)  # playback seconds per wall-clock second
NO_PLAN = "No plan yet: choose a planner and press **Plan**."
MODE_LABELS = {BATCH: "Batch cell", LINE: "Line"}  # the Mode buttons
# a Mode button of the mode on show, and the other
ACTIVE_COLOR: Final[Literal["blue"]] = "blue"
INACTIVE_COLOR: Final[Literal["gray"]] = "gray"
MODE_NOTES = {
    BATCH: "One robot, one batch of cubes known at t = 0: plan it.",
    LINE: "A sorting line: a fed stream seen by a camera, one to four robots. Set it up, press **Run line**.",
}


class ControlPanel(StatusPanel):
    """GUI folders of one client: cell, planner, playback, scoreboard, convergence, compare and program."""

    def __init__(
        self,
        client: viser.ClientHandle,
        *,
        scenes: list[str],
        scene: str,
        robots: list[str],
        robot: str,
        speed: float,
        line_scenes: list[str],
    ) -> None:
        gui = client.gui
        self.client = client
        gui.configure_theme(control_width="medium", show_share_button=False, dark_mode=False)
        gui.set_panel_label("SortCell planner")
        gui.main_panel.dock_right()  # beside the view, not over it: the line's dashboard docks on the left
        defaults = ga_defaults(DEFAULT_PLANNER)

        # Number boxes are text inputs on purpose. viser's number input never sends an emptied box to the
        # server (its client ignores empty values), its formatter took "0.5.5" for 0.55, and the server
        # casts what a client sends to the type of the box's value (2.7 becomes 2 in a whole-number box).
        # As text, what was typed reaches controls.parse_int / parse_float, which refuse it visibly.
        def number_box(label: str, value: float, accepted: str, *, visible: bool = True) -> viser.GuiTextHandle:
            return gui.add_text(label, number_text(value), hint=accepted, visible=visible)

        # Two buttons, not a button group: viser's group shows no choice, and the mode on show must be seen.
        self.mode_buttons = {
            mode: gui.add_button(label, color=ACTIVE_COLOR if mode == BATCH else INACTIVE_COLOR,
                                 icon=viser.Icon.CHECK if mode == BATCH else None)
            for mode, label in MODE_LABELS.items()
        }  # fmt: skip
        self.mode_note = gui.add_markdown(MODE_NOTES[BATCH])

        self.cell_folder = gui.add_folder("Cell")
        with self.cell_folder:
            self.scene = gui.add_dropdown("Scene", [*scenes, RANDOM_SCENE], initial_value=scene)
            self.scene_seed = number_box("Scene seed", 1, accepted_whole(*SEED_RANGE), visible=False)
            self.n_cubes = number_box("Cubes", 9, accepted_whole(*CUBES_RANGE), visible=False)
            self.robot = gui.add_dropdown("Robot", robots, initial_value=robot)
            self.speed = number_box("Belt speed (m/s)", speed, accepted_number(*SPEED_RANGE, "m/s"))
            self.legend = gui.add_html("")  # the cell's materials: colour, name, value (show_legend)

        self.planner_folder = gui.add_folder("Planner")
        with self.planner_folder:
            self.planner = gui.add_dropdown("Planner", list(PLANNER_NAMES), initial_value=DEFAULT_PLANNER)
            self.plan_seed = number_box("Planner seed", 0, accepted_whole(*SEED_RANGE))
            self.population = number_box("Population", defaults["population"], accepted_whole(*POPULATION_RANGE))
            self.generations = number_box(
                "Generations", defaults["generations"], accepted_whole(*GENERATIONS_RANGE)
            )
            self.mutation_rate = number_box(
                "Mutation rate", defaults["mutation_rate"], accepted_number(*RATE_RANGE)
            )
            self.crossover_rate = number_box(
                "Crossover rate", defaults["crossover_rate"], accepted_number(*RATE_RANGE)
            )
            self.plan_button = gui.add_button("Plan", color="green", icon=viser.Icon.PLAYER_PLAY)
            self.compare_button = gui.add_button("Compare all", icon=viser.Icon.TABLE)
            self.cancel_button = gui.add_button("Cancel", color="red", visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.status = gui.add_markdown("")
            self.error = gui.add_markdown("", visible=False)

        self.line = LinePanel(client, scenes=line_scenes, robots=robots)

        with gui.add_folder("Playback"):
            # Two buttons, each saying what it does, the state on show filled: a toggle's click would mean
            # whatever the server's state is by the time it arrives, not what the person saw on the button.
            self.play_button = gui.add_button("Play", color=INACTIVE_COLOR, icon=viser.Icon.PLAYER_PLAY)
            self.pause_button = gui.add_button("Pause", color=ACTIVE_COLOR, icon=viser.Icon.PLAYER_PAUSE)
            self._playing = False  # the state the buttons show
            self.time = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            self.rate = gui.add_slider(
                "Playback speed (x)", min=PLAYBACK_RATES[0], max=PLAYBACK_RATES[1], step=0.1, initial_value=1.0
            )
            self.clock = gui.add_markdown("t = 0.00 s")

        self.line.add_dashboard()

        self.batch_folders = [self.cell_folder, self.planner_folder]
        self.scoreboard_folder = gui.add_folder("Scoreboard")
        with self.scoreboard_folder:
            self.scoreboard = gui.add_markdown(NO_PLAN)

        self.convergence_folder = gui.add_folder("GA convergence")
        with self.convergence_folder:
            self.convergence_note = gui.add_markdown("Plan with a GA to see its best value per generation.")
            self.convergence = gui.add_uplot(
                data=(np.zeros(1), np.zeros(1)),
                series=({"label": "generation"}, {"label": "best value", "stroke": "#d62728", "width": 2}),
                title="best value per generation",
                scales={"x": {"time": False}},
                axes=({"label": "generation"}, {"label": "best value"}),
                aspect=1.6,
                visible=False,
            )

        self.compare_folder = gui.add_folder("Compare all planners")
        with self.compare_folder:
            self.compare = gui.add_markdown("Press **Compare all** to run every planner on this cell.")

        self.program_folder = gui.add_folder("Program")
        with self.program_folder:
            self.download_program = gui.add_button(
                "Download program (JSON)", icon=viser.Icon.DOWNLOAD, disabled=True
            )
            self.download_csv = gui.add_button(
                "Download trajectory (CSV)", icon=viser.Icon.DOWNLOAD, disabled=True
            )
            self.listing = gui.add_markdown("")

        self.batch_folders += [self.scoreboard_folder, self.convergence_folder, self.compare_folder]
        self.batch_folders.append(self.program_folder)
        self._shown: dict[str, str] = {}  # markdown last sent per element, to send only changes

    def show_mode(self, mode: str) -> None:
        """Show the folders of one mode (BATCH or LINE); the playback folder serves both."""
        for folder in self.batch_folders:
            folder.visible = mode == BATCH
        for m, button in self.mode_buttons.items():
            button.color = ACTIVE_COLOR if m == mode else INACTIVE_COLOR
            button.icon = viser.Icon.CHECK if m == mode else None
        self.line.set_visible(mode == LINE)
        self.set_markdown(self.mode_note, "mode", MODE_NOTES[mode])

    # ----------------------------------------------------------------------------------- reading
    def scene_values(self) -> dict[str, Any]:
        return {
            "scene": self.scene.value,
            "scene_seed": self.scene_seed.value,
            "n_cubes": self.n_cubes.value,
            "robot": self.robot.value,
            "speed": self.speed.value,
        }

    def plan_values(self) -> dict[str, Any]:
        return {
            "planner": self.planner.value,
            "seed": self.plan_seed.value,
            "population": self.population.value,
            "generations": self.generations.value,
            "mutation_rate": self.mutation_rate.value,
            "crossover_rate": self.crossover_rate.value,
        }

    # ----------------------------------------------------------------------------------- showing
    def show_busy(self, busy: bool, *, progress: bool = True) -> None:
        """One job at a time per tab: buttons off while one runs; `progress`: it is this folder's job."""
        self.plan_button.disabled = busy
        self.compare_button.disabled = busy
        self.cancel_button.visible = busy
        if progress:
            self.show_progress_from_zero()

    def show_random_controls(self) -> None:
        random = self.scene.value == RANDOM_SCENE
        self.scene_seed.visible = random
        self.n_cubes.visible = random

    def show_ga_controls(self) -> None:
        """GA parameters apply to the GA planners only; a GA's choice fills in its defaults."""
        name = self.planner.value
        ga = name in GA_PLANNERS
        if ga:
            d = ga_defaults(name)
            set_value(self.population, number_text(d["population"]))
            set_value(self.generations, number_text(d["generations"]))
            set_value(self.mutation_rate, number_text(d["mutation_rate"]))
            set_value(self.crossover_rate, number_text(d["crossover_rate"]))
        for handle in (self.population, self.generations, self.mutation_rate, self.crossover_rate):
            handle.disabled = not ga

    def show_time_range(self, t_end: float) -> None:
        self.time.max = round(max(t_end, 0.01), 2)

    def show_time(self, t: float, t_end: float, *, playing: bool) -> None:
        """The clock, and the play state on its buttons (Play filled while playing, Pause while paused)."""
        if playing != self._playing:  # the buttons first: the clock's text then says what they show
            self._playing = playing
            self.play_button.color = ACTIVE_COLOR if playing else INACTIVE_COLOR
            self.pause_button.color = INACTIVE_COLOR if playing else ACTIVE_COLOR
        set_value(self.time, round(t, 2))
        state = "**playing**" if playing else "**paused**"
        self.set_markdown(self.clock, "clock", f"{state} · t = {t:.2f} s of {t_end:.2f} s")

    def show_history(self, history: tuple[float, ...]) -> None:
        if history:
            y = np.asarray(history, dtype=float)
            self.convergence.data = (np.arange(1, len(y) + 1, dtype=float), y)
            self.convergence.visible = True
            self.set_markdown(
                self.convergence_note, "convergence", f"{len(y)} generations, best value {y.max():g}."
            )
        else:
            self.convergence.visible = False
            self.set_markdown(
                self.convergence_note, "convergence", "No convergence history: this planner is not a GA."
            )

    def show_legend(self, scene: Scene) -> None:
        """The legend of the cell's materials, in the colours its cubes and bins are drawn in."""
        self.legend.content = legend_html(scene)  # viser sends it only when it changed

    def show_downloads(self, enabled: bool) -> None:
        self.download_program.disabled = not enabled
        self.download_csv.disabled = not enabled
