"""Our GA, the default planner: a memetic GA on permutations, seeded with the dispatching rules.

Why permutations: decoding skips cubes that can no longer be met, and a cube at the end of the order
can only add value, so every variable-length plan is the prefix of some permutation that decodes to at
least its value. Fixed length makes order crossover (OX) and insert/swap mutations exact and cheap.
What makes it fast: the whole population, and the whole insert-and-swap neighbourhood of the best
plan, are each evaluated in one vectorised call on the precomputed tables (a neighbour from its first
changed place on); ties in value go to the plan that frees the arm earliest, which keeps the search
moving across plateaus of equal value. A line replans with a smaller search (`LINE_OPTIONS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.planning.base import GAParams, Progress, check_int, complete
from app.planning.heuristics import greedy, sequential, spt
from app.planning.operators import (
    first_distinct,
    insert_mutation,
    neighbourhood_columns,
    neighbourhood_maps,
    order_crossover,
    swap_mutation,
)
from app.planning.problem import Problem

# Values are compared on a grid of total / VALUE_LEVELS (whatever the scene's scale of values), and
# among plans of equal value the one that frees the arm earliest is fitter.
VALUE_LEVELS = 1e9


@dataclass(frozen=True, kw_only=True)
class GAOptions(GAParams):
    """Defaults tuned on random paper-like scenes (benchmarks/bench_planners.py)."""

    population: int = 24
    generations: int = 60
    mutation_rate: float = 0.4
    crossover_rate: float = 0.9
    patience: int = 6
    local_search: bool = True
    kicks: int = 2  # per generation: perturb the best plan by two random moves, climb, keep if no worse
    # The climb's moves: None, every insert and swap; else those within this many places, and every cube
    # moved to the end (`app.planning.operators.neighbourhood_maps`).
    window: int | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("kicks", self.kicks, 0, 1000)
        if self.window is not None:
            check_int("window", self.window, 1, 1_000_000)


# The line's replan preset (app.line.policy; goal: p99 <= 20 ms at 15-25 known cubes, <= 50 ms at 30-50). A
# line commits only the first pick of a plan and replans at the next, so it searches less than a batch plan:
# no kicks (they were 59-86 % of a replan), patience 3, and climbs over moves within 12 places (plus every
# cube moved to the end), the whole neighbourhood up to 13 cubes. Measured side by side (2 cores, 2026-12-19,
# benchmarks/bench_line.py): replan CPU p50 / p99 7.6 / 13.8 ms at 15-25 known (default 52 / 132) and
# 15.2 / 33.3 ms at 30-50 (default 180 / 648); online / hindsight 0.9809 against the default's 0.9810 on 40
# streams of line.json; independent robots of line-2 0.7 % less value, line-scara 0.5 % less; ga / exact from
# arbitrary start states 0.981 (default 0.996): a weaker batch planner, as good a replanner.
LINE_OPTIONS = GAOptions(kicks=0, patience=3, window=12)


class _Fitness:
    """Lexicographic (value, then earliest end) folded into one float: a whole-number value level minus
    a tie-break below one half, so no difference in end time can outweigh any difference in value."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.per_level = VALUE_LEVELS / max(float(problem.values.sum()), 1e-300)
        self.end_scale = 2.0 * (problem.latest_finish + 1.0)

    def __call__(self, pop: np.ndarray) -> np.ndarray:
        return self.fold(*self.problem.evaluate_with_end_time(pop))

    def fold(self, value: np.ndarray, end: np.ndarray) -> np.ndarray:
        return np.round(value * self.per_level) - end / self.end_scale


def _climb(fitness: _Fitness, perm: np.ndarray, fit: float, window: int | None = None) -> tuple[np.ndarray, float]:
    """Best-improvement hill climbing over the insert moves and swaps (within `window`), each round one batch."""
    n = len(perm)
    if window is not None and window >= n - 1:
        window = None  # the whole neighbourhood: one cache entry per plan length
    maps = neighbourhood_maps(n, window)
    by_first, columns, first = neighbourhood_columns(n, window)
    f = np.empty(len(maps))
    while True:
        # The neighbours place by place, in order of their first move: each is evaluated from there on.
        f[by_first] = fitness.fold(*fitness.problem.evaluate_move_columns(perm, columns, first, places=True))
        k = int(np.argmax(f))
        if f[k] <= fit + 1e-12:
            return perm, fit
        perm, fit = perm[maps[k]], float(f[k])


def ga(problem: Problem, options: GAOptions, progress: Progress | None = None) -> tuple[list[int], list[float]]:
    """(best order, best value after each generation)."""
    rng = np.random.default_rng(options.seed)
    n, P = problem.n_cubes, options.population
    if n == 1:
        return [0], [float(problem.evaluate(np.zeros((1, 1), dtype=int))[0])]
    fitness = _Fitness(problem)
    seeds = [complete(problem, rule(problem)) for rule in (sequential, greedy, spt)]
    pop = np.array((seeds + [rng.permutation(n) for _ in range(P)])[:P])
    fit = fitness(pop)
    b = int(np.argmax(fit))
    best, best_fit = pop[b].copy(), float(fit[b])
    if options.local_search:
        best, best_fit = _climb(fitness, best, best_fit, options.window)
    if progress is not None:
        progress(0.0, float(problem.evaluate(best[None, :])[0]))
    history: list[float] = []
    stall = 0
    for g in range(options.generations):
        # Binary tournaments, then OX and one mutation per child. The population may hold fewer than P
        # distinct plans (a scene of a few cubes has only so many); P children are bred all the same.
        duel = rng.integers(len(pop), size=(P, 2))
        parents = np.where(fit[duel[:, 0]] >= fit[duel[:, 1]], duel[:, 0], duel[:, 1])
        children = np.empty((P, n), dtype=pop.dtype)
        for c in range(P):
            a, b2 = pop[parents[c]], pop[parents[(c + 1) % P]]
            child = order_crossover(a, b2, rng) if rng.random() < options.crossover_rate else a.copy()
            if rng.random() < options.mutation_rate:
                child = insert_mutation(child, rng) if rng.random() < 0.5 else swap_mutation(child, rng)
            children[c] = child
        child_fit = fitness(children)
        # (mu + lambda) survival of distinct plans, the best plan always among them.
        merged = np.vstack([pop, children, best[None, :]])
        merged_fit = np.concatenate([fit, child_fit, [best_fit]])
        first = first_distinct(merged)
        keep = first[np.argsort(-merged_fit[first], kind="stable")][:P]
        pop, fit = merged[keep], merged_fit[keep]
        improved = fit[0] > best_fit + 1e-12
        if improved:
            best, best_fit = pop[0].copy(), float(fit[0])
            if options.local_search:
                best, best_fit = _climb(fitness, best, best_fit, options.window)
        if options.local_search:
            # Iterated local search: the optimum is often two or three moves from a local one.
            for _ in range(options.kicks):
                kicked = best
                for _ in range(2):
                    kicked = insert_mutation(kicked, rng) if rng.random() < 0.5 else swap_mutation(kicked, rng)
                kicked, kicked_fit = _climb(fitness, kicked, float(fitness(kicked[None, :])[0]), options.window)
                if kicked_fit > best_fit + 1e-12:
                    improved = True
                if kicked_fit >= best_fit - 1e-12:
                    best, best_fit = kicked, kicked_fit
        pop[0], fit[0] = best, best_fit
        history.append(float(problem.evaluate(best[None, :])[0]))
        stall = 0 if improved else stall + 1
        if progress is not None:
            progress((g + 1) / options.generations, history[-1])
        if stall >= options.patience:
            break
    return [int(x) for x in best], history
