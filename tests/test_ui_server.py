"""The planner server in-process, without a browser: it binds localhost, serves the page, and gives every
websocket client (a stand-in for a browser tab) its own working page."""

from __future__ import annotations

import logging
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from app.errors import SceneError
from app.planning import PLANNER_NAMES, run_planner
from app.ui import PlannerServer, start
from app.ui.app import ClientPage, is_loopback_host, network_warning
from app.ui.headless_tab import HeadlessTab

REPO = Path(__file__).resolve().parent.parent
# Closing a tab while its page is busy is part of what is tested here; viser warns that the updates still
# on their way to that tab are dropped, which is the point.
pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning")


def wait_for(condition: Callable[[], object], timeout: float = 20.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def listening_addresses(port: int) -> set[str]:
    """Local addresses of the sockets listening on `port`, from /proc/net/tcp and tcp6 (Linux)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, port_hex = local.split(":")
            if int(port_hex, 16) == port and state == "0A":  # 0A: LISTEN
                found.add(addr)
    return found


@pytest.fixture
def planner() -> Iterator[PlannerServer]:
    server = start(port=0)
    yield server
    server.stop()


def open_tab(planner: PlannerServer) -> tuple[HeadlessTab, ClientPage]:
    before = set(planner.pages())
    tab = HeadlessTab(planner.port)
    wait_for(lambda: set(planner.pages()) - before, what="the page of a new tab")
    (cid,) = set(planner.pages()) - before
    page = planner.pages()[cid]
    wait_for(lambda: page.session.cell is not None, what="the start cell")
    page.session.when_idle().result(timeout=20)  # drawn, too
    return tab, page


def open_line_tab(planner: PlannerServer) -> tuple[HeadlessTab, ClientPage]:
    """A new tab switched to line mode, its first line laid out and drawn."""
    tab, page = open_tab(planner)
    page.on_mode("line")
    page.session.when_idle().result(timeout=60)
    return tab, page


def close_tab(tab: HeadlessTab, page: ClientPage) -> None:
    """Close a tab once its page has finished what it was asked to do."""
    page.session.when_idle().result(timeout=30)
    tab.close()


def test_server_listens_on_localhost_only_and_serves_the_page(planner: PlannerServer):
    assert planner.url == f"http://127.0.0.1:{planner.port}"
    if Path("/proc/net/tcp").exists():
        assert listening_addresses(planner.port) == {"0100007F"}  # 127.0.0.1, nothing else
    with urllib.request.urlopen(planner.url, timeout=10) as response:
        assert response.status == 200
        body = response.read().decode("utf-8", "replace")
    assert "<html" in body.lower()


def test_a_broken_start_scene_fails_before_listening(tmp_path: Path):
    broken = tmp_path / "broken.json"
    broken.write_text("{}")
    with pytest.raises(SceneError):
        start(port=0, scene_path=broken)


def test_a_tab_plans_and_shows_the_scoreboard_program_and_downloads(planner: PlannerServer):
    tab, page = open_tab(planner)
    try:
        p = page.panel
        assert page.on_plan()
        wait_for(lambda: page.session.outcome is not None and not page.session.busy, what="the plan")
        expected = run_planner(page.session.cell.problem, "ga", seed=0).value
        wait_for(lambda: f"Planned value: {expected:g}" in p.scoreboard.content, what="the scoreboard")
        assert "MoveJ" in p.listing.content
        assert not p.download_program.disabled and not p.download_csv.disabled
        assert p.convergence.visible
        page.on_play(False)
        page.on_scrub(10.0)
        assert page.session.clock.t == 10.0 and "t = 10.00 s" in p.clock.content
        page.download("program")  # sends the file to the tab; must not raise
    finally:
        close_tab(tab, page)


def test_the_mode_on_show_and_the_play_state_are_marked_on_their_buttons(planner: PlannerServer):
    """viser's button groups show no choice: the mode on show is its filled, ticked button, and the play state
    its filled button (Play while playing, Pause while paused), as the clock says."""
    tab, page = open_tab(planner)
    try:
        buttons = page.panel.mode_buttons
        assert (buttons["batch"].color, buttons["line"].color) == ("blue", "gray")
        page.on_mode("line")
        page.session.when_idle().result(timeout=60)
        assert (buttons["batch"].color, buttons["line"].color) == ("gray", "blue")
        assert buttons["line"].icon is not None and buttons["batch"].icon is None
        page.on_mode("batch")
        assert (buttons["batch"].color, buttons["line"].color) == ("blue", "gray")
        play, pause, clock = page.panel.play_button, page.panel.pause_button, page.panel.clock
        assert (play.color, pause.color) == ("gray", "blue")  # paused at the start
        page.on_play(True)
        assert page.session.clock.playing and (play.color, pause.color) == ("blue", "gray")
        assert "**playing** · t = " in clock.content
        page.on_play(False)
        assert not page.session.clock.playing and (play.color, pause.color) == ("gray", "blue")
        assert "**paused** · t = " in clock.content
    finally:
        close_tab(tab, page)


def test_bad_values_are_refused_with_a_visible_message(planner: PlannerServer):
    tab, page = open_tab(planner)
    try:
        p = page.panel
        p.population.value = "0"
        page.on_plan_values_changed()
        assert p.error.visible and "Population must be a whole number from 2 to 5000 (got '0')" in p.error.content
        assert not page.on_plan()  # refused: nothing runs
        p.population.value = "24"
        p.speed.value = "-1"
        page.on_scene_changed()
        assert "Belt speed must be a number" in p.error.content
        p.speed.value = "0.03"
        page.on_scene_changed()
        assert not p.error.visible
        p.planner.value = "ga-paper"
        page.on_planner_changed()
        assert p.population.value == "20" and not p.population.disabled  # ga-paper's defaults
        assert p.mutation_rate.value == "0.15"
        p.planner.value = "greedy"
        page.on_planner_changed()
        assert p.population.disabled
        p.population.value = "0"  # ignored by a planner that is not a GA
        page.on_plan_values_changed()
        assert not p.error.visible
        page.on_rate(50)
        assert "Playback speed must be a number from 0.1 to 10" in p.error.content
        page.on_rate(2)
        assert page.session.clock.rate == 2.0 and not p.error.visible
    finally:
        close_tab(tab, page)


@pytest.mark.slow
def test_choosing_a_random_scene_and_another_robot_redraws_the_cell(planner: PlannerServer):
    tab, page = open_tab(planner)
    try:
        p = page.panel
        p.scene.value = "random"
        p.n_cubes.value = "5"
        p.scene_seed.value = "3"
        p.robot.value = "scara4"
        page.on_scene_changed()
        assert p.n_cubes.visible and p.scene_seed.visible
        wait_for(lambda: page.session.cell.scene.name == "random-s3-n5", what="the random cell")
        assert page.session.cell.scene.robot.model == "scara4"
        assert page.on_plan()
        wait_for(lambda: page.session.outcome is not None, what="the plan")
        assert page.session.outcome.cell.scene.name == "random-s3-n5"
    finally:
        close_tab(tab, page)


def test_choosing_the_gantry_on_the_paper_cell_shows_and_loads_the_gantry_cell(planner: PlannerServer):
    tab, page = open_tab(planner)
    try:
        p = page.panel
        assert p.scene.value == "paper.json" and "gantry4" in p.robot.options
        p.robot.value = "gantry4"
        page.on_robot_changed()
        assert (p.scene.value, p.speed.value) == ("gantry.json", "0.4")  # scenes/gantry.json's cell
        wait_for(lambda: page.session.cell.scene.robot.model == "gantry4", what="the gantry cell")
        assert page.session.cell.scene.name == "gantry" and not p.error.visible
    finally:
        close_tab(tab, page)


@pytest.mark.slow
def test_two_tabs_work_at_once_and_a_tab_closed_mid_plan_breaks_nothing(
    planner: PlannerServer, caplog: pytest.LogCaptureFixture
):
    caplog.set_level(logging.ERROR)
    tab_a, page_a = open_tab(planner)
    tab_b, page_b = open_tab(planner)
    assert page_a.session is not page_b.session
    try:
        assert page_b.on_compare()
        wait_for(lambda: "| exact |" in page_b.panel.compare.content, what="the compare table")
        wait_for(lambda: not page_b.session.busy, what="the comparison to end")
        for name in PLANNER_NAMES:
            assert f"| {name} |" in page_b.panel.compare.content
        assert page_a.session.outcome is None  # tab A saw nothing of B's work

        page_b.panel.population.value = "2000"
        page_b.panel.generations.value = "10000"
        assert page_b.on_plan()
        wait_for(lambda: page_b.session.busy, what="B's long plan to start")
        tab_b.close()
        wait_for(lambda: page_b.session.closed, what="B's session to close")

        assert page_a.on_plan()
        wait_for(lambda: page_a.session.outcome is not None, what="A's plan")
        page_a.on_scrub(5.0)
        assert "Planned value" in page_a.panel.scoreboard.content
    finally:
        close_tab(tab_a, page_a)
    errors = [r for r in caplog.records if r.name.startswith("app.ui") and r.levelno >= logging.ERROR]
    assert errors == []


# ------------------------------------------------------------------------- what a hostile client sends
class HoldingListener:
    """Stands between a page's session and the page: forwards every call, counts finished plans and
    comparisons and refusals, and holds the worker at the first plan's or comparison's first progress
    report until `release` is set, so the test knows what runs while it keeps clicking."""

    def __init__(self, page: ClientPage) -> None:
        self.page = page
        self.held = threading.Event()
        self.release = threading.Event()
        self.changed = threading.Condition()
        self.finished = 0
        self.refusals = 0

    def show_status(self, text: str, fraction: float | None) -> None:
        self.page.show_status(text, fraction)
        if text.startswith(("planning with", "comparing")) and not self.held.is_set():
            self.held.set()
            assert self.release.wait(timeout=60)

    def show_error(self, text: str) -> None:
        self.page.show_error(text)
        with self.changed:
            self.refusals += "already queued or running" in text
            self.changed.notify_all()

    def show_busy(self, busy: bool) -> None:
        self.page.show_busy(busy)

    def show_cell(self, cell) -> None:
        self.page.show_cell(cell)

    def show_outcome(self, outcome) -> None:
        self.page.show_outcome(outcome)
        self.finished += 1

    def show_compare(self, rows, cell, plan) -> None:
        self.page.show_compare(rows, cell, plan)
        self.finished += 1

    def wait_refusals(self, n: int) -> None:
        with self.changed:
            assert self.changed.wait_for(lambda: self.refusals >= n, timeout=30), f"{self.refusals} of {n}"


def test_a_tab_that_floods_plan_and_compare_clicks_gets_one_job_and_a_visible_refusal(planner: PlannerServer):
    tab, page = open_tab(planner)
    listener = HoldingListener(page)
    page.session.listener = listener
    try:
        p = page.panel
        clicks = 40
        for k in range(clicks):  # straight down the websocket: viser runs each callback on its thread pool
            tab.send_update(p.plan_button if k % 2 else p.compare_button, True)
        listener.wait_refusals(clicks - 1)  # every click but the one that won is refused ...
        assert listener.held.wait(timeout=30)  # ... and the winner runs, held
        assert p.error.visible and "already queued or running" in p.error.content
        assert p.plan_button.disabled and p.compare_button.disabled and p.cancel_button.visible
        listener.release.set()
        wait_for(lambda: not page.session.busy, what="the one job to end")
        page.session.when_idle().result(timeout=60)
        assert listener.finished == 1 and listener.refusals == clicks - 1
        assert not p.plan_button.disabled and not p.cancel_button.visible
    finally:
        listener.release.set()
        close_tab(tab, page)


def test_a_cancel_click_stops_the_running_plan(planner: PlannerServer):
    tab, page = open_tab(planner)
    listener = HoldingListener(page)
    page.session.listener = listener
    try:
        p = page.panel
        tab.send_update(p.plan_button, True)
        assert listener.held.wait(timeout=30)
        tab.send_update(p.cancel_button, True)
        wait_for(lambda: p.status.content == "cancelling", what="the cancel click")
        listener.release.set()
        wait_for(lambda: not page.session.busy, what="the plan to stop")
        assert listener.finished == 0 and page.session.outcome is None
        assert p.status.content == "cancelled"
    finally:
        listener.release.set()
        close_tab(tab, page)


# (box, what the client sends, the message the page must show). Text is what a browser sends for a text
# box; a number is what a hostile client may send instead (viser turns it into its text).
HOSTILE_BOXES = [
    ("population", "", "Population is empty: type a whole number from 2 to 5000"),
    ("mutation_rate", "nan", "Mutation rate must be a number from 0 to 1 (got 'nan')"),
    ("mutation_rate", float("nan"), "Mutation rate must be a number from 0 to 1 (got 'nan')"),
    ("crossover_rate", "inf", "Crossover rate must be a number from 0 to 1 (got 'inf')"),
    ("crossover_rate", float("-inf"), "Crossover rate must be a number from 0 to 1 (got '-inf')"),
    ("mutation_rate", "0.5.5", "Mutation rate must be a number from 0 to 1 (got '0.5.5')"),
    ("generations", "1e999", "Generations must be a whole number from 1 to 10000 (got '1e999')"),
    ("speed", "1e999", "Belt speed must be a number from 0.001 to 0.5 m/s (got '1e999')"),
    ("speed", "", "Belt speed is empty: type a number from 0.001 to 0.5 m/s"),
    ("population", 2.7, "Population must be a whole number from 2 to 5000 (got '2.7')"),
    ("population", "5001", "Population must be a whole number from 2 to 5000 (got '5001')"),
    ("crossover_rate", "1.01", "Crossover rate must be a number from 0 to 1 (got '1.01')"),
]


def test_number_boxes_typed_over_the_websocket_refuse_what_is_not_a_number_in_range(planner: PlannerServer):
    tab, page = open_tab(planner)
    try:
        p = page.panel
        for name, sent, message in HOSTILE_BOXES:
            box = getattr(p, name)
            good = box.value
            tab.send_update(box, sent)
            wait_for(lambda m=message: p.error.visible and m in p.error.content, what=f"{name} = {sent!r} refused")
            assert box.value == str(sent)  # the box keeps what was typed, beside the message
            assert not page.on_plan() and not page.on_compare() and not page.session.busy
            tab.send_update(box, good)
            wait_for(lambda: not p.error.visible, what=f"{name} back to {good!r}")
        tab.send_update(p.time, float("nan"))  # a slider: viser passes a NaN on as a float
        wait_for(lambda: "Time must be a number from 0 to" in p.error.content, what="the NaN time refused")
        tab.send_update(p.time, 3.0)
        wait_for(lambda: not p.error.visible and page.session.clock.t == 3.0, what="the time 3 s")
        assert page.on_plan()  # every box good again: the page plans
        wait_for(lambda: page.session.outcome is not None, what="the plan")
    finally:
        close_tab(tab, page)


# ------------------------------------------------------------------------------------------- serving
@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True),
        ("127.0.0.2", True),
        ("127.255.255.254", True),
        ("::1", True),
        ("localhost", True),
        ("LocalHost", True),
        ("0.0.0.0", False),
        ("", False),
        ("::", False),
        ("128.0.0.1", False),
        ("126.255.255.255", False),
        ("192.168.1.20", False),
        ("10.0.0.1", False),
        ("::2", False),
        ("planner.example.org", False),
        ("localhost.example.org", False),
    ],
)
def test_only_loopback_hosts_keep_the_planner_on_this_machine(host: str, loopback: bool):
    assert is_loopback_host(host) is loopback
    warning = network_warning(host)
    if loopback:
        assert warning is None
    else:
        assert warning is not None and "\n" not in warning
        assert "reachable from the network" in warning and "no authentication" in warning


def _netns_available() -> bool:
    """Can this machine run a process in a network namespace of its own (only a loopback interface)?"""
    if shutil.which("unshare") is None:
        return False
    try:
        return subprocess.run(["unshare", "-rn", "true"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


@pytest.mark.slow
@pytest.mark.skipif(not _netns_available(), reason="needs `unshare -rn` to bind 0.0.0.0 with no network")
def test_serve_on_every_interface_warns_in_one_line_on_stderr_and_still_starts():
    # In a network namespace of its own the process has no interface but loopback: binding 0.0.0.0 there
    # reaches nothing beyond this process, and the CLI behaves exactly as it would on a real host.
    proc = subprocess.Popen(
        ["unshare", "-rn", sys.executable, "-m", "app", "serve", "--host", "0.0.0.0", "--port", "0"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None and proc.stderr is not None
        started = any("SortCell planner at http://0.0.0.0:" in line for line in proc.stdout)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
        assert started and proc.returncode == 0, err
        assert err.splitlines() == [
            "sortcell: warning: --host 0.0.0.0 is not loopback: the planner is reachable from the network, "
            "with no authentication (anyone who can reach it can run plans); use 127.0.0.1 to keep it on "
            "this machine"
        ]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_serve_prints_its_address_and_exits_cleanly_on_ctrl_c():
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--port", "0"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        url = None
        assert proc.stdout is not None
        for line in proc.stdout:
            match = re.search(r"SortCell planner at (http://127\.0\.0\.1:\d+)", line)
            if match:
                url = match.group(1)
                break
        assert url is not None
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
        assert proc.returncode == 0, out
        assert "Traceback" not in out
        assert "warning" not in out  # 127.0.0.1, the default, is this machine only
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.slow
def test_a_tab_in_line_mode_runs_the_line_while_another_tab_keeps_its_batch_cell(planner: PlannerServer):
    line_tab, line_page = open_tab(planner)
    batch_tab, batch_page = open_tab(planner)
    try:
        line_page.on_mode("line")
        p, lp = line_page.panel, line_page.panel.line
        assert lp.setup.visible and not p.cell_folder.visible and not p.scoreboard_folder.visible
        wait_for(lambda: line_page.session.line_cell is not None, what="the line's layout")
        line_page.session.when_idle().result(timeout=60)  # drawn, too
        assert [r.id for r in line_page.session.line_cell.scene.robots] == ["r1", "r2"]  # line-2.json
        assert len(line_page.view._urdfs) == 2  # both robots drawn

        lp.n_robots.value = "3"  # a robot added takes the model before it and is laid out downstream
        line_page.on_line_robots_changed()
        assert lp.models[2].visible and lp.models[2].value == "scara4" and not lp.models[3].visible
        assert "robots: 2" in lp.compare.options
        line_page.session.when_idle().result(timeout=60)
        assert [r.model for r in line_page.session.line_cell.scene.robots] == ["scara4"] * 3
        assert len(line_page.view._urdfs) == 3 and not lp.error.visible
        lp.n_robots.value = "2"
        line_page.on_line_robots_changed()
        line_page.session.when_idle().result(timeout=60)

        lp.scene.value = "line-3.json"  # another line scene: the controls take its robots, belt and feed
        line_page.on_line_scene_changed()
        assert [m.value for m in lp.models[:3]] == ["scara4", "scara4", "gantry4"] and lp.n_robots.value == "3"
        assert lp.rate.value == "4"
        lp.scene.value = "line-2.json"
        line_page.on_line_scene_changed()
        line_page.session.when_idle().result(timeout=60)
        assert lp.n_robots.value == "2" and not lp.models[2].visible

        lp.duration.value = "0"  # refused in plain sight: nothing runs
        line_page.show_error(line_page.validate_line()[1])
        assert lp.error.visible and "Duration must be a number from 1 to 600 s (got '0')" in lp.error.content
        assert not line_page.on_run_line()
        lp.duration.value = "6"
        lp.planner.value = "greedy"
        lp.compare.value = "policy: independent"
        assert line_page.on_run_line()
        wait_for(lambda: line_page.session.line_outcome is not None, timeout=300, what="the line run")
        line_page.session.when_idle().result(timeout=60)
        wait_for(lambda: "picks/min" in lp.kpis.content, what="the KPI readout")
        assert set(lp.plots) == {"value_per_min", "picks_per_min", "recovery"}
        assert not lp.download_zip.disabled
        line_page.on_play(False)
        line_page.on_scrub(5.0)
        assert "| at t = 5.0 s |" in lp.kpis.content and "compared: independent (r1+r2)" in lp.kpis.content
        for what in ("report", "series", "programs"):
            line_page.download_line(what)  # sends the file to the tab; must not raise

        # The other tab has its own state: still the batch mode on its own cell, no line run.
        assert batch_page.session.mode == "batch" and batch_page.session.line_outcome is None
        assert batch_page.panel.cell_folder.visible and not batch_page.panel.line.setup.visible
        line_page.on_mode("batch")  # and back: the batch cell is shown again
        assert p.cell_folder.visible and not lp.setup.visible and len(line_page.view._urdfs) == 1
    finally:
        close_tab(line_tab, line_page)
        close_tab(batch_tab, batch_page)


@pytest.mark.slow
def test_a_line_runs_status_stays_in_the_line_folder_when_the_tab_switches_to_batch(planner: PlannerServer):
    tab, page = open_line_tab(planner)
    try:
        p, lp = page.panel, page.panel.line
        lp.duration.value = "8"
        lp.planner.value = "greedy"
        assert page.on_run_line()
        page.on_mode("batch")  # while the line runs
        wait_for(lambda: page.session.line_outcome is not None and not page.session.busy, timeout=300, what="run")
        page.session.when_idle().result(timeout=60)
        assert lp.status.content.startswith("ran ") and "of the line" in lp.status.content
        assert "line" not in p.status.content and not p.progress.visible  # the batch folder heard nothing
        assert not p.plan_button.disabled and not lp.run_button.disabled
        assert len(page.view._urdfs) == 1  # the batch cell stays drawn; the line waits for its mode
        page.on_mode("line")
        assert len(page.view._urdfs) == 2 and set(lp.plots) == {"value_per_min", "picks_per_min", "recovery"}
    finally:
        close_tab(tab, page)


def test_robots_changed_while_another_line_value_is_refused_still_shows_every_robots_model(planner: PlannerServer):
    tab, page = open_line_tab(planner)
    try:
        lp = page.panel.line
        lp.duration.value = "0"
        lp.n_robots.value = "3"
        page.on_line_robots_changed()
        assert lp.models[2].visible and lp.models[2].value == "scara4"  # what will run is on show
        assert "Duration must be a number from 1 to 600 s" in lp.error.content
    finally:
        close_tab(tab, page)
