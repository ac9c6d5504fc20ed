"""The planners held to counts and results worked out here, independently of their code: the exact DP's work
(the states it keeps per layer and the (state, cube) pairs it tries) by a plain restatement of its
dominance rule, and its optimum by that restatement's best state; the paper GA's selection by what
fitness-proportional selection implies (values matter only by their ratios; none to draw by when nothing
can be met). Written to kill the mutants the planners' own tests let live (docs/benchmarks.md, "Mutation
testing"); every case takes about a second or less."""

import copy
import math

import pytest

from app.planning import PlannerError
from app.planning.exact import MAX_CUBES, ExactOptions, solve_exact
from app.planning.ga_paper import GAPaperOptions, ga_paper
from app.planning.problem import HOME, Problem, Start
from app.world.random_scene import random_scene_dict
from app.world.scene_file import scene_from_dict


def pruned_layers(problem) -> tuple[list[int], int, tuple[float, float]]:
    """The DP restated state by state, in plain Python: (states kept per layer, (state, cube) pairs tried in
    all, best (value, -finish) over every kept state).

    A state is (cubes sorted, the arm's bin, its free time, value). Each layer extends every state of the
    last by every cube it has not sorted (one pair tried each) that can still be met; of the new states that
    agree on the cubes still alive and not sorted (a cube is alive while some pick of it may still depart,
    at the state's time or later) and on the bin, one that another beats on (value, time) - no less value
    and no later time - is dropped (of equals, one is kept). It stops after the last cube or at a layer that
    meets nothing (its pairs still tried)."""
    n = problem.n_cubes
    layer = [(frozenset(), problem.start.source, problem.start.t_free, 0.0)]
    counts, tried, best = [], 0, (0.0, -problem.start.t_free)
    for _ in range(n):
        children: dict[tuple[frozenset[int], int], list[tuple[float, float, frozenset[int]]]] = {}
        for sorted_, source, t, value in layer:
            for j in range(n):
                if j in sorted_:
                    continue
                tried += 1
                finish, _ = problem.earliest_finish_one(source, j, t)
                if not math.isfinite(finish):
                    continue
                now_sorted = sorted_ | {j}
                alive = frozenset(c for c in range(n) if c not in now_sorted and problem.last_depart[c] >= finish)
                key = (alive, int(problem.cube_bin[j]) + 1)
                children.setdefault(key, []).append((value + float(problem.values[j]), finish, now_sorted))
        if not children:
            break
        layer = []
        for (_, source), group in children.items():
            earliest = math.inf  # of the states with more value (or as much, listed before)
            for value, finish, now_sorted in sorted(group, key=lambda s: (-s[0], s[1])):
                if finish < earliest - 1e-12:
                    layer.append((now_sorted, source, finish, value))
                    earliest = finish
        counts.append(len(layer))
        best = max([best] + [(value, -t) for _, _, t, value in layer])
    return counts, tried, best


def _cases(random_problem):
    """Small random scenes of each robot, from home at 0 and from a bin later on."""
    for seed, n, robot in [(0, 7, "arm4"), (3, 9, "arm4"), (5, 8, "scara4"), (7, 8, "gantry4")]:
        problem = random_problem(seed, n, robot)
        yield problem
        ids = [c.id for c in problem.cubes]
        yield problem.view(ids[::-1], start=Start(source=1, t_free=1.0))


def test_exact_keeps_exactly_the_states_its_dominance_rule_keeps_and_tries_every_pair_once(random_problem):
    """Budgets set to the restated counts - the largest layer, the pairs in all - are met exactly: the plan is
    the same as without them, and one state or one pair fewer is refused. So the DP keeps no state its rule
    drops (nor drops one it keeps) and tries each (state, cube) pair once."""
    for problem in _cases(random_problem):
        counts, tried, _ = pruned_layers(problem)
        assert len(counts) >= 4 and max(counts) > problem.n_cubes  # a few layers, more states than cubes
        plan = solve_exact(problem)
        assert solve_exact(problem, ExactOptions(max_states=max(counts), max_expansions=tried)) == plan
        with pytest.raises(PlannerError, match="states per layer"):
            solve_exact(problem, ExactOptions(max_states=max(counts) - 1))
        with pytest.raises(PlannerError, match="expansions"):
            solve_exact(problem, ExactOptions(max_expansions=tried - 1))


def test_exacts_plan_has_the_restated_dps_best_value_and_earliest_finish(random_problem):
    for problem in _cases(random_problem):
        _, _, (value, minus_finish) = pruned_layers(problem)
        decoded = problem.decode(solve_exact(problem))
        assert decoded.value == value and decoded.picks
        assert decoded.cycle_time == pytest.approx(-minus_finish, abs=1e-12)


def test_exact_plans_nothing_when_no_cube_can_be_met_any_more(random_problem):
    """From a start after every cube has left the arm's reach, and on no cubes at all, the plan is empty."""
    problem = random_problem(0, 5)
    ids = [c.id for c in problem.cubes]
    late = problem.view(ids, start=Start(source=HOME, t_free=1000.0))
    assert all(problem.last_depart < 1000.0)
    assert solve_exact(late) == []
    assert solve_exact(problem.view([], start=Start(source=HOME, t_free=0.0))) == []


def test_exact_represents_up_to_62_cubes_and_refuses_63_by_saying_so(random_problem):
    """62 cubes fit its int64 bit masks: 62 of a paper-like scene's cubes are solved (within the default
    budget: on this belt few cubes can be met together); at 63 it refuses, naming the limit."""
    assert MAX_CUBES == 62
    problem = random_problem(0, 63)
    ids = [c.id for c in problem.cubes]
    plan = solve_exact(problem.view(ids[:62], start=Start(source=HOME, t_free=0.0)))
    assert plan and len(set(plan)) == len(plan)
    with pytest.raises(PlannerError, match="^exact: 63 cubes is more than the 62 it can represent$"):
        solve_exact(problem)


def test_the_paper_ga_runs_the_same_on_values_scaled_alike_since_it_selects_by_share_of_fitness():
    """Fitness-proportional selection draws parent k with probability fit_k / sum(fit), and replacing the two
    least fit and keeping the best compare fitnesses only: values all divided by 1024 (exactly, a power of
    two) give the same draws, the same plan and the history divided by 1024. Here every fitness, and so
    their sum, is below 1."""
    data = random_scene_dict(seed=22, n_cubes=9, robot="arm4")
    scaled = copy.deepcopy(data)
    for material in scaled["materials"].values():
        material["value"] /= 1024
    problem, small = (Problem(scene_from_dict(d, source="scaled")) for d in (data, scaled))
    assert float(small.values.sum()) < 1.0 / 20  # a population of 20 sums to less than 1
    for seed in (0, 1):
        order, history = ga_paper(problem, GAPaperOptions(seed=seed))
        small_order, small_history = ga_paper(small, GAPaperOptions(seed=seed))
        assert small_order == order
        assert small_history == [h / 1024 for h in history] and history[-1] > history[0]  # it did evolve


def test_the_paper_ga_draws_parents_uniformly_when_no_cube_can_be_met(random_problem):
    """From a start after every cube has left the arm's reach every chromosome is worth 0: there is no share
    of fitness to draw by, so parents are drawn uniformly; nothing improves, so it stops after exactly
    `patience` generations, every one with best 0, on a plan that sorts nothing."""
    problem = random_problem(22)
    late = problem.view([c.id for c in problem.cubes], start=Start(source=HOME, t_free=1000.0))
    order, history = ga_paper(late, GAPaperOptions(seed=0, patience=7))
    assert history == [0.0] * 7
    assert late.decode(order).picks == ()


def test_of_plans_equal_in_value_exact_takes_the_earliest_finish_and_then_the_fewest_picks():
    """Two cubes worth 1 and 0 (a camera's expected values can be): A at the belt's start, B nearer, so [A]
    and [B, A] are both worth 1. With B at x = -0.10 m, [B, A] meets A later than [A] alone; at -0.05 m B is
    done in time and [B, A] finishes at the same float time. Either way the plan is [A]: the earliest
    finish, then the fewest picks."""
    for x_b, tie in ((-0.10, False), (-0.05, True)):
        data = random_scene_dict(seed=3, n_cubes=2)
        data["cubes"][0]["xyz"][0], data["cubes"][1]["xyz"][0] = -0.45, x_b
        scene = scene_from_dict(data, source="ties.json")
        problem = Problem(scene, cubes=())
        problem.add(scene.cubes, values=[1.0, 0.0])
        for ids, a in ((["c1", "c2"], 0), (["c2", "c1"], 1)):
            view = problem.view(ids, start=Start())
            lone, after_b = view.decode([a]), view.decode([1 - a, a])
            assert lone.value == after_b.value == 1.0 and len(after_b.picks) == 2
            assert (lone.cycle_time == after_b.cycle_time) is tie and lone.cycle_time <= after_b.cycle_time
            assert solve_exact(view) == [a]
