"""Shared zones of a several-robot line: where two robots can reach the same stretch of belt, one at a time.

Why a zone and not a path planner: industrial lines keep robots apart the same way, with an interlock on
the stretch both can reach, and it needs nothing but the planner's own tables. Each robot's reach along
the belt is the stretch its tool tracks cubes over (descent, grip and lift of every feasible pick, on
probe paths across the feed's lateral range), widened by BODY_MARGIN_M for the arm around the tool. Two
robots whose widened stretches overlap share that overlap as a zone. A pick uses a zone when its own
tracking stretch, widened the same way, meets it; it holds the zone from the moment it leaves its bin
(start of the MoveJ) until its cube is over its own bin (release), since the arm may sweep anywhere
between. A pick may not hold a zone while another robot's committed pick holds it: the line delays it
(the arm waits at its bin) or picks another cube. The robots' bodies are then checked, sample by sample,
against the URDF geometry (app.collision): the zone is the rule, the check is the proof.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.problem import Problem

BODY_MARGIN_M = 0.12  # m along the belt: the arm's width around the tool (links, quill, gantry carriage)


@dataclass(frozen=True, kw_only=True)
class Zone:
    """A stretch of belt two robots can both reach: [lo, hi] m along the belt from its start."""

    robots: tuple[int, int]  # indices of the two robots, upstream first
    lo: float
    hi: float


@dataclass(frozen=True, kw_only=True)
class Hold:
    """A committed pick holding zones over [t0, t1] s (leaving its bin until the release)."""

    robot: int
    zones: frozenset[int]
    t0: float
    t1: float


def reach_stretch(problem: Problem) -> tuple[float, float] | None:
    """[lo, hi] m along the belt that the tool tracks over in the problem's feasible picks (None: none)."""
    lo, hi = np.inf, -np.inf
    for i in range(problem.n_cubes):
        valid = problem.valid[i]
        if not valid.any():
            continue
        ks = np.flatnonzero(valid)
        t0 = (ks[0] - problem.n_desc) * problem.dt
        t1 = (ks[-1] + problem.n_grip + problem.n_lift) * problem.dt
        along = problem.scene.conveyor.along(problem.scene.p_world_cube_of(problem.cubes[i], np.array([t0, t1])))
        lo, hi = min(lo, float(along.min())), max(hi, float(along.max()))
    return (lo, hi) if lo <= hi else None


def shared_zones(stretches: list[tuple[float, float] | None]) -> tuple[Zone, ...]:
    """The zones of every pair of robots whose widened reach stretches overlap."""
    zones = []
    for a in range(len(stretches)):
        for b in range(a + 1, len(stretches)):
            sa, sb = stretches[a], stretches[b]
            if sa is None or sb is None:
                continue
            lo = max(sa[0], sb[0]) - BODY_MARGIN_M
            hi = min(sa[1], sb[1]) + BODY_MARGIN_M
            if lo < hi:
                zones.append(Zone(robots=(a, b), lo=lo, hi=hi))
    return tuple(zones)


def pick_stretch(problem: Problem, cube: int, k: int) -> tuple[float, float]:
    """[lo, hi] m along the belt the tool tracks over in the pick of `cube` with contact at grid index k."""
    t = np.array([k - problem.n_desc, k + problem.n_grip + problem.n_lift]) * problem.dt
    along = problem.scene.conveyor.along(problem.scene.p_world_cube_of(problem.cubes[cube], t))
    return float(along.min()), float(along.max())


def zones_of_pick(zones: tuple[Zone, ...], robot: int, stretch: tuple[float, float]) -> frozenset[int]:
    """Indices of the zones of `robot` that a pick tracking over `stretch` (m along the belt) uses."""
    lo, hi = stretch[0] - BODY_MARGIN_M, stretch[1] + BODY_MARGIN_M
    return frozenset(n for n, z in enumerate(zones) if robot in z.robots and lo < z.hi and hi > z.lo)


def free_from(holds: list[Hold], robot: int, zones: frozenset[int], t0: float, t1: float) -> float | None:
    """None if a hold of `zones` over [t0, t1] meets no other robot's hold; else when those holds end (s)."""
    clash = [h.t1 for h in holds if h.robot != robot and h.zones & zones and h.t0 < t1 and t0 < h.t1]
    return max(clash) if clash else None


__all__ = [
    "BODY_MARGIN_M",
    "Hold",
    "Zone",
    "free_from",
    "pick_stretch",
    "reach_stretch",
    "shared_zones",
    "zones_of_pick",
]
