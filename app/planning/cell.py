"""The coordinated planner of a cell of 1-4 robots on one belt (which robot takes which cube, in what order),
and the exact yardstick it is measured against on small instances.

The cell model: one Problem per robot, all over the same cubes in the same order, each from that robot's own
start state. Robots interact only through claims: a cube is picked by at most one robot. So a cell plan is one
order per robot over disjoint cubes, each robot's order decodes exactly like a single-robot plan on its own
Problem, and the plan's value is the sum of the robots' values (ties: the smaller sum over robots of the
square of each one's end, counted from the earliest start: it shares the work, see `_Cell`).

Encoding (`plan_cell`): a permutation of all cubes plus a robot gene per cube; robot r's plan is the
permutation filtered to the cubes whose gene is r. A cube given to a robot that cannot meet it is skipped at
no cost (decoding skips it and the arm does not move), so "nobody" needs no gene and, as in the single-robot
GA, every plan is reachable. Chosen over a permutation with R-1 separator genes because there the position of
a cube decides both its robot and its order, so order crossover scrambles assignments and moving a cube to
another robot means dragging it across a separator; with a gene per cube, uniform crossover passes on each
cube's robot (mostly a property of the cube: where it is, when it passes) and OX passes on the relative order.
The population is evaluated in one vectorised call per robot (its filtered orders, -1 padded).
Local search works on the robots' own sequences: every insert and swap within a robot, every removal of a cube
from a robot and every insertion of any other cube at every place of a robot's sequence, all evaluated in one
call per robot per round; a move of a cube between robots combines one robot's removal with another's
insertion, since the total is a sum over robots. Seeds: each robot's rules (sequential, greedy, spt) on the
whole set, the same rules run independently upstream first (each robot takes what it gets first come), and
cell dispatching rules (the pick that finishes earliest over all robots; the most valuable cube to the robot
that finishes it earliest; cubes in arrival order, each to the robot that finishes it earliest).
With one robot, `plan_cell` is the single-robot GA (`app.planning.ga`) with the same settings.

Exact (`solve_cell_exact`): for each robot, every set of cubes it can sort, found by the single-robot dynamic
programme over (set, bin) -> earliest free time WITHOUT dominance pruning (pruning keeps one state per key and
would lose sets a split needs). Per (set, bin) the earliest time is exact because arriving earlier never hurts
(the arm can wait), so a set is sortable iff some (set, bin) state exists, and its earliest end is the least
time over bins. Since robots interact only through claims, the cell optimum is the best combination of one
sortable set per robot, pairwise disjoint: a subset DP (best sortable subset of every set of cubes by a
sum-over-subsets pass, then one robot at a time over the disjoint complements).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from app.planning.base import PlannerError, arrival_order, check_int
from app.planning.ga import VALUE_LEVELS, GAOptions, ga
from app.planning.operators import insert_mutation, neighbourhood_maps, order_crossover, swap_mutation
from app.planning.problem import Decoded, Problem

MAX_ROBOTS = 4
EXACT_CUBE_LIMIT = 20  # 2^N tables: 20 cubes are 1M entries per robot
_EPS = 1e-12


@dataclass(frozen=True, kw_only=True)
class CellGAOptions(GAOptions):
    """Settings of the coordinated GA: the single-robot GA's (so it searches as hard), plus multi-start.

    The `seed` field (from GAParams) is not used: `plan_cell` takes its seed as an argument.
    """

    starts: int = 3  # climb from this many of the best distinct rule-made plans before the first generation

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("starts", self.starts, 1, 1000)


# The line's replan preset (goal: p99 <= 50 ms with two robots and about 40 known cubes): the rule seeds,
# one climb from the best of them and one generation, no kicks. Measured on two-robot cells (2 cores,
# benchmarks/bench_cell_planner.py, 2026-12-17): at 40 cubes 0.977 of the default's value at median 40 ms,
# p99 59 ms (the goal is missed there; the default takes 311 / 666 ms); at 20-30 cubes p99 23-25 ms.
LINE_OPTIONS = CellGAOptions(population=8, generations=1, patience=1, kicks=0, starts=1)


@dataclass(frozen=True, kw_only=True)
class CellPlan:
    """A cell plan: per robot the cube indices it really picks, in order; their schedules and the total value."""

    orders: tuple[tuple[int, ...], ...]
    value: float
    decoded: tuple[Decoded, ...]
    plan_time_s: float
    history: tuple[float, ...] = field(default=())  # GA: best total value after each generation


def _check_cell(problems: Sequence[Problem]) -> None:
    if not 1 <= len(problems) <= MAX_ROBOTS:
        raise PlannerError(f"problems: a cell has 1 to {MAX_ROBOTS} robots, got {len(problems)}")
    ids = [c.id for c in problems[0].cubes]
    for r, p in enumerate(problems[1:], start=1):
        if [c.id for c in p.cubes] != ids:
            raise PlannerError(f"problems[{r}]: must hold the same cubes in the same order as problems[0]")


def _plan(
    problems: Sequence[Problem], seqs: Sequence[Sequence[int]], t0: float, history: Sequence[float]
) -> CellPlan:
    decoded = tuple(p.decode(list(s)) for p, s in zip(problems, seqs, strict=True))
    taken = [pk.cube for d in decoded for pk in d.picks]
    if len(taken) != len(set(taken)):  # the search keeps the robots' cubes disjoint; never hand out a double pick
        raise AssertionError("cell plan picks a cube twice")
    return CellPlan(
        orders=tuple(tuple(pk.cube for pk in d.picks) for d in decoded),
        value=float(sum(d.value for d in decoded)),
        decoded=decoded,
        plan_time_s=time.perf_counter() - t0,
        history=tuple(history),
    )


# ------------------------------------------------------------------------------------------- evaluation
def _picked(problem: Problem, order: Sequence[int] | np.ndarray) -> list[int]:
    """The cubes of `order` that the robot really picks (the rest it skips at no cost)."""
    t_free, source, out = problem.start.t_free, problem.start.source, []
    for i in order:
        finish, _ = problem.earliest_finish(np.array(source), np.array(i), np.array(t_free))
        if np.isfinite(finish):
            out.append(int(i))
            t_free, source = float(finish), int(problem.cube_bin[i]) + 1
    return out


class _Cell:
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
            np.array(_picked(self.problems[r], [int(c) for c in perm if genes[c] == r]), dtype=int)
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


# ------------------------------------------------------------------------------------------ local search
@lru_cache(maxsize=64)
def _move_maps(n: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Index maps of a robot's neighbourhood of an n-sequence, padded to n + 1 places.

    fixed (F, n + 1) indexes `seq + [-1]` (index n is padding): the sequence itself, every insert and swap
    within it, every removal of one cube. insert (n + 1, n + 1) indexes `seq + [new cube]`: the new cube
    put at each place. Also the number of within-robot moves.
    """
    base = np.append(np.arange(n), n)[None, :]
    within = neighbourhood_maps(n) if n >= 2 else np.zeros((0, n), dtype=int)
    within = np.hstack([within, np.full((len(within), 1), n)])
    removals = np.array([np.append(np.delete(np.arange(n), p), [n, n]) for p in range(n)], dtype=int)
    fixed = np.vstack([base, within, removals.reshape(n, n + 1)])
    insert = np.array([np.insert(np.arange(n), j, n) for j in range(n + 1)], dtype=int)
    for m in (fixed, insert):
        m.flags.writeable = False  # shared by every caller through the cache
    return fixed, insert, len(within)


def _robot_moves(cell: _Cell, r: int, seq: np.ndarray) -> dict[str, np.ndarray]:
    """Robot r's neighbourhood of `seq`, evaluated in one call: the sequence itself, every insert and swap
    within it, every removal of one of its cubes, every insertion of another cube at every place, and every
    replacement of one of its cubes by another cube at the same place."""
    n = len(seq)
    fixed, insert, n_within = _move_maps(n)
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
    v, e = cell.robot(r, np.vstack([ext[fixed], ins, rep.reshape(-1, n + 1)]))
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


def _climb(cell: _Cell, seqs: list[np.ndarray]) -> list[np.ndarray]:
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
                if f.flat[k] > best_fit + _EPS:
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
            seqs[rr] = np.array(_picked(cell.problems[rr], seqs[rr]), dtype=int)


def _kick(cell: _Cell, seqs: list[np.ndarray], rng: np.random.Generator) -> list[np.ndarray]:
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


# ------------------------------------------------------------------------------------------------- seeds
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


def _cell_spt(rob: np.ndarray, cub: np.ndarray, fin: np.ndarray, val: np.ndarray) -> int:
    return int(np.lexsort((rob, cub, -val, fin))[0])


def _cell_greedy(rob: np.ndarray, cub: np.ndarray, fin: np.ndarray, val: np.ndarray) -> int:
    return int(np.lexsort((rob, cub, fin, -val))[0])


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
        return _picked(problem, [i for i in arrival_order(problem) if allowed[i]])
    # The same choices, ties included, as app.planning.heuristics.greedy and spt.
    choose = _cell_greedy if rule == "greedy" else _cell_spt
    return _dispatch([problem], [0], allowed, choose)[0]


def _seeds(cell: _Cell) -> list[list[list[int]]]:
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
        f = [
            float(P[r].earliest_finish(np.array(state[r][1]), np.array(c), np.array(state[r][0]))[0])
            for r in range(R)
        ]
        r = int(np.argmin(f))
        if np.isfinite(f[r]):
            seqs[r].append(c)
            state[r] = (f[r], int(P[r].cube_bin[c]) + 1)
    out.append(seqs)
    return out


def independent_plan(problems: Sequence[Problem], rule: str = "greedy") -> CellPlan:
    """Each robot plans alone with a rule on what the robots upstream of it left (first come, first served)."""
    _check_cell(problems)
    if rule not in ("sequential", "greedy", "spt"):
        raise PlannerError(f"rule must be sequential, greedy or spt, got {rule!r}")
    t0 = time.perf_counter()
    left = np.ones(problems[0].n_cubes, dtype=bool)
    seqs: list[list[int]] = [[] for _ in problems]
    for r in _upstream_first(problems):
        seqs[r] = _sub_rule(problems[r], left, rule)
        left[seqs[r]] = False
    return _plan(problems, seqs, t0, ())


# --------------------------------------------------------------------------------------------------- GA
def plan_cell(problems: Sequence[Problem], *, seed: int = 0, options: CellGAOptions | None = None) -> CellPlan:
    """The coordinated plan of a cell: a memetic GA over assignment (a robot per cube) and order. Same seed,
    same plan; it stops on generations or patience, never on the clock."""
    t0 = time.perf_counter()
    _check_cell(problems)
    opts = options or CellGAOptions()
    check_int("seed", seed, 0, 2**63 - 1)
    R, n = len(problems), problems[0].n_cubes
    if n == 0:
        return _plan(problems, [[] for _ in problems], t0, ())
    if R == 1:
        single = GAOptions(
            population=opts.population,
            generations=opts.generations,
            mutation_rate=opts.mutation_rate,
            crossover_rate=opts.crossover_rate,
            patience=opts.patience,
            local_search=opts.local_search,
            kicks=opts.kicks,
            seed=seed,
        )
        order, single_history = ga(problems[0], single)
        return _plan(problems, [order], t0, single_history)
    rng = np.random.default_rng(seed)
    cell = _Cell(problems)
    P = opts.population
    base_genes = np.zeros(n, dtype=int)
    seeded = [cell.to_perm(s, base_genes) for s in _seeds(cell)]
    randoms = [(rng.permutation(n), rng.integers(R, size=n)) for _ in range(P)]
    members = (seeded + randoms)[: max(P, len(seeded))]
    perms = np.array([m[0] for m in members])
    genes = np.array([m[1] for m in members])
    fit = cell.fitness(perms, genes)
    b = int(np.argmax(fit))
    best_p, best_g, best_fit = perms[b].copy(), genes[b].copy(), float(fit[b])

    def polish(perm: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        p2, g2 = cell.to_perm(_climb(cell, cell.to_seqs(perm, g)), g)
        return p2, g2, float(cell.fitness(p2[None], g2[None])[0])

    if opts.local_search:
        # Multi-start: the rules' plans climb to different local optima, so climb the best few of them.
        _, first = np.unique(np.hstack([perms, genes]), axis=0, return_index=True)
        for m in first[np.argsort(-fit[first], kind="stable")][: opts.starts]:
            perms[m], genes[m], fit[m] = polish(perms[m], genes[m])
            if fit[m] > best_fit + _EPS:
                best_p, best_g, best_fit = perms[m].copy(), genes[m].copy(), float(fit[m])
    history: list[float] = []
    stall = 0
    for _ in range(opts.generations):
        duel = rng.integers(len(perms), size=(P, 2))
        parents = np.where(fit[duel[:, 0]] >= fit[duel[:, 1]], duel[:, 0], duel[:, 1])
        kids_p = np.empty((P, n), dtype=int)
        kids_g = np.empty((P, n), dtype=int)
        for c in range(P):
            a, b2 = parents[c], parents[(c + 1) % P]
            if rng.random() < opts.crossover_rate:
                child = order_crossover(perms[a], perms[b2], rng) if n >= 2 else perms[a].copy()
                g = np.where(rng.random(n) < 0.5, genes[a], genes[b2])
            else:
                child, g = perms[a].copy(), genes[a].copy()
            if rng.random() < opts.mutation_rate:
                u = rng.random()
                if n >= 2 and u < 1 / 3:
                    child = insert_mutation(child, rng)
                elif n >= 2 and u < 2 / 3:
                    child = swap_mutation(child, rng)
                else:
                    g = g.copy()
                    g[int(rng.integers(n))] = int(rng.integers(R))
            kids_p[c], kids_g[c] = child, g
        kid_fit = cell.fitness(kids_p, kids_g)
        # (mu + lambda) survival of distinct plans, the best plan always among them.
        m_p = np.vstack([perms, kids_p, best_p[None]])
        m_g = np.vstack([genes, kids_g, best_g[None]])
        m_fit = np.concatenate([fit, kid_fit, [best_fit]])
        _, first = np.unique(np.hstack([m_p, m_g]), axis=0, return_index=True)
        keep = first[np.argsort(-m_fit[first], kind="stable")][:P]
        perms, genes, fit = m_p[keep], m_g[keep], m_fit[keep]
        improved = fit[0] > best_fit + _EPS
        if improved:
            best_p, best_g, best_fit = perms[0].copy(), genes[0].copy(), float(fit[0])
            if opts.local_search:
                cand = polish(best_p, best_g)
                if cand[2] >= best_fit - _EPS:
                    best_p, best_g, best_fit = cand
        if opts.local_search:
            # Iterated local search: the optimum is often two or three moves from a local one.
            for _ in range(opts.kicks):
                kicked = _kick(cell, cell.to_seqs(best_p, best_g), rng)
                kp, kg = cell.to_perm(_climb(cell, kicked), best_g)
                kf = float(cell.fitness(kp[None], kg[None])[0])
                if kf > best_fit + _EPS:
                    improved = True
                if kf >= best_fit - _EPS:
                    best_p, best_g, best_fit = kp, kg, kf
        perms[0], genes[0], fit[0] = best_p, best_g, best_fit
        v, _ = cell.population(best_p[None], best_g[None])
        history.append(float(v[0]))
        stall = 0 if improved else stall + 1
        if stall >= opts.patience:
            break
    seqs = [[int(c) for c in best_p if best_g[c] == r] for r in range(R)]
    return _plan(problems, seqs, t0, history)


# ------------------------------------------------------------------------------------------------ exact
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
    _check_cell(problems)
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
    return _plan(problems, seqs, t0, ())


__all__ = ["LINE_OPTIONS", "CellGAOptions", "CellPlan", "independent_plan", "plan_cell", "solve_cell_exact"]
