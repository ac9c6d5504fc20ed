"""The planning grid worked out by hand for robots of made-up pick times: the coarsest round step of at most a
tenth of the shortest pick (2 x approach + grip + release) that the approach and grip times are whole
multiples of, the tenth met exactly, and the refusal word for word (written to kill mutants of
app/world/grid.py; docs/benchmarks.md, "Mutation testing")."""

from __future__ import annotations

import dataclasses

import pytest

from app.errors import SceneError
from app.world.grid import grid_dt_for
from app.world.robot import load_robot

ARM = load_robot("arm4")


@pytest.mark.parametrize(
    ("approach", "grip", "release", "dt"),
    [
        (0.5, 0.2, 0.2, 0.1),  # the paper's arm: a pick of at least 1.4 s
        (0.3, 0.2, 0.2, 0.1),  # 1.0 s: a tenth is exactly 0.1 s, which is allowed
        (0.1, 0.2, 0.3, 0.05),  # 0.7 s: 0.1 is over a tenth (0.07)
        (0.3, 0.1, 0.0, 0.05),  # 0.7 s with no release dwell: 3 x approach would allow 0.1
        (0.1, 0.1, 0.1, 0.02),  # 0.4 s: 0.04 is under a tenth, but 0.1 s is not a whole number of 0.04 s
        (0.02, 0.01, 0.03, 0.005),  # 0.08 s: only the finest step is under a tenth
    ],
)
def test_the_grid_is_the_coarsest_round_step_under_a_tenth_of_the_shortest_pick(approach, grip, release, dt):
    robot = dataclasses.replace(ARM, approach_time_s=approach, grip_dwell_s=grip, release_dwell_s=release)
    assert grid_dt_for(robot) == dt


def test_pick_times_no_round_step_divides_are_refused_naming_the_robot_json():
    robot = dataclasses.replace(ARM, approach_time_s=0.0123)
    with pytest.raises(SceneError) as caught:
        grid_dt_for(robot)
    assert str(caught.value) == (
        f"{ARM.directory / 'robot.json'}: approach_time_s and grip_dwell_s (0.0123 s, 0.2 s) must be whole "
        "multiples of a planning grid step of at most a tenth of the shortest pick (0.4246 s), one of 0.1, "
        "0.05, 0.04, 0.02, 0.01, 0.005 s"
    )
