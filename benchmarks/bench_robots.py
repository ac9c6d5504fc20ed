"""Benchmark of the robots at real speed, per motion profile: precompute time and picks per minute.

Run: .venv/bin/python benchmarks/bench_robots.py [--repeat N] [--seeds N]

Prints two markdown tables (the README's):

1. precompute: for every robot of robots/ and both profiles (`app.world.motion.MOTIONS`), the wall time of
   building the planning tables (`Problem`) of the robot's own nine-cube cell (scenes/paper.json,
   scara.json, gantry.json) and of random 20-cube scenes of that cell (`sortcell scene --robot R`, seeds
   0..N-1). Median wall and CPU time of `--repeat` builds; the two profiles are built in turn within each
   repeat, side by side in one process, so a busy machine slows both alike (the CPU time is the process's
   own, which a shared machine inflates less). Also the planning grid and the IK solves.
2. speed: per robot and profile, the standard cycle (25 mm up, 300 mm across, 25 mm down and back), the
   mean seconds per pick and picks per minute on a dense belt (`app/catalog.py`, as `sortcell robots`),
   and the default planner's plan of the robot's own cell: value and cycle time.

Figures, not tests: nothing here asserts.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from app.experiments.catalog import DENSE_CUBES, DENSE_SPACING, robot_figures
from app.planning import DEFAULT_PLANNER, run_planner
from app.planning.problem import Problem, ProblemSettings
from app.world.motion import MOTIONS
from app.world.random_scene import cell_for, random_scene_dict
from app.world.robot import available_robots, load_robot
from app.world.scene import Scene
from app.world.scene_file import load_scene, scene_from_dict

RANDOM_CUBES = 20
PRECOMPUTE_TARGET_S = 0.5  # the bound per scene


def _scenes(name: str, seeds: int) -> list[Scene]:
    """The robot's own nine-cube cell and random 20-cube scenes of that cell."""
    out = [load_scene(cell_for(name))]
    for seed in range(seeds):
        data = random_scene_dict(seed=seed, n_cubes=RANDOM_CUBES, robot=name)
        out.append(scene_from_dict(data, source=data["name"]))
    return out


def _build_times(scene: Scene, repeat: int) -> dict[str, tuple[float, float]]:
    """Median wall and CPU time (s) of building the scene's tables per profile, the profiles interleaved.

    CPU time is this process's own: on a shared machine the wall time also counts others' work.
    """
    robot = load_robot(scene.robot.model)
    wall: dict[str, list[float]] = {m: [] for m in MOTIONS}
    cpu: dict[str, list[float]] = {m: [] for m in MOTIONS}
    for _ in range(repeat):
        for m in MOTIONS:
            t0, c0 = time.perf_counter(), time.process_time()
            Problem(scene, settings=ProblemSettings(motion=m), robot=robot)
            wall[m].append(time.perf_counter() - t0)
            cpu[m].append(time.process_time() - c0)
    return {m: (statistics.median(wall[m]), statistics.median(cpu[m])) for m in MOTIONS}


def precompute_table(repeat: int, seeds: int) -> None:
    header = " | ".join(f"{m}: wall, CPU (ms)" for m in MOTIONS)
    print(f"| robot | scene | grid (s) | grid steps | IK solves | {header} |")
    print("| --- | --- | --- | --- | --- |" + " --- |" * len(MOTIONS))
    worst = {"wall": 0.0, "CPU": 0.0}
    for name in available_robots():
        for scene in _scenes(name, seeds):
            pr = Problem(scene)
            n_ik = int(np.sum(~np.isnan(pr.q_contact[..., 0])) + np.sum(~np.isnan(pr.q_above[..., 0])))
            t = _build_times(scene, repeat)
            worst["wall"] = max(worst["wall"], *(w for w, _ in t.values()))
            worst["CPU"] = max(worst["CPU"], *(c for _, c in t.values()))
            cells = " | ".join(f"{t[m][0] * 1e3:.0f}, {t[m][1] * 1e3:.0f}" for m in MOTIONS)
            print(f"| {name} | {scene.name} | {pr.dt:g} | {pr.K} | {n_ik} | {cells} |")
    print()
    target = PRECOMPUTE_TARGET_S * 1e3
    slowest = ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in worst.items())
    print(f"median of {repeat} builds; slowest: {slowest} (target <= {target:.0f} ms); load {_load()}")


def _load() -> str:
    """The machine's load average over the last minute, and its cores: how shared the run was."""
    try:
        return f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    except OSError:
        return "unknown"


def speed_table() -> None:
    print("| robot | motion | standard cycle (s) | s per pick | picks per minute | own cell: value, cycle (s) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name in available_robots():
        f = robot_figures(name)
        cell = load_scene(cell_for(name))
        for m in MOTIONS:
            problem = Problem(cell, settings=ProblemSettings(motion=m))
            plan = run_planner(problem, DEFAULT_PLANNER, seed=0)
            cycle = problem.decode(list(plan.order)).cycle_time
            print(
                f"| {name} | {m} | {f.standard_cycle.total_s[m]:.3f} | {f.pick_s[m]:.3f} "
                f"| {f.picks_per_min[m]:.1f} | {plan.value:g}, {cycle:.2f} |"
            )
    print()
    print(
        f"dense belt: {DENSE_CUBES} cubes, {DENSE_SPACING} m of belt each, seed 0, the default planner "
        f"({DEFAULT_PLANNER}, seed 0); the first pick (from home, waiting for the belt) is left out"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="builds per scene and profile (median)")
    parser.add_argument("--seeds", type=int, default=3, help="random 20-cube scenes per robot")
    args = parser.parse_args()
    precompute_table(args.repeat, args.seeds)
    print()
    speed_table()


if __name__ == "__main__":
    main()
