"""The coordinated cell planner measured: its gap to the exact yardstick on small two-robot cells, its plan
time on about 40 known cubes (the line's replan goal: p99 <= 50 ms with two robots), and what coordination
brings over robots planning independently, upstream first.

Instances: the scara4 of scenes/scara.json and a copy shifted downstream along the belt (its bins with it;
0.45 m: its reach starts about where the first one's ends, 0.3 m: they overlap by about 0.1 m), over the same
random cubes (app.world.scene.random_scene_dict on the first), one Problem per robot. Run:

    .venv/bin/python benchmarks/bench_cell_planner.py [--small 20] [--large 12] [--seeds 4]
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import numpy as np
from tqdm import tqdm

from app.paths import SCENES_DIR
from app.planning import run_planner
from app.planning.cell import LINE_OPTIONS, CellGAOptions, CellPlan, independent_plan, plan_cell, solve_cell_exact
from app.planning.problem import Problem
from app.world.random_scene import random_scene_dict
from app.world.scene_file import load_scene, scene_from_dict

SHIFTS = (0.45, 0.3)  # m: adjacent reaches, overlapping reaches


def cell(seed: int, n_cubes: int, shift: float) -> list[Problem]:
    """Two scara4 robots `shift` m apart along one belt, over the same random cubes."""
    data = random_scene_dict(seed=seed, n_cubes=n_cubes, template=load_scene(SCENES_DIR / "scara.json"))
    out = []
    for dx in (0.0, shift):
        d = copy.deepcopy(data)
        d["conveyor"]["length"] = round(d["conveyor"]["length"] + shift, 6)
        d["robot"]["base_xyz"][0] += dx
        for b in d["bins"]:
            b["center_xyz"][0] += dx
        out.append(Problem(scene_from_dict(d, source=f"{d['name']}+{dx}")))
    return out


def independent_ga(problems: list[Problem], seed: int) -> tuple[float, float]:
    """(value, s) of each robot running the single-robot GA on what the robots upstream left, upstream first."""
    t0 = time.perf_counter()
    left = [c.id for c in problems[0].cubes]
    value = 0.0
    for p in problems:  # robot 0 is upstream
        view = p.view(left, start=p.start)
        res = run_planner(view, "ga", seed=seed)
        value += res.value
        taken = {view.cubes[i].id for i in res.order}
        left = [c for c in left if c not in taken]
    return value, time.perf_counter() - t0


def best_rule(problems: list[Problem]) -> float:
    return max(independent_plan(problems, rule).value for rule in ("sequential", "greedy", "spt"))


def ms(xs: list[float]) -> str:
    return f"median {1e3 * statistics.median(xs):6.1f} ms  p99 {1e3 * float(np.percentile(xs, 99)):6.1f} ms"


def main() -> None:
    """Small cells against exact, then 40-cube cells for time, side by side."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--small", type=int, default=20, help="small two-robot instances (10 cubes)")
    ap.add_argument("--large", type=int, default=12, help="large two-robot instances (40 cubes)")
    ap.add_argument("--seeds", type=int, default=4, help="planner seeds per large instance (timing samples)")
    args = ap.parse_args()
    presets: dict[str, CellGAOptions] = {"default": CellGAOptions(), "line": LINE_OPTIONS}

    rows: dict[str, list[tuple[float, float, float]]] = {k: [] for k in presets}  # (value, exact, s)
    ex_t: list[float] = []
    indep: list[tuple[float, float, float]] = []  # (rules, ga, exact)
    for k in tqdm(range(args.small), desc="10 cubes"):
        pr = cell(100 + k, 10, SHIFTS[k % 2])
        ex: CellPlan = solve_cell_exact(pr)
        ex_t.append(ex.plan_time_s)
        for name, opts in presets.items():
            c0 = time.process_time()
            plan = plan_cell(pr, seed=k, options=opts)
            rows[name].append((plan.value, ex.value, time.process_time() - c0))
        indep.append((best_rule(pr), independent_ga(pr, k)[0], ex.value))
    print(f"\n{args.small} two-robot cells of 10 cubes (shifts {SHIFTS[0]} / {SHIFTS[1]} m alternating)")
    print(f"  exact                 {ms(ex_t)} (wall; plan_cell below: cpu)")
    for name, r in rows.items():
        ratio = [v / e for v, e, _ in r]
        share = np.mean([v >= e - 1e-9 for v, e, _ in r])
        gap = f"value/exact mean {np.mean(ratio):.4f} min {min(ratio):.3f}  optimal {share:.2f}"
        print(f"  plan_cell {name:8s}  {gap}  {ms([t for *_, t in r])}")
    print(f"  independent rules (best of 3)  value/exact mean {np.mean([a / e for a, _, e in indep]):.4f}")
    print(f"  independent ga                 value/exact mean {np.mean([g / e for _, g, e in indep]):.4f}")

    big: dict[str, list[tuple[float, float]]] = {k: [] for k in presets}
    cpu: dict[str, list[float]] = {
        k: [] for k in presets
    }  # CPU time: what other load on the machine inflates less
    big_indep: list[tuple[float, float, float]] = []  # rules value, ga value, ga s
    for k in tqdm(range(args.large), desc="40 cubes"):
        pr = cell(200 + k, 40, SHIFTS[k % 2])
        for s in range(args.seeds):
            for name, opts in presets.items():
                t0, c0 = time.perf_counter(), time.process_time()
                plan = plan_cell(pr, seed=s, options=opts)
                big[name].append((plan.value, time.perf_counter() - t0))
                cpu[name].append(time.process_time() - c0)
        big_indep.append((best_rule(pr), *independent_ga(pr, 0)))
    print(f"\n{args.large} two-robot cells of 40 cubes x {args.seeds} seeds")
    rules_v = np.repeat([r for r, _, _ in big_indep], args.seeds)
    ga_v = np.repeat([g for _, g, _ in big_indep], args.seeds)
    for name, b in big.items():
        v = np.array([x for x, _ in b])
        vs = f"/ rules {np.mean(v / rules_v):.4f}  / independent ga {np.mean(v / ga_v):.4f}"
        print(f"  plan_cell {name:8s}  value mean {v.mean():6.2f}  {vs}")
        print(f"      wall {ms([t for _, t in b])}   cpu {ms(cpu[name])}")
    print(f"  independent rules (best of 3)  value mean {rules_v.mean():6.2f}")
    print(f"  independent ga                 value mean {ga_v.mean():6.2f}  {ms([t for *_, t in big_indep])}")


if __name__ == "__main__":
    main()
