"""The planner server in-process, without a browser: it binds localhost, serves the page, and gives every
websocket client (a stand-in for a browser tab) its own working page."""

from __future__ import annotations

import logging
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path

import msgspec
import pytest
import viser
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

from app.errors import SceneError
from app.planning import PLANNER_NAMES, run_planner
from app.ui import PlannerServer, start
from app.ui.app import ClientPage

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


class FakeTab:
    """A websocket client speaking viser's protocol: it reports a camera (which is when viser counts a
    client as connected) and drains whatever the server sends."""

    def __init__(self, port: int) -> None:
        self.ws: ClientConnection = connect(
            f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None
        )
        camera = {
            "type": "ViewerCameraMessage",
            "wxyz": [1.0, 0.0, 0.0, 0.0],
            "position": [0.4, -0.6, 0.5],
            "fov": 1.0,
            "near": 0.01,
            "far": 100.0,
            "image_height": 600,
            "image_width": 800,
            "look_at": [0.0, 0.0, 0.0],
            "up_direction": [0.0, 0.0, 1.0],
        }
        self.ws.send(msgspec.msgpack.encode(camera))
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()

    def _drain(self) -> None:
        try:
            while True:
                self.ws.recv()
        except (ConnectionClosed, OSError):
            pass

    def close(self) -> None:
        self.ws.close()


@pytest.fixture
def planner() -> Iterator[PlannerServer]:
    server = start(port=0)
    yield server
    server.stop()


def open_tab(planner: PlannerServer) -> tuple[FakeTab, ClientPage]:
    before = set(planner.pages())
    tab = FakeTab(planner.port)
    wait_for(lambda: set(planner.pages()) - before, what="the page of a new tab")
    (cid,) = set(planner.pages()) - before
    page = planner.pages()[cid]
    wait_for(lambda: page.session.cell is not None, what="the start cell")
    page.session.when_idle().result(timeout=20)  # drawn, too
    return tab, page


def close_tab(tab: FakeTab, page: ClientPage) -> None:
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


def test_bad_values_are_refused_with_a_visible_message(planner: PlannerServer):
    tab, page = open_tab(planner)
    try:
        p = page.panel
        p.population.value = 0
        page.on_plan_values_changed()
        assert p.error.visible and "Population must be a whole number from 2 to 5000 (got 0)" in p.error.content
        assert not page.on_plan()  # refused: nothing runs
        p.population.value = 24
        p.speed.value = -1.0
        page.on_scene_changed()
        assert "Belt speed must be a number" in p.error.content
        p.speed.value = 0.03
        page.on_scene_changed()
        assert not p.error.visible
        p.planner.value = "ga-paper"
        page.on_planner_changed()
        assert p.population.value == 20 and not p.population.disabled  # ga-paper's defaults
        p.planner.value = "greedy"
        page.on_planner_changed()
        assert p.population.disabled
        p.population.value = 0  # ignored by a planner that is not a GA
        page.on_plan_values_changed()
        assert not p.error.visible
        page.on_rate(50)
        assert "Playback speed must be a number from 0.1 to 10" in p.error.content
        page.on_rate(2)
        assert page.session.clock.rate == 2.0 and not p.error.visible
    finally:
        close_tab(tab, page)


def test_choosing_a_random_scene_and_another_robot_redraws_the_cell(planner: PlannerServer):
    tab, page = open_tab(planner)
    try:
        p = page.panel
        p.scene.value = "random"
        p.n_cubes.value = 5
        p.scene_seed.value = 3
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
        for name in PLANNER_NAMES:
            assert f"| {name} |" in page_b.panel.compare.content
        assert page_a.session.outcome is None  # tab A saw nothing of B's work

        page_b.panel.population.value = 2000
        page_b.panel.generations.value = 10_000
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
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
