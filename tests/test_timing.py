"""Trapezoidal MoveJ timing and sampling, checked against textbook values and finite differences."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.timing import (
    joint_move_times,
    movej_duration,
    sample_movej,
    tracking_ramp_in,
    tracking_ramp_out,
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
