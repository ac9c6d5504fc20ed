"""The exact yardstick of a cell: the optimal cell plan of a few cubes, by subset dynamic programming.

For each robot, every set of cubes it can sort, found by the single-robot dynamic programme over
(set, bin) -> earliest free time WITHOUT dominance pruning (pruning keeps one state per key and would lose
sets a split needs). Per (set, bin) the earliest time is exact because arriving earlier never hurts (the arm
can wait), so a set is sortable iff some (set, bin) state exists, and its earliest end is the least time over
bins. Since robots interact only through claims, the cell optimum is the best combination of one sortable set
per robot, pairwise disjoint: a subset DP (best sortable subset of every set of cubes by a sum-over-subsets
pass, then one robot at a time over the disjoint complements).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from app.planning.base import PlannerError, check_int
from app.planning.cell.plan import CellPlan, cell_plan, check_cell
from app.planning.problem import Problem

EXACT_CUBE_LIMIT = 20  # 2^N tables: 20 cubes are 1M entries per robot


def _sortable_sets(problem: Problem) -> tuple[np.ndarray, np.ndarray, dict[int, list[int]]]:
    """Every set of cubes the robot can sort, as (masks (F,), earliest ends (F,) s, mask -> an order).

    Layer d holds the (set of d cubes, bin) states with the earliest time each, without dominance pruning.
    """
    N = problem.n_cubes
    bit = np.left_shift(np.int64(1), np.arange(N, dtype=np.int64))
    dest = problem.cube_bin + 1
    mask = np.zeros(1, dtype=np.int64)
    src = np.full(1, problem.start.source, dtype=np.int64)
    t = np.full(1, problem.start.t_free)
    layers: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = [
        (mask, t, np.full(1, -1), np.full(1, -1))
    ]
    for _ in range(N):
        s_idx, j = np.nonzero((mask[:, None] & bit[None, :]) == 0)
        finish, _ = problem.earliest_finish(src[s_idx], j, t[s_idx])
        ok = np.isfinite(finish)
        s_idx, j, finish = s_idx[ok], j[ok], finish[ok]
        if not len(s_idx):
            break
        n_mask, n_src = mask[s_idx] | bit[j], dest[j]
        order = np.lexsort((finish, n_src, n_mask))
        first = np.ones(len(order), dtype=bool)
        first[1:] = (n_mask[order][1:] != n_mask[order][:-1]) | (n_src[order][1:] != n_src[order][:-1])
        keep = order[first]
        mask, src, t = n_mask[keep], n_src[keep], finish[keep]
        layers.append((mask, t, s_idx[keep], j[keep]))
    masks, ends, orders = [], [], {}
    for d, (m, tt, _, _) in enumerate(layers):
        by = np.lexsort((tt, m))
        first = np.ones(len(by), dtype=bool)
        first[1:] = m[by][1:] != m[by][:-1]
        for idx in by[first]:
            masks.append(int(m[idx]))
            ends.append(float(tt[idx]))
            seq, k = [], int(idx)
            for dd in range(d, 0, -1):
                seq.append(int(layers[dd][3][k]))
                k = int(layers[dd][2][k])
            orders[int(m[idx])] = seq[::-1]
    return np.array(masks, dtype=np.int64), np.array(ends), orders


def _better(v: np.ndarray, e: np.ndarray, v0: np.ndarray, e0: np.ndarray, tol: float) -> np.ndarray:
    """(v, e) lexicographically better than (v0, e0): more value, then an earlier end."""
    with np.errstate(invalid="ignore"):  # -inf against -inf: neither is better
        return (v > v0 + tol) | ((np.abs(v - v0) <= tol) & (e < e0 - 1e-12))


def solve_cell_exact(problems: Sequence[Problem], *, max_cubes: int = 14) -> CellPlan:
    """The optimal cell plan (most total value; of those, the smallest sum of robots' end times)."""
    t0 = time.perf_counter()
    check_cell(problems)
    check_int("max_cubes", max_cubes, 0, EXACT_CUBE_LIMIT)
    N, R = problems[0].n_cubes, len(problems)
    if max_cubes < N:
        raise PlannerError(f"exact cell: {N} cubes is more than max_cubes ({max_cubes})")
    size = 1 << N
    full = size - 1
    allU = np.arange(size, dtype=np.int64)
    tol = 1e-9 * max(1.0, max(float(p.values.sum()) for p in problems))
    tables = []
    for p in problems:
        masks, ends, orders = _sortable_sets(p)
        bits = (masks[:, None] >> np.arange(N, dtype=np.int64)[None, :]) & 1
        vals = (bits * p.values[None, :]).sum(axis=1) if N else np.zeros(len(masks))
        tables.append((masks, vals, ends, orders))
    # G[U]: the best combination for robots 0..r of disjoint sortable sets within U; choice[r][U]: robot r's set.
    masks, vals, ends, _ = tables[0]
    gv = np.full(size, -np.inf)
    ge = np.full(size, np.inf)
    gc = np.zeros(size, dtype=np.int64)
    gv[masks], ge[masks], gc[masks] = vals, ends, masks
    for b in range(N):  # sum over subsets: the best sortable subset of every U
        has = (allU >> b) & 1 == 1
        U, sub = allU[has], allU[has] ^ (1 << b)
        take = _better(gv[sub], ge[sub], gv[U], ge[U], tol)
        gv[U[take]], ge[U[take]], gc[U[take]] = gv[sub[take]], ge[sub[take]], gc[sub[take]]
    choices = [gc]
    for r in range(1, R):
        masks, vals, ends, _ = tables[r]
        last = r == R - 1
        targets = np.array([full], dtype=np.int64) if last else allU
        nv = np.full(len(targets), -np.inf)
        ne = np.full(len(targets), np.inf)
        nc = np.zeros(len(targets), dtype=np.int64)
        for m, v, e in zip(masks, vals, ends, strict=True):
            sel = targets[(targets & m) == m]
            cv, ce = v + gv[sel ^ m], e + ge[sel ^ m]
            pos = sel if not last else np.zeros(len(sel), dtype=np.int64)
            take = _better(cv, ce, nv[pos], ne[pos], tol)
            nv[pos[take]], ne[pos[take]], nc[pos[take]] = cv[take], ce[take], m
        if last:
            gv, ge = nv, ne
            choices.append(np.full(size, nc[0], dtype=np.int64))
        else:
            gv, ge = nv, ne
            choices.append(nc)
    U = full
    sets = [0] * R
    for r in range(R - 1, -1, -1):
        sets[r] = int(choices[r][U])
        U ^= sets[r]
    seqs = [tables[r][3][sets[r]] for r in range(R)]
    return cell_plan(problems, seqs, t0, ())
