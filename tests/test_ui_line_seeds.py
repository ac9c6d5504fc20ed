"""Several stream seeds on the page: the steady figures of each seed's run, their means and 95 % intervals at the
head of the readout, as `sortcell line --seeds` gives them, and the seeds' runs kept like the others."""

from __future__ import annotations

import json
import re
import statistics
from dataclasses import replace
from pathlib import Path

import pytest
from scipy import stats

from app.line.engine import run_line
from app.line.report import line_report
from app.planning.problem import ProblemSettings
from app.ui.controls import InputError, scene_files
from app.ui.line_board import kpi_markdown
from app.ui.line_work import build_line_scene, cli_command, load_line_cell, run_line_outcome, scene_json_bytes
from tests.support.cli import sortcell
from tests.test_ui_line import parse
from tests.test_ui_line_work_kept import PLAIN, engine_runs, press_run_line, statuses, tab  # noqa: F401


def fresh_steady(settings, seed: int):
    """The steady figures of one seed's run made afresh through the engine, as `sortcell line` reports them."""
    scene = build_line_scene(settings, scene_files())
    run = run_line(
        scene, planner=settings.planner, policy=settings.policy, seed=seed, duration_s=settings.duration_s,
        settings=ProblemSettings(motion=settings.motion),
    )  # fmt: skip
    return line_report(run, scene=settings.scene)["steady"]


def test_the_seeds_box_takes_one_to_ten_seeds_that_stay_within_the_stream_seeds():
    assert parse().seeds == 1  # a page that never shows the box runs one seed
    assert parse(seeds="4").seeds == 4
    for bad in ("0", "11", "2.5", "", "nan"):
        with pytest.raises(InputError, match=r"^Seeds (must be|is empty: type) a whole number from 1 to 10"):
            parse(seeds=bad)
    with pytest.raises(InputError, match=r"^Seeds: 3 seeds from 2147483646 go past the last stream seed"):
        parse(seed=str(2**31 - 2), seeds="3")


def test_each_seed_is_the_engines_own_run_and_the_readout_leads_with_their_means_and_intervals():
    settings = replace(PLAIN, seeds=3)
    outcome = run_line_outcome(load_line_cell(settings, scene_files()), lambda _t, _f: None, scene_files())
    assert [s for s, _ in outcome.seeds_steady] == [1, 2, 3] and outcome.seeds_made == 2
    assert outcome.seeds_steady[0][1] == outcome.main.report["steady"]  # the run on show is the first seed
    for seed, steady in outcome.seeds_steady:
        assert steady == fresh_steady(settings, seed), seed
    values = [st["value_per_h"] for _, st in outcome.seeds_steady]
    assert len(set(values)) > 1  # three streams, three figures
    mean = statistics.fmean(values)
    half = stats.t.ppf(0.975, 2) * statistics.stdev(values) / 3**0.5  # worked here, apart from the page's code
    md = kpi_markdown(outcome.main, None, 2.0, outcome.seeds_steady)
    first = md.split("\n\n")[0]
    shown = re.match(
        r"\*\*Value per hour (-?[0-9,.]+) \[(-?[0-9,.]+) – (-?[0-9,.]+)\]\*\* points/h "
        r"over 3 stream seeds \(1–3\)",
        first,
    )
    assert shown, first
    assert [float(x.replace(",", "")) for x in shown.groups()] == [
        pytest.approx(x, abs=0.5) for x in (mean, mean - half, mean + half)
    ]
    assert md.split("\n\n")[1].startswith("Seed 1: **Value per hour")  # then the run on show
    assert kpi_markdown(outcome.main, None, 2.0).startswith("**Value per hour")  # one seed: no such line


def test_more_seeds_run_only_the_seeds_not_yet_run_and_fewer_run_nothing(tab, engine_runs):  # noqa: F811
    two, _ = press_run_line(tab, replace(PLAIN, seeds=2))
    assert [r[2] for r in engine_runs] == [1, 2]
    four, calls = press_run_line(tab, replace(PLAIN, seeds=4))
    assert [r[2] for r in engine_runs[2:]] == [3, 4]  # the first seed's run and seed 2's figures kept
    assert four.main is two.main and dict(four.seeds_steady)[2] == dict(two.seeds_steady)[2]
    assert any("running seed 3 (seeds 1-4)" in text for text, _ in statuses(calls))
    assert statuses(calls)[-1][0].endswith("; 4 stream seeds for the steady figures (2 run now, 1 kept)")
    three, _ = press_run_line(tab, replace(PLAIN, seeds=3))
    assert len(engine_runs) == 4 and [s for s, _ in three.seeds_steady] == [1, 2, 3]
    press_run_line(tab, replace(PLAIN, seed=2, seeds=2))
    assert [r[2] for r in engine_runs[4:]] == [2]  # the run on show is seed 2's now; seed 3's figures kept


@pytest.mark.slow
def test_the_pages_seeds_figures_are_what_sortcell_line_seeds_gives_for_its_saved_scene(tmp_path: Path):
    settings = replace(PLAIN, seeds=3)
    outcome = run_line_outcome(load_line_cell(settings, scene_files()), lambda _t, _f: None, scene_files())
    (tmp_path / "line.json").write_bytes(scene_json_bytes(outcome.cell.scene))
    command = cli_command(settings, "line.json")
    assert "--seeds 1-3" in command and "--seed " not in command
    done = sortcell("line", *command.split()[2:], "--json", "seeds.json", cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr
    point = json.loads((tmp_path / "seeds.json").read_text())["points"][0]
    xs = [st["value_per_h"] for _, st in outcome.seeds_steady]
    cli = point["steady"]["value_per_h"]
    assert cli["n"] == 3 and cli["mean"] == pytest.approx(statistics.fmean(xs))
    half = stats.t.ppf(0.975, 2) * statistics.stdev(xs) / 3**0.5
    assert cli["ci95"] == pytest.approx([cli["mean"] - half, cli["mean"] + half])
