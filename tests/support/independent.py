"""The spec's rules restated for tests, from raw scene and robot data: never the code they check.

Each helper is written from the README's words (arrival order, trapezoidal MoveJ, the pick's timing)
and reads only a scene's JSON, a robot's raw numbers and the tables' raw IK poses, so that a bug in
the planner's own statement of a rule shows up as a disagreement rather than being tested against itself.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

# s: contact times lie on each robot's planning grid, a tenth of its shortest pick or finer (README, motion
# and timing model): 0.1 s for the paper's slow arm, 0.02 s for the industrial SCARA and the gantry.
GRID_DT = {"arm4": 0.1, "scara4": 0.02, "gantry4": 0.02}


def arrival_order_from_geometry(scene_data: dict[str, Any]) -> list[str]:
    """Cube ids, most downstream first: distance along the belt from its start, from the JSON numbers."""
    start = np.array(scene_data["conveyor"]["start_xyz"], dtype=float)
    direction = np.array(scene_data["conveyor"]["direction"], dtype=float)
    direction /= np.linalg.norm(direction)
    along = {c["id"]: float((np.array(c["xyz"], dtype=float) - start) @ direction) for c in scene_data["cubes"]}
    # Python's sort is stable: equal distances keep the file's order.
    return sorted(along, key=lambda cid: -along[cid])


def trapezoid_movej_time(q_from: np.ndarray, q_to: np.ndarray, v_max: np.ndarray, a_max: np.ndarray) -> float:
    """Synchronised MoveJ: each joint accelerates at a_max, cruises at most at v_max, and the slowest sets it."""
    times = []
    for d, v, a in zip(np.abs(np.asarray(q_to) - np.asarray(q_from)), v_max, a_max, strict=True):
        if d * a < v * v:  # never reaches v: accelerate over half the distance, decelerate over the rest
            times.append(2.0 * float(np.sqrt(d / a)))
        else:  # ramps of v / a each (together covering v^2 / a), the rest at v
            times.append(float(d / v + v / a))
    return max(times)


def best_value_then_earliest_finish(problem: Any) -> tuple[float, float, int]:
    """Brute force over every ordered subset of the cubes: (most value, earliest cycle time at that value,
    how many distinct cycle times the plans of that value have)."""
    best_value, ends = 0.0, np.array([0.0])
    for length in range(1, problem.n_cubes + 1):
        orders = np.array(list(itertools.permutations(range(problem.n_cubes), length)))
        value, end = problem.evaluate_with_end_time(orders)
        top = float(value.max())
        if top > best_value + 1e-9:
            best_value, ends = top, end[value >= top - 1e-9]
        elif top >= best_value - 1e-9:
            ends = np.concatenate([ends, end[value >= top - 1e-9]])
    return best_value, float(ends.min()), len(np.unique(np.round(ends, 9)))


GOLDEN_TOL = 1e-6  # s for times, rad (or m) for joints, m for positions: a golden program's tolerance


def assert_close_to_golden(got, want, where: str = "program") -> None:
    """A program equals its golden file: same keys and lengths, numbers within GOLDEN_TOL, the rest equal."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and sorted(got) == sorted(want), (
            f"{where}: keys {sorted(got)} != {sorted(want)}"
        )
        for k in want:
            assert_close_to_golden(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), f"{where}: length {len(got)} != {len(want)}"
        for n, (g, w) in enumerate(zip(got, want, strict=True)):
            assert_close_to_golden(g, w, f"{where}[{n}]")
    elif isinstance(want, float | int) and not isinstance(want, bool):
        assert isinstance(got, float | int) and abs(got - want) <= GOLDEN_TOL, f"{where}: {got} != {want}"
    else:
        assert got == want, f"{where}: {got!r} != {want!r}"
