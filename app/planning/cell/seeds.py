"""Rule-made cell plans: the GA's seeds, and the independent plan (each robot first come, first served).

Seeds: each robot's rules (sequential, greedy, spt) on the whole set, the same rules run independently
upstream first (each robot takes what it gets first come), and cell dispatching rules (the pick that finishes
earliest over all robots; the most valuable cube to the robot that finishes it earliest; cubes in arrival
order, each to the robot that finishes it earliest).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from app.planning.base import PlannerError, arrival_order
from app.planning.cell.evaluate import Cell, picked
from app.planning.cell.plan import CellPlan, cell_plan, check_cell
from app.planning.problem import Problem

Choose = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], int]


def _dispatch(
    problems: Sequence[Problem], robots: Sequence[int], allowed: np.ndarray, choose: Choose
) -> list[list[int]]:
    """Build the robots' plans one pick at a time: among every (robot, meetable allowed cube) pair,
    `choose(robot, cube, finish, value)` (arrays over the pairs) names the pair to commit."""
    robots = list(robots)
    n = len(allowed)
    every = np.arange(n)
    left = allowed.copy()
    seqs: list[list[int]] = [[] for _ in problems]
    # Each robot's earliest finish of every cube; only the robot that just picked needs a new row.
    finish = np.full((len(robots), n), np.inf)
    values = np.array([problems[r].values for r in robots])
    rob_of = np.repeat(np.array(robots), n)
    cube_of = np.tile(every, len(robots))

    def refresh(k: int, t: float, source: int) -> None:
        finish[k] = problems[robots[k]].earliest_finish(np.full(n, source), every, np.full(n, t))[0]

    for k, r in enumerate(robots):
        refresh(k, problems[r].start.t_free, problems[r].start.source)
    while True:
        ok = (np.isfinite(finish) & left[None, :]).ravel()
        if not ok.any():
            return seqs
        sel = np.flatnonzero(ok)
        pick = sel[choose(rob_of[sel], cube_of[sel], finish.ravel()[sel], values.ravel()[sel])]
        k, c = divmod(int(pick), n)
        r = robots[k]
        seqs[r].append(c)
        left[c] = False
        refresh(k, float(finish[k, c]), int(problems[r].cube_bin[c]) + 1)


def _lex_first(*keys: np.ndarray) -> int:
    """Index of the lexicographically least entry (keys, most significant first), as np.lexsort's first:
    each key narrows the ties of the ones before, and the first key seldom leaves any."""
    idx = np.arange(len(keys[0]))
    for key in keys:
        sub = key[idx]
        idx = idx[sub == sub.min()]
        if len(idx) == 1:
            break
    return int(idx[0])


def _cell_spt(rob: np.ndarray, cub: np.ndarray, fin: np.ndarray, val: np.ndarray) -> int:
    return _lex_first(fin, -val, cub, rob)


def _cell_greedy(rob: np.ndarray, cub: np.ndarray, fin: np.ndarray, val: np.ndarray) -> int:
    return _lex_first(-val, fin, cub, rob)


def _upstream_first(problems: Sequence[Problem]) -> list[int]:
    """Robots ordered by when cubes leave their reach (mean last departure over the cubes they can meet)."""

    def key(r: int) -> tuple[float, int]:
        ld = problems[r].last_depart
        ok = ld >= 0
        return (float(ld[ok].mean()) if ok.any() else np.inf, r)

    return sorted(range(len(problems)), key=key)


def _sub_rule(problem: Problem, allowed: np.ndarray, rule: str) -> list[int]:
    """A single-robot rule on the allowed cubes only."""
    if rule == "sequential":
        return picked(problem, [i for i in arrival_order(problem) if allowed[i]])
    # The same choices, ties included, as app.planning.heuristics.greedy and spt.
    choose = _cell_greedy if rule == "greedy" else _cell_spt
    return _dispatch([problem], [0], allowed, choose)[0]


def rule_seeds(cell: Cell) -> list[list[list[int]]]:
    """Rule-made cell plans (robots' sequences) the GA starts from."""
    P, R, n = cell.problems, cell.R, cell.n
    out: list[list[list[int]]] = []
    rules = ("sequential", "greedy", "spt")
    everything = np.ones(n, dtype=bool)
    alone = {(r, name): _sub_rule(P[r], everything, name) for r in range(R) for name in rules}
    # The whole set to one robot, each rule (the rest, at the end of robot 0's order, can only add value).
    for r in range(R):
        for name in rules:
            seqs: list[list[int]] = [[] for _ in range(R)]
            seqs[r] = alone[r, name]
            out.append(seqs)
    # Independent, upstream first: each robot runs the rule on what the robots upstream of it left.
    for name in rules:
        left = np.ones(n, dtype=bool)
        seqs = [[] for _ in range(R)]
        for k, r in enumerate(_upstream_first(P)):
            seqs[r] = alone[r, name] if k == 0 else _sub_rule(P[r], left, name)
            left[seqs[r]] = False
        out.append(seqs)
    # Cell rules: every robot at once.
    out.append(_dispatch(P, range(R), everything, _cell_spt))
    out.append(_dispatch(P, range(R), everything, _cell_greedy))
    state = [(p.start.t_free, p.start.source) for p in P]
    seqs = [[] for _ in range(R)]
    for c in arrival_order(P[0]):  # each cube in arrival order to the robot that finishes it earliest
        f = [P[r].earliest_finish_one(state[r][1], c, state[r][0])[0] for r in range(R)]
        r = int(np.argmin(f))
        if np.isfinite(f[r]):
            seqs[r].append(c)
            state[r] = (f[r], int(P[r].cube_bin[c]) + 1)
    out.append(seqs)
    return out


def independent_plan(problems: Sequence[Problem], rule: str = "greedy") -> CellPlan:
    """Each robot plans alone with a rule on what the robots upstream of it left (first come, first served)."""
    check_cell(problems)
    if rule not in ("sequential", "greedy", "spt"):
        raise PlannerError(f"rule must be sequential, greedy or spt, got {rule!r}")
    t0 = time.perf_counter()
    left = np.ones(problems[0].n_cubes, dtype=bool)
    seqs: list[list[int]] = [[] for _ in problems]
    for r in _upstream_first(problems):
        seqs[r] = _sub_rule(problems[r], left, rule)
        left[seqs[r]] = False
    return cell_plan(problems, seqs, t0, ())
