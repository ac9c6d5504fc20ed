"""Benchmark of the line engine's speed targets, this checkout side by side with another commit in one run.

Run: .venv/bin/python benchmarks/bench_engine.py [--against 21a668b] [--repeat 3] [--duration 120] [--json F]
     .venv/bin/python benchmarks/bench_engine.py --memory [--duration 3600]   # memory over a long line-3 run

`--against` is checked out (git worktree) into a temporary folder and every measurement runs in a fresh
process per tree (PYTHONPATH), the two trees interleaved, each figure the median of `--repeat`:
1. simulated / wall of `run_line` (the engine, after its imports and the scene file) over `--duration` s of
   feed, for scenes/line-2.json (coordinated), line-scara.json, line.json, line-3.json and a 4-robot line
   (line-3 laid out as scara4, scara4, gantry4, scara4 by app.line.layout.line_layout); the same runs as
   whole commands (`sortcell line`, the process's start included); goals 50x, 100x, 50x, 30x, 30x;
2. a line's scene build: the scene from its data (checked, robots loaded) and the run built up to its first
   event (goal 0.3 s);
3. `sortcell robots`, the whole command (goal 3 s);
4. sweep rows per second, in one process (the spec of bench_sweep.py: line.json, 2 belt speeds x 2 feed
   rates x 4 seeds, 20 cubes), with greedy and with ga (goal: at least twice the other tree's);
5. IK changes no run: each line scene's run with its closed-form IK and with placo forced for every
   robot (this checkout only): the same cubes, outcomes, robots and pick order, and how far apart their
   times are (placo stops 3e-8 m short at full stretch, which moves a reach's end by nanoseconds).
The default `--against` is the commit before the engine issue's work (closed-form IK, cheap evaluations,
the replan budgets and standing plans). Figures are indicative, not tests: the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from app.io.tables import columns

HERE = Path(__file__).resolve().parents[1]
LINES = {  # case -> (scene, goal sim/wall)
    "line-2": ("line-2", 50.0),
    "line-scara": ("line-scara", 100.0),
    "line": ("line", 50.0),
    "line-3": ("line-3", 30.0),
    "4 robots": ("line-4", 30.0),
}
FOUR = ("scara4", "scara4", "gantry4", "scara4")


# ---------------------------------------------------------------------------------- one job, in a process
def _scene_data(name: str) -> dict[str, Any]:
    """The scene file `name` of the tree on PYTHONPATH, as data (line-4: line-3 laid out with four robots)."""
    from app.paths import SCENES_DIR

    data = json.loads((SCENES_DIR / f"{'line-3' if name == 'line-4' else name}.json").read_text())
    if name != "line-4":
        return data
    from app.line.layout import line_layout

    return line_layout(data, models=FOUR)


def _scene(data: dict[str, Any]) -> Any:
    from app.world.scene_file import scene_from_dict

    return scene_from_dict(data, source=str(data["name"]))


def _force_placo() -> None:
    """Every robot walked by placo instead of its closed form (robot.json's ik)."""
    import dataclasses

    import app.planning.problem as problem
    import app.world.robot as robot

    loaded = robot.load_robot

    def placo_robot(name: str) -> Any:
        return dataclasses.replace(loaded(name), ik="placo")

    robot.load_robot = problem.load_robot = placo_robot  # type: ignore[assignment]


def _run_log(run: Any) -> dict[str, Any]:
    """What a run decided: every cube's outcome and robot, their times, and the pick order."""
    cubes = [(c.id, c.outcome, c.robot) for c in run.cubes]
    times = [[c.t_grip, c.t_release, c.t_outcome] for c in run.cubes]
    return {"cubes": cubes, "order": list(run.order), "times": times}


def _same_run(a: dict[str, Any], b: dict[str, Any]) -> tuple[bool, float]:
    """Whether two run logs decided the same (cubes, outcomes, robots, order), and the largest time apart."""
    same = a["cubes"] == b["cubes"] and a["order"] == b["order"]
    gaps = [abs(x - y) for ta, tb in zip(a["times"], b["times"], strict=True) for x, y in zip(ta, tb, strict=True)
            if x is not None and y is not None]  # fmt: skip
    return same, max(gaps, default=0.0)


def job(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one measurement in this process (the tree on PYTHONPATH) and return its figures."""
    import coal  # noqa: F401  the imports (a process's start) are not the engine's time
    import placo  # noqa: F401
    import yourdfpy  # noqa: F401

    import app.line.engine  # noqa: F401

    kind = spec["kind"]
    if kind in ("line", "build"):
        if spec.get("placo"):
            _force_placo()
        from app.line.engine import run_line

        data = _scene_data(spec["scene"])
        t0 = time.perf_counter()
        scene = _scene(data)
        t_run = time.perf_counter()
        first: list[float] = []

        def progress(_done: int, _seen: int, _t: float) -> None:
            if not first:
                first.append(time.perf_counter())
                if kind == "build":
                    raise _Built

        try:
            run = run_line(scene, duration_s=spec["duration"], on_progress=progress)
        except _Built:
            return {"build_s": first[0] - t0}
        wall = time.perf_counter() - t_run
        return {"wall_s": wall, "sim_s": run.sim_s, "value": run.value, "log": _run_log(run)}
    if kind == "sweep":
        from app.experiments.sweep import SweepOptions, run_sweep, spec_from_dict
        from app.paths import DATA_ROOT

        data = {
            "format": "sortcell.sweep/1",
            "scene": "scenes/line.json",
            "count": 20,
            "seeds": [1, 2, 3, 4],
            "grid": {"planner": [spec["planner"]], "conveyor.speed": [0.03, 0.05], "feed.rate_per_s": [0.5, 1.0]},
        }
        sweep = spec_from_dict(data, source="bench", relative_to=DATA_ROOT)
        t0 = time.perf_counter()
        rows = run_sweep(sweep, SweepOptions(workers=1)).results["rows"]
        return {"wall_s": time.perf_counter() - t0, "rows": len(rows)}
    raise ValueError(f"unknown job {kind!r}")


class _Built(Exception):
    """The run reached its first event: the scene build is over."""


# ---------------------------------------------------------------------------------------- the driver
def _in(tree: Path, spec: dict[str, Any]) -> dict[str, Any]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--job", json.dumps(spec)],
        env=env, cwd=tree, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def _command(tree: Path, argv: list[str]) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    code = "import sys; from app.cli import main; sys.argv[0] = 'sortcell'; sys.exit(main())"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code, *argv], env=env, cwd=tree, capture_output=True, check=True)
    return time.perf_counter() - t0


def compare(against: str, repeat: int, duration: float) -> dict[str, Any]:
    """Every target, this checkout and `against` side by side; medians of `repeat`."""
    other = Path(tempfile.mkdtemp(prefix="sortcell-against-"))
    subprocess.run(["git", "worktree", "add", "--detach", str(other), against], cwd=HERE, check=True,
                   capture_output=True)  # fmt: skip
    trees = {"this": HERE, against: other}
    out: dict[str, Any] = {"against": against, "repeat": repeat, "duration_s": duration, "load0": os.getloadavg()}
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {t: {c: [] for c in LINES} for t in trees}
    commands: dict[str, dict[str, list[float]]] = {t: {c: [] for c in [*LINES, "robots"]} for t in trees}
    builds: dict[str, dict[str, list[float]]] = {t: {c: [] for c in LINES} for t in trees}
    sweeps: dict[str, dict[str, list[dict[str, Any]]]] = {t: {"greedy": [], "ga": []} for t in trees}
    try:
        for _ in range(repeat):
            for case, (scene, _goal) in LINES.items():
                for t, tree in trees.items():
                    runs[t][case].append(_in(tree, {"kind": "line", "scene": scene, "duration": duration}))
                    builds[t][case].append(
                        _in(tree, {"kind": "build", "scene": scene, "duration": duration})["build_s"]
                    )
                    if scene != "line-4":
                        argv = ["line", "--scene", f"scenes/{scene}.json", "--duration", str(duration)]
                        commands[t][case].append(_command(tree, argv))
            for t, tree in trees.items():
                commands[t]["robots"].append(_command(tree, ["robots"]))
                for planner in ("greedy", "ga"):
                    sweeps[t][planner].append(_in(tree, {"kind": "sweep", "planner": planner}))
        placo = {case: _in(HERE, {"kind": "line", "scene": s, "duration": 60.0, "placo": True})["log"]
                 for case, (s, _g) in LINES.items()}  # fmt: skip
        closed = {case: _in(HERE, {"kind": "line", "scene": s, "duration": 60.0})["log"]
                  for case, (s, _g) in LINES.items()}  # fmt: skip
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(other)], cwd=HERE, check=False)
    med = statistics.median
    out["load1"] = os.getloadavg()
    print(f"median of {repeat}, {duration:g} s of feed; this checkout against {against}; load average "
          f"{out['load0'][0]:.1f} to {out['load1'][0]:.1f} on {os.cpu_count()} cores")  # fmt: skip
    rows = []
    for case, (_s, goal) in LINES.items():
        r = []
        for t in trees:
            ratios = [x["sim_s"] / x["wall_s"] for x in runs[t][case]]
            cmd = [x["sim_s"] / w for x, w in zip(runs[t][case], commands[t][case], strict=False)]
            r.append((med(ratios), med(cmd) if cmd else None, med(x["value"] for x in runs[t][case]),
                      med(builds[t][case])))  # fmt: skip
        (a, ac, av, ab), (b, bc, bv, bb) = r
        rows.append([case, f"{b:.1f}x", f"{a:.1f}x", f"{a / b:.1f}", "n/a" if ac is None else f"{bc:.1f}x",
                     "n/a" if ac is None else f"{ac:.1f}x", f"{goal:g}x: {'met' if a >= goal else 'NOT met'}",
                     f"{bv:g} / {av:g}", f"{bb:.2f} / {ab:.2f}"])  # fmt: skip
        out.setdefault("lines", {})[case] = {"against": r[1], "this": r[0], "goal": goal}
    head = ["line", f"{against} engine", "this engine", "speed-up", f"{against} command", "this command",
            "goal (engine)", "value", "scene build s"]  # fmt: skip
    print("\n".join(columns(head, rows, "l" + "r" * (len(head) - 1))))
    rb, ra = med(commands[against]["robots"]), med(commands["this"]["robots"])
    print(f"sortcell robots: {rb:.2f} s -> {ra:.2f} s (goal 3 s: {'met' if ra <= 3.0 else 'NOT met'})")
    for planner in ("greedy", "ga"):
        b = med(x["rows"] / x["wall_s"] for x in sweeps[against][planner])
        a = med(x["rows"] / x["wall_s"] for x in sweeps["this"][planner])
        met = "met" if a >= 2 * b else "NOT met"
        print(f"sweep rows/s, {planner}: {b:.2f} -> {a:.2f} ({a / b:.2f}x; goal 2x: {met})")
        out.setdefault("sweep", {})[planner] = {"against": b, "this": a}
    same = {case: _same_run(placo[case], closed[case]) for case in LINES}
    verdicts = [f"{c} {'same' if ok else 'DIFFERENT'} ({gap:.1g} s)" for c, (ok, gap) in same.items()]
    print("IK changes no run (60 s of feed, closed form against placo: the same cubes, outcomes, robots and "
          "order; the times' largest difference): " + ", ".join(verdicts))  # fmt: skip
    out["ik_same"], out["robots_s"] = same, {"against": rb, "this": ra}
    return out


def memory(duration: float) -> dict[str, Any]:
    """A long run of line-3 in this process: resident memory sampled as the run goes, and its peak."""
    from app.line.engine import run_line

    scene = _scene(_scene_data("line-3"))
    samples: list[tuple[float, float]] = []
    step = duration / 12

    def progress(_done: int, _seen: int, t: float) -> None:
        if not samples or t >= samples[-1][0] + step:
            with open("/proc/self/statm") as f:
                rss = int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
            samples.append((t, rss))

    t0 = time.perf_counter()
    run = run_line(scene, duration_s=duration, on_progress=progress)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"line-3, {duration:g} s of feed: {len(run.cubes)} cubes, {run.sim_s:.0f} s simulated in {wall:.0f} s "
          f"({run.sim_s / wall:.1f}x); peak resident {peak:.0f} MB; most cubes one robot's problem held "
          f"{run.peak_rows}")  # fmt: skip
    print("resident MB by simulated time: " + ", ".join(f"{t:.0f} s {m:.0f}" for t, m in samples))
    return {"peak_mb": peak, "samples": samples, "sim_s": run.sim_s, "wall_s": wall, "peak_rows": run.peak_rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--against", default="21a668b", help="the commit to compare with (default: before the engine issue)"
    )
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=None, help="s of feed (120; --memory: 3600)")
    ap.add_argument("--memory", action="store_true", help="measure memory over one long line-3 run instead")
    ap.add_argument("--json", default=None)
    ap.add_argument("--job", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.job is not None:
        print(json.dumps(job(json.loads(args.job))))
        return
    if args.memory:
        result = memory(args.duration or 3600.0)
    else:
        result = compare(args.against, args.repeat, args.duration or 120.0)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
