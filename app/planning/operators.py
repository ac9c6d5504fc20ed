"""GA operators: small pure functions on chromosomes (int arrays of distinct cube indices), explicit rng."""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def first_distinct(rows: np.ndarray) -> np.ndarray:
    """Index of the first occurrence of each distinct row of (M, n) ints, rows in ascending lexicographic order:
    `np.unique(rows, axis=0, return_index=True)[1]`, without its structured-array sort (5x faster here)."""
    order = np.lexsort(rows.T[::-1])  # stable, column 0 most significant
    ranked = rows[order]
    new = np.ones(len(rows), dtype=bool)
    np.any(ranked[1:] != ranked[:-1], axis=1, out=new[1:])
    return order[new]


def random_chromosome(n_cubes: int, rng: np.random.Generator) -> np.ndarray:
    """Variable length 1..n: a random subset of the cubes in random order."""
    return rng.permutation(n_cubes)[: int(rng.integers(1, n_cubes + 1))]


def _dedupe(genes: np.ndarray) -> np.ndarray:
    """Keep the first occurrence of each cube, in order."""
    _, first = np.unique(genes, return_index=True)
    return genes[np.sort(first)]


def single_point_crossover(
    a: np.ndarray, b: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's crossover for variable lengths: a cut in each parent, tails swapped, repeats dropped."""
    i, j = int(rng.integers(0, len(a) + 1)), int(rng.integers(0, len(b) + 1))
    c1, c2 = _dedupe(np.concatenate([a[:i], b[j:]])), _dedupe(np.concatenate([b[:j], a[i:]]))
    # An empty child is no plan at all: fall back to the parent.
    return (c1 if len(c1) else a.copy()), (c2 if len(c2) else b.copy())


def paper_mutation(genes: np.ndarray, n_cubes: int, rng: np.random.Generator) -> np.ndarray:
    """Change the pick order (swap two genes) or the cube picked (a gene becomes an unused cube)."""
    out = genes.copy()
    unused = np.setdiff1d(np.arange(n_cubes), out)
    if len(out) >= 2 and (len(unused) == 0 or rng.random() < 0.5):
        i, j = rng.choice(len(out), 2, replace=False)
        out[[i, j]] = out[[j, i]]
    elif len(unused):
        out[int(rng.integers(len(out)))] = unused[int(rng.integers(len(unused)))]
    return out


def order_crossover(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """OX on permutations: keep a slice of `a` in place, fill the rest in the order the cubes have in `b`."""
    n = len(a)
    i, j = sorted(rng.choice(n + 1, 2, replace=False))
    used = np.zeros(n, dtype=bool)
    used[a[i:j]] = True
    rest = b[~used[b]]
    return np.concatenate([rest[:i], a[i:j], rest[i:]])


def insert_mutation(perm: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Move one cube to another place in the order."""
    i, j = rng.choice(len(perm), 2, replace=False)
    rest = np.concatenate([perm[:i], perm[i + 1 :]])
    return np.concatenate([rest[:j], perm[i : i + 1], rest[j:]])


def swap_mutation(perm: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Exchange two cubes' places."""
    out = perm.copy()
    i, j = rng.choice(len(perm), 2, replace=False)
    out[[i, j]] = out[[j, i]]
    return out


# (M, n) grows as n^3 (n = 50: 1.5 MB). A line's replans see every cube count from 1 to ~50 in turn, so
# a cache of a few counts missed on most replans and rebuilt the maps (20 ms at n = 40) every climb.
@lru_cache(maxsize=128)
def neighbourhood_maps(n: int, window: int | None = None) -> np.ndarray:
    """(M, n) index maps of every insert move and swap of an n-permutation: `perm[maps]` lists its neighbours.

    With a `window`, only the moves within it: a cube moved by at most `window` places, two cubes at most
    `window` places apart swapped; and every cube moved to the end (where it can only add value: the plan
    without it). In that order too, so a window as long as the plan is the whole neighbourhood.
    """
    base = np.arange(n)
    if window is not None:
        # Only the moves within the window (and to the end) are built: O(n^2 window), not O(n^3).
        i, j = (a.ravel() for a in np.meshgrid(base, base, indexing="ij"))
        near = (np.abs(i - j) <= window) & (j != i) & (j != i - 1)  # j == i - 1: moving i-1 after i
        to_end = (j == n - 1) & (i < n - 1)
        i, j = i[near | to_end, None], j[near | to_end, None]
        k = base[None, :]
        inserts = np.where(k < j, k + (k >= i), np.where(k == j, i, k - 1 + (k - 1 >= i)))
        a, b = np.triu_indices(n, 1)
        a, b = a[b - a <= window], b[b - a <= window]
        swaps = np.broadcast_to(base, (len(a), n)).copy()
        swaps[np.arange(len(a)), a], swaps[np.arange(len(a)), b] = b, a
        rows = np.concatenate([inserts, swaps]).astype(int).reshape(-1, n)
        out = rows[first_distinct(rows)]  # np.unique(rows, axis=0), faster
        out = out[~np.all(out == base, axis=1)]
        out.flags.writeable = False
        return out
    # Insert moves, all at once: cube i taken out (rest[m] = m, or m + 1 from i on) and put back at j.
    i, j, k = np.ix_(base, base, base)
    inserts = np.where(k < j, k + (k >= i), np.where(k == j, i, k - 1 + (k - 1 >= i)))
    keep = (j != i) & (j != i - 1)  # j == i - 1 is the same as moving i-1 after i
    inserts = inserts[np.broadcast_to(keep, (n, n, 1))[..., 0]]
    # Swaps of positions a < b.
    a, b = np.triu_indices(n, 1)
    swaps = np.broadcast_to(base, (len(a), n)).copy()
    swaps[np.arange(len(a)), a], swaps[np.arange(len(a)), b] = b, a
    maps = np.concatenate([inserts.reshape(-1, n), swaps]).astype(int)
    out = maps[first_distinct(maps)]  # np.unique(maps, axis=0), faster
    out = out[~np.all(out == base, axis=1)]
    out.flags.writeable = False  # shared by every caller through the cache
    return out


def _spans(maps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first, last) place at which each row of index maps differs from the identity."""
    n = maps.shape[1]
    moved = maps != np.arange(n)[None, :]
    if not moved.size:
        return np.zeros(len(maps), dtype=int), np.zeros(len(maps), dtype=int)
    return moved.argmax(axis=1), n - 1 - moved[:, ::-1].argmax(axis=1)


@lru_cache(maxsize=128)
def neighbourhood_spans(n: int, window: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(first, last) place at which each neighbour of `neighbourhood_maps(n, window)` differs from the plan."""
    out = _spans(neighbourhood_maps(n, window))
    for a in out:
        a.flags.writeable = False
    return out


@lru_cache(maxsize=128)
def neighbourhood_columns(n: int, window: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The neighbourhood of `neighbourhood_maps(n, window)` in order of each move's first place, place by
    place: (that order (M,), its maps transposed (n, M): `perm[columns]` lists the neighbours' places, their
    first places (M,) ascending), as `Problem.evaluate_move_columns` takes them."""
    first = neighbourhood_spans(n, window)[0]
    by_first = np.argsort(first, kind="stable")
    columns = np.ascontiguousarray(neighbourhood_maps(n, window)[by_first].T)
    out = (by_first, columns, np.ascontiguousarray(first[by_first]))
    for a in out:
        a.flags.writeable = False
    return out
