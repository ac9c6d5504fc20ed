"""The planners' registry: every planner behind one call, `run_planner(problem, name, ...)` -> PlanResult.

sequential, greedy and spt are dispatching rules; ga-paper is the paper's GA as written; ga is ours
(the default); exact is the dynamic programme every other planner is measured against.
"""

from __future__ import annotations

import time
from typing import Any

from app.planning.base import PlannerError, PlanResult, Progress
from app.planning.problem import Problem

PLANNER_NAMES: tuple[str, ...] = ("sequential", "greedy", "spt", "ga-paper", "ga", "exact")
DEFAULT_PLANNER = "ga"
GA_PLANNERS = ("ga-paper", "ga")


def ga_defaults(name: str) -> dict[str, Any]:
    """The GA parameters a planner uses when none are given (population, generations, rates)."""
    from app.planning.ga import GAOptions
    from app.planning.ga_paper import GAPaperOptions

    opts = GAPaperOptions() if name == "ga-paper" else GAOptions()
    return {
        "population": opts.population,
        "generations": opts.generations,
        "mutation_rate": opts.mutation_rate,
        "crossover_rate": opts.crossover_rate,
    }


def run_planner(
    problem: Problem,
    name: str = DEFAULT_PLANNER,
    *,
    seed: int = 0,
    population: int | None = None,
    generations: int | None = None,
    mutation_rate: float | None = None,
    crossover_rate: float | None = None,
    progress: Progress | None = None,
) -> PlanResult:
    """Plan with planner `name`; GA parameters left None take the planner's defaults. Same seed, same plan."""
    if name not in PLANNER_NAMES:
        raise PlannerError(f"unknown planner {name!r} (known: {', '.join(PLANNER_NAMES)})")
    ga_args: dict[str, Any] = {
        k: v
        for k, v in dict(
            population=population,
            generations=generations,
            mutation_rate=mutation_rate,
            crossover_rate=crossover_rate,
        ).items()
        if v is not None
    }
    if ga_args and name not in GA_PLANNERS:
        raise PlannerError(
            f"GA parameters ({', '.join(sorted(ga_args))}) apply only to the GA planners, not to {name}"
        )
    history: list[float] = []
    params: dict[str, Any] = {}
    t0 = time.perf_counter()
    if name == "sequential":
        from app.planning.heuristics import sequential

        order = sequential(problem)
    elif name == "greedy":
        from app.planning.heuristics import greedy

        order = greedy(problem)
    elif name == "spt":
        from app.planning.heuristics import spt

        order = spt(problem)
    elif name == "exact":
        from app.planning.exact import solve_exact

        order = solve_exact(problem, progress=progress)
    elif name == "ga-paper":
        from app.planning.ga_paper import GAPaperOptions, ga_paper

        paper_opts = GAPaperOptions(seed=seed, **ga_args)
        order, history = ga_paper(problem, paper_opts, progress=progress)
        params = paper_opts.params()
    else:
        from app.planning.ga import GAOptions, ga

        opts = GAOptions(seed=seed, **ga_args)
        order, history = ga(problem, opts, progress=progress)
        params = opts.params()
    decoded = problem.decode(order)
    plan_time = time.perf_counter() - t0
    return PlanResult(
        planner=name,
        seed=seed if name in GA_PLANNERS else None,
        params=params,
        order=tuple(pk.cube for pk in decoded.picks),
        decoded=decoded,
        plan_time_s=plan_time,
        history=tuple(history),
    )
