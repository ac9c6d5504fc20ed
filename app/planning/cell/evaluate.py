"""How good a cell plan is: the robots' sequences evaluated in one vectorised call per robot.

The fitness is lexicographic (total value, then the smaller sum of squared ends); plans move between two
forms, the GA's permutation with a robot gene per cube and the local search's sequence per robot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from app.planning.base import arrival_order
from app.planning.ga import VALUE_LEVELS
from app.planning.problem import Problem

EPS = 1e-12  # a fitness must beat another by more than this to count as better (float noise is no gain)


def picked(problem: Problem, order: Sequence[int] | np.ndarray) -> list[int]:
    """The cubes of `order` that the robot really picks (the rest it skips at no cost)."""
    t_free, source, out = problem.start.t_free, problem.start.source, []
    for i in order:
        finish, _ = problem.earliest_finish_one(source, int(i), t_free)
        if finish < math.inf:
            out.append(int(i))
            t_free, source = finish, int(problem.cube_bin[i]) + 1
    return out


class Cell:
    """The robots' problems and the lexicographic fitness (total value, then the smaller sum of squared ends)."""

    def __init__(self, problems: Sequence[Problem]) -> None:
        self.problems = list(problems)
        self.R, self.n = len(problems), problems[0].n_cubes
        self.per_level = VALUE_LEVELS / max(max(float(p.values.sum()) for p in problems), 1e-300)
        # The tie-break: the sum over robots of the square of each one's end, counted from the earliest
        # start. Squares favour plans that share the work: a robot idle now cannot bank its idle time,
        # while one freed earlier meets the cubes still to come (the plain sum is indifferent between an
        # idle robot and a busy one). Every robot ends by its latest finish or its start, so the sum of
        # squares stays below half a value level.
        self.t0 = min(p.start.t_free for p in problems)
        ends = [max(p.latest_finish, p.start.t_free) - self.t0 for p in problems]
        self.end_scale = 2.0 * (sum(e * e for e in ends) + 1.0)
        self.arrival = arrival_order(problems[0])
        self.meetable = [p.last_depart >= p.start.t_free for p in problems]  # (N,) per robot

    def fit(self, value: np.ndarray, end: np.ndarray) -> np.ndarray:
        return np.round(value * self.per_level) - end / self.end_scale

    def robot(self, r: int, orders: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(values, ends) of robot r's orders (P, L), -1 padded; an empty plan ends at the robot's start."""
        p = self.problems[r]
        if orders.shape[1] == 0:
            P = orders.shape[0]
            value, end = np.zeros(P), np.full(P, p.start.t_free)
        else:
            value, end = p.evaluate_with_end_time(orders)
        return value, (end - self.t0) ** 2  # the tie-break's share of this robot (see __init__)

    def robot_moves(
        self, r: int, base: np.ndarray, orders: np.ndarray, first: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """`robot(r, orders)` for orders that each agree with `base` before their place `first`."""
        value, end = self.problems[r].evaluate_moves(base, orders, first)
        return value, (end - self.t0) ** 2

    def population(self, perms: np.ndarray, genes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(values, ends) summed over robots of plans (P, N) permutations with (P, N) robot genes per cube."""
        P = perms.shape[0]
        gene_at = np.take_along_axis(genes, perms, axis=1)  # (P, N): the robot of the cube at each place
        value, end = np.zeros(P), np.zeros(P)
        for r in range(self.R):
            on = gene_at == r
            width = int(on.sum(axis=1).max()) if P else 0
            # Robot r's cubes first, in permutation order (a stable sort), then -1 padding.
            idx = np.argsort(~on, axis=1, kind="stable")[:, :width]
            orders = np.where(np.take_along_axis(on, idx, axis=1), np.take_along_axis(perms, idx, axis=1), -1)
            v, e = self.robot(r, orders)
            value += v
            end += e
        return value, end

    def fitness(self, perms: np.ndarray, genes: np.ndarray) -> np.ndarray:
        return self.fit(*self.population(perms, genes))

    # -------------------------------------------------------------------- sequences <-> permutation
    def to_seqs(self, perm: np.ndarray, genes: np.ndarray) -> list[np.ndarray]:
        """Each robot's cubes in permutation order, without those it would skip."""
        return [
            np.array(picked(self.problems[r], [int(c) for c in perm if genes[c] == r]), dtype=int)
            for r in range(self.R)
        ]

    def to_perm(
        self, seqs: Sequence[Sequence[int] | np.ndarray], genes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """A permutation (the robots' sequences, then the unassigned cubes in arrival order) and its genes.

        An unassigned cube keeps its old gene: at the end of that robot's order it can only add value.
        """
        genes = genes.copy()
        used = [int(c) for s in seqs for c in s]
        for r, s in enumerate(seqs):
            genes[np.asarray(s, dtype=int)] = r
        taken = set(used)
        rest = [c for c in self.arrival if c not in taken]
        return np.array(used + rest, dtype=int), genes
