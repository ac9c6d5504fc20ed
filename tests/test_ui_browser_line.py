"""The line mode's set-up and dashboard in a real browser (Debian's chromium, driven by Playwright), at the
two window sizes a desk has: the readout's figures, the fit of the dashboard (readout, charts, timeline) in
its panel, the mode and play state on show, a second Run line that keeps the run, and a saved scene the CLI
runs."""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.support.browser import CHROMIUM, CHROMIUM_FLAGS, served
from tests.support.cli import sortcell
from tests.test_ui_browser import (  # skips this module too when there is no browser
    ARTIFACTS,
    open_page,
    sync_api,
    text_box,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]

SIZES = ((1280, 800), (1600, 1000))

# Every element of the line's dashboard (the docked panel holding the readout `p`: its tables, charts,
# timeline and downloads) that pokes out of the panel's scroll area (its width less the scrollbar), as
# "tag 'text': left-right px of the area's left-right", and the area if it scrolls sideways: the dashboard
# must fit its width.
OUTSIDE_JS = """(p) => {
  const panel = p.closest('[data-dock-leaf]'), view = panel.querySelector('[data-scrollarea-viewport]');
  const left = view.getBoundingClientRect().left, right = left + view.clientWidth;
  const out = [];
  for (const e of view.querySelectorAll('*')) {
    const r = e.getBoundingClientRect();
    if (r.width > 0 && (r.left < left - 0.5 || r.right > right + 0.5))
      out.push(`${e.tagName} '${e.textContent.slice(0, 30)}': ${r.left}-${r.right} of ${left}-${right}`);
  }
  if (view.scrollWidth > view.clientWidth + 1) out.push(`scrolls: ${view.scrollWidth} > ${view.clientWidth}`);
  return out;
}"""

# The charts' y-axis titles, as the page draws them (uPlot paints them on its canvas, out of the DOM's reach):
# each must fit the height of its chart's plot area in uPlot's own axis font, or it is cut.
Y_TITLES = ("points/min", "picks/min", "recovery (%)")
TITLES_FIT_JS = """(titles) => {
  const ctx = document.createElement('canvas').getContext('2d');
  ctx.font = 'bold 12px system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, sans-serif';
  const plots = [...document.querySelectorAll('.uplot .u-under')].map(u => u.getBoundingClientRect().height);
  return titles.map((t, k) => [t, ctx.measureText(t).width, plots[k]]);
}"""


@pytest.fixture(scope="module")
def server_url() -> Iterator[str]:
    """`sortcell serve` on a free port, in its own process, once for the module."""
    with served() as url:
        yield url


def choose(page, box: str, option: str) -> None:
    page.get_by_role("combobox", name=box).click()
    page.get_by_role("option", name=option, exact=True).click()


def test_an_edited_line_runs_shows_its_figures_in_the_panel_and_its_saved_scene_runs_in_the_cli(
    server_url: str, tmp_path: Path
):
    width, height = SIZES[0]
    with sync_api.sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            str(tmp_path / "profile"),
            executable_path=str(CHROMIUM),
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport={"width": width, "height": height},
            accept_downloads=True,
        )
        try:
            page = open_page(context, server_url)
            page.get_by_role("button", name="Line", exact=True).click()
            page.get_by_role("button", name="Run line", exact=True).wait_for()

            # One Mix box per material; a mix that does not sum to 1 is refused naming the boxes, not normalised.
            assert text_box(page, "Mix: plastic").input_value() == "0.5"
            text_box(page, "Mix: wood").fill("0.2")
            page.get_by_text("Mix: plastic, Mix: wood, Mix: metal must sum to 1 (they sum to 0.9)").wait_for()
            text_box(page, "Mix: plastic").fill("0.6")
            page.get_by_text("must sum to 1").wait_for(state="hidden")
            text_box(page, "Line belt speed (m/s)").fill("0.2")
            text_box(page, "Duration (s)").fill("8")
            choose(page, "Line planner", "greedy")
            choose(page, "Compare with", "policy: independent")

            page.get_by_role("button", name="Run line", exact=True).click()
            readout = page.get_by_text(re.compile(r"^Value per hour [0-9,]+ points/h")).first
            readout.wait_for(timeout=120_000)
            page.get_by_role("button", name="Pause", exact=True).click()
            folder = readout.locator("xpath=..")
            text = folder.inner_text()
            # The mode on show and the play state are visibly selected: Line and (paused) Pause filled in the
            # active colour, Batch cell and Play in the other one; the clock says paused.
            page.get_by_text(re.compile(r"^paused · t = [0-9.]+ s of")).wait_for()
            page.mouse.move(0, 0)  # off the Pause button just clicked (hovered, its blue is darker)
            page.wait_for_timeout(300)
            background = "b => getComputedStyle(b).backgroundColor"
            colour = {
                name: page.get_by_role("button", name=name, exact=True).evaluate(background)
                for name in ("Batch cell", "Line", "Play", "Pause")
            }
            assert colour["Line"] == colour["Pause"] != colour["Batch cell"] == colour["Play"], colour
            status = page.get_by_text(re.compile(r"^ran \d+ s of the line and run 2 \(independent \(r1\+r2\)\)"))
            status.wait_for()
            per_h = re.search(r"Value per hour ([0-9,]+) points/h", text)
            use = re.search(
                r"Utilisation ([0-9.]+) % \(r1 ([0-9.]+) %, r2 ([0-9.]+) %\) · purity ([0-9.]+) %", text
            )
            lost = re.search(
                r"Lost ([0-9]+) of ([0-9]+) cubes(?: \([0-9.]+ points?\): ((?:[0-9]+ [a-z-]+(?:, )?)+))?", text
            )
            assert per_h and use and lost, text
            assert int(lost[1]) == 0 or lost[3], text  # lost cubes come with their reasons, counted

            # The timeline: a row per robot, under the charts.
            gantt = page.locator(".sortcell-gantt")
            assert gantt.locator("text", has_text=re.compile(r"^r[12]$")).count() == 2
            assert page.locator(".uplot").count() == 3
            for width, height in SIZES:  # the dashboard fits its panel at both sizes, its axis titles whole
                page.set_viewport_size({"width": width, "height": height})
                page.wait_for_timeout(500)
                assert readout.evaluate(OUTSIDE_JS) == []
                for title, text_px, plot_px in page.evaluate(TITLES_FIT_JS, list(Y_TITLES)):
                    assert text_px < plot_px, (title, text_px, plot_px, width)
                readout.scroll_into_view_if_needed()
                page.wait_for_timeout(300)
                shot = tmp_path / f"sortcell_ui_line_{width}x{height}.png"
                page.screenshot(path=str(shot))
                ARTIFACTS.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(shot, ARTIFACTS / shot.name)

            with page.expect_download() as saved:
                page.get_by_role("button", name="Save line scene").click()
            scene = tmp_path / saved.value.suggested_filename
            saved.value.save_as(scene)
            status = page.get_by_text(re.compile(r"^saved \S+_scene\.json")).first.inner_text()
            with page.expect_download() as info:
                page.get_by_role("button", name="Download line report (JSON)").click()
            report = tmp_path / info.value.suggested_filename
            info.value.save_as(report)

            # Nothing to compare with any more: Run line keeps the run it has, and runs nothing.
            choose(page, "Compare with", "nothing")
            page.get_by_role("button", name="Run line", exact=True).click()
            page.get_by_text(re.compile(r"^kept the run \(coordinated \(r1\+r2\)\)")).wait_for()
            assert "compared:" not in readout.locator("xpath=..").inner_text()
        finally:
            context.close()

    assert scene.name == "line-2_2-robots_scara4-scara4_scene.json"
    assert report.name == "line-2_2-robots_scara4-scara4_seed1_report.json"
    command = re.search(r"(sortcell line .*?) runs it", status)
    assert command is not None, status
    args = command[1].split()[2:]
    assert args[:2] == ["--scene", scene.name], args
    done = sortcell("line", *args, "--json", "cli.json", cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr
    cli, page_report = json.loads((tmp_path / "cli.json").read_text()), json.loads(report.read_text())
    assert cli["kpi"] == page_report["kpi"] and cli["steady"] == page_report["steady"]
    assert page_report["inputs"]["scene"] == json.loads(scene.read_text())  # the report holds the edits
    st, kpi = cli["steady"], cli["kpi"]  # what the page showed is what the CLI computes for the saved scene
    assert per_h[1] == f"{st['value_per_h']:,.0f}"
    robots = {r["id"]: r["utilisation"] for r in cli["robots"]}
    assert use.groups() == tuple(
        f"{100 * x:.1f}" for x in (kpi["utilisation"], robots["r1"], robots["r2"], kpi["purity"])
    )  # fmt: skip
    assert int(lost[1]) == kpi["lost"] and int(lost[2]) == kpi["fed"]
    why = ", ".join(f"{n} {reason}" for reason, n in kpi["lost_because"].items() if n)
    assert (lost[3] or "") == why
    assert cli["inputs"]["scene"]["feed"]["mix"] == {"plastic": 0.6, "wood": 0.2, "metal": 0.2}
    assert cli["inputs"]["scene"]["conveyor"]["speed"] == 0.2
