"""The planner page in a real browser: Debian's chromium, driven by Playwright, renders viser in software."""

from __future__ import annotations

import json
import os
import re
import shutil
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from app.paths import DEFAULT_SCENE
from app.planning import DEFAULT_PLANNER, run_planner
from app.planning.problem import Problem
from app.ui.scoreboard import optimality_gap, rgb255
from app.world.scene_file import load_scene
from tests.support.browser import CHROMIUM, CHROMIUM_FLAGS, REPO, served
from tests.support.cli import sortcell

pytestmark = [pytest.mark.browser, pytest.mark.slow]

# Screenshots are kept as test artefacts here (CI may point SORTCELL_ARTIFACTS elsewhere).
ARTIFACTS = Path(os.environ.get("SORTCELL_ARTIFACTS", REPO / "test-artifacts"))

# CI sets SORTCELL_REQUIRE_BROWSER=1: there a missing browser is a failure, not a skip.
REQUIRED = os.environ.get("SORTCELL_REQUIRE_BROWSER") == "1"


def _missing(reason: str) -> None:
    if REQUIRED:
        pytest.fail(f"SORTCELL_REQUIRE_BROWSER=1 but {reason}", pytrace=False)
    pytest.skip(reason, allow_module_level=True)


if not CHROMIUM.exists():
    _missing(f"{CHROMIUM} is missing (install it with: apt-get install -y chromium)")
try:
    from playwright import sync_api
except ImportError:
    _missing("the Python package playwright is missing (pip install playwright)")


@pytest.fixture
def server_url() -> Iterator[str]:
    """`sortcell serve` on a free port, in its own process, as a user would run it."""
    with served() as url:
        yield url


def open_page(context, server_url: str):
    """The planner page, loaded, with the "software WebGL" notice closed."""
    page = context.pages[0] if context.pages else context.new_page()
    page.set_default_timeout(30_000)
    page.goto(server_url)
    page.get_by_role("button", name="Plan", exact=True).wait_for()
    close = page.locator(".mantine-Notification-closeButton")
    if close.count():
        close.first.click()
    return page


def text_box(page, label: str):
    """The text input of a labelled number box (viser puts the label three levels above the input)."""
    return page.locator("label", has_text=label).locator("xpath=../../..").locator("input")


def launch(pw, tmp_path: Path):
    return pw.chromium.launch_persistent_context(
        str(tmp_path / "profile"),
        executable_path=str(CHROMIUM),
        headless=True,
        args=CHROMIUM_FLAGS,
        viewport={"width": 800, "height": 600},
        accept_downloads=True,
    )


def test_plan_scrub_download_and_verify_in_a_real_browser(server_url: str, tmp_path: Path):
    expected = run_planner(Problem(load_scene(DEFAULT_SCENE)), DEFAULT_PLANNER, seed=0).value
    t0 = time.monotonic()
    with sync_api.sync_playwright() as pw:
        context = launch(pw, tmp_path)
        try:
            page = open_page(context, server_url)
            plan = page.get_by_role("button", name="Plan", exact=True)

            # A number box that holds no number says so in plain sight, as typed in a real browser: the
            # emptied box (which viser's number input never reported) and "0.5.5" (which it read as 0.55).
            page.get_by_text("No plan yet").wait_for()
            rate_box = text_box(page, "Mutation rate")
            good_rate = rate_box.input_value()
            rate_box.fill("0.5.5")
            page.get_by_text("Mutation rate must be a number from 0 to 1 (got '0.5.5')").wait_for()
            rate_box.fill("")
            page.get_by_text("Mutation rate is empty: type a number from 0 to 1").wait_for()
            rate_box.fill(good_rate)
            page.get_by_text("Mutation rate is empty").wait_for(state="hidden")

            # Plan: the scoreboard shows the value the library computes for the same scene, planner, seed.
            plan.click()
            page.get_by_text(f"Planned value: {expected:g}").wait_for()
            page.get_by_text("exact optimum").wait_for()

            # Pause, then scrub: type a time into the box beside the time slider.
            page.get_by_role("button", name="Pause", exact=True).click()
            slider_id = page.locator("label", has_text="Time (s)").get_attribute("for")
            box = (
                page.locator(f"[id='{slider_id}']").locator("xpath=..").locator("input.mantine-NumberInput-input")
            )
            box.fill("12.5")
            box.press("Enter")
            page.get_by_text("t = 12.50 s of").wait_for()
            page.get_by_text("at t = 12.5 s").wait_for()

            # Download the program and check it with `sortcell verify`.
            with page.expect_download() as info:
                page.get_by_role("button", name="Download program (JSON)").click()
            program = tmp_path / info.value.suggested_filename
            info.value.save_as(program)
            assert program.name.endswith(".program.json")

            # Screenshot of the cell at t = 12.5 s (arm, belt, bins, cubes) beside the scoreboard.
            page.get_by_text("Planned value").scroll_into_view_if_needed()
            page.wait_for_timeout(500)
            shot = tmp_path / "sortcell_ui.png"
            page.screenshot(path=str(shot))
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(shot, ARTIFACTS / shot.name)
        finally:
            context.close()
    verify = sortcell("verify", str(program), timeout=60)
    assert verify.returncode == 0, verify.stdout + verify.stderr
    assert time.monotonic() - t0 < 60


def test_the_legend_shows_each_material_with_its_value_and_plan_shows_the_plans_value(
    server_url: str, tmp_path: Path
):
    scene = load_scene(DEFAULT_SCENE)
    colours = {name: m["color"] for name, m in json.loads(DEFAULT_SCENE.read_text())["materials"].items()}
    problem = Problem(scene)
    planned = run_planner(problem, DEFAULT_PLANNER, seed=0)
    optimum = run_planner(problem, "exact").value
    headline = (
        f"Planned value: {planned.value:g} ({DEFAULT_PLANNER}, seed 0) · exact optimum {optimum:g} · "
        f"gap {optimality_gap(planned.value, optimum):.1f} %"
    )
    with sync_api.sync_playwright() as pw:
        context = launch(pw, tmp_path)
        try:
            page = open_page(context, server_url)
            page.get_by_text("No plan yet").wait_for()
            # The legend: every material of the scene file, its value, a swatch in its cubes' colour.
            legend = page.locator(".sortcell-legend-entry")
            legend.first.wait_for()
            assert legend.count() == len(scene.materials)
            for name, material in scene.materials.items():
                entry = page.locator(f".sortcell-legend-entry[data-material='{name}']")
                unit = "point" if material.value == 1 else "points"
                assert entry.inner_text().strip() == f"{name} · {material.value:g} {unit}"
                shown = entry.locator(".sortcell-swatch").evaluate("e => getComputedStyle(e).backgroundColor")
                rgb = tuple(int(v) for v in re.findall(r"\d+", shown)[:3])
                assert rgb == rgb255(material.rgb), (name, shown)
                # and it is the colour the scene file names: red, green or blue is its strongest channel
                assert ("red", "green", "blue")[max(range(3), key=lambda k: rgb[k])] == colours[name]

            # Plan: the scoreboard shows the plan's value, the optimum and the gap, then the plan plays.
            page.get_by_role("button", name="Plan", exact=True).click()
            page.wait_for_function("(text) => document.body.innerText.includes(text)", arg=headline)
            page.get_by_text("planned with").wait_for()
            page.wait_for_function(  # the clock runs: "t = 0.73 s of 32.24 s"
                "() => { const m = document.body.innerText.match(/t = ([0-9.]+) s of/); "
                "return m !== null && parseFloat(m[1]) > 0.5; }"
            )
            page.get_by_text("Planned value").scroll_into_view_if_needed()
            rows = page.locator("table").filter(has_text="final value").locator("tr", has_text="final value")
            assert rows.first.locator("td").nth(1).inner_text().strip() == f"{planned.value:g}"
        finally:
            context.close()


def test_line_mode_runs_two_robots_shows_picks_per_minute_and_its_programs_verify(server_url: str, tmp_path: Path):
    with sync_api.sync_playwright() as pw:
        context = launch(pw, tmp_path)
        try:
            page = open_page(context, server_url)
            page.get_by_role("button", name="Line", exact=True).click()
            run = page.get_by_role("button", name="Run line", exact=True)
            run.wait_for()
            # The first line scene is scenes/line-2.json: two SCARAs, each with its own model choice.
            assert page.get_by_role("combobox", name="Line scene").input_value() == "line-2.json"
            assert text_box(page, "Robots").input_value() == "2"
            page.get_by_role("combobox", name="Robot 2").wait_for()

            # A bad value is refused in plain sight, as in the batch mode.
            duration = text_box(page, "Duration (s)")
            duration.fill("0")
            page.get_by_text("Duration must be a number from 1 to 600 s (got '0')").wait_for()
            duration.fill("15")
            page.get_by_text("Duration must be").wait_for(state="hidden")
            page.get_by_role("combobox", name="Line planner").click()
            page.get_by_role("option", name="greedy", exact=True).click()

            run.click()
            page.get_by_text("picks/min").first.wait_for(timeout=120_000)
            for robot in ("r1 (scara4)", "r2 (scara4)"):  # the readout has a row per robot
                page.get_by_text(robot, exact=True).wait_for()
            assert page.locator(".uplot").count() >= 3  # value/min, picks/min, recovery
            page.wait_for_timeout(2000)  # let the playback run a moment: cubes ride and arms move
            page.locator(".uplot").first.scroll_into_view_if_needed()
            shot = tmp_path / "sortcell_ui_line.png"
            page.screenshot(path=str(shot))
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(shot, ARTIFACTS / shot.name)

            with page.expect_download() as info:
                page.get_by_role("button", name="Download programs (zip)").click()
            archive = tmp_path / info.value.suggested_filename
            info.value.save_as(archive)
        finally:
            context.close()
    assert archive.name.endswith(".programs.zip")
    folder = tmp_path / "run"
    with zipfile.ZipFile(archive) as z:
        assert sorted(z.namelist()) == ["cell.json", "r1.json", "r2.json"]
        z.extractall(folder)
    verify = sortcell("verify", str(folder / "cell.json"), timeout=120)
    assert verify.returncode == 0, verify.stdout + verify.stderr
