"""The coordinated cell planner and its exact yardstick, against brute force written here with Problem.decode."""

from __future__ import annotations

import copy
import functools
import itertools

import numpy as np
import pytest

from app.paths import SCENES_DIR
from app.planning import run_planner
from app.planning.base import PlannerError
from app.planning.cell import CellGAOptions, independent_plan, plan_cell, solve_cell_exact
from app.problem import Problem, Start
from app.scene import load_scene, random_scene_dict, scene_from_dict

ADJACENT = 0.45  # m: the downstream scara4's reach starts about where the upstream one's ends
OVERLAP = 0.3  # m: their reaches share about 0.1 m of belt


@functools.cache
def cell(seed: int, n_cubes: int, shifts: tuple[float, ...] = (0.0, ADJACENT)) -> tuple[Problem, ...]:
    """Robots of scenes/scara.json shifted downstream (bins with them) over one belt and the same random cubes."""
    template = load_scene(SCENES_DIR / "scara.json")
    data = random_scene_dict(seed=seed, n_cubes=n_cubes, template=template)
    out = []
    for dx in shifts:
        d = copy.deepcopy(data)
        d["conveyor"]["length"] = round(d["conveyor"]["length"] + max(shifts), 6)  # the belt reaches them all
        d["robot"]["base_xyz"][0] += dx
        for b in d["bins"]:
            b["center_xyz"][0] += dx
        out.append(Problem(scene_from_dict(d, source=f"{d['name']}+{dx}")))
    return tuple(out)


def best_per_subset(problem: Problem) -> dict[frozenset[int], tuple[float, float]]:
    """Brute force: for every set of cubes, the best (value, -end) over every order of it, by decoding."""
    n = problem.n_cubes
    out = {}
    for k in range(n + 1):
        for subset in itertools.combinations(range(n), k):
            best = (-1.0, 0.0)
            for order in itertools.permutations(subset):
                d = problem.decode(list(order))
                end = d.cycle_time if d.picks else problem.start.t_free
                best = max(best, (d.value, -end))
            out[frozenset(subset)] = best
    return out


def brute_force(problems: tuple[Problem, ...]) -> tuple[float, float]:
    """(best total value, least sum of end times at that value) over every assignment of each cube to a robot
    or to nobody and every order of each robot's cubes."""
    tables = [best_per_subset(p) for p in problems]
    R, n = len(problems), problems[0].n_cubes
    best = (-1.0, 0.0)
    for assign in itertools.product(range(R + 1), repeat=n):  # R: nobody
        sets = [frozenset(i for i in range(n) if assign[i] == r) for r in range(R)]
        v = sum(tables[r][sets[r]][0] for r in range(R))
        e = sum(tables[r][sets[r]][1] for r in range(R))
        best = max(best, (round(v, 9), e))
    return best[0], -best[1]


def ends(problems, plan) -> float:
    return sum(d.cycle_time if d.picks else p.start.t_free for p, d in zip(problems, plan.decoded, strict=True))


def later(problems: tuple[Problem, ...], r: int, start: Start) -> tuple[Problem, ...]:
    """The same cell with robot r starting from `start`."""
    out = list(problems)
    out[r] = problems[r].view([c.id for c in problems[r].cubes], start=start)
    return tuple(out)


# --------------------------------------------------------------------------------------------- exact
@pytest.mark.parametrize(
    ("seed", "n", "shifts", "late"),
    [
        (0, 6, (0.0, ADJACENT), None),
        (1, 6, (0.0, OVERLAP), None),
        (2, 5, (0.0, 0.15), None),  # reaches mostly shared: who takes what is the whole question
        (3, 6, (0.0, OVERLAP), Start(source=2, t_free=1.5)),  # the downstream robot busy, at its wood bin
    ],
)
def test_the_exact_cell_plan_equals_brute_force_over_every_assignment_and_order(seed, n, shifts, late):
    problems = cell(seed, n, shifts)
    if late is not None:
        problems = later(problems, 1, late)
    value, end_sum = brute_force(problems)
    plan = solve_cell_exact(problems)
    assert plan.value == pytest.approx(value, abs=1e-9)
    assert ends(problems, plan) == pytest.approx(end_sum, abs=1e-9)
    assert value > max(run_planner(p, "exact").value for p in problems)  # two robots beat either alone


def test_the_exact_plan_of_three_robots_equals_brute_force():
    problems = cell(4, 5, (0.0, 0.2, 0.4))
    value, end_sum = brute_force(problems)
    plan = solve_cell_exact(problems)
    assert plan.value == pytest.approx(value, abs=1e-9)
    assert ends(problems, plan) == pytest.approx(end_sum, abs=1e-9)


def test_each_robots_exact_order_decodes_to_the_plan_it_reports():
    problems = cell(0, 6)
    plan = solve_cell_exact(problems)
    picked = [c for o in plan.orders for c in o]
    assert len(picked) == len(set(picked))
    for p, order, d in zip(problems, plan.orders, plan.decoded, strict=True):
        redo = p.decode(list(order))
        assert [pk.cube for pk in redo.picks] == list(order) and redo.value == d.value
    assert plan.value == sum(p.decode(list(o)).value for p, o in zip(problems, plan.orders, strict=True))


def test_exact_takes_max_cubes_and_refuses_one_more():
    problems = cell(0, 6)
    assert solve_cell_exact(problems, max_cubes=6).value > 0
    with pytest.raises(PlannerError, match="max_cubes"):
        solve_cell_exact(problems, max_cubes=5)


def test_one_robot_exact_equals_the_single_robot_exact():
    (p,) = cell(5, 9, (0.0,))
    assert solve_cell_exact([p]).value == run_planner(p, "exact").value


# ---------------------------------------------------------------------------------------------- plan_cell
SHARE_SEEDS = [(s, ADJACENT) for s in range(10, 16)] + [(s, OVERLAP) for s in range(20, 26)]


@functools.cache
def share_results() -> list[tuple[float, float, float, tuple[tuple[int, ...], ...]]]:
    """(GA value, exact value, best rule value, GA orders) on 12 ten-cube two-robot cells."""
    out = []
    for seed, dx in SHARE_SEEDS:
        problems = cell(seed, 10, (0.0, dx))
        ga = plan_cell(problems, seed=seed)
        rules = [independent_plan(problems, rule).value for rule in ("sequential", "greedy", "spt")]
        rules += [run_planner(p, rule).value for p in problems for rule in ("sequential", "greedy", "spt")]
        out.append((ga.value, solve_cell_exact(problems).value, max(rules), ga.orders))
    return out


def test_the_cell_ga_reaches_the_exact_optimum_on_most_small_cells():
    results = share_results()
    share = np.mean([ga >= exact - 1e-9 for ga, exact, _, _ in results])
    assert share >= 9 / 12  # measured 11 / 12 (benchmarks/bench_cell_planner.py: see the report)
    assert np.mean([ga / exact for ga, exact, _, _ in results]) >= 0.98


def test_the_cell_ga_is_never_above_the_exact_optimum_nor_below_a_rule():
    for ga, exact, rule, _ in share_results():
        assert rule - 1e-9 <= ga <= exact + 1e-9


def test_no_cube_is_in_two_robots_orders_and_each_order_decodes_to_its_value():
    for (seed, dx), (value, _, _, orders) in zip(SHARE_SEEDS, share_results(), strict=True):
        problems = cell(seed, 10, (0.0, dx))
        picked = [c for o in orders for c in o]
        assert len(picked) == len(set(picked))
        decoded = [p.decode(list(o)) for p, o in zip(problems, orders, strict=True)]
        assert [[pk.cube for pk in d.picks] for d in decoded] == [list(o) for o in orders]  # none skipped
        assert sum(d.value for d in decoded) == pytest.approx(value, abs=1e-12)


def test_three_robots_plan_disjointly_and_never_above_exact():
    problems = cell(6, 9, (0.0, 0.2, 0.4))
    ga, exact = plan_cell(problems, seed=1), solve_cell_exact(problems)
    picked = [c for o in ga.orders for c in o]
    assert len(picked) == len(set(picked)) and len(ga.orders) == 3
    assert ga.value <= exact.value + 1e-9 and ga.value >= 0.9 * exact.value


@pytest.mark.parametrize("seed", [0, 7])
def test_one_robot_plan_cell_is_the_single_robot_ga(seed):
    (p,) = cell(5, 9, (0.0,))
    single = run_planner(p, "ga", seed=seed)
    plan = plan_cell([p], seed=seed)
    assert plan.value == single.value and plan.orders == (single.order,)


def test_the_same_seed_gives_the_same_plan():
    problems = cell(10, 10)
    a, b = plan_cell(problems, seed=3), plan_cell(problems, seed=3)
    assert a.orders == b.orders and a.history == b.history


def test_a_late_downstream_robot_leaves_more_to_the_upstream_one():
    problems = cell(11, 10, (0.0, OVERLAP))
    free = plan_cell(problems, seed=0)
    busy = plan_cell(later(problems, 1, Start(source=0, t_free=4.0)), seed=0)
    assert len(busy.orders[1]) < len(free.orders[1])
    assert all(pk.t_start >= 4.0 for pk in busy.decoded[1].picks)


def test_cells_with_no_cubes_give_empty_plans():
    problems = tuple(p.view([], start=Start()) for p in cell(0, 6))
    for plan in (plan_cell(problems), solve_cell_exact(problems)):
        assert plan.orders == ((), ()) and plan.value == 0.0


def test_one_cube_goes_to_one_robot():
    problems = tuple(p.view([p.cubes[0].id], start=Start()) for p in cell(0, 6))
    assert plan_cell(problems).value == solve_cell_exact(problems).value > 0
    assert sum(len(o) for o in plan_cell(problems).orders) == 1


def test_problems_over_different_cubes_are_refused_by_name():
    a, b = cell(0, 6)
    with pytest.raises(PlannerError, match=r"problems\[1\]"):
        plan_cell([a, b.view([c.id for c in b.cubes][::-1], start=Start())])
    with pytest.raises(PlannerError, match="problems"):
        plan_cell([a] * 5)


def test_bad_options_are_refused_by_name():
    with pytest.raises(PlannerError, match="kicks"):
        CellGAOptions(kicks=-1)
    with pytest.raises(PlannerError, match="seed"):
        plan_cell(cell(0, 6), seed=-1)
