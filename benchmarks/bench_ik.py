"""Benchmark of IK along whole paths: placo's walk against the closed form, per path and in line runs.

Run: .venv/bin/python benchmarks/bench_ik.py [--duration 60] [--runs 3] [--json out.json]
     .venv/bin/python benchmarks/bench_ik.py --quick   (short runs: a smoke test)

Measured side by side in one process (the machine is shared; these are not tests):
1. per path: every walk (`Kinematics.ik_along`) of a line run of each built-in robot (scara4 on
   scenes/line-scara.json, arm4 on scenes/line.json, gantry4 on scenes/line-3.json), timed again with
   fresh memos by placo and by the robot's closed form; median and 90th percentile per path;
2. the arm points (`Kinematics.arm_points`, 16 poses as the interlock asks): numpy against placo's FK;
3. wall time of a run of scenes/line-2.json and scenes/line-scara.json, placo and the closed form
   alternately, `--runs` of each (medians); each run's cubes must come out the same.
The placo runs use a copy of each robot folder whose robot.json says "ik": "placo": the same robot to
every planner, walked by placo. The load average is printed before and after.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.io.tables import columns
from app.line.engine import run_line
from app.paths import ROBOTS_DIR, SCENES_DIR
from app.world.kinematics import Kinematics, clear_memos
from app.world.robot import load_robot
from app.world.scene_file import scene_from_dict

WALK_SCENES = {"scara4": "line-scara", "arm4": "line", "gantry4": "line-3"}


def _table(rows: list[dict[str, Any]]) -> str:
    header = list(rows[0])
    cells = [[f"{v:.3g}" if isinstance(v, float) else str(v) for v in r.values()] for r in rows]
    return "\n".join(columns(header, cells, "l" + "r" * (len(header) - 1)))


def _scene(name: str, placo_dir: Path | None) -> Any:
    """scenes/<name>.json, its robots taken from `placo_dir` (copies that say "ik": "placo") if given."""
    data = json.loads((SCENES_DIR / f"{name}.json").read_text())
    if placo_dir is not None:
        for robot in data.get("robots", [data.get("robot")]):
            robot["model"] = str(placo_dir / robot["model"])
    return scene_from_dict(data, source=name)


def _placo_robots(tmp: Path) -> Path:
    for folder in ROBOTS_DIR.glob("*/robot.json"):
        copy = tmp / folder.parent.name
        shutil.copytree(folder.parent, copy)
        spec = json.loads((copy / "robot.json").read_text())
        spec["ik"] = "placo"
        (copy / "robot.json").write_text(json.dumps(spec))
    return tmp


def _recorded_walks(
    scene_name: str, robot_name: str, duration: float
) -> list[tuple[np.ndarray, float, np.ndarray, int]]:
    """(base, yaw, points, k_start) of every walk robot `robot_name` makes in a run of the scene."""
    recorded = []
    original = Kinematics.ik_along

    def record(self: Kinematics, points: np.ndarray, k_start: int) -> np.ndarray:
        if self.robot.name == robot_name:
            T = self.T_world_base
            recorded.append((T[:3, 3].copy(), float(np.arctan2(T[1, 0], T[0, 0])), np.array(points), k_start))
        return original(self, points, k_start)

    Kinematics.ik_along = record  # type: ignore[method-assign]
    try:
        run_line(_scene(scene_name, None), duration_s=duration)
    finally:
        Kinematics.ik_along = original  # type: ignore[method-assign]
    return recorded


def walks(duration: float) -> list[dict[str, Any]]:
    rows = []
    for name, scene_name in WALK_SCENES.items():
        recorded = _recorded_walks(scene_name, name, duration)
        robot = load_robot(name)
        times: dict[str, list[float]] = {"placo": [], "closed": []}
        kins: dict[tuple[str, tuple[float, ...]], Kinematics] = {}
        points_total = 0
        for base, yaw, points, k in recorded:
            for solver in ("placo", "closed"):
                key = (solver, (*base, yaw))
                if key not in kins:
                    r = robot if solver == "closed" else dataclasses.replace(robot, ik="placo")
                    kins[key] = Kinematics(r, base, yaw)
                clear_memos()
                t0 = time.perf_counter()
                kins[key].ik_along(points, k)
                times[solver].append(time.perf_counter() - t0)
            points_total += len(points)
        p, c = (np.array(times[s]) * 1e3 for s in ("placo", "closed"))
        rows.append(
            {
                "robot": name,
                "solver": robot.ik,
                "paths": len(recorded),
                "points/path": points_total / max(len(recorded), 1),
                "placo ms/path (median)": float(np.median(p)),
                "placo p90": float(np.percentile(p, 90)),
                "closed ms/path (median)": float(np.median(c)),
                "closed p90": float(np.percentile(c, 90)),
                "speed-up (median)": float(np.median(p) / np.median(c)),
            }
        )
        print(_table([rows[-1]]), flush=True)
    return rows


def _placo_fk(robot: Any) -> Any:
    """Link origins by placo's FK in a Python loop, as `Kinematics.arm_points` did before (base frame)."""
    import placo
    import yourdfpy

    wrapper = placo.RobotWrapper(str(robot.urdf_path), placo.Flags.ignore_collisions)
    frames = [*yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False).link_map, robot.tool_frame]

    def points(qs: np.ndarray) -> np.ndarray:
        out = np.empty((len(qs), len(frames), 3))
        for n, q in enumerate(qs):
            for joint, value in zip(robot.joint_names, q, strict=True):
                wrapper.set_joint(joint, float(value))
            wrapper.update_kinematics()
            for m, frame in enumerate(frames):
                out[n, m] = wrapper.get_T_world_frame(frame)[:3, 3]
        return out

    return points


def arm_points(repeats: int) -> list[dict[str, Any]]:
    rows = []
    for name in WALK_SCENES:
        robot = load_robot(name)
        kin = Kinematics(robot, np.zeros(3), 0.0)
        by_placo = _placo_fk(robot)
        qs = np.random.default_rng(0).uniform(robot.q_lower, robot.q_upper, (16, 4))  # 2 x SWEEP_SAMPLES poses
        timed = {}
        for label, fk in (("numpy", kin.arm_points), ("placo", by_placo)):
            t0 = time.perf_counter()
            for _ in range(repeats):
                out = fk(qs)
            timed[label] = ((time.perf_counter() - t0) / repeats, out)
        rows.append(
            {
                "robot": name,
                "numpy us/call (16 poses)": timed["numpy"][0] * 1e6,
                "placo us/call": timed["placo"][0] * 1e6,
                "max |diff| m": float(np.abs(timed["numpy"][1] - timed["placo"][1]).max()),
            }
        )
    print(_table(rows), flush=True)
    return rows


def line_runs(duration: float, runs: int, placo_dir: Path) -> list[dict[str, Any]]:
    rows = []
    for name in ("line-2", "line-scara"):
        walls: dict[str, list[float]] = {"placo": [], "closed": []}
        values: dict[str, set[tuple[Any, ...]]] = {"placo": set(), "closed": set()}
        for _ in range(runs):
            for solver in ("placo", "closed"):  # alternately: the machine's load drifts
                clear_memos()
                run = run_line(_scene(name, placo_dir if solver == "placo" else None), duration_s=duration)
                walls[solver].append(run.wall_s)
                values[solver].add(tuple((c.id, c.outcome, c.robot) for c in run.cubes))
        same = values["placo"] == values["closed"] and len(values["closed"]) == 1
        p, c = statistics.median(walls["placo"]), statistics.median(walls["closed"])
        rows.append(
            {
                "scene": name,
                "simulated s": duration,
                "placo wall s (median)": p,
                "closed wall s (median)": c,
                "speed-up": p / c,
                "sim/wall placo": duration / p,
                "sim/wall closed": duration / c,
                "same cubes": same,
                "walls placo": " ".join(f"{w:.2f}" for w in walls["placo"]),
                "walls closed": " ".join(f"{w:.2f}" for w in walls["closed"]),
            }
        )
        print(_table([rows[-1]]), flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated s of each line run")
    ap.add_argument(
        "--walk-duration", type=float, default=30.0, help="simulated s of the runs whose walks are timed"
    )
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    if args.quick:
        args.duration, args.walk_duration, args.runs = 10.0, 5.0, 1
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        placo_dir = _placo_robots(Path(tmp))
        result = {
            "walks": walks(args.walk_duration),
            "arm_points": arm_points(100 if args.quick else 1000),
            "line_runs": line_runs(args.duration, args.runs, placo_dir),
            "load_after": os.getloadavg(),
        }
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=float))


if __name__ == "__main__":
    main()
