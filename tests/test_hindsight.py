"""The hindsight bound against a second computation: brute force over every set and order of the run's cubes,
decoded one by one on the clairvoyant tables (one robot, and two robots sharing the cubes)."""

import itertools

import pytest

from app.line.engine import run_line
from app.line.hindsight import hindsight_value
from app.paths import SCENES_DIR
from app.world.scene_file import load_scene


def _best_per_subset(problem) -> dict[frozenset[int], float]:
    """For every set of cubes, the most value any order of it sorts, by decoding each order."""
    n, out = problem.n_cubes, {}
    for k in range(n + 1):
        for subset in itertools.combinations(range(n), k):
            out[frozenset(subset)] = max(problem.decode(list(o)).value for o in itertools.permutations(subset))
    return out


def _brute_force(run) -> float:
    """The best total over robots of disjoint sets of cubes, each robot's set in its best order."""
    best = [_best_per_subset(run.clairvoyant_problem(r.id)) for r in run.robots]
    if len(best) == 1:
        return max(best[0].values())
    (a, b), top = best, 0.0
    for sa, va in a.items():
        for sb, vb in b.items():
            if not sa & sb:
                top = max(top, va + vb)
    return top


@pytest.mark.parametrize(
    ("scene", "count", "seeds"), [("line.json", 6, range(1, 7)), ("line-2.json", 5, range(1, 5))]
)
def test_hindsight_is_the_brute_force_optimum_and_sometimes_beats_the_online_run(scene, count, seeds):
    line = load_scene(SCENES_DIR / scene)
    above = 0
    for seed in seeds:
        run = run_line(line, planner="greedy", policy="independent" if scene == "line-2.json" else None, seed=seed,
                       count=count)  # fmt: skip
        h = hindsight_value(run)
        assert h == pytest.approx(_brute_force(run), abs=1e-9), seed
        assert h >= run.value - 1e-9
        above += h > run.value + 1e-9
    assert above >= 1  # the bound is not merely the online value: on some stream the clairvoyant does better
