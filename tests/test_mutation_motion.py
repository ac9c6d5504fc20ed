"""The motion profiles at their edges: a move of no length or no time under the jerk profile, ruckig's
refusals as one line, and the jerk limits and profile names a robot may have, each refused in words that name
it (written to kill mutants of app/world/motion.py; docs/benchmarks.md, "Mutation testing")."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.errors import RobotError
from app.world.motion import JerkProfile, MotionError, check_motion, motion_profile, require_jerk_limits
from app.world.robot import load_robot

ARM = load_robot("arm4")


@pytest.fixture(scope="module")
def jerk():
    return JerkProfile(ARM)


def test_a_jerk_move_of_no_length_takes_no_time_and_stays_put(jerk):
    q = np.array([0.1, -0.2, 0.3, 0.4])
    assert jerk.duration(q, q).tolist() == 0.0
    assert jerk.duration(np.stack([q, q]), np.stack([q, q + 0.1])).tolist()[0] == 0.0
    still = jerk.sample(q, q, 1.5, np.array([0.0, 0.7, 1.5]))
    assert still.shape == (3, 4) and still.tolist() == [q.tolist()] * 3


def test_a_jerk_move_of_no_time_is_at_its_end_at_once(jerk):
    """A scheduled duration of 0 s (or less) puts the joints at the target for every sample, whole numbers
    given or not."""
    q0, q1 = np.zeros(4), np.array([0.3, 0.2, -0.1, 0.5])
    for duration in (0.0, -1.0):
        at_end = jerk.sample(q0, q1, duration, np.array([0.0, 0.5]))
        assert at_end.shape == (2, 4) and at_end.tolist() == [q1.tolist()] * 2
    whole = jerk.sample([0, 0, 0, 0], [1, 0, 0, 0], 0.0, [0.0])
    assert whole.dtype == np.float64 and whole.tolist() == [[1.0, 0.0, 0.0, 0.0]]


def test_a_move_ruckig_cannot_time_is_one_line_naming_the_robot_the_move_to_4_digits_and_why(jerk):
    with pytest.raises(MotionError) as caught:
        jerk.duration(np.array([0.123456, 0.0, 0.0, 0.0]), np.array([1e30, 0.654321, 0.0, 0.0]))
    text = str(caught.value)
    head = "robot arm4: ruckig cannot time the MoveJ [0.1235, 0.0, 0.0, 0.0] -> [1e+30, 0.6543, 0.0, 0.0]: "
    assert text.startswith(head)
    why = text[len(head) :]
    assert why.startswith("[ruckig] ") and len(why) == 160  # ruckig's long report, cut
    assert why == " ".join(why.split())  # on one line, single spaces


@pytest.mark.parametrize(
    ("limits", "shown"),
    [
        (None, "None"),
        (np.array([160.0, 200.0, 200.0]), "[160.0, 200.0, 200.0]"),
        (np.array([160.0, np.inf, 200.0, 300.0]), "[160.0, inf, 200.0, 300.0]"),
        (np.array([160.0, 0.0, 200.0, 300.0]), "[160.0, 0.0, 200.0, 300.0]"),
        (np.array([160.0, -1.0, 200.0, 300.0]), "[160.0, -1.0, 200.0, 300.0]"),
    ],
)
def test_jerk_limits_that_are_not_four_positive_numbers_are_refused_naming_the_robot_json(limits, shown):
    robot = dataclasses.replace(ARM, jerk_limits=limits)
    with pytest.raises(RobotError) as caught:
        require_jerk_limits(robot)
    assert str(caught.value) == (
        f"{ARM.directory / 'robot.json'}: jerk_limits: robot arm4 needs 4 positive jerk limits "
        f"(rad/s^3 or m/s^3) for motion 'jerk', got {shown}"
    )


def test_jerk_limits_under_one_are_still_limits():
    robot = dataclasses.replace(ARM, jerk_limits=np.array([0.5, 0.5, 0.5, 0.5]))
    assert require_jerk_limits(robot).tolist() == [0.5] * 4
    assert motion_profile(robot, "jerk").duration(np.zeros(4), np.full(4, 0.01)) > 0


def test_an_unknown_motion_is_refused_naming_where_it_was_asked():
    with pytest.raises(MotionError) as caught:
        check_motion("fast")
    assert str(caught.value) == "motion: unknown motion 'fast' (known: trapezoid, jerk)"
    with pytest.raises(MotionError) as caught:
        check_motion(3, "robot.json: motion")
    assert str(caught.value) == "robot.json: motion: unknown motion 3 (known: trapezoid, jerk)"
