"""Motion timing: synchronised trapezoidal joint moves (MoveJ) and the belt-tracking approach and lift.

MoveJ: every joint follows a trapezoidal velocity profile within its velocity and acceleration limits,
and all joints finish together, so a move lasts as long as its slowest joint needs (RoboDK's cycle-time
model). The slower joints keep their full acceleration and cruise slower to stretch to that duration.

Belt-tracking ramps come in two families: the cubic ones (trapezoid mode, as the paper's model has
them) start and end with a jump in acceleration; the quintic ones (jerk mode) start and end with zero
acceleration too, so that they join rest-to-rest jerk-limited MoveJs without a jump. `Ramps` bundles a
family with its peak factors, which the planner's tracking-rate estimate needs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


def joint_move_times(dq: np.ndarray, v_max: np.ndarray, a_max: np.ndarray) -> np.ndarray:
    """Per-joint minimum time (s) of trapezoidal moves over distances |dq| (..., 4)."""
    d = np.abs(dq)
    v_max, a_max = np.asarray(v_max), np.asarray(a_max)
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
    dq = np.asarray(q_to) - q_from
    d = np.abs(dq)
    a = np.asarray(a_max)
    T = float(duration)
    tau = np.clip(tau, 0.0, T)[:, None]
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
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def tracking_ramp_in(tau: np.ndarray, duration: float, speed: float) -> np.ndarray:
    """Distance (m) along the belt covered while ramping from rest to belt speed over `duration`.

    u(0) = 0, u'(0) = 0, u(T) = speed * T, u'(T) = speed: the tool starts above where the cube is at
    the start of the descent and meets it, at belt speed, exactly at contact.
    """
    x = np.clip(tau, 0.0, duration) / duration
    return speed * duration * (2.0 * x**2 - x**3)


def tracking_ramp_out(tau: np.ndarray, duration: float, speed: float) -> np.ndarray:
    """Mirror of `tracking_ramp_in`: from belt speed to rest, covering speed * duration in total."""
    return speed * duration - tracking_ramp_in(duration - np.asarray(tau), duration, speed)


# ------------------------------------------------------------------------- zero-acceleration ramps (jerk mode)
def smootherstep(x: np.ndarray) -> np.ndarray:
    """6x^5 - 15x^4 + 10x^3 on [0, 1]: starts and ends at rest with zero acceleration."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


def tracking_ramp_in_smooth(tau: np.ndarray, duration: float, speed: float) -> np.ndarray:
    """Like `tracking_ramp_in`, with zero acceleration at both ends: speed * T * (6x^3 - 8x^4 + 3x^5).

    The quintic meets u(0) = u'(0) = u''(0) = 0 and u(T) = speed * T, u'(T) = speed, u''(T) = 0.
    """
    x = np.clip(tau, 0.0, duration) / duration
    return speed * duration * x**3 * (6.0 - 8.0 * x + 3.0 * x * x)


def tracking_ramp_out_smooth(tau: np.ndarray, duration: float, speed: float) -> np.ndarray:
    """Mirror of `tracking_ramp_in_smooth`: from belt speed to rest, covering speed * duration in total."""
    return speed * duration - tracking_ramp_in_smooth(duration - np.asarray(tau), duration, speed)


@dataclass(frozen=True, kw_only=True)
class Ramps:
    """A family of approach/lift ramps and the peaks of their derivatives on x = tau / T in [0, 1].

    height(x) goes 0 -> 1 at rest at both ends; ramp_in/ramp_out(tau, T, speed) are the along-belt
    distances. Peaks: |height^(n)| <= height_peaks[n-1] (per T^n), |ramp^(n)| <= speed * ramp_peaks[n-1]
    / T^(n-1) for n = 1, 2, 3 (inf where the derivative jumps).
    """

    name: str
    height: Callable[[np.ndarray], np.ndarray]
    ramp_in: Callable[[np.ndarray, float, float], np.ndarray]
    ramp_out: Callable[[np.ndarray, float, float], np.ndarray]
    height_peaks: tuple[float, float, float]
    ramp_peaks: tuple[float, float, float]


# Cubic: height 3x^2 - 2x^3 (peak speed 1.5 at x = 1/2, acceleration 6 at the ends, jerk a jump);
# ramp 2x^2 - x^3 (peak speed 4/3 at x = 2/3, acceleration 4 at x = 0).
CUBIC_RAMPS = Ramps(
    name="cubic",
    height=smoothstep,
    ramp_in=tracking_ramp_in,
    ramp_out=tracking_ramp_out,
    height_peaks=(1.5, 6.0, math.inf),
    ramp_peaks=(4.0 / 3.0, 4.0, math.inf),
)
# Quintic: height speed 30x^2(1-x)^2 peaks at 15/8 (x = 1/2), acceleration 60x(1-x)(1-2x) at 10/sqrt(3)
# (x = (3 - sqrt 3)/6), jerk 60 at the ends; ramp speed 18x^2 - 32x^3 + 15x^4 peaks at 1.512 (x = 0.6),
# acceleration 12x(5x-3)(x-1) at 3.9402 (x = (8 - sqrt 19)/15), jerk 36 - 192x + 180x^2 at 36 (x = 0).
_X_ACC = (8.0 - math.sqrt(19.0)) / 15.0
QUINTIC_RAMPS = Ramps(
    name="quintic",
    height=smootherstep,
    ramp_in=tracking_ramp_in_smooth,
    ramp_out=tracking_ramp_out_smooth,
    height_peaks=(15.0 / 8.0, 10.0 / math.sqrt(3.0), 60.0),
    ramp_peaks=(1.512, 12.0 * _X_ACC * (3.0 - 5.0 * _X_ACC) * (1.0 - _X_ACC), 36.0),
)
