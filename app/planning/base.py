"""What every planner returns, and the helpers planners share."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from app.errors import SortCellError
from app.planning.problem import Decoded, Problem

# progress(fraction_done in [0, 1], best value so far); planners call it now and then, never in hot loops.
Progress = Callable[[float, float], None]


class PlannerError(SortCellError):
    """A planner was asked for something it cannot do (bad parameter, problem too large)."""


@dataclass(frozen=True, kw_only=True)
class PlanResult:
    """A plan: cube indices in pick order (only those really sorted), their schedule and its value."""

    planner: str
    seed: int | None
    params: dict[str, Any]
    order: tuple[int, ...]
    decoded: Decoded
    plan_time_s: float
    history: tuple[float, ...] = field(default=())  # GAs: best value after each generation

    @property
    def value(self) -> float:
        return self.decoded.value

    def cube_ids(self, problem: Problem) -> list[str]:
        return [problem.cubes[i].id for i in self.order]

    def record(self) -> dict[str, Any]:
        """What a robot program stores about the planner that made it."""
        return {"name": self.planner, "seed": self.seed, "params": self.params, "plan_time_s": self.plan_time_s}


@dataclass(frozen=True, kw_only=True)
class GAParams:
    """Settings every GA shares, validated on construction; subclasses set their own defaults."""

    population: int
    generations: int
    mutation_rate: float
    crossover_rate: float
    patience: int  # stop after this many generations without a better plan
    seed: int = 0

    def __post_init__(self) -> None:
        check_int("population", self.population, 2, 100_000)
        check_int("generations", self.generations, 1, 1_000_000)
        check_int("patience", self.patience, 1, 1_000_000)
        check_rate("mutation_rate", self.mutation_rate)
        check_rate("crossover_rate", self.crossover_rate)
        check_int("seed", self.seed, 0, 2**63 - 1)

    def params(self) -> dict[str, Any]:
        """The settings without the seed, as plain values; a setting left at None (not used) is left out."""
        return {k: v for k, v in asdict(self).items() if k != "seed" and v is not None}


def arrival_order(problem: Problem) -> list[int]:
    """Cube indices, most downstream (first to arrive and first to leave) first."""
    along = problem.along0
    return sorted(range(problem.n_cubes), key=lambda i: (-along[i], i))


def complete(problem: Problem, order: list[int] | tuple[int, ...]) -> np.ndarray:
    """A full permutation that starts with `order` and ends with the other cubes in arrival order."""
    seen = set(order)
    return np.array(list(order) + [i for i in arrival_order(problem) if i not in seen], dtype=int)


def dispatch(problem: Problem, choose: Callable[[np.ndarray, np.ndarray], int]) -> list[int]:
    """Build a plan one pick at a time from the start state: `choose(candidates, finish_times)` picks
    among meetable cubes."""
    left = np.ones(problem.n_cubes, dtype=bool)
    t_free, source, order = problem.start.t_free, problem.start.source, []
    while left.any():
        cand = np.flatnonzero(left)
        finish, _ = problem.earliest_finish(np.full(len(cand), source), cand, np.full(len(cand), t_free))
        ok = np.isfinite(finish)
        if not ok.any():
            break
        j = choose(cand[ok], finish[ok])
        order.append(int(j))
        left[j] = False
        t_free = float(finish[ok][list(cand[ok]).index(j)])
        source = int(problem.cube_bin[j]) + 1
    return order


def check_int(name: str, value: int, lo: int, hi: int) -> int:
    if not isinstance(value, int | np.integer) or isinstance(value, bool) or not lo <= value <= hi:
        raise PlannerError(f"{name} must be a whole number from {lo} to {hi}, got {value!r}")
    return int(value)


def check_rate(name: str, value: float) -> float:
    if not isinstance(value, int | float) or isinstance(value, bool) or not (0.0 <= float(value) <= 1.0):
        raise PlannerError(f"{name} must be a number from 0 to 1, got {value!r}")
    return float(value)
