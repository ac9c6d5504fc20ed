"""A cell plan (one order per robot over disjoint cubes) and the checks every cell planner shares.

The cell model: one Problem per robot, all over the same cubes in the same order, each from that robot's own
start state. Robots interact only through claims: a cube is picked by at most one robot. So a cell plan is one
order per robot over disjoint cubes, each robot's order decodes exactly like a single-robot plan on its own
Problem, and the plan's value is the sum of the robots' values (ties: the smaller sum over robots of the
square of each one's end, counted from the earliest start: it shares the work, see
`app.planning.cell.evaluate.Cell`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from app.planning.base import PlannerError
from app.planning.problem import Decoded, Problem

MAX_ROBOTS = 4


@dataclass(frozen=True, kw_only=True)
class CellPlan:
    """A cell plan: per robot the cube indices it really picks, in order; their schedules and the total value."""

    orders: tuple[tuple[int, ...], ...]
    value: float
    decoded: tuple[Decoded, ...]
    plan_time_s: float
    history: tuple[float, ...] = field(default=())  # GA: best total value after each generation


def check_cell(problems: Sequence[Problem]) -> None:
    """Refuse a cell of no or too many robots, or robots' problems over different cubes."""
    if not 1 <= len(problems) <= MAX_ROBOTS:
        raise PlannerError(f"problems: a cell has 1 to {MAX_ROBOTS} robots, got {len(problems)}")
    ids = [c.id for c in problems[0].cubes]
    for r, p in enumerate(problems[1:], start=1):
        if [c.id for c in p.cubes] != ids:
            raise PlannerError(f"problems[{r}]: must hold the same cubes in the same order as problems[0]")


def cell_plan(
    problems: Sequence[Problem], seqs: Sequence[Sequence[int]], t0: float, history: Sequence[float]
) -> CellPlan:
    """The CellPlan of the robots' sequences (cube indices), decoded; `t0` is when planning began."""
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
