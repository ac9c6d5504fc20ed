"""The paper's GA, as its Algorithm 1 and Table 1 describe it.

Variable-length chromosomes of distinct cube ids; fitness is the value sorted when the genes are
decoded in order (genes that can no longer be met are skipped); each generation draws two parents by
fitness-proportional selection, crosses them at one point, mutates each child with probability
`mutation_rate` and puts the children in place of the two least fit (steady state). It stops after
`generations` or when the best fitness has not improved for `patience` generations.

Table 1 lists "Iteration 80" beside 110 generations. We read it as that patience: the paper stops
"after 110 generations or when no significant improvement in fitness was observed over successive
iterations", and Algorithm 1 makes one steady-state step per generation, so iterations are
generations. The paper gives no crossover rate; Algorithm 1 always crosses, hence 1.0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.planning.base import GAParams, Progress
from app.planning.operators import paper_mutation, random_chromosome, single_point_crossover
from app.planning.problem import Problem


@dataclass(frozen=True, kw_only=True)
class GAPaperOptions(GAParams):
    """Table 1's parameters."""

    population: int = 20
    generations: int = 110
    mutation_rate: float = 0.15
    crossover_rate: float = 1.0
    patience: int = 80


def pad(chromosomes: list[np.ndarray], n: int) -> np.ndarray:
    out = np.full((len(chromosomes), n), -1, dtype=int)
    for r, c in enumerate(chromosomes):
        out[r, : len(c)] = c
    return out


def ga_paper(
    problem: Problem, options: GAPaperOptions, progress: Progress | None = None
) -> tuple[list[int], list[float]]:
    """(best order, best value after each generation)."""
    rng = np.random.default_rng(options.seed)
    n = problem.n_cubes
    pop = [random_chromosome(n, rng) for _ in range(options.population)]
    fit = problem.evaluate(pad(pop, n))
    b = int(np.argmax(fit))
    best, best_fit = pop[b].copy(), float(fit[b])
    history: list[float] = []
    stall = 0
    for g in range(options.generations):
        total = fit.sum()
        weights = fit / total if total > 0 else None  # all zero: draw uniformly
        i1, i2 = rng.choice(len(pop), 2, p=weights)
        if rng.random() < options.crossover_rate:
            c1, c2 = single_point_crossover(pop[i1], pop[i2], rng)
        else:
            c1, c2 = pop[i1].copy(), pop[i2].copy()
        children = [paper_mutation(c, n, rng) if rng.random() < options.mutation_rate else c for c in (c1, c2)]
        child_fit = problem.evaluate(pad(children, n))
        worst = np.argsort(fit, kind="stable")[:2]
        for slot, child, f in zip(worst, children, child_fit, strict=True):
            pop[slot], fit[slot] = child, f
        improved = False
        for child, f in zip(children, child_fit, strict=True):
            if f > best_fit:
                best, best_fit, improved = child.copy(), float(f), True
        history.append(best_fit)
        stall = 0 if improved else stall + 1
        if progress is not None and g % 10 == 0:
            progress((g + 1) / options.generations, best_fit)
        if stall >= options.patience:
            break
    return [int(x) for x in best], history
