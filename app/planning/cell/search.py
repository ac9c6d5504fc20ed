"""Local search over a cell plan: best-improvement climbing over the robots' own sequences, and the kick.

Local search works on the robots' own sequences: every insert and swap within a robot, every removal of a cube
from a robot and every insertion of any other cube at every place of a robot's sequence, all evaluated in one
call per robot per round; a move of a cube between robots combines one robot's removal with another's
insertion, since the total is a sum over robots.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from app.planning.cell.evaluate import EPS, Cell, picked
from app.planning.operators import insert_mutation, neighbourhood_maps, neighbourhood_spans, swap_mutation


@lru_cache(maxsize=64)
def _move_maps(n: int) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """Index maps of a robot's neighbourhood of an n-sequence, padded to n + 1 places.

    fixed (F, n + 1) indexes `seq + [-1]` (index n is padding): the sequence itself, every insert and swap
    within it, every removal of one cube. insert (n + 1, n + 1) indexes `seq + [new cube]`: the new cube
    put at each place. Also the number of within-robot moves, and the first place at which each row of
    fixed, then of insert, differs from the sequence (n + 1: the sequence itself).
    """
    base = np.append(np.arange(n), n)[None, :]
    within = neighbourhood_maps(n) if n >= 2 else np.zeros((0, n), dtype=int)
    within_first = neighbourhood_spans(n)[0] if n >= 2 else np.zeros(0, dtype=int)
    within = np.hstack([within, np.full((len(within), 1), n)])
    removals = np.array([np.append(np.delete(np.arange(n), p), [n, n]) for p in range(n)], dtype=int)
    fixed = np.vstack([base, within, removals.reshape(n, n + 1)])
    insert = np.array([np.insert(np.arange(n), j, n) for j in range(n + 1)], dtype=int)
    first = np.concatenate([[n + 1], within_first, np.arange(n), np.arange(n + 1)])
    for m in (fixed, insert, first):
        m.flags.writeable = False  # shared by every caller through the cache
    return fixed, insert, len(within), first


def _robot_moves(cell: Cell, r: int, seq: np.ndarray) -> dict[str, np.ndarray]:
    """Robot r's neighbourhood of `seq`, evaluated in one call: the sequence itself, every insert and swap
    within it, every removal of one of its cubes, every insertion of another cube at every place, and every
    replacement of one of its cubes by another cube at the same place."""
    n = len(seq)
    fixed, insert, n_within, first = _move_maps(n)
    ext = np.append(seq, -1)
    # The cubes this robot could take: not its own, and still meetable after its start (the rest never are).
    candidate = cell.meetable[r].copy()
    candidate[seq] = False
    others = np.flatnonzero(candidate)
    index = np.full(cell.n, -1)
    index[others] = np.arange(len(others))
    # Insert cube c at place j, and put c in place of the cube at p: rows ordered (cube, place).
    ins = np.where(insert[None] == n, others[:, None, None], ext[insert][None]).reshape(-1, n + 1)
    rep = np.full((len(others), n, n + 1), -1)
    rep[:, :, :n] = seq
    rep[:, np.arange(n), np.arange(n)] = others[:, None]
    # Every row agrees with the sequence up to its first changed place: it is evaluated from there.
    k = len(others)
    starts = np.concatenate([first[: len(fixed)], np.tile(first[len(fixed) :], k), np.tile(np.arange(n), k)])
    v, e = cell.robot_moves(r, ext, np.vstack([ext[fixed], ins, rep.reshape(-1, n + 1)]), starts)
    a, b, c, d = 1, 1 + n_within, 1 + n_within + n, 1 + n_within + n + len(ins)
    return {
        "base": np.array([v[0], e[0]]),
        "within": ext[fixed[a:b, :n]],
        "within_v": v[a:b],
        "within_e": e[a:b],
        "rem_v": v[b:c],
        "rem_e": e[b:c],
        "others": others,
        "index": index,  # cube -> its row in `others` (-1: in the sequence)
        "ins_v": v[c:d].reshape(len(others), n + 1),
        "ins_e": e[c:d].reshape(len(others), n + 1),
        "rep_v": v[d:].reshape(len(others), n),
        "rep_e": e[d:].reshape(len(others), n),
    }


def climb(cell: Cell, seqs: list[np.ndarray]) -> list[np.ndarray]:
    """Best-improvement hill climbing over moves within a robot, moves of a cube to (another) robot,
    replacements of a robot's cube by another (taken from its owner, if any) and exchanges between robots."""
    seqs = [np.asarray(s, dtype=int) for s in seqs]
    moves: list[dict[str, np.ndarray]] = [{} for _ in range(cell.R)]
    changed = set(range(cell.R))
    expected, prev = -np.inf, seqs
    while True:
        for r in changed:  # a move changes one or two robots: the others' neighbourhoods stand
            moves[r] = _robot_moves(cell, r, seqs[r])
        V = sum(float(m["base"][0]) for m in moves)
        E = sum(float(m["base"][1]) for m in moves)
        cur = float(cell.fit(np.array(V), np.array(E)))
        if cur < expected - 1e-6:
            # The move brought less than its evaluation said (it never should): undo it and stop, so the
            # climb can never cycle.
            return prev
        owner = np.full(cell.n, -1)
        pos = np.full(cell.n, -1)
        for r, s in enumerate(seqs):
            owner[s] = r
            pos[s] = np.arange(len(s))
        best_fit, best_move = cur, None

        def consider(f: np.ndarray, kind: str, r: int) -> None:
            nonlocal best_fit, best_move
            if f.size:
                k = int(np.argmax(f))
                if f.flat[k] > best_fit + EPS:
                    best_fit, best_move = float(f.flat[k]), (kind, r, k)

        for r, m in enumerate(moves):
            bv, be = m["base"]
            consider(cell.fit(V - bv + m["within_v"], E - be + m["within_e"]), "within", r)
            others = m["others"]
            if not len(others):
                continue
            # Taking cube c from its owner q (if any) costs q's removal of c; in an exchange q puts the
            # cube r gives up in c's place instead.
            q = owner[others]
            dv, de = np.zeros(len(q)), np.zeros(len(q))
            xv = np.full((len(q), len(seqs[r])), -np.inf)
            xe = np.zeros((len(q), len(seqs[r])))
            for qq in range(cell.R):
                sel = q == qq
                if sel.any():
                    mq = moves[qq]
                    at = pos[others[sel]]
                    dv[sel] = mq["rem_v"][at] - mq["base"][0]
                    de[sel] = mq["rem_e"][at] - mq["base"][1]
                    given = mq["index"][seqs[r]]  # the row of each of r's cubes among q's others
                    can = given >= 0  # q can still meet it (else no exchange)
                    if can.any():
                        g = np.where(can, given, 0)[None, :]
                        xv[sel] = np.where(can, mq["rep_v"][g, at[:, None]] - mq["base"][0], -np.inf)
                        xe[sel] = np.where(can, mq["rep_e"][g, at[:, None]] - mq["base"][1], 0.0)
            consider(cell.fit(V - bv + dv[:, None] + m["ins_v"], E - be + de[:, None] + m["ins_e"]), "insert", r)
            consider(cell.fit(V - bv + dv[:, None] + m["rep_v"], E - be + de[:, None] + m["rep_e"]), "replace", r)
            with np.errstate(invalid="ignore"):
                consider(cell.fit(V - bv + xv + m["rep_v"], E - be + xe + m["rep_e"]), "exchange", r)
        if best_move is None:
            return seqs
        kind, r, k = best_move
        expected, prev = best_fit, [x.copy() for x in seqs]
        m = moves[r]
        changed = {r}
        if kind == "within":
            seqs[r] = m["within"][k].copy()
            continue
        width = len(seqs[r]) + (kind == "insert")
        ci, j = divmod(k, width)
        c = int(m["others"][ci])
        q = int(owner[c])
        if q >= 0:
            changed.add(q)
        if kind == "exchange":
            seqs[q] = seqs[q].copy()
            seqs[q][pos[c]] = seqs[r][j]
        elif q >= 0:
            seqs[q] = np.delete(seqs[q], pos[c])
        if kind == "insert":
            seqs[r] = np.insert(seqs[r], j, c)
        else:
            seqs[r] = seqs[r].copy()
            seqs[r][j] = c
        # Drop cubes a move made a robot skip: it spends no time on them, and another robot may take them.
        for rr in changed:
            seqs[rr] = np.array(picked(cell.problems[rr], seqs[rr]), dtype=int)


def kick(cell: Cell, seqs: list[np.ndarray], rng: np.random.Generator) -> list[np.ndarray]:
    """Two random moves: an insert or swap within a robot, or a cube given to a random robot at a random place."""
    seqs = [s.copy() for s in seqs]
    for _ in range(2):
        r = int(rng.integers(cell.R))
        if len(seqs[r]) >= 2 and rng.random() < 0.5:
            seqs[r] = insert_mutation(seqs[r], rng) if rng.random() < 0.5 else swap_mutation(seqs[r], rng)
        else:
            c = int(rng.integers(cell.n))
            for q in range(cell.R):
                seqs[q] = seqs[q][seqs[q] != c]
            seqs[r] = np.insert(seqs[r], int(rng.integers(len(seqs[r]) + 1)), c)
    return seqs
