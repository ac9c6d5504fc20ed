"""The comparison as a reader of the paper checks it: textbook t quantiles, intervals, honest refusals."""

import dataclasses
import math
import statistics

import pytest

from app.experiments.compare import run_comparison, summarise
from app.io.stats import t95
from app.world.random_scene import random_scene_dict
from app.world.scene_file import scene_from_dict


@pytest.mark.parametrize("df, quantile", [(1, 12.706), (2, 4.303), (4, 2.776), (30, 2.042), (100, 1.984)])
def test_t95_is_the_textbook_two_sided_student_t_quantile(df, quantile):
    assert t95(df) == pytest.approx(quantile, abs=5e-4)


def test_t95_stays_above_the_normal_quantile_past_30_degrees_of_freedom():
    values = [t95(df) for df in range(30, 400)]
    assert all(a > b for a, b in zip(values, values[1:], strict=False))  # strictly falling
    assert values[-1] > 1.96  # never the normal 1.96 (the old table jumped to it at 31)
    assert t95(31) > 2.039


def _scene(seed, n_cubes=9):
    data = random_scene_dict(seed=seed, n_cubes=n_cubes)
    return scene_from_dict(data, source=data["name"])


@pytest.fixture(scope="module")
def three_scenes():
    return run_comparison([_scene(s) for s in (11, 12, 13)], ["sequential", "greedy"], seed=0)


def test_the_mean_and_its_interval_use_the_t_quantile_of_n_minus_one_degrees(three_scenes):
    (row, _) = summarise(three_scenes, ["sequential", "greedy"])
    values = [r.results["sequential"].value for r in three_scenes]
    mean = sum(values) / 3
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / 2)
    assert row.n == 3 and row.mean == pytest.approx(mean)
    assert row.ci95 == pytest.approx(4.303 * sd / math.sqrt(3), abs=1e-3)  # t(0.975, df=2) = 4.303


def test_exact_is_the_yardstick_even_when_not_asked_for(three_scenes):
    for r in three_scenes:
        assert set(r.results) == {"sequential", "greedy", "exact"} and r.refused == {}
    (row, _) = summarise(three_scenes, ["sequential", "greedy"])
    pairs = [(r.results["sequential"].value, r.results["exact"].value) for r in three_scenes]
    assert row.n_ratio == 3
    assert row.mean_ratio == pytest.approx(statistics.fmean(v / o for v, o in pairs))
    assert row.share_optimal == pytest.approx(sum(v == o for v, o in pairs) / 3)


def test_ratio_and_share_are_over_the_scenes_exact_answered_only(three_scenes):
    refused = dataclasses.replace(
        three_scenes[1],
        results={p: r for p, r in three_scenes[1].results.items() if p != "exact"},
        refused={"exact": "exact: too large"},
    )
    mixed = [three_scenes[0], refused, three_scenes[2]]
    (seq, ex) = summarise(mixed, ["sequential", "exact"])
    kept = [three_scenes[0], three_scenes[2]]
    assert seq.n == 3 and seq.n_ratio == 2 and seq.refused == 0
    assert seq.mean_ratio == pytest.approx(
        statistics.fmean(r.results["sequential"].value / r.results["exact"].value for r in kept)
    )
    assert ex.n == 2 and ex.refused == 1 and ex.mean_ratio == 1.0 and ex.share_optimal == 1.0
    assert ex.mean == pytest.approx(statistics.fmean(r.results["exact"].value for r in kept))


@pytest.mark.slow
def test_a_scene_exact_cannot_represent_is_marked_refused_and_the_comparison_goes_on():
    big = _scene(5, n_cubes=70)  # exact represents at most 62 cubes (int64 bit masks)
    (r,) = run_comparison([big], ["sequential", "exact"], seed=0)
    assert set(r.results) == {"sequential"}
    assert "70 cubes" in r.refused["exact"]
    (seq, ex) = summarise([r], ["sequential", "exact"])
    assert seq.n == 1 and seq.mean == r.results["sequential"].value and math.isnan(seq.ci95)
    assert seq.n_ratio == 0 and math.isnan(seq.mean_ratio) and math.isnan(seq.share_optimal)
    assert ex.n == 0 and ex.refused == 1 and math.isnan(ex.mean)
