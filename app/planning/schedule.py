"""Simulation of a pick order: the schedule, the motion timeline and the joint trajectory sampled at dt.

The schedule comes from the problem's tables; the motion between table poses is then worked out for
real: synchronised MoveJs of the problem's motion profile (trapezoid or ruckig's jerk-limited one, the
same that timed the tables), and IK at every sample of the belt-tracking approach, grip and lift, whose
ramps are the profile's (quintic in jerk mode, so that they join the MoveJs without a jump in acceleration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.errors import UnreachableError
from app.planning.problem import HOME, Decoded, Pick, Problem
from app.world.scene import Scene

TRAJECTORY_DT = 0.01  # s


@dataclass(frozen=True, kw_only=True)
class Motion:
    """One stretch of the timeline. kind: MoveJ, Wait, Approach, Grip, Lift, Release (times in s)."""

    kind: str
    t0: float
    t1: float
    q0: np.ndarray  # (4,) joints at t0
    q1: np.ndarray  # (4,) joints at t1
    cube: int | None = None  # index of the cube being picked or carried
    bin: int | None = None  # index of the target bin (MoveJ to bin, Release)

    @property
    def duration(self) -> float:
        return self.t1 - self.t0


@dataclass(frozen=True, kw_only=True)
class Event:
    kind: str  # "grip" or "release"
    t: float
    cube: int
    bin: int | None = None


@dataclass(frozen=True, kw_only=True)
class Simulation:
    """Everything that happens in one cycle; `t` (M,) s and `q` (M, 4) are the sampled trajectory."""

    problem: Problem
    decoded: Decoded
    motions: tuple[Motion, ...]
    events: tuple[Event, ...]
    dt: float
    t: np.ndarray
    q: np.ndarray

    @property
    def value(self) -> float:
        return self.decoded.value

    @property
    def cycle_time(self) -> float:
        return self.decoded.cycle_time


def _timeline(problem: Problem, decoded: Decoded) -> tuple[list[Motion], list[Event]]:
    motions: list[Motion] = []
    events: list[Event] = []
    q_here = problem.q_sources[problem.start.source].copy()
    t_here = 0.0  # a plan from a later start state waits at its source until then
    for pk in decoded.picks:
        i, k = pk.cube, pk.k
        b = int(problem.cube_bin[i])
        q_desc = problem.q_above_at(i, k - problem.n_desc)
        q_lift = problem.q_above_at(i, k + problem.n_grip + problem.n_lift)
        q_touch, q_grip_end = problem.q_contact_at(i, k), problem.q_contact_at(i, k + problem.n_grip)
        t_desc = pk.t_contact - problem.n_desc * problem.dt
        t_arrive = pk.t_start + problem.approach_time_at(pk.source, i, k)
        t_grip_end = pk.t_contact + problem.n_grip * problem.dt
        t_lift_end = t_grip_end + problem.n_lift * problem.dt
        if pk.t_start > t_here + 1e-12:
            # A line decides its next pick only when it has seen the cube: the arm waits where it is.
            motions.append(Motion(kind="Wait", t0=t_here, t1=pk.t_start, q0=q_here, q1=q_here))
        motions.append(Motion(kind="MoveJ", t0=pk.t_start, t1=t_arrive, q0=q_here, q1=q_desc, cube=i))
        if t_desc > t_arrive + 1e-12:
            motions.append(Motion(kind="Wait", t0=t_arrive, t1=t_desc, q0=q_desc, q1=q_desc, cube=i))
        motions.append(Motion(kind="Approach", t0=t_desc, t1=pk.t_contact, q0=q_desc, q1=q_touch, cube=i))
        events.append(Event(kind="grip", t=pk.t_contact, cube=i))
        motions.append(
            Motion(
                kind="Grip",
                t0=pk.t_contact,
                t1=t_grip_end,
                q0=q_touch,
                q1=q_grip_end,
                cube=i,
            )
        )
        motions.append(
            Motion(
                kind="Lift",
                t0=t_grip_end,
                t1=t_lift_end,
                q0=q_grip_end,
                q1=q_lift,
                cube=i,
            )
        )
        motions.append(
            Motion(kind="MoveJ", t0=t_lift_end, t1=pk.t_release, q0=q_lift, q1=problem.q_bins[b], cube=i, bin=b)
        )
        events.append(Event(kind="release", t=pk.t_release, cube=i, bin=b))
        motions.append(
            Motion(
                kind="Release",
                t0=pk.t_release,
                t1=pk.t_finish,
                q0=problem.q_bins[b],
                q1=problem.q_bins[b],
                cube=i,
                bin=b,
            )
        )
        q_here, t_here = problem.q_bins[b], pk.t_finish
    return motions, events


def tool_target(problem: Problem, m: Motion, t: np.ndarray) -> np.ndarray:
    """World tool positions (M, 3) m at times t during a belt-tracking motion (Approach, Grip, Lift)."""
    i = m.cube
    assert i is not None
    d = problem.scene.conveyor.direction
    h = problem.robot.approach_height
    tau = np.asarray(t, dtype=float) - m.t0
    T = m.t1 - m.t0
    z = np.array([0.0, 0.0, 1.0])
    ramps = problem.profile.ramps
    if m.kind == "Grip":
        return problem.p_world_top(i, t)
    if m.kind == "Approach":
        start = problem.p_world_top(i, m.t0)
        u = ramps.ramp_in(tau, T, problem.speed)
        return start + u[:, None] * d + (h * (1.0 - ramps.height(tau / T)))[:, None] * z
    if m.kind == "Lift":
        start = problem.p_world_top(i, m.t0)
        u = ramps.ramp_out(tau, T, problem.speed)
        return start + u[:, None] * d + (h * ramps.height(tau / T))[:, None] * z
    raise ValueError(f"{m.kind} is not a tracking motion")


def sample(problem: Problem, motions: list[Motion], dt: float = TRAJECTORY_DT) -> tuple[np.ndarray, np.ndarray]:
    """The joint trajectory (t (M,), q (M, 4)) at a uniform dt over the whole timeline."""
    if not motions:
        return np.zeros(1), problem.robot.home_q[None, :].copy()
    t_end = motions[-1].t1
    n_samples = int(math.ceil(t_end / dt - 1e-9)) + 1  # the last sample is at or just after the end
    t = np.arange(n_samples) * dt
    q = np.empty((n_samples, 4))
    for m in motions:
        lo = int(math.ceil(m.t0 / dt - 1e-9))
        hi = int(math.ceil(m.t1 / dt - 1e-9)) if m is not motions[-1] else n_samples
        idx = np.arange(lo, min(hi, n_samples))
        if len(idx) == 0:
            continue
        ts = t[idx]
        if m.kind == "MoveJ":
            q[idx] = problem.profile.sample(m.q0, m.q1, m.duration, ts - m.t0)
        elif m.kind in ("Wait", "Release"):
            q[idx] = m.q0
        else:
            q_prev = m.q0
            cube_id = problem.cubes[m.cube].id if m.cube is not None else "?"
            for n, p in zip(idx, tool_target(problem, m, ts), strict=True):
                qn = problem.kin.ik(p, q_prev)
                if qn is None:
                    raise UnreachableError(
                        f"{m.kind} of cube {cube_id} at t={t[n]:.2f} s: "
                        f"tool position {np.round(p, 4).tolist()} is out of reach"
                    )
                q[n] = q_prev = qn
    return t, q


def simulate(
    problem: Problem | Scene,
    order: list[int] | list[str],
    dt: float = TRAJECTORY_DT,
    *,
    not_before: list[float] | tuple[float, ...] | None = None,
) -> Simulation:
    """Decode `order` (cube indices or ids) against the tables and simulate the resulting cycle.

    Given a Scene, its problem tables are built first (about 0.2 s); pass a Problem to reuse them.
    `not_before[j]`: the j-th pick starts no earlier (a line run decides each pick when it sees it).
    """
    if isinstance(problem, Scene):
        problem = Problem(problem)
    idx = [problem.cube_index(c) if isinstance(c, str) else int(c) for c in order]
    decoded = problem.decode(idx, not_before=not_before)
    motions, events = _timeline(problem, decoded)
    t, q = sample(problem, motions, dt)
    return Simulation(
        problem=problem, decoded=decoded, motions=tuple(motions), events=tuple(events), dt=dt, t=t, q=q
    )


__all__ = ["HOME", "Event", "Motion", "Pick", "Simulation", "TRAJECTORY_DT", "sample", "simulate", "tool_target"]
