"""Shared zones of a several-robot line: where two robots can reach the same stretch of belt, one at a time.

Why a zone and not a path planner: industrial lines keep robots apart the same way, with an interlock on the
stretch both can reach, and it needs nothing but the planner's own tables. Each robot's reach along the belt
is the stretch its arm sweeps over (every link and the tool, along both MoveJs and the tracked descent, grip
and lift of feasible picks on probe paths across the belt), widened by BODY_MARGIN_M for the links' width.
Two robots whose widened stretches overlap share that overlap as a zone. A pick uses a zone when its own
sweep, widened the same way, meets it; it holds the zone from the moment it leaves its bin (start of the
MoveJ) until it has let its cube go over its own bin (end of the release dwell), since the arm may sweep
anywhere between; each robot's bins stand on its own side, away from the zone. A pick may not hold a zone
while another robot's committed pick holds it: the line delays it (the arm waits at its bin) or picks
another cube. The robots' bodies are then checked, sample by sample, against the URDF geometry
(app.world.collision): the zone is the rule, the check is the proof.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.planning.problem import Problem

# m along the belt around the swept link origins: half the widest link (scara4's 0.11 m shoulder,
# gantry4's 0.12 m carriage) plus the 10 mm clearance and a few mm for the poses between samples
BODY_MARGIN_M = 0.08
SWEEP_SAMPLES = 8  # poses along each MoveJ of a pick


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


def pick_poses(problem: Problem, source: int, cube: int, k: int) -> np.ndarray:
    """(2 * SWEEP_SAMPLES, 4) joint poses along one pick's two MoveJs: from `source` to above the cube (the
    start of its tracked descent), and from the end of its lift to its bin.

    A MoveJ is a straight line in joint space whatever its timing, so poses along it bound where the arm
    goes (a SCARA's elbow swings wide of the line between its tool's end points).
    """
    q_from = problem.q_sources[source]
    q_desc = problem.q_above_at(cube, k - problem.n_desc)
    q_lift = problem.q_above_at(cube, k + problem.n_grip + problem.n_lift)
    q_bin = problem.q_bins[int(problem.cube_bin[cube])]
    s = np.linspace(0.0, 1.0, SWEEP_SAMPLES)[:, None]
    return np.vstack([q_from + s * (q_desc - q_from), q_lift + s * (q_bin - q_lift)])


def pick_sweep(problem: Problem, source: int, cube: int, k: int) -> tuple[float, float]:
    """[lo, hi] m along the belt that the arm (every link origin and the tool) sweeps over in one pick."""
    points = problem.kin.arm_points(pick_poses(problem, source, cube, k)).reshape(-1, 3)
    along = problem.scene.conveyor.along(points)
    return float(along.min()), float(along.max())


def reach_poses(problem: Problem, every: int = 10) -> np.ndarray:
    """(M, 4) joint poses of the problem's feasible picks: every `every`-th feasible contact of each cube,
    from every source (the probes of a line: where the arm can go at all)."""
    poses = [np.asarray(problem.q_sources)]
    for i in range(problem.n_cubes):
        for k in np.flatnonzero(problem.valid[i])[::every]:
            for source in range(len(problem.q_sources)):
                poses.append(pick_poses(problem, source, i, int(k)))
    return np.vstack(poses)


def reach_stretch(problem: Problem, poses: np.ndarray) -> tuple[float, float] | None:
    """[lo, hi] m along the belt the arm sweeps over at `poses` (reach_poses); None without a feasible pick."""
    if len(poses) <= len(problem.q_sources):
        return None
    along = problem.scene.conveyor.along(problem.kin.arm_points(poses).reshape(-1, 3))
    return float(along.min()), float(along.max())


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
    "pick_sweep",
    "pick_poses",
    "reach_poses",
    "reach_stretch",
    "shared_zones",
    "zones_of_pick",
]
