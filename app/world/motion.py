"""Motion profiles behind one interface, so tables, simulation and programs all time a MoveJ the same way.

A profile answers two questions about a rest-to-rest synchronised MoveJ: how long it takes
(`duration`, vectorised over the planner's tables) and where the joints are at given times into it
(`sample`, for the trajectory). It also names the belt-tracking ramps that join it: a profile without a
jump in acceleration needs ramps without one too.

- "trapezoid": per-joint trapezoidal velocity (RoboDK's cycle-time model), `app.world.timing`; cubic ramps.
- "jerk": the time-optimal jerk-limited profile of ruckig (all joints finish together), quintic ramps
  that start and end with zero acceleration. Ruckig is the well-kept library for exactly this: the
  profile is never written by hand here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
import ruckig
from ruckig import Trajectory

from app.errors import RobotError, SortCellError
from app.world.timing import CUBIC_RAMPS, QUINTIC_RAMPS, Ramps, movej_duration, sample_movej

if TYPE_CHECKING:
    from app.world.robot import Robot

MOTIONS = ("trapezoid", "jerk")  # the first is the default of a robot.json without "motion"
_RUCKIG_OK = (ruckig.Result.Working, ruckig.Result.Finished)
JERK_NUDGE = 1e-9  # share by which a retry lowers the jerk limits when ruckig fails on a profile boundary


class MotionError(SortCellError):
    """A motion profile was asked for that does not exist, or cannot time a move (names the robot)."""


class MotionProfile(Protocol):
    """Timing and sampling of rest-to-rest synchronised MoveJs of one robot."""

    name: str
    ramps: Ramps

    def duration(self, q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
        """Durations (s) of MoveJs between joint vectors (..., 4) (broadcast), shape (...)."""
        ...

    def sample(self, q_from: np.ndarray, q_to: np.ndarray, duration: float, tau: np.ndarray) -> np.ndarray:
        """Joints (M, 4) at times `tau` (M,) s into a MoveJ q_from -> q_to stretched to `duration` s."""
        ...


class TrapezoidProfile:
    """Per-joint trapezoidal velocity within velocity and acceleration limits; the slowest joint sets the time."""

    name = "trapezoid"
    ramps = CUBIC_RAMPS

    def __init__(self, robot: Robot) -> None:
        self.v_max = robot.velocity_limits
        self.a_max = robot.acceleration_limits

    def duration(self, q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
        return np.asarray(movej_duration(q_from, q_to, self.v_max, self.a_max))

    def sample(self, q_from: np.ndarray, q_to: np.ndarray, duration: float, tau: np.ndarray) -> np.ndarray:
        return sample_movej(q_from, q_to, duration, tau, self.a_max)


class JerkProfile:
    """Ruckig's time-optimal jerk-limited MoveJ, from rest to rest, all joints finishing together."""

    name = "jerk"
    ramps = QUINTIC_RAMPS

    def __init__(self, robot: Robot) -> None:
        self.robot_name = robot.name
        self.jerk = require_jerk_limits(robot)
        self._otg = ruckig.Ruckig(4)
        self._traj = ruckig.Trajectory(4)
        self._inp = ruckig.InputParameter(4)
        self._inp.max_velocity = robot.velocity_limits.tolist()
        self._inp.max_acceleration = robot.acceleration_limits.tolist()
        self._inp.max_jerk = self.jerk.tolist()
        # current/target velocity and acceleration stay at their default 0: every MoveJ is rest to rest

    def _calculate(self, q_from: list[float], q_to: list[float], minimum: float | None = None) -> Trajectory:
        inp = self._inp
        inp.current_position = q_from
        inp.target_position = q_to
        inp.minimum_duration = minimum
        try:
            try:
                result = self._otg.calculate(inp, self._traj)
            except ruckig.RuckigError:
                # Ruckig can fail numerically exactly on a boundary between its profile types (a move of
                # 2 a^3 / j^2, a round number for a gantry's round limits): a jerk limit lower by a
                # billionth moves off it. Invalid input (a NaN, a zero limit) fails again.
                inp.max_jerk = (self.jerk * (1.0 - JERK_NUDGE)).tolist()
                try:
                    result = self._otg.calculate(inp, self._traj)
                finally:
                    inp.max_jerk = self.jerk.tolist()
        except ruckig.RuckigError as exc:
            why = " ".join(str(exc).split())[:160]
        else:
            if result in _RUCKIG_OK:
                return self._traj
            why = result.name
        move = f"{[round(x, 4) for x in q_from]} -> {[round(x, 4) for x in q_to]}"
        raise MotionError(f"robot {self.robot_name}: ruckig cannot time the MoveJ {move}: {why}")

    def duration(self, q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
        a, b = np.broadcast_arrays(np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float))
        flat_a, flat_b = a.reshape(-1, 4).tolist(), b.reshape(-1, 4).tolist()
        out = np.empty(len(flat_a))
        for n, (qa, qb) in enumerate(zip(flat_a, flat_b, strict=True)):
            out[n] = self._calculate(qa, qb).duration if qa != qb else 0.0
        return out.reshape(a.shape[:-1])

    def sample(self, q_from: np.ndarray, q_to: np.ndarray, duration: float, tau: np.ndarray) -> np.ndarray:
        q_from = np.asarray(q_from, dtype=float)
        q_to = np.asarray(q_to, dtype=float)
        tau = np.asarray(tau, dtype=float)
        if np.array_equal(q_from, q_to) or duration <= 0.0:
            return np.repeat((q_to if duration <= 0.0 else q_from)[None, :], len(tau), axis=0)
        # Stretched to the scheduled duration (never shorter than the optimum; equal to it in a simulation).
        traj = self._calculate(q_from.tolist(), q_to.tolist(), float(duration))
        T = traj.duration
        return np.array([traj.at_time(float(min(max(x, 0.0), T)))[0] for x in tau]).reshape(len(tau), 4)


def require_jerk_limits(robot: Robot) -> np.ndarray:
    """The robot's jerk limits (4,) rad/s^3 or m/s^3, or one error naming its robot.json and the field."""
    jl = robot.jerk_limits
    if jl is None or jl.shape != (4,) or not np.all(np.isfinite(jl)) or np.any(jl <= 0):
        shown = None if jl is None else jl.tolist()
        raise RobotError(
            f"{robot.directory / 'robot.json'}: jerk_limits: robot {robot.name} needs 4 positive jerk limits "
            f"(rad/s^3 or m/s^3) for motion 'jerk', got {shown}"
        )
    return jl


def check_motion(name: object, where: str = "motion") -> str:
    """`name` if it is a known motion profile, else one error naming `where`."""
    if name not in MOTIONS:
        raise MotionError(f"{where}: unknown motion {name!r} (known: {', '.join(MOTIONS)})")
    assert isinstance(name, str)
    return name


def motion_profile(robot: Robot, motion: str | None = None) -> MotionProfile:
    """The profile `motion` ("trapezoid" or "jerk") of `robot`; None: the robot's default (robot.json motion)."""
    name = check_motion(robot.motion if motion is None else motion)
    return JerkProfile(robot) if name == "jerk" else TrapezoidProfile(robot)
