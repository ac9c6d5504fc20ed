"""The coordinated cell planner and its exact yardstick, against brute force written here with Problem.decode."""

from __future__ import annotations

import copy
import functools
import itertools
import re

import numpy as np
import pytest

from app.paths import SCENES_DIR
from app.planning import run_planner
from app.planning.base import PlannerError
from app.planning.cell import LINE_OPTIONS, CellGAOptions, independent_plan, plan_cell, solve_cell_exact
from app.planning.problem import Problem, ProblemSettings, Start
from app.world.random_scene import random_scene_dict
from app.world.scene_file import load_scene, scene_from_dict

# The scara4's reach along the belt is 0.31-0.55 m long depending on the lane (the cube's lateral offset).
ADJACENT = 0.45  # m: the downstream reach starts about where the upstream one ends (far lane: a gap)
OVERLAP = 0.3  # m: their reaches share 0.01-0.26 m of belt, by lane


@functools.cache
def cell(
    seed: int, n_cubes: int, shifts: tuple[float, ...] = (0.0, ADJACENT), last_dt: float | None = None
) -> tuple[Problem, ...]:
    """Robots of scenes/scara.json shifted downstream (bins with them) over one belt and the same random cubes;
    `last_dt`: the last robot's own planning grid (s)."""
    template = load_scene(SCENES_DIR / "scara.json")
    data = random_scene_dict(seed=seed, n_cubes=n_cubes, template=template)
    out = []
    for dx in shifts:
        d = copy.deepcopy(data)
        d["conveyor"]["length"] = round(d["conveyor"]["length"] + max(shifts), 6)  # the belt reaches them all
        d["robot"]["base_xyz"][0] += dx
        for b in d["bins"]:
            b["center_xyz"][0] += dx
        settings = ProblemSettings(grid_dt=last_dt) if dx == shifts[-1] else None
        out.append(Problem(scene_from_dict(d, source=f"{d['name']}+{dx}"), settings=settings))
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
    ("seed", "n", "shifts", "late", "dt"),
    [
        (0, 6, (0.0, ADJACENT), None, None),
        pytest.param(1, 6, (0.0, OVERLAP), None, None, marks=pytest.mark.slow),
        (2, 5, (0.0, 0.15), None, None),  # reaches mostly shared: who takes what is the whole question
        # the downstream robot busy, at its wood bin
        pytest.param(3, 6, (0.0, OVERLAP), Start(source=2, t_free=1.5), None, marks=pytest.mark.slow),
        # the downstream robot on a coarser grid than its own 0.02 s
        pytest.param(5, 6, (0.0, OVERLAP), None, 0.04, marks=pytest.mark.slow),
    ],
)
def test_the_exact_cell_plan_equals_brute_force_over_every_assignment_and_order(seed, n, shifts, late, dt):
    problems = cell(seed, n, shifts, dt)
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
def share_results() -> list[tuple[float, float, float, tuple[tuple[int, ...], ...], float]]:
    """(GA value, exact value, best rule value, GA orders, line preset value) on 12 ten-cube two-robot cells."""
    out = []
    for seed, dx in SHARE_SEEDS:
        problems = cell(seed, 10, (0.0, dx))
        ga = plan_cell(problems, seed=seed)
        rules = [independent_plan(problems, rule).value for rule in ("sequential", "greedy", "spt")]
        rules += [run_planner(p, rule).value for p in problems for rule in ("sequential", "greedy", "spt")]
        line = plan_cell(problems, seed=seed, options=LINE_OPTIONS).value
        out.append((ga.value, solve_cell_exact(problems).value, max(rules), ga.orders, line))
    return out


@pytest.mark.slow
def test_the_cell_ga_reaches_the_exact_optimum_on_most_small_cells():
    results = share_results()
    share = np.mean([ga >= exact - 1e-9 for ga, exact, *_ in results])
    assert share >= 9 / 12  # measured 11 / 12 (benchmarks/bench_cell_planner.py: see the report)
    assert np.mean([ga / exact for ga, exact, *_ in results]) >= 0.98


@pytest.mark.slow
def test_the_cell_ga_is_never_above_the_exact_optimum_nor_below_a_rule():
    for ga, exact, rule, _, line in share_results():
        assert rule - 1e-9 <= ga <= exact + 1e-9
        assert rule - 1e-9 <= line <= exact + 1e-9  # the line preset keeps every rule seed


@pytest.mark.slow
def test_no_cube_is_in_two_robots_orders_and_each_order_decodes_to_its_value():
    for (seed, dx), (value, _, _, orders, _) in zip(SHARE_SEEDS, share_results(), strict=True):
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
    for options in (None, LINE_OPTIONS):
        a, b = plan_cell(problems, seed=3, options=options), plan_cell(problems, seed=3, options=options)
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


# ------------------------------------------------------------------------------------------- the climb
def cell_score(problems, seqs) -> tuple[float, float]:
    """(total value, -sum of squared ends) of the robots' sequences, by decoding each: a robot's end counts
    from the earliest start of any robot (an idle robot ends at its own start)."""
    ds = [p.decode(list(s)) for p, s in zip(problems, seqs, strict=True)]
    t0 = min(p.start.t_free for p in problems)
    ends = [d.cycle_time if d.picks else p.start.t_free for p, d in zip(problems, ds, strict=True)]
    return round(sum(d.value for d in ds), 9), -sum((e - t0) ** 2 for e in ends)


def neighbours(seqs: list[list[int]], n: int):
    """Every plan one move away, written out by hand: an insert or swap within a robot; a cube (from its
    robot or from nobody) inserted anywhere in another robot, or put in place of one of that robot's cubes;
    two robots exchanging a cube each, in place."""
    R = len(seqs)
    owner = {c: r for r, s in enumerate(seqs) for c in s}
    for r, s in enumerate(seqs):
        for i, j in itertools.permutations(range(len(s)), 2):
            moved = s[:i] + s[i + 1 :]
            yield [x if q != r else moved[:j] + [s[i]] + moved[j:] for q, x in enumerate(seqs)]
            swapped = list(s)
            swapped[i], swapped[j] = s[j], s[i]
            yield [x if q != r else swapped for q, x in enumerate(seqs)]
    for c in range(n):
        q = owner.get(c)
        for r in range(R):
            if r == q:
                continue
            rest = [[x for x in s if x != c] for s in seqs]
            for j in range(len(seqs[r]) + 1):
                yield [x if k != r else x[:j] + [c] + x[j:] for k, x in enumerate(rest)]
            for p in range(len(seqs[r])):
                yield [x if k != r else x[:p] + [c] + x[p + 1 :] for k, x in enumerate(rest)]
                if q is not None:
                    swapped = [list(x) for x in seqs]
                    swapped[q][seqs[q].index(c)], swapped[r][p] = seqs[r][p], c
                    yield swapped


@pytest.mark.parametrize(
    ("seed", "dx", "rule", "on", "late"),
    [
        (30, ADJACENT, "greedy", 0, None),
        pytest.param(31, OVERLAP, "spt", 1, None, marks=pytest.mark.slow),
        pytest.param(32, OVERLAP, "sequential", 0, None, marks=pytest.mark.slow),
        pytest.param(33, 0.15, "greedy", 1, None, marks=pytest.mark.slow),
        # The downstream robot busy until some of the upstream robot's cubes have passed it: it cannot
        # meet them, so it can take them in no move (an exchange offering them must not be considered).
        (34, 0.15, "greedy", 0, 2.5),
        pytest.param(35, OVERLAP, "greedy", 0, 3.0, marks=pytest.mark.slow),
    ],
)
def test_the_climb_ends_where_no_single_move_written_out_by_hand_improves_the_plan(seed, dx, rule, on, late):
    from app.planning.cell import Cell, climb

    problems = cell(seed, 10, (0.0, dx))
    if late is not None:
        problems = later(problems, 1, Start(source=0, t_free=late))
        assert any(problems[1].last_depart < late)  # some cubes are out of its reach for good
    start: list[list[int]] = [[], []]
    start[on] = list(run_planner(problems[on], rule).order)  # everything on one robot
    climbed = [[int(c) for c in s] for s in climb(Cell(problems), [np.array(s) for s in start])]
    here = cell_score(problems, climbed)
    assert here > cell_score(problems, start) and climbed[1 - on]  # it gave the other robot cubes
    tried = 0
    for other in neighbours(climbed, 10):
        tried += 1
        assert cell_score(problems, other) <= (here[0], here[1] + 1e-9), other
    assert tried > 100


# ------------------------------------------------------------------------------------------ the repair
def test_a_repair_takes_new_cubes_in_and_ends_where_no_single_move_improves_the_plan():
    """The line's repair: a plan over the cubes known before, with cubes new to it left out; climbed, it
    must sort at least what it sorted and end at a plan no move written out by hand improves."""
    from app.planning.cell import repair_cell

    problems = cell(36, 10, (0.0, OVERLAP))
    before = [[c for c in order if c < 7] for order in independent_plan(problems[:2], "greedy").orders]
    repaired = repair_cell(problems, before)
    seqs = [list(o) for o in repaired.orders]
    here = cell_score(problems, seqs)
    assert here > cell_score(problems, before)
    assert {c for s in seqs for c in s} & {7, 8, 9}  # it took new cubes in
    assert repaired.value == pytest.approx(here[0])
    tried = 0
    for other in neighbours(seqs, 10):
        tried += 1
        assert cell_score(problems, other) <= (here[0], here[1] + 1e-9), other
    assert tried > 100


@pytest.mark.parametrize(
    ("seqs", "says"),
    [
        ([[0, 1]], "one order per robot (2), got 1"),
        ([[0, 1], [1]], "disjoint"),
        ([[0], [10]], "name cubes of the problems"),
        ([[-1], []], "name cubes of the problems"),
    ],
)
def test_a_repair_from_orders_that_are_not_a_plan_is_refused(seqs, says):
    from app.planning.cell import repair_cell

    with pytest.raises(PlannerError, match=re.escape(says)):
        repair_cell(cell(36, 10, (0.0, OVERLAP)), seqs)


def test_the_cell_ga_depends_on_its_seed_and_only_on_it():
    """Seeded random members and operators: over ten seeds the searches do not all go the same way, while
    each seed gives the same plan twice."""
    problems = cell(40, 12, (0.0, OVERLAP))
    options = CellGAOptions(population=12, generations=6, patience=6, kicks=1)
    runs = {s: plan_cell(problems, seed=s, options=options) for s in range(10)}
    assert all(plan_cell(problems, seed=s, options=options).orders == runs[s].orders for s in (0, 7))
    assert len({(p.orders, p.history) for p in runs.values()}) > 1
