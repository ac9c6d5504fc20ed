"""Benchmark of the robot cell core: per-scene precomputation, population evaluation and simulation.

Run: .venv/bin/python benchmarks/bench_core.py [--repeat N]
Reports medians over repeated runs measured side by side in one process (the machine is shared).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from app.paths import DEFAULT_SCENE
from app.planning.problem import Problem
from app.planning.schedule import simulate
from app.world.scene_file import load_scene


def _median_s(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    """Core benchmark: precompute < 0.5 s, 100 nine-cube plans evaluated < 2 ms."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=11)
    args = parser.parse_args()
    scene = load_scene(DEFAULT_SCENE)
    rng = np.random.default_rng(0)
    print(f"{'robot':<8}{'precompute_ms':>15}{'eval_100x9_ms':>15}{'simulate_ms':>13}{'IK_calls/scene':>16}")
    for robot in ("arm4", "scara4"):
        sc = scene.with_robot(robot)
        t_build = _median_s(lambda sc=sc: Problem(sc), args.repeat)
        pr = Problem(sc)
        pop = np.array([rng.permutation(pr.n_cubes) for _ in range(100)])
        t_eval = _median_s(lambda pr=pr, pop=pop: pr.evaluate(pop), args.repeat * 20)
        arrival = list(np.argsort([-sc.conveyor.along(c.xyz) for c in sc.cubes]))
        t_sim = _median_s(lambda pr=pr, arrival=arrival: simulate(pr, arrival), args.repeat)
        n_ik = int(np.sum(~np.isnan(pr.q_contact[..., 0])) + np.sum(~np.isnan(pr.q_above[..., 0])))
        print(f"{robot:<8}{t_build * 1e3:>15.1f}{t_eval * 1e3:>15.3f}{t_sim * 1e3:>13.1f}{n_ik:>16}")
    print("targets: precompute < 500 ms for scenes/paper.json; 100 nine-cube sequences < 2 ms")


if __name__ == "__main__":
    main()
