"""Our GA (app/planning/ga.py) held to what its design implies, checked by code of its own here: the plan it
returns is the best by (value, then earliest finish) over every order of a small scene (brute force), and a
local optimum of its climb's moves (every insert and swap, or those within its window, restated here); the
tests mutation testing asked for (docs/benchmarks.md, "Mutation testing"); about a second in all."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from app.planning import PlannerError
from app.planning.ga import LINE_OPTIONS, GAOptions, ga
from tests.support.problems import random_problem

EPS_S = 1e-9  # an earlier finish than this counts as earlier


def lexicographic_best(problem) -> tuple[float, float]:
    """(best value, earliest finish among plans of that value) over every order of the cubes."""
    perms = np.array(list(itertools.permutations(range(problem.n_cubes))))
    value, end = problem.evaluate_with_end_time(perms)
    best = value.max()
    return float(best), float(end[value == best].min())


def moves(perm: list[int], window: int | None) -> list[list[int]]:
    """Every plan one insert move or one swap away (within `window` places when given), in plain Python."""
    n, out = len(perm), []
    for i in range(n):
        for j in range(n):
            if i != j and (window is None or abs(i - j) <= window or j == n - 1):
                rest = perm[:i] + perm[i + 1 :]
                out.append(rest[:j] + [perm[i]] + rest[j:])
            if i < j and (window is None or j - i <= window):
                swapped = list(perm)
                swapped[i], swapped[j] = swapped[j], swapped[i]
                out.append(swapped)
    return out


def evaluate(problem, plans) -> tuple[np.ndarray, np.ndarray]:
    return problem.evaluate_with_end_time(np.asarray(plans, dtype=int))


def distinct_moves(n: int, window: int | None) -> int:
    """How many distinct plans lie one move (within `window`) from a plan of n cubes, itself left out."""
    identity = list(range(n))
    return len({tuple(m) for m in moves(identity, window)} - {tuple(identity)})


def climb_sizes(monkeypatch, problem, options: GAOptions) -> tuple[list[int], list[float]]:
    """(plans evaluated per round of every climb, the GA's history) of one run: counted on the problem's move
    evaluation, which each round calls once."""
    sizes: list[int] = []
    original = problem.evaluate_move_columns

    def counted(base, columns, first, **kwargs):
        sizes.append(columns.shape[1])
        return original(base, columns, first, **kwargs)

    monkeypatch.setattr(problem, "evaluate_move_columns", counted)
    _, history = ga(problem, options)
    return sizes, history


@pytest.mark.parametrize("robot", ["arm4", "scara4", "gantry4"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_ga_returns_the_best_value_and_of_those_the_earliest_finish_over_every_order(robot, seed):
    problem = random_problem(seed, 6, robot)
    want_value, want_end = lexicographic_best(problem)
    for options in (GAOptions(seed=seed), GAOptions(seed=seed, local_search=False)):
        order, history = ga(problem, options)
        assert sorted(order) == list(range(6))
        value, end = evaluate(problem, [order])
        assert float(value[0]) == want_value == history[-1], options
        assert float(end[0]) == pytest.approx(want_end, abs=EPS_S), options
        assert history == sorted(history)  # the best so far never gets worse


@pytest.mark.parametrize(("seed", "n", "window"), [(3, 10, None), (4, 10, None), (5, 16, 3), (6, 16, 12)])
def test_the_plan_returned_after_climbing_is_a_local_optimum_of_the_climbs_moves(seed, n, window):
    """No insert or swap (within the window, and every cube moved to the end) gives more value, or as much
    finishing earlier."""
    problem = random_problem(seed, n, "arm4")
    options = GAOptions(seed=seed, window=window, generations=8)
    order, history = ga(problem, options)
    value, end = evaluate(problem, [order])
    assert float(value[0]) == history[-1]
    values, ends = evaluate(problem, moves(list(order), window))
    better = (values > value[0]) | ((values == value[0]) & (ends < end[0] - EPS_S))
    assert not better.any()


@pytest.mark.parametrize("patience", [1, 2, 5])
def test_on_two_cubes_the_ga_stops_after_exactly_its_patience(patience):
    """Two cubes: the seeds and their climb already hold the best of both orders, so nothing improves."""
    problem = random_problem(7, 2, "arm4")
    want_value, want_end = lexicographic_best(problem)
    for local_search in (True, False):
        order, history = ga(problem, GAOptions(seed=1, patience=patience, local_search=local_search))
        assert history == [want_value] * patience
        assert float(evaluate(problem, [order])[1][0]) == pytest.approx(want_end, abs=EPS_S)


def test_one_cube_is_its_own_plan_and_the_line_preset_searches_less():
    problem = random_problem(8, 1, "arm4")
    assert ga(problem, GAOptions()) == ([0], [float(evaluate(problem, [[0]])[0][0])])
    assert (LINE_OPTIONS.kicks, LINE_OPTIONS.patience, LINE_OPTIONS.window) == (0, 3, 12)
    assert (LINE_OPTIONS.population, LINE_OPTIONS.generations) == (GAOptions().population, GAOptions().generations)


@pytest.mark.parametrize(("n", "window"), [(10, 3), (14, 12), (9, None)])
def test_every_climb_tries_exactly_the_moves_within_its_window(monkeypatch, n, window):
    """Each round of every climb (of the seeds, of an improved plan, of each kick) evaluates each distinct
    plan one move away once: the moves within the window (every move when it spans the plan or is None)."""
    want = distinct_moves(n, window)
    sizes, history = climb_sizes(
        monkeypatch,
        random_problem(9, n, "arm4"),
        GAOptions(seed=2, window=window, generations=6, local_search=True),
    )
    assert len(sizes) > 1 + 2 * len(history) and set(sizes) == {want}  # the seeds' climb, two kicks a generation
    if window is not None:
        assert want < distinct_moves(n, None)


def test_the_ga_runs_its_patience_past_each_gain_in_value():
    """Without the climb the population finds gains generations apart; after the last gain in value it runs
    at least `patience` more generations (a gain in finish time alone, not in the history, may add more)."""
    gains_seen = 0
    for seed in range(6):
        problem = random_problem(20 + seed, 9, "arm4")
        _, history = ga(problem, GAOptions(seed=seed, local_search=False, patience=2))
        gains = [g for g in range(1, len(history)) if history[g] > history[g - 1]]
        assert len(history) >= (gains[-1] + 1 if gains else 0) + 2, seed
        gains_seen += bool(gains)
    assert gains_seen >= 2


def test_a_window_runs_up_to_a_million_places():
    assert GAOptions(window=1_000_000).window == 1_000_000
    with pytest.raises(PlannerError, match=r"^window must be a whole number from 1 to 1000000, got 1000001$"):
        GAOptions(window=1_000_001)


def test_the_climb_after_a_gain_of_the_population_keeps_to_the_window(monkeypatch):
    """Without kicks, a plan climbs only after the seeds and after a generation improves on the best; here (16
    cubes, seed 5) one does, and that climb too tries exactly the moves within two places."""
    options = GAOptions(seed=5, window=2, generations=12, local_search=True, kicks=0)
    sizes, history = climb_sizes(monkeypatch, random_problem(9, 16, "arm4"), options)
    assert any(b > a for a, b in zip(history, history[1:], strict=False))  # the population gained
    assert set(sizes) == {distinct_moves(16, 2)} and distinct_moves(16, 2) < distinct_moves(16, None)


def test_values_far_below_one_point_are_weighed_as_finely_as_whole_points():
    """Plans are compared on a grid of the total value / 1e9, whatever the scale: a scene whose cubes are worth
    a millionth of a millionth of their points (expected values can be tiny) is planned to the same best."""
    from app.planning.problem import Problem, Start

    base = random_problem(1, 6, "arm4")
    tiny = Problem(base.scene, cubes=())
    tiny.add(base.scene.cubes, values=[v * 1e-12 for v in base.values.tolist()])
    tiny = tiny.view([c.id for c in base.cubes], start=Start())
    want_value, want_end = lexicographic_best(tiny)
    assert want_value == pytest.approx(lexicographic_best(base)[0] * 1e-12, rel=1e-9) and want_value > 0
    order, _ = ga(tiny, GAOptions(seed=1))
    value, end = evaluate(tiny, [order])
    assert float(value[0]) == want_value and float(end[0]) == pytest.approx(want_end, abs=EPS_S)
