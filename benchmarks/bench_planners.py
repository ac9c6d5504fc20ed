"""Benchmark of every planner against the exact optimum on random paper-like scenes.

Run: .venv/bin/python benchmarks/bench_planners.py [--sets9 1000] [--sets20 200] [--json out.json]
Per planner: mean value, mean ratio to the optimum, share of scenes solved optimally and median plan
time, all planners run side by side on the same scenes in one process; then the paper's experiment
(five sets of nine cubes) next to the paper's figures (GA 10.6, sequential 8.0).
"""

from __future__ import annotations

import argparse
import json

from tqdm import tqdm

from app.experiments.compare import run_comparison, summarise
from app.experiments.report import summary_table
from app.planning import PLANNER_NAMES
from app.world.random_scene import random_scene_dict
from app.world.scene_file import scene_from_dict

PAPER = {"ga-paper": 10.6, "sequential": 8.0}  # the paper's own GA and its sequential baseline


def _scenes(n_sets: int, n_cubes: int, seed: int):
    out = []
    for n in range(n_sets):
        data = random_scene_dict(seed=seed + n, n_cubes=n_cubes)
        out.append(scene_from_dict(data, source=data["name"]))
    return out


def _run(n_sets: int, n_cubes: int, seed: int):
    scenes = _scenes(n_sets, n_cubes, seed)
    with tqdm(total=n_sets, desc=f"{n_cubes} cubes", unit="scene", leave=False) as bar:
        results = run_comparison(scenes, PLANNER_NAMES, seed=seed, on_scene=lambda _n: bar.update())
    return results, summarise(results, PLANNER_NAMES)


def main() -> None:
    """Planner benchmark: optimality and plan time on many random scenes, and the paper's experiment."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets9", type=int, default=1000)
    parser.add_argument("--sets20", type=int, default=200)
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    report = {}
    for n_sets, n_cubes in ((args.sets9, 9), (args.sets20, 20)):
        if n_sets <= 0:
            continue
        _, rows = _run(n_sets, n_cubes, args.seed)
        print(f"\n{n_sets} random scenes of {n_cubes} cubes (seeds {args.seed}..{args.seed + n_sets - 1})")
        print(summary_table(rows))
        report[f"{n_cubes}_cubes"] = {r.planner: r.__dict__ for r in rows}
    results, rows = _run(5, 9, 0)  # the paper's experiment: the five sets `sortcell compare` makes by default
    print("\nThe paper's experiment: five sets of nine cubes (sortcell compare --sets 5 --seed 0)")
    for r in rows:
        paper = f"   paper: {PAPER[r.planner]}" if r.planner in PAPER else ""
        print(f"{r.planner:<11} mean {r.mean:5.2f}  ratio to exact {r.mean_ratio:.3f}{paper}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2, default=float)


if __name__ == "__main__":
    main()
