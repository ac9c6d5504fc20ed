"""The coordinated planner of a cell: a memetic GA over assignment (a robot per cube) and order.

Encoding (`plan_cell`): a permutation of all cubes plus a robot gene per cube; robot r's plan is the
permutation filtered to the cubes whose gene is r. A cube given to a robot that cannot meet it is skipped at
no cost (decoding skips it and the arm does not move), so "nobody" needs no gene and, as in the single-robot
GA, every plan is reachable. Chosen over a permutation with R-1 separator genes because there the position of
a cube decides both its robot and its order, so order crossover scrambles assignments and moving a cube to
another robot means dragging it across a separator; with a gene per cube, uniform crossover passes on each
cube's robot (mostly a property of the cube: where it is, when it passes) and OX passes on the relative order.
The population is evaluated in one vectorised call per robot (its filtered orders, -1 padded); it starts
from the rule-made seeds (`app.planning.cell.seeds`) and climbs (`app.planning.cell.search`).
With one robot, `plan_cell` is the single-robot GA (`app.planning.ga`) with the same settings.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.planning.base import PlannerError, check_int
from app.planning.cell.evaluate import EPS, Cell, picked
from app.planning.cell.plan import CellPlan, cell_plan, check_cell
from app.planning.cell.search import climb, kick
from app.planning.cell.seeds import rule_seeds
from app.planning.ga import GAOptions, ga
from app.planning.operators import first_distinct, insert_mutation, order_crossover, swap_mutation
from app.planning.problem import Problem


@dataclass(frozen=True, kw_only=True)
class CellGAOptions(GAOptions):
    """Settings of the coordinated GA: the single-robot GA's (so it searches as hard), plus multi-start.

    The `seed` field (from GAParams) is not used: `plan_cell` takes its seed as an argument.
    """

    starts: int = 3  # climb from this many of the best distinct rule-made plans before the first generation

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("starts", self.starts, 1, 1000)


# The line's replan preset (goal: p99 <= 50 ms with two robots and about 40 known cubes): the rule seeds,
# one climb from the best of them and one generation, no kicks. Measured on two-robot cells (2 cores,
# benchmarks/bench_cell_planner.py, 2026-12-17): at 40 cubes 0.977 of the default's value at median 40 ms,
# p99 59 ms (the goal is missed there; the default takes 311 / 666 ms); at 20-30 cubes p99 23-25 ms.
LINE_OPTIONS = CellGAOptions(population=8, generations=1, patience=1, kicks=0, starts=1)


def plan_cell(problems: Sequence[Problem], *, seed: int = 0, options: CellGAOptions | None = None) -> CellPlan:
    """The coordinated plan of a cell: a memetic GA over assignment (a robot per cube) and order. Same seed,
    same plan; it stops on generations or patience, never on the clock."""
    t0 = time.perf_counter()
    check_cell(problems)
    opts = options or CellGAOptions()
    check_int("seed", seed, 0, 2**63 - 1)
    R, n = len(problems), problems[0].n_cubes
    if n == 0:
        return cell_plan(problems, [[] for _ in problems], t0, ())
    if R == 1:
        single = GAOptions(
            population=opts.population,
            generations=opts.generations,
            mutation_rate=opts.mutation_rate,
            crossover_rate=opts.crossover_rate,
            patience=opts.patience,
            local_search=opts.local_search,
            kicks=opts.kicks,
            seed=seed,
        )
        order, single_history = ga(problems[0], single)
        return cell_plan(problems, [order], t0, single_history)
    rng = np.random.default_rng(seed)
    cell = Cell(problems)
    P = opts.population
    base_genes = np.zeros(n, dtype=int)
    seeded = [cell.to_perm(s, base_genes) for s in rule_seeds(cell)]
    randoms = [(rng.permutation(n), rng.integers(R, size=n)) for _ in range(P)]
    members = (seeded + randoms)[: max(P, len(seeded))]
    perms = np.array([m[0] for m in members])
    genes = np.array([m[1] for m in members])
    fit = cell.fitness(perms, genes)
    b = int(np.argmax(fit))
    best_p, best_g, best_fit = perms[b].copy(), genes[b].copy(), float(fit[b])

    def polish(perm: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        p2, g2 = cell.to_perm(climb(cell, cell.to_seqs(perm, g)), g)
        return p2, g2, float(cell.fitness(p2[None], g2[None])[0])

    if opts.local_search:
        # Multi-start: the rules' plans climb to different local optima, so climb the best few of them.
        first = first_distinct(np.hstack([perms, genes]))
        for m in first[np.argsort(-fit[first], kind="stable")][: opts.starts]:
            perms[m], genes[m], fit[m] = polish(perms[m], genes[m])
            if fit[m] > best_fit + EPS:
                best_p, best_g, best_fit = perms[m].copy(), genes[m].copy(), float(fit[m])
    history: list[float] = []
    stall = 0
    for _ in range(opts.generations):
        duel = rng.integers(len(perms), size=(P, 2))
        parents = np.where(fit[duel[:, 0]] >= fit[duel[:, 1]], duel[:, 0], duel[:, 1])
        kids_p = np.empty((P, n), dtype=int)
        kids_g = np.empty((P, n), dtype=int)
        for c in range(P):
            a, b2 = parents[c], parents[(c + 1) % P]
            if rng.random() < opts.crossover_rate:
                child = order_crossover(perms[a], perms[b2], rng) if n >= 2 else perms[a].copy()
                g = np.where(rng.random(n) < 0.5, genes[a], genes[b2])
            else:
                child, g = perms[a].copy(), genes[a].copy()
            if rng.random() < opts.mutation_rate:
                u = rng.random()
                if n >= 2 and u < 1 / 3:
                    child = insert_mutation(child, rng)
                elif n >= 2 and u < 2 / 3:
                    child = swap_mutation(child, rng)
                else:
                    g = g.copy()
                    g[int(rng.integers(n))] = int(rng.integers(R))
            kids_p[c], kids_g[c] = child, g
        kid_fit = cell.fitness(kids_p, kids_g)
        # (mu + lambda) survival of distinct plans, the best plan always among them.
        m_p = np.vstack([perms, kids_p, best_p[None]])
        m_g = np.vstack([genes, kids_g, best_g[None]])
        m_fit = np.concatenate([fit, kid_fit, [best_fit]])
        first = first_distinct(np.hstack([m_p, m_g]))
        keep = first[np.argsort(-m_fit[first], kind="stable")][:P]
        perms, genes, fit = m_p[keep], m_g[keep], m_fit[keep]
        improved = fit[0] > best_fit + EPS
        if improved:
            best_p, best_g, best_fit = perms[0].copy(), genes[0].copy(), float(fit[0])
            if opts.local_search:
                cand = polish(best_p, best_g)
                if cand[2] >= best_fit - EPS:
                    best_p, best_g, best_fit = cand
        if opts.local_search:
            # Iterated local search: the optimum is often two or three moves from a local one.
            for _ in range(opts.kicks):
                kicked = kick(cell, cell.to_seqs(best_p, best_g), rng)
                kp, kg = cell.to_perm(climb(cell, kicked), best_g)
                kf = float(cell.fitness(kp[None], kg[None])[0])
                if kf > best_fit + EPS:
                    improved = True
                if kf >= best_fit - EPS:
                    best_p, best_g, best_fit = kp, kg, kf
        perms[0], genes[0], fit[0] = best_p, best_g, best_fit
        v, _ = cell.population(best_p[None], best_g[None])
        history.append(float(v[0]))
        stall = 0 if improved else stall + 1
        if stall >= opts.patience:
            break
    seqs = [[int(c) for c in best_p if best_g[c] == r] for r in range(R)]
    return cell_plan(problems, seqs, t0, history)


def repair_cell(problems: Sequence[Problem], seqs: Sequence[Sequence[int]]) -> CellPlan:
    """The plan of a cell climbed from `seqs` (each robot's order over disjoint cubes; a cube in none is free
    to take): the repair of a plan that stood until the line did what it had not foreseen (a new cube, a
    delayed pick), in place of a search from the rule seeds. Deterministic: no seed."""
    t0 = time.perf_counter()
    check_cell(problems)
    if len(seqs) != len(problems):
        raise PlannerError(f"seqs: one order per robot ({len(problems)}), got {len(seqs)}")
    flat = [int(c) for s in seqs for c in s]
    if len(flat) != len(set(flat)) or not all(0 <= c < problems[0].n_cubes for c in flat):
        raise PlannerError("seqs: the robots' orders must be disjoint and name cubes of the problems")
    start = [np.array(picked(p, s), dtype=int) for p, s in zip(problems, seqs, strict=True)]
    climbed = climb(Cell(problems), start)
    return cell_plan(problems, [[int(c) for c in s] for s in climbed], t0, ())
