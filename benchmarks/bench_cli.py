"""Benchmark of the command line's start: CPU and wall time of `sortcell --help`, `line --help`, `plan --help`.

Run: .venv/bin/python benchmarks/bench_cli.py [--runs 7]

Each command runs `--runs` times as a fresh subprocess (the `sortcell` script beside this Python, else
`python -m app`); the table gives the median CPU time of the child (user + sys, from os.wait4) and the
median wall time. Every CLI test and every user pays this start, so the budget is 0.5 s of CPU for
`--help` and `line --help`. A last column names the heavy libraries each command's help imports (from
sys.modules in one more subprocess): `--help` should import none, a command's help only what its
choices (planners, policies, motions) need. Figures are indicative, not tests: on a shared machine the
CPU time says what a start costs, the wall time what the other users left of the cores.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from app.io.tables import columns

COMMANDS = (("--help",), ("line", "--help"), ("plan", "--help"))
HEAVY = (
    "numpy", "scipy", "jsonschema", "matplotlib", "tqdm", "placo", "pinocchio", "yourdfpy", "trimesh", "coal",
    "hppfcl", "ruckig", "viser", "ray",
)  # fmt: skip
BUDGET_CPU_S = 0.5

# Runs the command line in-process in a fresh interpreter and prints what it imported, as JSON.
PROBE = """
import contextlib, io, json, sys
from app.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        main(sys.argv[1:])
    except SystemExit:
        pass
top = {m.split(".")[0] for m in sys.modules}
print(json.dumps({"heavy": sorted(top & set(json.loads(sys.stdin.read()))),
                  "app": sum(m == "app" or m.startswith("app.") for m in sys.modules)}))
"""


def sortcell_command() -> list[str]:
    """The installed `sortcell` script beside this Python, else `python -m app`."""
    script = Path(sys.executable).with_name("sortcell")
    return [str(script)] if script.exists() else [sys.executable, "-m", "app"]


def timed_run(argv: list[str]) -> tuple[float, float]:
    """(CPU s of the child, user + sys; wall s) of one run, its output discarded."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here: Popen must not wait for it again
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)}: exit {proc.returncode}")
    return usage.ru_utime + usage.ru_stime, wall


def imported(args: tuple[str, ...]) -> dict:
    """The heavy top-level packages and the number of app modules one run of `args` imports."""
    out = subprocess.run(
        [sys.executable, "-c", PROBE, *args], input=json.dumps(HEAVY), capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


def main() -> None:
    """Time each command's start and print the medians with what it imported."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="runs per command (the median is reported)")
    args = ap.parse_args()
    base = sortcell_command()
    print(f"{' '.join(base)}: {args.runs} runs per command, median; load average {os.getloadavg()[0]:.2f}")
    rows = []
    for command in COMMANDS:
        timed_run([*base, *command])  # one unmeasured run: the file cache is warm for every measured one
        cpu, wall = zip(*(timed_run([*base, *command]) for _ in range(args.runs)), strict=True)
        probe = imported(command)
        rows.append(
            [
                "sortcell " + " ".join(command),
                f"{statistics.median(cpu):.3f}",
                f"{min(cpu):.3f}",
                f"{statistics.median(wall):.3f}",
                "yes" if statistics.median(cpu) <= BUDGET_CPU_S else "NO",
                str(probe["app"]),
                ", ".join(probe["heavy"]) or "none",
            ]
        )
    head = ["command", "CPU s", "min CPU s", "wall s", f"<= {BUDGET_CPU_S} s", "app modules", "heavy imports"]
    print("\n".join(columns(head, rows, "lrrrrrl")))


if __name__ == "__main__":
    main()
