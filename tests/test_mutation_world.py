"""The timing model's edges, asked directly against numbers worked by hand: the ramps before their start and
after their end, a trapezoid move on each side of its cruise threshold, several moves timed at once, and a move
of no length or no time (written to kill mutants of app/world/timing.py; docs/benchmarks.md, "Mutation
testing")."""

from __future__ import annotations

import numpy as np
import pytest

from app.world.timing import (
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


@pytest.mark.parametrize("height", [smoothstep, smootherstep])
def test_a_height_ramp_rests_at_0_before_its_start_and_at_1_after_its_end(height):
    assert height(np.array([-0.5, 0.0, 0.5, 1.0, 1.5, 3.0])).tolist() == [0.0, 0.0, 0.5, 1.0, 1.0, 1.0]
    assert height(np.array([0, 1])).tolist() == [0.0, 1.0]  # whole numbers in, floats out


@pytest.mark.parametrize(
    ("ramp", "half"),
    [
        (tracking_ramp_in, 2 * 0.25 - 0.125),  # 2x^2 - x^3 at x = 1/2
        (tracking_ramp_in_smooth, 0.125 * (6 - 4 + 0.75)),  # x^3 (6 - 8x + 3x^2)
        (tracking_ramp_out, 1 - (2 * 0.25 - 0.125)),
        (tracking_ramp_out_smooth, 1 - 0.125 * (6 - 4 + 0.75)),
    ],
)
def test_a_tracking_ramp_covers_nothing_before_and_speed_times_duration_after(ramp, half):
    """Over 0.4 s at 0.05 m/s: 0 m before the start, 0.02 m at and after the end, the polynomial in between."""
    T, v = 0.4, 0.05
    got = ramp(np.array([-0.3, 0.0, 0.2, 0.4, 0.7, 5.0]), T, v)
    assert got == pytest.approx([0.0, 0.0, v * T * half, v * T, v * T, v * T], abs=1e-15)


def test_a_trapezoid_times_each_joint_on_its_side_of_the_cruise_threshold():
    """v = 1.5 rad/s, a = 2 rad/s^2: cruise is reached beyond v^2 / a = 1.125 rad. 1 rad takes 2 sqrt(1/2) s;
    1.3 rad takes 1.3 / 1.5 + 1.5 / 2 s; at exactly 1.125 rad both formulas give 1.5 s."""
    v, a = np.full(4, 1.5), np.full(4, 2.0)
    got = joint_move_times(np.array([1.0, -1.3, 1.125, 0.0]), v, a)
    assert got == pytest.approx([2 * np.sqrt(0.5), 1.3 / 1.5 + 0.75, 1.5, 0.0], abs=1e-12)
    assert joint_move_times(np.array([1, 2, 0, 0]), np.array([1, 1, 1, 1]), np.array([1, 1, 1, 1])).tolist() == [
        2.0,
        3.0,
        0.0,
        0.0,
    ]  # whole numbers in: 2 sqrt(1) and 2 / 1 + 1 / 1


def test_moves_timed_at_once_take_each_their_slowest_joint():
    v, a = np.array([1.0, 2.0, 2.0, 3.0]), np.array([4.0, 4.0, 4.0, 4.0])
    q_from = np.zeros((3, 4))
    q_to = np.array([[1.0, 0, 0, 0], [0, 3.0, 0, 0], [0, 0, 0, 0.25]])
    # joint 0: 1 / 1 + 1 / 4; joint 1: 3 / 2 + 2 / 4; joint 3: 2 sqrt(0.25 / 4)
    assert movej_duration(q_from, q_to, v, a).tolist() == pytest.approx([1.25, 2.0, 0.5])


def test_a_movej_samples_clamp_to_its_ends_and_a_move_of_no_time_stays_put():
    q0, q1, a = np.array([0.0, 1.0, 0.0, 0.0]), np.array([1.0, 1.0, -0.5, 0.0]), np.full(4, 4.0)
    T = 1.5  # joint 0 needs 1 s (triangular), so it cruises: v = (4 * 1.5 - sqrt(36 - 16)) / 2
    q = sample_movej(q0, q1, T, np.array([-1.0, 0.0, T, T + 2.0]), a)
    assert q.shape == (4, 4)
    assert (
        q[0].tolist() == q[1].tolist() == q0.tolist() and q[2] == pytest.approx(q1) and q[3] == pytest.approx(q1)
    )
    v = (4 * T - np.sqrt(36 - 16)) / 2
    assert sample_movej(q0, q1, T, np.array([v / 4]), a)[0, 0] == pytest.approx(0.5 * 4 * (v / 4) ** 2)
    still = sample_movej(q0, q0, 0.0, np.array([0.0, 0.3, 1.0]), a)
    assert still.shape == (3, 4) and (still == q0).all()
    whole = sample_movej([0, 1, 0, 0], [0, 1, 0, 0], 0.0, np.array([0.0, 1.0]), a)
    assert whole.dtype == np.float64 and whole.tolist() == [[0.0, 1.0, 0.0, 0.0]] * 2  # whole numbers in: floats
