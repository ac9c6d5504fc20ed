"""Dispatching rules: the paper's sequential baseline, value-greedy and shortest-processing-time."""

from __future__ import annotations

import numpy as np

from app.planning.base import arrival_order, dispatch
from app.planning.problem import Problem


def sequential(problem: Problem) -> list[int]:
    """The paper's baseline: pick in arrival order (most downstream first), skipping what can't be met."""
    return arrival_order(problem)


def greedy(problem: Problem) -> list[int]:
    """Next, the most valuable cube that can still be met; ties go to the pick that finishes soonest."""

    def choose(cand: np.ndarray, finish: np.ndarray) -> int:
        return int(cand[np.lexsort((finish, -problem.values[cand]))[0]])

    return dispatch(problem, choose)


def spt(problem: Problem) -> list[int]:
    """Shortest processing time first: next, the pick that finishes soonest; ties go to the higher value."""

    def choose(cand: np.ndarray, finish: np.ndarray) -> int:
        return int(cand[np.lexsort((-problem.values[cand], finish))[0]])

    return dispatch(problem, choose)
