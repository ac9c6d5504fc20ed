"""Benchmark of `sortcell sweep`: rows per second on 1 and 2 local workers and on a local Ray of 2 CPUs.

Run: .venv/bin/python benchmarks/bench_sweep.py [--repeat 3] [--count 20] [--seeds 4] [--planner greedy]

One spec for every engine (scenes/line.json, 2 belt speeds x 2 feed rates x `--seeds` seeds, `--count`
cubes per run), measured side by side in one process; every engine's rows must equal the first's. One
worker runs the rows in this process (no pool); two workers are a process pool; Ray is started once
(its start-up time is reported apart) and each repeat's sweep joins it. With --repeat N the table gives
the median of N, and the CPU time per row (this process and its pool's workers; Ray's workers are not
its children, so n/a), with the load average and the CPU that two busy processes get just after: on a
shared machine the CPU per row says what the rows cost, the wall time what the other users left of the
cores. Figures are indicative, not tests.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

from app.experiments.sweep import SweepOptions, run_sweep, spec_from_dict
from app.io.tables import columns
from app.paths import DATA_ROOT


def main() -> None:
    """Time the same sweep on each engine and print rows per second side by side."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--count", type=int, default=20, help="cubes fed per run")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--planner", default="greedy")
    args = ap.parse_args()
    data = {
        "format": "sortcell.sweep/1",
        "scene": "scenes/line.json",
        "count": args.count,
        "seeds": list(range(1, args.seeds + 1)),
        "grid": {"planner": [args.planner], "conveyor.speed": [0.03, 0.05], "feed.rate_per_s": [0.5, 1.0]},
    }
    spec = spec_from_dict(data, source="bench", relative_to=DATA_ROOT)
    engines = [("local, 1 worker", SweepOptions(workers=1)), ("local, 2 workers", SweepOptions(workers=2))]
    ray_start = None
    try:
        import ray

        t0 = time.perf_counter()
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        ray_start = time.perf_counter() - t0
        engines.append(("ray, 2 CPUs", SweepOptions(engine="ray", workers=2)))
    except ImportError:
        print("ray is not installed (pip install -e '.[ray]'): its row is left out")
    walls: dict[str, list[float]] = {name: [] for name, _ in engines}
    cpus: dict[str, list[float]] = {name: [] for name, _ in engines}
    reference = None
    load0 = os.getloadavg()[0]
    for _ in range(args.repeat):
        for name, options in engines:
            t0, c0 = time.perf_counter(), _cpu_s()
            rows = run_sweep(spec, options).results["rows"]
            walls[name].append(time.perf_counter() - t0)
            cpus[name].append(_cpu_s() - c0)
            reference = reference or rows
            assert rows == reference, f"{name}: rows differ from the first engine's"
    if ray_start is not None:
        ray.shutdown()
    n = spec.n_rows
    head = ["engine", "rows", "wall s (median)", "rows/s", "speed-up", "CPU s/row"]
    base = n / statistics.median(walls[engines[0][0]])
    body = []
    for name, _ in engines:
        wall = statistics.median(walls[name])
        cpu = "n/a" if name.startswith("ray") else f"{statistics.median(cpus[name]) / n:.2f}"
        body.append([name, str(n), f"{wall:.2f}", f"{n / wall:.2f}", f"{n / wall / base:.2f}x", cpu])
    print(f"sweep of {n} rows ({spec.n_combinations} combinations x {len(spec.seeds)} seeds, {args.count} cubes, "
          f"planner {args.planner}), median of {args.repeat}; load average {load0:.1f} to "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")  # fmt: skip
    print("\n".join(columns(head, body, "lrrrrr")))
    if ray_start is not None:
        print(f"ray start-up (once, not in its row): {ray_start:.2f} s")
    print(f"two busy processes got {free_cores():.2f} cores' worth of CPU just after (2.00: both cores free)")


def _spin(wall_s: float) -> float:
    """Busy-loop for `wall_s` of wall time; return the CPU s this process got meanwhile."""
    t0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < wall_s:
        pass
    return time.process_time() - c0


def free_cores(wall_s: float = 2.0) -> float:
    """Cores' worth of CPU two busy processes get at once: what a 2-worker pool can hope for right now."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=2) as pool:
        return sum(pool.map(_spin, [wall_s, wall_s])) / wall_s


def _cpu_s() -> float:
    """CPU s of this process and of its children that have ended (the pool's workers, once shut down)."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


if __name__ == "__main__":
    main()
