"""Planners: exact equals brute force (value, then earliest finish), none beats exact, baselines follow their
rules restated from the scene's geometry, same seed same plan."""

import itertools
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.planning import PLANNER_NAMES, PlannerError, run_planner
from app.planning.exact import ExactOptions, solve_exact
from app.planning.ga_paper import GAPaperOptions
from app.planning.operators import (
    first_distinct,
    insert_mutation,
    neighbourhood_maps,
    order_crossover,
    paper_mutation,
    random_chromosome,
    single_point_crossover,
    swap_mutation,
)
from app.planning.problem import HOME
from tests.golden.regenerate import GOLDEN
from tests.support.independent import arrival_order_from_geometry, best_value_then_earliest_finish
from tests.support.tiers import slow_except


def brute_force_best(problem) -> float:
    """Best value over every ordered subset of the cubes, evaluated from the tables."""
    best = 0.0
    for length in range(1, problem.n_cubes + 1):
        orders = np.array(list(itertools.permutations(range(problem.n_cubes), length)))
        best = max(best, float(problem.evaluate(orders).max()))
    return best


@pytest.mark.parametrize(
    "seed, robot",
    slow_except(
        [(s, r) for s in (11, 12, 13) for r in ("arm4", "scara4", "gantry4")],
        [(12, "arm4"), (13, "scara4")],
        rows=True,
    ),
)
def test_the_exact_planner_equals_brute_force_over_every_order(seed, robot, random_problem):
    pr = random_problem(seed, 7, robot)
    order = solve_exact(pr)
    assert pr.decode(order).value == brute_force_best(pr)


@pytest.mark.parametrize("seed", slow_except(range(8), [1, 4]))
def test_no_planner_beats_exact_and_every_plan_decodes_to_the_cubes_it_names(seed, random_problem):
    pr = random_problem(100 + seed, 9, ("arm4", "scara4", "gantry4")[seed % 3])
    results = {name: run_planner(pr, name, seed=seed) for name in PLANNER_NAMES}
    optimum = results["exact"].value
    values = {m: float(v["value"]) for m, v in pr.scene.data["materials"].items()}
    for name, res in results.items():
        assert res.value <= optimum, name
        assert [pk.cube for pk in res.decoded.picks] == list(res.order), name
        # The value from the scene file's own numbers, not from the problem's value table.
        assert res.value == sum(values[pr.scene.data["cubes"][i]["material"]] for i in res.order), name


@pytest.mark.slow
def test_our_ga_finds_the_optimum_on_every_one_of_twenty_fixed_scenes(random_problem):
    for seed in range(300, 320):
        pr = random_problem(seed, 9)
        assert run_planner(pr, "ga", seed=seed).value == run_planner(pr, "exact").value, seed


@pytest.mark.parametrize("name", ["ga", "ga-paper"])
def test_the_same_seed_gives_the_same_plan(name, random_problem):
    pr = random_problem(21)
    a, b = run_planner(pr, name, seed=5), run_planner(pr, name, seed=5)
    assert a.order == b.order and a.history == b.history


def test_ga_paper_runs_with_exactly_the_papers_parameters(random_problem):
    pr = random_problem(22)
    res = run_planner(pr, "ga-paper", seed=1)
    assert res.params == {
        "population": 20, "generations": 110, "mutation_rate": 0.15, "crossover_rate": 1.0, "patience": 80
    }  # fmt: skip
    assert 1 <= len(res.history) <= 110
    assert list(res.history) == sorted(res.history)  # the best so far never gets worse
    from app.planning.ga_paper import ga_paper

    _, history = ga_paper(pr, GAPaperOptions(seed=1, patience=1000))
    assert len(history) == 110  # without the early stop, exactly 110 generations


def test_on_the_paper_scene_sequential_sorts_8_points_as_the_golden_program_does(paper_problem):
    res = run_planner(paper_problem(), "sequential")
    assert res.value == 8  # the paper's own figure for sequential sorting, and our golden program's
    golden = json.loads(GOLDEN.read_text())
    assert res.cube_ids(paper_problem()) == golden["summary"]["picked"] == ["c1", "c2", "c3", "c4", "c7"]


@pytest.mark.parametrize(
    "seed, robot",
    slow_except([(s, r) for s in (23, 24, 25) for r in ("arm4", "scara4")], [(24, "scara4")], rows=True),
)
def test_sequential_picks_in_the_arrival_order_the_scenes_geometry_gives(seed, robot, random_problem):
    """Most downstream first, computed here from the cubes' xyz and the belt's direction in the JSON."""
    pr = random_problem(seed, 9, robot)
    ids = [c.id for c in pr.scene.cubes]
    arrival = [ids.index(cid) for cid in arrival_order_from_geometry(pr.scene.data)]
    res = run_planner(pr, "sequential")
    assert list(res.order) == [pk.cube for pk in pr.decode(arrival).picks]
    assert list(res.order) == [i for i in arrival if i in res.order]
    assert len(res.order) >= 2  # enough picks that an order can be wrong


def _earliest_finish_by_brute_force(pr, source: int, cube: int, t_free: float) -> float:
    """Earliest finish over every contact the arm, free at t_free at `source`, can still make."""
    ok = pr.valid[cube] & (pr.depart[source, cube] >= t_free)
    return float(pr.finish[cube][ok].min()) if ok.any() else np.inf


def _dispatch_by_rule(pr, key) -> list[int]:
    """The dispatching loop restated: from where the arm is, take the meetable cube of least key."""
    left, order, source, t_free = set(range(pr.n_cubes)), [], HOME, 0.0
    while True:
        finish = {i: _earliest_finish_by_brute_force(pr, source, i, t_free) for i in left}
        options = [(key(i, f), i, f) for i, f in finish.items() if np.isfinite(f)]
        if not options:
            return order
        _, i, f = min(options)
        order.append(i)
        left.remove(i)
        source, t_free = pr.scene.bin_index(pr.scene.cubes[i].material) + 1, f


@pytest.mark.parametrize("seed, robot", [(s, r) for s in (24, 26) for r in ("arm4", "scara4")])
def test_greedy_and_spt_follow_their_rules_restated_pick_by_pick(seed, robot, random_problem):
    """greedy: most valuable meetable cube, ties to the soonest finish; spt: soonest finish, ties to the
    higher value; remaining ties to the cube listed first in the scene."""
    pr = random_problem(seed, 9, robot)
    value = {m: float(v["value"]) for m, v in pr.scene.data["materials"].items()}
    v = [value[c["material"]] for c in pr.scene.data["cubes"]]
    greedy = _dispatch_by_rule(pr, lambda i, f: (-v[i], f, i))
    spt = _dispatch_by_rule(pr, lambda i, f: (f, -v[i], i))
    assert greedy != spt  # the two rules must disagree somewhere for the test to tell them apart
    assert list(run_planner(pr, "greedy").order) == greedy
    assert list(run_planner(pr, "spt").order) == spt


TIE_CASES = [(s, n, r) for s in (500, 501, 502, 503) for n in (6, 7) for r in ("arm4", "scara4")]


@pytest.mark.slow
def test_exact_takes_the_earliest_finish_among_plans_of_the_best_value(random_problem):
    """Brute force over every ordered subset: of all plans with the most value, exact's frees the arm first."""
    tied = 0
    for seed, n, robot in TIE_CASES:
        pr = random_problem(seed, n, robot)
        best_value, earliest, n_ends = best_value_then_earliest_finish(pr)
        res = run_planner(pr, "exact")
        assert res.value == best_value, (seed, n, robot)
        assert res.decoded.cycle_time == pytest.approx(earliest, abs=1e-9), (seed, n, robot)
        tied += n_ends > 1
    assert tied >= len(TIE_CASES) // 2  # most scenes have optimal plans of different cycle times


@pytest.mark.parametrize("robot", slow_except(["arm4", "scara4"], ["arm4"]))
def test_the_ga_breaks_ties_in_value_by_the_earliest_finish(robot, random_problem):
    """README: ties in value go to the plan that frees the arm earliest; brute force says which that is."""
    for seed, n in [(500, 6), (501, 6), (502, 7), (503, 7)]:
        pr = random_problem(seed, n, robot)
        best_value, earliest, _ = best_value_then_earliest_finish(pr)
        res = run_planner(pr, "ga", seed=seed)
        assert res.value == best_value and res.decoded.cycle_time == pytest.approx(earliest, abs=1e-9), seed


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"population": 1}, "population"),
        ({"generations": 0}, "generations"),
        ({"mutation_rate": 1.5}, "mutation_rate"),
        ({"crossover_rate": -0.1}, "crossover_rate"),
    ],
)
def test_out_of_range_ga_parameters_are_refused_by_name(kwargs, field, random_problem):
    with pytest.raises(PlannerError, match=field):
        run_planner(random_problem(0), "ga", **kwargs)


def test_unknown_planners_and_ga_parameters_for_other_planners_are_refused(random_problem):
    with pytest.raises(PlannerError, match="unknown planner"):
        run_planner(random_problem(0), "simulated-annealing")
    with pytest.raises(PlannerError, match="only to the GA"):
        run_planner(random_problem(0), "exact", population=10)


def test_exact_refuses_a_scene_past_its_size_limit_with_a_clear_message(random_problem):
    with pytest.raises(PlannerError, match="too large to solve exactly"):
        solve_exact(random_problem(0, 20), ExactOptions(max_states=50))


def test_exact_solves_twenty_cube_scenes(random_problem):
    pr = random_problem(31, 20)
    res = run_planner(pr, "exact")
    assert res.value >= run_planner(pr, "greedy").value and res.value >= run_planner(pr, "ga", seed=0).value


# ------------------------------------------------------------------------------ operator properties
N_CUBES = st.integers(min_value=2, max_value=25)


@settings(max_examples=200, deadline=None)
@given(n=N_CUBES, seed=st.integers(0, 2**32 - 1))
def test_paper_operators_keep_variable_length_chromosomes_valid(n, seed):
    rng = np.random.default_rng(seed)
    a, b = random_chromosome(n, rng), random_chromosome(n, rng)
    for chrom in (*single_point_crossover(a, b, rng), paper_mutation(a, n, rng)):
        assert 1 <= len(chrom) <= n
        assert len(set(chrom.tolist())) == len(chrom)
        assert all(0 <= g < n for g in chrom)


@settings(max_examples=200, deadline=None)
@given(n=N_CUBES, seed=st.integers(0, 2**32 - 1))
def test_permutation_operators_keep_permutations(n, seed):
    rng = np.random.default_rng(seed)
    a, b = rng.permutation(n), rng.permutation(n)
    for perm in (order_crossover(a, b, rng), insert_mutation(a, rng), swap_mutation(a, rng)):
        assert sorted(perm.tolist()) == list(range(n))


@pytest.mark.parametrize("n", [2, 3, 5, 9])
def test_the_neighbourhood_holds_every_insert_and_swap_exactly_once(n):
    maps = neighbourhood_maps(n)
    assert all(sorted(m.tolist()) == list(range(n)) for m in maps)
    expected = set()
    base = list(range(n))
    for i, j in itertools.permutations(range(n), 2):
        moved = base[:i] + base[i + 1 :]
        moved.insert(j, i)
        swapped = base.copy()
        swapped[i], swapped[j] = swapped[j], swapped[i]
        expected |= {tuple(moved), tuple(swapped)}
    expected.discard(tuple(base))
    assert {tuple(m) for m in maps.tolist()} == expected


@pytest.mark.parametrize("n, window", [(5, 1), (9, 2), (9, 3), (14, 4), (9, 8), (9, 20)])
def test_a_windowed_neighbourhood_holds_the_moves_within_it_and_every_move_to_the_end_in_the_same_order(n, window):
    every = neighbourhood_maps(n)
    base = list(range(n))

    def within(m: tuple[int, ...]) -> bool:
        moved = [p for p in range(n) if m[p] != p]
        to_end = m[-1] == moved[0] and list(m[moved[0] : -1]) == base[moved[0] + 1 :]
        return moved[-1] - moved[0] <= window or to_end

    expected = [tuple(m) for m in every.tolist() if within(tuple(m))]
    assert [tuple(m) for m in neighbourhood_maps(n, window).tolist()] == expected
    if window >= n - 1:
        assert len(expected) == len(every)


def test_first_distinct_is_numpys_unique_rows_first_occurrences():
    rng = np.random.default_rng(0)
    rows = rng.integers(0, 3, size=(60, 4))
    assert first_distinct(rows).tolist() == np.unique(rows, axis=0, return_index=True)[1].tolist()


def test_the_line_preset_of_our_ga_plans_a_view_and_leaves_a_batch_plan_as_it_was(random_problem):
    from dataclasses import replace

    from app.planning.ga import LINE_OPTIONS, GAOptions, ga

    pr = random_problem(2, n_cubes=20)
    order, _ = ga(pr, replace(LINE_OPTIONS, seed=3))
    assert sorted(order) == list(range(20)) and pr.decode(order).value > 0
    assert "window" not in GAOptions().params() and GAOptions(window=4).params()["window"] == 4
    for bad in (0, -1, 1.5):
        with pytest.raises(PlannerError, match="window must be a whole number from 1"):
            GAOptions(window=bad)


@pytest.mark.parametrize("n_cubes", slow_except([1, 2, 3, 4, 5], [1, 2]))
def test_every_planner_handles_scenes_of_a_few_cubes_and_the_ga_finds_their_optimum(n_cubes, random_problem):
    for seed in range(3):
        pr = random_problem(seed, n_cubes)
        results = {name: run_planner(pr, name, seed=seed) for name in PLANNER_NAMES}
        assert results["ga"].value == results["exact"].value == brute_force_best(pr)
        assert all(r.value <= results["exact"].value for r in results.values())


@pytest.mark.parametrize("scale", [1e-6, 1e3, 3e5])  # values within the format's [1e-6, 1e6] points
def test_the_ga_compares_value_first_whatever_the_scale_of_the_values(scale):
    from app.planning.problem import Problem
    from app.world.random_scene import random_scene_dict
    from app.world.scene_file import scene_from_dict

    data = random_scene_dict(seed=3, n_cubes=9)
    for material in data["materials"].values():
        material["value"] *= scale  # values are scene data: a tie-break in seconds must not outweigh them
    pr = Problem(scene_from_dict(data))
    assert run_planner(pr, "ga").value == pytest.approx(run_planner(pr, "exact").value, rel=1e-12)


def test_exact_refuses_a_problem_past_its_work_budget(random_problem):
    with pytest.raises(PlannerError, match="expansions"):
        solve_exact(random_problem(0, 20), ExactOptions(max_expansions=1000))


def test_a_negative_seed_is_refused_by_name(random_problem):
    with pytest.raises(PlannerError, match="seed"):
        run_planner(random_problem(0), "ga", seed=-1)


# ------------------------------------------------------------------------ the paper's GA, step by step
def _initial_best(pr, seed: int, population: int = 20) -> float:
    """Best value of the paper GA's first population: random chromosomes drawn from the seed's generator."""
    rng = np.random.default_rng(seed)
    return max(pr.decode(random_chromosome(pr.n_cubes, rng)).value for _ in range(population))


def test_the_paper_ga_stops_exactly_patience_generations_after_its_last_improvement(random_problem):
    """Table 1's early stop restated: count generations whose best is no better than before; stop when the
    count reaches the patience. The best reported is the value of the plan returned, and never below the
    best of the first population."""
    from app.planning.ga_paper import ga_paper

    improved_late = 0
    for seed, patience in [(1, 8), (2, 40), (6, 3), (6, 5)]:
        pr = random_problem(22 + seed)
        order, history = ga_paper(pr, GAPaperOptions(seed=seed, patience=patience))
        best, stall, expected_len = _initial_best(pr, seed), 0, 110
        for g, h in enumerate(history):
            assert h >= best
            stall = 0 if h > best else stall + 1
            improved_late += h > best
            best = max(best, h)
            if stall == patience:
                expected_len = g + 1
                break
        assert len(history) == expected_len, (seed, patience)
        assert history[-1] == pr.decode(order).value  # the fitness it reports is the plan's real value
    assert improved_late >= 2  # guard: some runs did improve on their first population, and the count restarted


def test_without_crossover_or_mutation_the_paper_ga_never_improves_on_its_first_population(random_problem):
    from app.planning.ga_paper import ga_paper

    for seed in (2, 6):
        pr = random_problem(22 + seed)
        order, history = ga_paper(
            pr, GAPaperOptions(seed=seed, crossover_rate=0.0, mutation_rate=0.0, patience=60)
        )
        assert history == [_initial_best(pr, seed)] * 60
        assert pr.decode(order).value == history[-1]


def test_mutation_alone_lets_the_paper_ga_improve_on_its_first_population(random_problem):
    from app.planning.ga_paper import ga_paper

    pr = random_problem(22)
    gains = [
        ga_paper(pr, GAPaperOptions(seed=seed, crossover_rate=0.0, mutation_rate=1.0))[1][-1]
        - _initial_best(pr, seed)
        for seed in range(3)
    ]
    assert max(gains) > 0


def test_the_paper_ga_reports_progress_every_ten_generations_with_its_best_so_far(random_problem):
    from app.planning.ga_paper import ga_paper

    calls: list[tuple[float, float]] = []
    pr = random_problem(22)
    _, history = ga_paper(
        pr, GAPaperOptions(seed=0, generations=35, patience=1000), progress=lambda *a: calls.append(a)
    )
    assert len(history) == 35
    assert calls == [((g + 1) / 35, history[g]) for g in (0, 10, 20, 30)]


def test_ga_defaults_are_table_1_for_the_paper_ga_and_the_tuned_ones_for_ours():
    from app.planning import ga_defaults

    assert ga_defaults("ga-paper") == {
        "population": 20,
        "generations": 110,
        "mutation_rate": 0.15,
        "crossover_rate": 1.0,
    }
    assert ga_defaults("ga") == {"population": 24, "generations": 60, "mutation_rate": 0.4, "crossover_rate": 0.9}


# --------------------------------------------------------------------- operators: how often, not only valid
def test_random_chromosomes_take_every_length_from_1_to_n_equally_often():
    rng = np.random.default_rng(0)
    lengths = np.bincount([len(random_chromosome(3, rng)) for _ in range(6000)], minlength=4)[1:]
    assert np.all(np.abs(lengths / 6000 - 1 / 3) < 0.03)


def test_single_point_crossover_cuts_each_parent_anywhere_from_before_its_first_gene_to_after_its_last():
    """With parents that share no cube, a child shows both cuts: a[:i] + b[j:], each cut uniform on 0..3."""
    rng = np.random.default_rng(0)
    a, b = np.array([0, 1, 2]), np.array([3, 4, 5])
    cuts_a, cuts_b = np.zeros(4), np.zeros(4)
    for _ in range(4000):
        c1, c2 = single_point_crossover(a, b, rng)
        if len(c2) == 6:  # cuts (0, 3): the first child would be empty and falls back to parent a
            i, j = 0, 3
            assert c1.tolist() == a.tolist() and c2.tolist() == b.tolist() + a.tolist()
        elif len(c1) == 6:  # cuts (3, 0): the second child falls back to parent b
            i, j = 3, 0
            assert c1.tolist() == a.tolist() + b.tolist() and c2.tolist() == b.tolist()
        else:
            i, j = int(np.isin(c1, a).sum()), 3 - int(np.isin(c1, b).sum())
            assert c1.tolist() == a[:i].tolist() + b[j:].tolist()
            assert c2.tolist() == b[:j].tolist() + a[i:].tolist()
        cuts_a[i] += 1
        cuts_b[j] += 1
    assert np.all(np.abs(cuts_a / cuts_a.sum() - 0.25) < 0.03) and np.all(
        np.abs(cuts_b / cuts_b.sum() - 0.25) < 0.03
    )


def test_paper_mutation_swaps_a_full_chromosome_and_otherwise_swaps_or_replaces_half_the_time_each():
    for seed in range(20):  # no unused cube: always a swap of two different places
        assert paper_mutation(np.array([0, 1]), 2, np.random.default_rng(seed)).tolist() == [1, 0]
    rng = np.random.default_rng(0)
    genes = np.array([0, 1, 2])
    kinds = {"swap": 0, "replace": 0}
    for _ in range(2000):
        out = paper_mutation(genes, 6, rng)
        if sorted(out.tolist()) == [0, 1, 2]:
            assert out.tolist() != genes.tolist()  # a swap always changes the order
            kinds["swap"] += 1
        else:
            assert int(np.sum(out != genes)) == 1 and len(set(out.tolist())) == 3  # one gene, a new cube
            kinds["replace"] += 1
    assert abs(kinds["swap"] / 2000 - 0.5) < 0.04


# ------------------------------------------------------------------------------ our GA, observable steps
def test_our_ga_reports_progress_from_its_climbed_seeds_then_once_per_generation(random_problem):
    from app.planning.ga import GAOptions, ga

    pr = random_problem(27)
    calls: list[tuple[float, float]] = []
    _, history = ga(pr, GAOptions(seed=0), progress=lambda *a: calls.append(a))
    rules = max(run_planner(pr, name).value for name in ("sequential", "greedy", "spt"))
    assert calls[0][0] == 0.0 and rules <= calls[0][1] <= history[0]  # the seeds, climbed: no worse than a rule
    assert calls[1:] == [((g + 1) / 60, h) for g, h in enumerate(history)]


@pytest.mark.slow
def test_our_ga_stops_6_generations_after_its_last_improvement_and_reports_the_plans_value(random_problem):
    """Patience 6: on two cubes the first climb already holds the best plan (its neighbourhood is every
    order), so it stops after exactly 6 generations; on nine cubes it runs at least 6 generations past its
    last gain in value (a gain in finish time, which the history does not show, may extend it)."""
    for seed in range(3):
        pr = random_problem(seed, 2)
        res = run_planner(pr, "ga", seed=seed)
        assert len(res.history) == 6 and res.history[-1] == res.value == brute_force_best(pr)
    longer = 0
    for seed in range(300, 306):
        pr = random_problem(seed, 9)
        res = run_planner(pr, "ga", seed=seed)
        gains = [g for g in range(1, len(res.history)) if res.history[g] > res.history[g - 1]]
        assert len(res.history) >= (gains[-1] + 1 if gains else 0) + 6, seed
        assert res.history[-1] == res.value, seed
        longer += len(res.history) > 6
    assert longer > 0  # an improvement does reset the count somewhere


def test_the_kicks_of_our_ga_are_checked_by_name_from_0_to_1000():
    from app.planning.ga import GAOptions

    assert GAOptions(kicks=0).kicks == 0 and GAOptions(kicks=1000).kicks == 1000
    for bad in (-1, 1001):
        with pytest.raises(PlannerError, match="kicks must be a whole number from 0 to 1000"):
            GAOptions(kicks=bad)


def test_insert_and_swap_mutations_always_move_a_cube():
    rng = np.random.default_rng(0)
    for n in (2, 3, 5):
        perm = np.arange(n)
        for _ in range(200):
            assert insert_mutation(perm, rng).tolist() != perm.tolist()
            swapped = swap_mutation(perm, rng)
            assert int(np.sum(swapped != perm)) == 2


def test_order_crossover_keeps_a_slice_of_the_first_parent_chosen_uniformly_among_all_slices():
    """OX restated: a slice a[i:j], 0 <= i < j <= n, every slice equally likely, stays in place; the other
    cubes fill the rest in the second parent's order. The children's frequencies must match."""
    n, draws = 4, 5000
    a, b = np.arange(n), np.arange(n)[::-1].copy()
    expected: dict[tuple[int, ...], float] = {}
    slices = list(itertools.combinations(range(n + 1), 2))
    for i, j in slices:
        rest = [c for c in b.tolist() if c not in a[i:j].tolist()]
        child = tuple(rest[:i] + a[i:j].tolist() + rest[i:])
        expected[child] = expected.get(child, 0.0) + 1 / len(slices)
    rng = np.random.default_rng(0)
    seen: dict[tuple[int, ...], int] = {}
    for _ in range(draws):
        child = tuple(order_crossover(a, b, rng).tolist())
        seen[child] = seen.get(child, 0) + 1
    assert set(seen) <= set(expected)
    for child, p in expected.items():
        assert abs(seen.get(child, 0) / draws - p) < 0.025, child


def test_our_ga_compares_value_first_when_one_material_is_worth_a_million_times_another():
    from app.planning.problem import Problem
    from app.world.random_scene import random_scene_dict
    from app.world.scene_file import scene_from_dict

    for seed in (3, 4, 5):
        data = random_scene_dict(seed=seed, n_cubes=9)
        data["materials"]["metal"]["value"] = (
            1e6  # the format's largest value; one plastic cube (1 point) must still outweigh any time
        )
        pr = Problem(scene_from_dict(data))
        assert run_planner(pr, "ga").value == run_planner(pr, "exact").value, seed


# ------------------------------------------------------------------------ settings: limits just past and inside
@pytest.mark.parametrize(
    "field, inside, past",
    [
        ("population", (2, 100_000), (1, 100_001)),
        ("generations", (1, 1_000_000), (0, 1_000_001)),
        ("patience", (1, 1_000_000), (0, 1_000_001)),
        ("seed", (0, 2**63 - 1), (-1, 2**63)),
    ],
)
def test_ga_settings_accept_their_limits_and_refuse_one_past_them_by_name(field, inside, past):
    lo, hi = inside
    for ok in inside:
        assert getattr(GAPaperOptions(**{field: ok}), field) == ok
    for bad in (*past, True, lo + 0.5, str(lo)):  # a bool or a fraction is no whole number, nor is text
        with pytest.raises(PlannerError, match=f"^{field} must be a whole number from {lo} to {hi}, got"):
            GAPaperOptions(**{field: bad})


@pytest.mark.parametrize("field", ["mutation_rate", "crossover_rate"])
def test_ga_rates_accept_0_and_1_and_refuse_what_is_past_them_or_not_a_number(field):
    for ok in (0.0, 1.0, 0, 1):
        assert getattr(GAPaperOptions(**{field: ok}), field) == ok
    for bad in (-1e-9, 1.000001, True, "0.5"):
        with pytest.raises(PlannerError, match=f"^{field} must be a number from 0 to 1, got"):
            GAPaperOptions(**{field: bad})


@pytest.mark.parametrize("field, hi", [("max_states", 10**8), ("max_expansions", 10**10)])
def test_exacts_limits_are_checked_by_name_from_1_to_their_maximum(field, hi, random_problem):
    pr = random_problem(0, 3)
    assert solve_exact(pr, ExactOptions(**{field: hi})) == solve_exact(pr)
    for bad in (0, hi + 1):
        with pytest.raises(PlannerError, match=f"^{field} must be a whole number from 1 to {hi}, got"):
            solve_exact(pr, ExactOptions(**{field: bad}))


def test_exacts_work_budget_counts_every_state_and_cube_pair_it_tries_in_all(random_problem):
    """Two cubes: 2 pairs from the start, then one per state of the first layer (a state per cube that can
    be met first); the budget is a total, so exactly that many pass and one fewer is refused."""
    for seed in range(6):
        pr = random_problem(seed, 2)
        first = [i for i in range(2) if (pr.valid[i] & (pr.depart[HOME, i] >= 0.0)).any()]
        if len(first) < 2:
            continue
        total = 2 + len(first)
        assert solve_exact(pr, ExactOptions(max_expansions=total)) == solve_exact(pr)
        with pytest.raises(PlannerError, match="expansions"):
            solve_exact(pr, ExactOptions(max_expansions=total - 1))
        break
    else:
        pytest.fail("no two-cube scene where both cubes can be met first")
    one = random_problem(0, 1)
    assert solve_exact(one, ExactOptions(max_expansions=1)) == [0]  # one cube: one pair, within a budget of 1


def test_sequential_follows_the_belt_not_the_order_cubes_are_listed_in_the_file(random_problem):
    from app.planning.problem import Problem
    from app.world.random_scene import random_scene_dict
    from app.world.scene_file import scene_from_dict

    data = random_scene_dict(seed=23, n_cubes=9)
    data["cubes"] = data["cubes"][::-1]  # the file now lists the most upstream cube first
    pr = Problem(scene_from_dict(data))
    ids = [c["id"] for c in data["cubes"]]
    arrival = [ids.index(cid) for cid in arrival_order_from_geometry(data)]
    assert arrival != list(range(9))
    res = run_planner(pr, "sequential")
    assert list(res.order) == [pk.cube for pk in pr.decode(arrival).picks]
    assert res.cube_ids(pr) == run_planner(random_problem(23), "sequential").cube_ids(random_problem(23))


def test_exact_says_where_its_budget_ran_out_and_reports_progress_layer_by_layer(random_problem):
    pr = random_problem(0)
    with pytest.raises(
        PlannerError, match=r"^exact: 9 cubes need more than 1 expansions \(at pick 1\); this scene is "
    ):
        solve_exact(pr, ExactOptions(max_expansions=1))
    with pytest.raises(
        PlannerError, match=r"^exact: 9 cubes need more than 1 states per layer \(layer 1 has \d+\); "
    ):
        solve_exact(pr, ExactOptions(max_states=1))
    assert solve_exact(random_problem(0, 1), ExactOptions(max_states=1)) == [0]  # one state in its one layer
    calls: list[tuple[float, float]] = []
    order = solve_exact(pr, progress=lambda *a: calls.append(a))
    fractions, values = zip(*calls, strict=True)
    assert list(fractions) == [(d + 1) / 9 for d in range(len(calls))]
    assert list(values) == sorted(values) and values[-1] == pr.decode(order).value


def test_the_paper_ga_pads_short_chromosomes_with_no_cube_at_all(random_problem):
    """Padding must add no pick: a padded gene (-1) is skipped, so a chromosome is worth what it decodes to."""
    from app.planning.ga_paper import pad

    pr = random_problem(22)
    chromosomes = [np.array([4]), np.array([1, 0]), np.arange(9)]
    padded = pad(chromosomes, 9)
    assert padded[0].tolist() == [4] + [-1] * 8 and padded[1].tolist() == [1, 0] + [-1] * 7
    assert pr.evaluate(padded).tolist() == [pr.decode(c).value for c in chromosomes]
