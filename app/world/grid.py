"""The planning grid of a robot: the time step its problem tables and its feed's arrivals are laid on.

It follows from the robot's fixed pick times alone, so the feed (world) and the problem tables (planning)
both read it here.
"""

from __future__ import annotations

from app.errors import SceneError
from app.world.robot import Robot

# Candidate planning grids (s), coarsest first: round steps, so that dwell times stay whole multiples.
GRID_CHOICES = (0.1, 0.05, 0.04, 0.02, 0.01, 0.005)
PICK_STEPS = 10  # at least this many grid steps per pick: contact times resolved to a tenth of a pick


def grid_dt_for(robot: Robot) -> float:
    """The planning grid (s) of a robot: the coarsest round step of at most a tenth of its shortest pick.

    Every pick lasts at least its fixed part (descent, grip, lift, release), whatever the moves between:
    a tenth of that bounds the grid against every real pick, so a fast robot gets a fine grid and the
    paper's slow arm keeps 0.1 s. The approach and grip times must be whole multiples of the step.
    """
    shortest_pick = 2 * robot.approach_time_s + robot.grip_dwell_s + robot.release_dwell_s
    for dt in GRID_CHOICES:
        if dt <= shortest_pick / PICK_STEPS + 1e-12 and all(
            abs(round(x / dt) * dt - x) < 1e-9 for x in (robot.approach_time_s, robot.grip_dwell_s)
        ):
            return dt
    raise SceneError(
        f"{robot.directory / 'robot.json'}: approach_time_s and grip_dwell_s ({robot.approach_time_s} s, "
        f"{robot.grip_dwell_s} s) must be whole multiples of a planning grid step of at most a tenth of the "
        f"shortest pick ({shortest_pick:g} s), one of {', '.join(f'{x:g}' for x in GRID_CHOICES)} s"
    )
