"""Reports as a reader meets them: columns that line up whatever the names, a Fig. 2 that says what it shows."""

import dataclasses
import math

import pytest
from matplotlib.container import BarContainer, ErrorbarContainer
from matplotlib.patches import Rectangle

from app.experiments.compare import run_comparison, summarise
from app.experiments.report import (
    choices_table,
    columns,
    comparison_dict,
    comparison_figure,
    refusal_note,
    summary_table,
)
from app.world.random_scene import random_scene_dict
from app.world.scene_file import scene_from_dict

PLANNERS = ["sequential", "greedy"]


def test_columns_are_as_wide_as_their_widest_cell():
    lines = columns(["id", "n"], [["a_very_long_cube_id", "1"], ["c1", "12345"]], "lr")
    assert lines == [
        "id                       n",
        "a_very_long_cube_id      1",
        "c1                   12345",
    ]


@pytest.fixture(scope="module")
def compared():
    scenes = []
    for s in (21, 22, 23):
        data = random_scene_dict(seed=s, n_cubes=9)
        scenes.append(scene_from_dict(data, source=data["name"]))
    results = run_comparison(scenes, PLANNERS, seed=0)
    return results, summarise(results, PLANNERS)


def _with_exact_refused(results, k):
    r = results[k]
    res = {p: v for p, v in r.results.items() if p != "exact"}
    return [
        *results[:k],
        dataclasses.replace(r, results=res, refused={"exact": "exact: too big"}),
        *results[k + 1 :],
    ]


def test_the_summary_says_over_how_many_scenes_ratio_and_share_were_computed(compared):
    results, _ = compared
    mixed = _with_exact_refused(results, 1)
    text = summary_table(summarise(mixed, [*PLANNERS, "exact"]))
    lines = text.splitlines()
    seq = next(ln for ln in lines if ln.startswith("sequential"))
    assert seq.count("(n=2)") == 2  # ratio and share: over the two scenes exact answered
    ex = next(ln for ln in lines if ln.startswith("exact"))
    assert "2 (1 refused)" in ex
    assert refusal_note(mixed).startswith("exact refused 1 of 3 sets (2)")
    assert refusal_note(results) is None


def test_a_set_exact_refused_shows_refused_in_the_choices_table_and_the_json(compared):
    results, _ = compared
    mixed = _with_exact_refused(results, 0)
    table = choices_table(mixed, "exact").splitlines()
    assert table[-1].split() == [
        "Total",
        "value",
        "refused",
        *(f"{r.results['exact'].value:g}" for r in mixed[1:]),
    ]
    data = comparison_dict(mixed, summarise(mixed, ["sequential", "exact"]), seed=0)
    assert data["scenes"][0]["results"]["exact"] == {"status": "refused", "reason": "exact: too big"}
    assert data["scenes"][1]["results"]["exact"]["status"] == "ok"
    assert data["summary"]["sequential"]["ratio_scenes"] == 2 and data["summary"]["exact"]["refused"] == 1


def test_fig2_shows_the_means_with_their_95_percent_intervals_set_apart(compared):
    results, rows = compared
    fig = comparison_figure(results, rows)
    (ax,) = fig.axes
    assert "points" in ax.get_ylabel()
    title = ax.get_title()
    assert "3 sets" in title and "9 cubes" in title and "robot arm4" in title
    errorbars = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
    assert len(errorbars) == len(PLANNERS)
    bars = [c for c in ax.containers if isinstance(c, BarContainer)]
    set_x = [p.get_x() + p.get_width() / 2 for c in bars for p in c.patches if len(c.patches) == 3]
    for p, eb in zip(PLANNERS, errorbars, strict=True):
        values = [r.results[p].value for r in results]
        mean = sum(values) / 3
        half = 4.303 * math.sqrt(sum((v - mean) ** 2 for v in values) / 2) / math.sqrt(3)  # t(0.975, 2)
        (segment,) = eb.lines[2][0].get_segments()  # the vertical bar of the interval
        (x0, lo), (x1, hi) = segment
        assert (lo, hi) == pytest.approx((mean - half, mean + half), abs=1e-3)  # 4.303 has 3 decimals
        assert x0 > max(set_x) + 1.0  # a gap wider than between two sets
    # a shaded band behind the means (axvspan: a Rectangle in data x), covering them and none of the sets
    in_bars = {id(pt) for c in bars for pt in c.patches}
    (band,) = [pt for pt in ax.patches if id(pt) not in in_bars]
    assert isinstance(band, Rectangle) and band.get_facecolor()[:3] != (1.0, 1.0, 1.0)
    assert max(set_x) < band.get_x() < x0 < band.get_x() + band.get_width()


def test_fig2_title_names_a_range_of_cubes_and_every_robot_when_scenes_differ(compared):
    results, rows = compared
    data = random_scene_dict(seed=3, n_cubes=12, robot="scara4")
    other = run_comparison([scene_from_dict(data, source="x")], PLANNERS, seed=0)
    title = comparison_figure([*results, *other], rows).axes[0].get_title()
    assert "4 sets" in title and "9–12 cubes" in title and "arm4, scara4" in title


def test_fig2_says_when_a_planners_mean_covers_fewer_sets(compared):
    results, _ = compared
    mixed = _with_exact_refused(results, 2)
    ax = comparison_figure(mixed, summarise(mixed, ["sequential", "exact"])).axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["sequential", "exact (mean of 2 sets)", "95 % CI of the mean"]
    assert "refused" in [t.get_text() for t in ax.texts]  # where exact's bar for set 3 would be
