"""Trapezoidal MoveJ timing and both modes' tracking ramps, against textbook values and finite differences."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.world.timing import (
    CUBIC_RAMPS,
    QUINTIC_RAMPS,
    joint_move_times,
    movej_duration,
    sample_movej,
    smootherstep,
    smoothstep,
    tracking_ramp_in,
    tracking_ramp_in_smooth,
    tracking_ramp_out,
    tracking_ramp_out_smooth,
)


def test_a_long_move_cruises_and_takes_distance_over_speed_plus_speed_over_acceleration():
    assert joint_move_times(np.array([2.0]), np.array([2.0]), np.array([6.0]))[0] == pytest.approx(1 + 2 / 6)


def test_a_short_move_is_triangular():
    assert joint_move_times(np.array([0.1]), np.array([2.0]), np.array([6.0]))[0] == pytest.approx(
        2 * math.sqrt(0.1 / 6)
    )


def test_the_slowest_joint_sets_the_duration():
    v, a = np.array([1.0, 2.0, 2.0, 3.0]), np.array([5.0, 5.0, 5.0, 5.0])
    d = movej_duration(np.zeros(4), np.array([0.5, 3.0, -0.1, 0.0]), v, a)
    assert d == pytest.approx(3.0 / 2.0 + 2.0 / 5.0)


@settings(max_examples=60, deadline=None)
@given(
    q0=st.lists(st.floats(-2, 2), min_size=4, max_size=4),
    q1=st.lists(st.floats(-2, 2), min_size=4, max_size=4),
)
def test_sampled_movej_starts_ends_and_stays_within_limits(q0, q1):
    q0, q1 = np.array(q0), np.array(q1)
    v, a = np.array([2.0, 2.0, 2.0, 3.0]), np.array([6.0, 6.0, 8.0, 12.0])
    T = float(movej_duration(q0, q1, v, a))
    dt = 0.001
    tau = np.arange(0.0, T + dt, dt)
    q = sample_movej(q0, q1, T, tau, a)
    assert np.allclose(q[0], q0)
    assert np.allclose(sample_movej(q0, q1, T, np.array([T]), a)[0], q1, atol=1e-12)
    vel = np.abs(np.diff(q, axis=0)) / dt
    acc = np.abs(np.diff(q, 2, axis=0)) / dt**2
    assert np.all(vel <= v * (1 + 1e-9) + 1e-9)
    assert np.all(acc <= a * (1 + 1e-6) + 1e-6)


def test_tracking_ramps_start_and_end_at_the_right_speeds():
    T, v, h = 0.5, 0.03, 1e-6
    assert tracking_ramp_in(np.array([0.0]), T, v)[0] == 0.0
    assert tracking_ramp_in(np.array([T]), T, v)[0] == pytest.approx(v * T)
    speed = lambda f, t: (f(np.array([t + h]), T, v)[0] - f(np.array([t - h]), T, v)[0]) / (2 * h)  # noqa: E731
    assert speed(tracking_ramp_in, h) == pytest.approx(0.0, abs=1e-5)
    assert speed(tracking_ramp_in, T - h) == pytest.approx(v, rel=1e-3)
    assert speed(tracking_ramp_out, h) == pytest.approx(v, rel=1e-3)
    assert speed(tracking_ramp_out, T - h) == pytest.approx(0.0, abs=1e-5)
    assert tracking_ramp_out(np.array([T]), T, v)[0] == pytest.approx(v * T)


# ------------------------------------------------------------------------------ jerk-mode ramps
def _derivatives(f, T, n=20001):
    """Samples of f on [0, T] and its first three derivatives by finite differences."""
    tau = np.linspace(0.0, T, n)
    h = tau[1] - tau[0]
    y = f(tau)
    d1 = np.gradient(y, h)
    d2 = np.gradient(d1, h)
    d3 = np.gradient(d2, h)
    return y, d1, d2, d3


def test_the_quintic_height_ramp_starts_and_ends_at_rest_with_zero_acceleration_and_its_peaks_are_stated():
    y, d1, d2, d3 = _derivatives(smootherstep, 1.0)
    assert y[0] == 0.0 and y[-1] == pytest.approx(1.0)
    # (finite differences at an end are one-sided: 1e-2 is far below the cubic's 6 there)
    for d in (d1, d2):
        assert abs(d[0]) < 1e-2 and abs(d[-1]) < 1e-2
    peaks = QUINTIC_RAMPS.height_peaks
    assert peaks == pytest.approx((15 / 8, 10 / math.sqrt(3), 60.0))
    for d, peak in zip((d1, d2, d3), peaks, strict=True):
        assert np.max(np.abs(d[2:-2])) <= peak * (1 + 1e-3)
        assert np.max(np.abs(d[2:-2])) >= peak * 0.99  # the stated peak is reached: a tight bound


def test_the_quintic_belt_ramps_meet_the_belt_speed_with_zero_acceleration_at_both_ends():
    T, v = 0.5, 0.03
    y, d1, d2, d3 = _derivatives(lambda tau: tracking_ramp_in_smooth(tau, T, v), T)
    assert y[0] == 0.0 and y[-1] == pytest.approx(v * T)
    assert abs(d1[0]) < 1e-6 and d1[-1] == pytest.approx(v, rel=1e-4)
    assert abs(d2[0]) < 1e-2 * v / T and abs(d2[-1]) < 1e-2 * v / T  # the cubic has 4 v/T and -2 v/T
    u1, u2, u3 = QUINTIC_RAMPS.ramp_peaks
    assert (u1, u2, u3) == pytest.approx((1.512, 3.9402, 36.0), abs=1e-4)
    for d, peak in ((d1, u1 * v), (d2, u2 * v / T), (d3, u3 * v / T**2)):
        assert np.max(np.abs(d[2:-2])) <= peak * (1 + 1e-3)
        assert np.max(np.abs(d[2:-2])) >= peak * 0.99
    y_out, o1, o2, _ = _derivatives(lambda tau: tracking_ramp_out_smooth(tau, T, v), T)
    assert y_out[0] == 0.0 and y_out[-1] == pytest.approx(v * T)
    assert o1[0] == pytest.approx(v, rel=1e-4) and abs(o1[-1]) < 1e-6
    assert abs(o2[0]) < 1e-2 * v / T and abs(o2[-1]) < 1e-2 * v / T


def test_the_cubic_ramps_of_trapezoid_mode_are_unchanged_and_start_with_a_jump_in_acceleration():
    T, v = 0.5, 0.03
    x = np.linspace(0.0, 1.0, 11)
    assert np.allclose(smoothstep(x), 3 * x**2 - 2 * x**3)
    assert np.allclose(tracking_ramp_in(x * T, T, v), v * T * (2 * x**2 - x**3))
    _, _, d2, _ = _derivatives(lambda tau: tracking_ramp_in(tau, T, v), T)
    assert d2[5] == pytest.approx(4 * v / T, rel=1e-2)  # 4 v/T from rest: what jerk mode must not have
    assert CUBIC_RAMPS.height_peaks[:2] == (1.5, 6.0) and CUBIC_RAMPS.ramp_peaks[1] == 4.0
