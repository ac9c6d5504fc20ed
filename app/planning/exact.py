"""The exact optimum: dynamic programming over (cubes sorted, bin the arm is at) -> earliest free time.

Exact because arriving earlier never hurts: the arm can always wait, so the earliest-finish query is
monotone in the time the arm becomes free. States grow one pick per layer and are pruned by dominance:
what the future can still bring depends only on the cubes not yet sorted that can still be met, the
arm's bin and its free time, so of two states that agree on the first two, the one with no less value
and no later time is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.planning.base import PlannerError, Progress, check_int
from app.planning.problem import Problem

MAX_CUBES = 62  # states are int64 bit masks


@dataclass(frozen=True, kw_only=True)
class ExactOptions:
    """Limit on the DP's size, so that it refuses clearly instead of running for minutes."""

    max_states: int = 100_000  # live states in one layer
    max_expansions: int = 6_000_000  # (state, cube) pairs tried in all: about 2 s of work on this machine


def solve_exact(
    problem: Problem, options: ExactOptions | None = None, progress: Progress | None = None
) -> list[int]:
    """Cube indices of an optimal plan (most value; of those, the earliest finish; of those, the fewest picks)."""
    opts = options or ExactOptions()
    check_int("max_states", opts.max_states, 1, 10**8)
    check_int("max_expansions", opts.max_expansions, 1, 10**10)
    N = problem.n_cubes
    if N > MAX_CUBES:
        raise PlannerError(f"exact: {N} cubes is more than the {MAX_CUBES} it can represent")
    bit = np.left_shift(np.int64(1), np.arange(N, dtype=np.int64))
    # A cube is still alive at time t if some pick of it may depart at t or later.
    last_depart = problem.last_depart  # (N,)
    dest = problem.cube_bin + 1
    # The bits of the cubes alive at t, for every t at once: with last departures in ascending order,
    # those alive at t are the ones from the first departure >= t on, an OR over a suffix (one lookup
    # per state instead of one pass over the states per cube).
    by_depart = np.argsort(last_depart)  # ties in any order: a lookup lands on the first of them
    depart_sorted = last_depart[by_depart]
    alive_from = np.zeros(N + 1, dtype=np.int64)
    if N:
        alive_from[:N] = np.bitwise_or.accumulate(bit[by_depart][::-1])[::-1]

    mask = np.zeros(1, dtype=np.int64)
    src = np.full(1, problem.start.source, dtype=np.int64)
    t = np.full(1, problem.start.t_free)
    value = np.zeros(1)
    layers: list[tuple[np.ndarray, np.ndarray]] = []  # per layer: (parent index, cube added)
    best = (0.0, 0.0, -1, -1)  # value, -time, layer, index
    expansions = 0
    for depth in range(N):
        # Expand every state by every cube it has not sorted yet.
        s_idx, j = np.nonzero((mask[:, None] & bit[None, :]) == 0)
        expansions += len(s_idx)
        if expansions > opts.max_expansions:
            raise PlannerError(
                f"exact: {N} cubes need more than {opts.max_expansions:,} expansions (at pick {depth + 1}); "
                "this scene is too large to solve exactly in about 2 s"
            )
        finish, _ = problem.earliest_finish(src[s_idx], j, t[s_idx])
        ok = np.isfinite(finish)
        s_idx, j, finish = s_idx[ok], j[ok], finish[ok]
        if len(s_idx) == 0:
            break
        n_mask, n_src, n_val = mask[s_idx] | bit[j], dest[j], value[s_idx] + problem.values[j]
        # Dominance: key = (alive unsorted cubes, bin); keep states not beaten on (value, time).
        alive = alive_from[np.searchsorted(depart_sorted, finish, side="left")]
        key_mask = alive & ~n_mask
        order = np.lexsort((finish, -n_val, n_src, key_mask))
        km, ks, fo = key_mask[order], n_src[order], finish[order]
        new_group = np.ones(len(order), dtype=bool)
        new_group[1:] = (km[1:] != km[:-1]) | (ks[1:] != ks[:-1])
        gid = np.cumsum(new_group) - 1
        big = float(fo.max() + 1.0)
        shifted = fo - gid * big  # groups later in the order sit lower, so the running min stays per group
        run_min = np.minimum.accumulate(shifted)
        prev_min = np.empty_like(run_min)
        prev_min[0] = np.inf
        prev_min[1:] = run_min[:-1]
        prev_min[new_group] = np.inf
        keep = order[shifted < prev_min - 1e-12]
        if len(keep) > opts.max_states:
            raise PlannerError(
                f"exact: {N} cubes need more than {opts.max_states} states per layer "
                f"(layer {depth + 1} has {len(keep)}); this scene is too large to solve exactly in about 2 s"
            )
        layers.append((s_idx[keep], j[keep]))
        mask, src, t, value = n_mask[keep], n_src[keep], finish[keep], n_val[keep]
        k = int(np.lexsort((t, -value))[0])
        if (value[k], -t[k]) > best[:2]:
            best = (float(value[k]), -float(t[k]), depth, k)
        if progress is not None:
            progress((depth + 1) / N, best[0])
    if best[2] < 0:
        return []
    picks: list[int] = []
    idx = best[3]
    for depth in range(best[2], -1, -1):
        parent, cube = layers[depth]
        picks.append(int(cube[idx]))
        idx = int(parent[idx])
    return picks[::-1]
