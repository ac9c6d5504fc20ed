"""A plan's value and times, checked without the decoder that made them: restated timing and the FK replay."""

import numpy as np
import pytest

from app.planning import PLANNER_NAMES, run_planner
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.verify.program import verify_program
from tests.support.independent import GRID_DT, trapezoid_movej_time

CASES = [(seed, robot) for seed in (140, 141) for robot in ("arm4", "scara4")]


def _scene_numbers(pr):
    """Per cube, from the scene file: material value, bin index, distance along the belt at t = 0."""
    data = pr.scene.data
    start = np.array(data["conveyor"]["start_xyz"], dtype=float)
    direction = np.array(data["conveyor"]["direction"], dtype=float)
    direction /= np.linalg.norm(direction)
    bins = [b["material"] for b in data["bins"]]
    value = [float(data["materials"][c["material"]]["value"]) for c in data["cubes"]]
    bin_of = [bins.index(c["material"]) for c in data["cubes"]]
    along = [float((np.array(c["xyz"]) - start) @ direction) for c in data["cubes"]]
    return value, bin_of, along, data["conveyor"]


@pytest.mark.parametrize("seed, robot", CASES)
def test_every_planners_schedule_follows_from_raw_ik_and_the_trapezoid_rule(seed, robot, random_problem):
    """Each pick, recomputed from the tables' IK poses and robot.json: MoveJ there (trapezoids), arrive
    before the descent, contact on the 0.1 s grid with the cube on the belt, grip, lift, carry, release."""
    pr = random_problem(seed, 9, robot)
    r = pr.robot
    v_max, a_max = r.velocity_limits, r.acceleration_limits
    value, bin_of, along, conveyor = _scene_numbers(pr)
    n_desc, n_grip = round(r.approach_time_s / GRID_DT[robot]), round(r.grip_dwell_s / GRID_DT[robot])
    for name in PLANNER_NAMES:
        res = run_planner(pr, name, seed=seed)
        t_free, q_here, total = 0.0, np.array(r.home_q), 0.0
        assert res.decoded.picks, name
        for pk in res.decoded.picks:
            i, k = pk.cube, pk.k
            assert pk.t_start == t_free and pk.t_contact == pytest.approx(GRID_DT[robot] * k, abs=1e-12), name
            t_grip_end = pk.t_contact + r.grip_dwell_s
            assert along[i] + conveyor["speed"] * t_grip_end <= conveyor["length"] + 1e-9, name  # on the belt
            move = trapezoid_movej_time(q_here, pr.q_above[i, k - n_desc], v_max, a_max)
            assert t_free + move <= pk.t_contact - r.approach_time_s + 1e-9, name  # there before the descent
            q_lift = pr.q_above[i, k + n_grip + n_desc]
            q_bin = pr.q_bins[bin_of[i]]
            carry = trapezoid_movej_time(q_lift, q_bin, v_max, a_max)
            t_release = t_grip_end + r.approach_time_s + carry
            assert pk.t_release == pytest.approx(t_release, abs=1e-9), name
            assert pk.t_finish == pytest.approx(t_release + r.release_dwell_s, abs=1e-9), name
            t_free, q_here, total = pk.t_finish, q_bin, total + value[i]
        assert res.value == total, name
        assert res.decoded.cycle_time == pytest.approx(t_free, abs=1e-9), name


@pytest.mark.parametrize("seed, robot", CASES[:2])
def test_every_planners_plan_passes_the_independent_replay_with_the_value_it_claims(seed, robot, random_problem):
    """Compiled to a program and replayed by app.verify.program (yourdfpy FK, cubes moved with the belt): no
    failed check, so the cubes the replay sees sorted are the plan's, worth what the plan says."""
    pr = random_problem(seed, 9, robot)
    for name in ("sequential", "ga", "exact"):
        res = run_planner(pr, name, seed=seed)
        program = compile_program(simulate(pr, list(res.order)), planner=res.record()).to_dict()
        assert verify_program(program) == [], name
        assert program["summary"]["total_value"] == res.value, name
        assert program["summary"]["picked"] == res.cube_ids(pr), name
