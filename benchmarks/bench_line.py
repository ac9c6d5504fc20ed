"""Benchmark of the sorting line: speed, replan times, the cost of seeing only part of the stream, the GA.

Run: .venv/bin/python benchmarks/bench_line.py [--duration 600] [--streams 100] [--starts 200] [--json out.json]
     .venv/bin/python benchmarks/bench_line.py --quick   (every measurement, on short runs: a smoke test)

Measured side by side in one process (the machine is shared; these are not tests):
1. simulated time / wall time of a run of scenes/line.json for every planner (goal >= 50x for ga);
2. replan wall times on line.json with the camera moved upstream (so that more cubes are known), over
   the replans with 15-25 and 30-50 known cubes (goals: p99 <= 20 ms and <= 50 ms): the run records the
   cubes each replan planned over (LineRun.replan_cubes) beside its wall time (LineRun.replan_ms);
3. online / hindsight value of every planner over finite streams of 40 cubes (goal >= 0.97 for ga): the
   hindsight optimum (every cube known at t = 0, exact) is solved once per stream;
4. the GA's ratio to exact from arbitrary start states (a random source and free time) over 20 known
   cubes of fresh streams (seeds from 50,000: not the ones the GA was tuned on; goal >= 0.995), with the
   default settings (a batch plan's) and the line's replan preset (app.planning.ga.LINE_OPTIONS).
The line replans a single robot's ga with that preset, so sections 1-3 measure it.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from dataclasses import replace
from typing import Any

import numpy as np
from tqdm import tqdm

from app.io.tables import columns
from app.line.engine import run_line
from app.line.hindsight import hindsight_value
from app.paths import SCENES_DIR
from app.planning import DEFAULT_PLANNER, PLANNER_NAMES, PlannerError, run_planner
from app.planning.ga import LINE_OPTIONS, ga
from app.planning.problem import Problem, Start
from app.world.feed import detect_time, stream
from app.world.scene import Scene
from app.world.scene_file import scene_from_dict

LINE = json.loads((SCENES_DIR / "line.json").read_text())
GOALS = {"speed": 50.0, "p99_20": 20.0, "p99_40": 50.0, "hindsight": 0.97, "ga_exact": 0.995}
FULL = {"duration": 600.0, "replan_duration": 200.0, "streams": 100, "starts": 200}
# --quick: every measurement runs and prints, on runs too short for their goals (a check that it works)
QUICK = {"duration": 20.0, "replan_duration": 80.0, "streams": 2, "starts": 10}


def _scene(lead_m: float = 0.0) -> Scene:
    """scenes/line.json, its belt (and so its camera) starting `lead_m` further upstream."""
    data = copy.deepcopy(LINE)
    data["conveyor"]["start_xyz"][0] -= lead_m
    data["conveyor"]["length"] += lead_m
    return scene_from_dict(data, source=f"line.json (camera {lead_m:+.2f} m upstream)")


def _pct(ms: tuple[float, ...] | list[float], q: float) -> float:
    return float(np.percentile(ms, q)) if len(ms) else float("nan")


def speed(duration: float, seed: int) -> list[dict[str, Any]]:
    scene = _scene()
    rows = []
    for p in tqdm(PLANNER_NAMES, desc="speed", leave=False):
        run = run_line(scene, planner=p, seed=seed, duration_s=duration)
        rows.append(
            {
                "planner": p,
                "sim_s": run.sim_s,
                "wall_s": run.wall_s,
                "speedup": run.sim_s / run.wall_s,
                "fed": len(run.cubes),
                "value": run.value,
                "picks_per_min": 60 * len(run.order) / run.sim_s,
                "replans": len(run.replan_ms),
                "known_mean": float(np.mean(run.replan_cubes)) if run.replan_cubes else 0.0,
                "p50_ms": _pct(run.replan_ms, 50),
                "p99_ms": _pct(run.replan_ms, 99),
                "fallbacks": run.fallbacks,
            }
        )
    return rows


KNOWN_BANDS = {20: (15, 25), 40: (30, 50)}  # "about 20 / 40 known cubes": replans with this many


def replan_times(duration: float, seed: int, planners: list[str]) -> list[dict[str, Any]]:
    rows = []
    for target, lead in ((20, 0.35), (40, 1.05)):
        scene = _scene(lead)
        lo, hi = KNOWN_BANDS[target]
        for p in planners:
            run = run_line(scene, planner=p, seed=seed, duration_s=duration)
            known = np.asarray(run.replan_cubes)  # aligned with replan_ms: one entry per replan
            ms = np.asarray(run.replan_ms)
            band = ms[(known >= lo) & (known <= hi)]
            rows.append(
                {
                    "target_known": target,
                    "band": [lo, hi],
                    "camera_lead_m": lead,
                    "planner": p,
                    "replans": len(ms),
                    "known_mean": float(known.mean()) if len(known) else float("nan"),
                    "in_band": len(band),
                    "p50_ms": _pct(list(band), 50),
                    "p99_ms": _pct(list(band), 99),
                    "max_ms": float(band.max()) if len(band) else float("nan"),
                    "fallbacks": run.fallbacks,
                }
            )
    return rows


def hindsight_ratios(n_streams: int, n_cubes: int, seed0: int) -> dict[str, Any]:
    scene = _scene()
    values: dict[str, list[float]] = {p: [] for p in PLANNER_NAMES}
    optimum: list[float] = []
    refused = 0
    for s in tqdm(range(seed0, seed0 + n_streams), desc="hindsight", leave=False):
        runs = {p: run_line(scene, planner=p, seed=s, count=n_cubes) for p in PLANNER_NAMES}
        try:
            h = hindsight_value(runs[DEFAULT_PLANNER])  # the same stream for every planner
        except PlannerError:
            refused += 1
            continue
        optimum.append(h)
        for p, r in runs.items():
            if r.value > h + 1e-9:
                raise AssertionError(f"stream {s}: {p} online {r.value} beats the hindsight optimum {h}")
            values[p].append(r.value)
    opt = np.asarray(optimum)
    keep = opt > 0
    out: dict[str, Any] = {"streams": n_streams, "cubes": n_cubes, "refused": refused, "planners": {}}
    for p in PLANNER_NAMES:
        v = np.asarray(values[p])
        ratio = v[keep] / opt[keep]
        out["planners"][p] = {
            "mean_ratio": float(ratio.mean()) if len(ratio) else float("nan"),
            "min_ratio": float(ratio.min()) if len(ratio) else float("nan"),
            "share_optimal": float(np.mean(v[keep] >= opt[keep] - 1e-9)) if len(ratio) else float("nan"),
            "mean_value": float(v.mean()) if len(v) else float("nan"),
        }
    out["mean_hindsight"] = float(opt.mean()) if len(opt) else float("nan")
    return out


def ga_vs_exact(n_states: int, n_cubes: int, seed0: int, per_stream: int = 10) -> dict[str, Any]:
    scene = _scene()
    rng = np.random.default_rng(seed0)
    ratios: list[float] = []
    line_ratios: list[float] = []
    ga_ms: list[float] = []
    line_ms: list[float] = []
    exact_ms: list[float] = []
    skipped = 0
    n_streams = -(-n_states // per_stream)
    with tqdm(total=n_streams * per_stream, desc="ga vs exact", leave=False) as bar:
        for s in range(seed0, seed0 + n_streams):
            pr = Problem(scene, cubes=())
            cubes = stream(scene, seed=s, count=n_cubes, grid_dt=pr.dt)
            pr.add(cubes)
            ids = [c.id for c in cubes]
            t_seen = [detect_time(scene, c) for c in cubes]
            for _ in range(per_stream):
                start = Start(
                    source=int(rng.integers(0, len(scene.bins) + 1)), t_free=float(rng.uniform(0, t_seen[9]))
                )
                view = pr.view(ids, start=start)
                t0 = time.perf_counter()
                best = run_planner(view, "exact").value
                t1 = time.perf_counter()
                seed = int(rng.integers(0, 2**31))
                got = run_planner(view, "ga", seed=seed).value
                t2 = time.perf_counter()
                line_order, _ = ga(view, replace(LINE_OPTIONS, seed=seed))
                line_got = view.decode(line_order).value
                t3 = time.perf_counter()
                exact_ms.append((t1 - t0) * 1e3)
                ga_ms.append((t2 - t1) * 1e3)
                line_ms.append((t3 - t2) * 1e3)
                if best > 0:
                    ratios.append(got / best)
                    line_ratios.append(line_got / best)
                else:
                    skipped += 1
                bar.update()
    r = np.asarray(ratios)
    lr = np.asarray(line_ratios)
    return {
        "states": len(ratios) + skipped,
        "cubes": n_cubes,
        "skipped_zero_optimum": skipped,
        "mean_ratio": float(r.mean()),
        "min_ratio": float(r.min()),
        "share_optimal": float(np.mean(r >= 1 - 1e-12)),
        "ga_median_ms": _pct(ga_ms, 50),
        "line_mean_ratio": float(lr.mean()),
        "line_min_ratio": float(lr.min()),
        "line_share_optimal": float(np.mean(lr >= 1 - 1e-12)),
        "line_median_ms": _pct(line_ms, 50),
        "exact_median_ms": _pct(exact_ms, 50),
    }


def _table(header: list[str], rows: list[list[Any]]) -> None:
    print("\n".join(columns(header, [[str(c) for c in r] for r in rows], "l" + "r" * (len(header) - 1))))


def _ok(good: bool) -> str:
    return "meets the goal" if good else "MISSES the goal"


def main() -> None:
    """Line benchmark: the four measurements above, printed as tables, optionally written as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None, help="s of feed for the speed runs (600)")
    parser.add_argument("--replan-duration", type=float, default=None, help="s of feed for the replan runs (200)")
    parser.add_argument(
        "--streams", type=int, default=None, help="finite streams of 40 cubes for the hindsight ratio (100)"
    )
    parser.add_argument("--starts", type=int, default=None, help="start states for the GA against exact (200)")
    parser.add_argument("--quick", action="store_true", help="short runs, too short to judge a goal")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    for key, size in (QUICK if args.quick else FULL).items():
        if getattr(args, key) is None:
            setattr(args, key, size)
    t_all = time.perf_counter()
    out: dict[str, Any] = {"date": time.strftime("%Y-%m-%d", time.gmtime()), "args": vars(args)}

    out["speed"] = rows = speed(args.duration, args.seed)
    print(f"\n1. scenes/line.json, {args.duration:g} s of feed, seed {args.seed}: simulated / wall time")
    _table(
        ["planner", "fed", "value", "picks/min", "sim s", "wall s", "sim/wall", "known", "p50 ms", "p99 ms"],
        [[r["planner"], r["fed"], f"{r['value']:g}", f"{r['picks_per_min']:.2f}", f"{r['sim_s']:.1f}",
          f"{r['wall_s']:.1f}", f"{r['speedup']:.0f}x", f"{r['known_mean']:.1f}", f"{r['p50_ms']:.1f}",
          f"{r['p99_ms']:.1f}"] for r in rows],
    )  # fmt: skip
    ga = next(r for r in rows if r["planner"] == DEFAULT_PLANNER)
    print(f"ga: {ga['speedup']:.0f}x, {_ok(ga['speedup'] >= GOALS['speed'])} (>= {GOALS['speed']:g}x)")

    out["replans"] = rows = replan_times(args.replan_duration, args.seed, [DEFAULT_PLANNER, "exact"])
    print(
        f"\n2. replan wall time with 15-25 and 30-50 known cubes, line.json with the camera moved upstream, "
        f"{args.replan_duration:g} s of feed"
    )
    _table(
        ["known", "camera lead", "planner", "replans", "known mean", "in band", "p50 ms", "p99 ms", "max ms"],
        [["{}-{}".format(*r["band"]), f"{r['camera_lead_m']:.2f} m", r["planner"], r["replans"],
          f"{r['known_mean']:.1f}", r["in_band"], f"{r['p50_ms']:.1f}", f"{r['p99_ms']:.1f}",
          f"{r['max_ms']:.1f}"] for r in rows],
    )  # fmt: skip
    for r in rows:
        if r["planner"] == DEFAULT_PLANNER:
            goal = GOALS["p99_20"] if r["target_known"] == 20 else GOALS["p99_40"]
            verdict = _ok(r["p99_ms"] <= goal)
            print(f"ga, about {r['target_known']} known: p99 {r['p99_ms']:.1f} ms, {verdict} (<= {goal:g} ms)")

    out["hindsight"] = h = hindsight_ratios(args.streams, 40, 1000)
    print(
        f"\n3. online / hindsight over {h['streams']} streams of {h['cubes']} cubes (seeds 1000..), "
        f"{h['refused']} refused by exact; mean hindsight value {h['mean_hindsight']:.2f}"
    )
    _table(
        ["planner", "mean value", "mean ratio", "min ratio", "optimal"],
        [[p, f"{r['mean_value']:.2f}", f"{r['mean_ratio']:.4f}", f"{r['min_ratio']:.4f}",
          f"{r['share_optimal'] * 100:.0f}%"] for p, r in h["planners"].items()],
    )  # fmt: skip
    g = h["planners"][DEFAULT_PLANNER]["mean_ratio"]
    print(f"ga: {g:.4f}, {_ok(g >= GOALS['hindsight'])} (>= {GOALS['hindsight']:g})")

    out["ga_vs_exact"] = e = ga_vs_exact(args.starts, 20, 50_000)
    print(
        f"\n4. ga / exact from {e['states']} arbitrary start states over 20 known cubes (streams from seed "
        f"50000; {e['skipped_zero_optimum']} with nothing reachable left out)"
    )
    print(
        f"mean ratio {e['mean_ratio']:.4f}, min {e['min_ratio']:.4f}, optimal {e['share_optimal'] * 100:.1f}%; "
        f"median plan time ga {e['ga_median_ms']:.1f} ms, exact {e['exact_median_ms']:.1f} ms; "
        f"{_ok(e['mean_ratio'] >= GOALS['ga_exact'])} (>= {GOALS['ga_exact']:g})"
    )
    print(
        f"line preset: mean ratio {e['line_mean_ratio']:.4f}, min {e['line_min_ratio']:.4f}, optimal "
        f"{e['line_share_optimal'] * 100:.1f}%; median plan time {e['line_median_ms']:.1f} ms"
    )
    out["wall_s"] = time.perf_counter() - t_all
    print(f"\nwhole benchmark: {out['wall_s']:.0f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
