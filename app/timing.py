"""Motion timing: synchronised trapezoidal joint moves (MoveJ) and the belt-tracking approach and lift.

MoveJ: every joint follows a trapezoidal velocity profile within its velocity and acceleration limits,
and all joints finish together, so a move lasts as long as its slowest joint needs (RoboDK's cycle-time
model). The slower joints keep their full acceleration and cruise slower to stretch to that duration.
"""

from __future__ import annotations

import numpy as np


def joint_move_times(dq: np.ndarray, v_max: np.ndarray, a_max: np.ndarray) -> np.ndarray:
    """Per-joint minimum time (s) of trapezoidal moves over distances |dq| (..., 4)."""
    d = np.abs(np.asarray(dq, dtype=float))
    v_max = np.asarray(v_max, dtype=float)
    a_max = np.asarray(a_max, dtype=float)
    triangular = d < v_max**2 / a_max  # never reaches cruise speed
    return np.where(triangular, 2.0 * np.sqrt(d / a_max), d / v_max + v_max / a_max)


def movej_duration(q_from: np.ndarray, q_to: np.ndarray, v_max: np.ndarray, a_max: np.ndarray) -> np.ndarray:
    """Duration (s) of synchronised MoveJs between joint vectors (..., 4): the slowest joint's time."""
    return joint_move_times(np.asarray(q_to) - np.asarray(q_from), v_max, a_max).max(axis=-1)


def sample_movej(
    q_from: np.ndarray, q_to: np.ndarray, duration: float, tau: np.ndarray, a_max: np.ndarray
) -> np.ndarray:
    """Joint positions (M, 4) at times `tau` (M,) s after the start of a synchronised MoveJ lasting `duration`.

    Each joint accelerates at its limit, cruises at the speed that makes it arrive exactly at `duration`
    (never above its own limit, since `duration` is at least its own minimum time), then decelerates.
    """
    q_from = np.asarray(q_from, dtype=float)
    dq = np.asarray(q_to, dtype=float) - q_from
    d = np.abs(dq)
    a = np.asarray(a_max, dtype=float)
    T = float(duration)
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, T)[:, None]
    if T <= 0.0:
        return np.repeat(q_from[None, :], len(tau), axis=0)
    disc = np.maximum(a * a * T * T - 4.0 * a * d, 0.0)
    v = (a * T - np.sqrt(disc)) / 2.0  # cruise speed per joint
    t_acc = np.where(v > 0, v / a, 0.0)
    s = np.where(
        tau < t_acc,
        0.5 * a * tau**2,
        np.where(
            tau <= T - t_acc,
            0.5 * a * t_acc**2 + v * (tau - t_acc),
            d - 0.5 * a * (T - tau) ** 2,
        ),
    )
    s = np.minimum(s, d)
    return q_from + np.sign(dq) * s


def smoothstep(x: np.ndarray) -> np.ndarray:
    """3x^2 - 2x^3 on [0, 1]: starts and ends at rest."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def tracking_ramp_in(tau: np.ndarray, duration: float, speed: float) -> np.ndarray:
    """Distance (m) along the belt covered while ramping from rest to belt speed over `duration`.

    u(0) = 0, u'(0) = 0, u(T) = speed * T, u'(T) = speed: the tool starts above where the cube is at
    the start of the descent and meets it, at belt speed, exactly at contact.
    """
    x = np.clip(np.asarray(tau, dtype=float), 0.0, duration) / duration
    return speed * duration * (2.0 * x**2 - x**3)


def tracking_ramp_out(tau: np.ndarray, duration: float, speed: float) -> np.ndarray:
    """Mirror of `tracking_ramp_in`: from belt speed to rest, covering speed * duration in total."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, duration)
    return speed * duration - tracking_ramp_in(duration - tau, duration, speed)
