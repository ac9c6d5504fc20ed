"""Benchmark of the browser's line playback: what one frame of the server's loop costs with four robots.

Run: .venv/bin/python benchmarks/bench_ui_frame.py [--frames 250] [--duration 60] [--json out.json]

A real planner server (viser, 127.0.0.1) with one connected websocket client that drains what it is
sent (a browser tab without the rendering); its page plays a line run of four robots (scenes/line-3.json
laid out with scara4, scara4, gantry4, scara4 by app.line.layout, fed 8 cubes/s) with about 150 cubes on show.
Each frame is the page's `render(t)`: every arm's joints (ViserUrdf), every cube's pose, the KPI readout and the
curves, as the playback loop calls it 25 times a second (app.ui.app.FRAME_S = 40 ms). Reported: median
and p95 wall ms of a frame and of its 3D update alone (alternate frames, each at a new time), the cube
poses, the readout and curves as the difference of the medians, and the share of the 40 ms budget.
Not a test: the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from app.ui import start
from app.ui.app import FRAME_S
from app.ui.controls import NO_COMPARISON, LineSettings, scene_files
from app.ui.headless_tab import HeadlessTab
from app.ui.line_work import load_line_cell, run_line_outcome
from app.ui.session import LINE

MODELS = ("scara4", "scara4", "gantry4", "scara4")


def stats(ms: list[float]) -> dict[str, float]:
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=250, help="frames timed (10 s of playback at 25 fps)")
    ap.add_argument("--duration", type=float, default=30.0, help="s of feed in the line run")
    ap.add_argument("--rate", type=float, default=8.0, help="cubes fed a second (8: about 150 on show)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    settings = LineSettings(
        scene="line-3.json",
        models=MODELS,
        speed=0.25,
        rate_per_s=args.rate,
        mix=(0.5, 0.3, 0.2),
        camera_at_m=0.1,
        duration_s=args.duration,
        seed=1,
        policy="independent",  # the frame's cost does not depend on who chose the picks
        planner="greedy",
        motion=None,
        compare=NO_COMPARISON,
        hindsight=False,
    )
    t0 = time.perf_counter()
    cell = load_line_cell(settings, scene_files())
    outcome = run_line_outcome(cell, lambda _text, _fraction: None, scene_files())
    print(f"line run: {len(outcome.main.run.cubes)} cubes fed, built in {time.perf_counter() - t0:.1f} s")

    planner = start(port=0)
    try:
        before = set(planner.pages())
        tab = HeadlessTab(planner.port)
        while not set(planner.pages()) - before:
            time.sleep(0.05)
        (cid,) = set(planner.pages()) - before
        page = planner.pages()[cid]
        page.session.when_idle().result(timeout=60)
        page.session.set_mode(LINE)
        page.session.line_cell, page.session.line_outcome = cell, outcome
        page.panel.show_mode(LINE)
        page.show_line_outcome(outcome)
        pb = outcome.playback
        # Start where the most cubes are on show, so that the frames hold about 150 of them.
        ts = np.arange(0.0, pb.t_end, 0.5)
        shown = [int(pb.cube_poses(float(t)).visible.sum()) for t in ts]
        t_start = float(ts[int(np.argmax(shown))]) - args.frames * FRAME_S / 2
        t_start = max(0.0, t_start)
        # Frames alternate: odd ones time the whole render(t) as the loop runs it, even ones the 3D update
        # alone, each at a time not shown before (viser skips a property set to the value it holds, so
        # timing two calls at one t would leave the second's sending out). Cube poses are pure numpy.
        frame, poses, view, on_show = [], [], [], []
        for k in range(args.frames):
            t = t_start + k * FRAME_S
            a = time.perf_counter()
            p = pb.cube_poses(t + 1e-3)
            b = time.perf_counter()
            if k % 2:
                page.render(t)
                frame.append(1e3 * (time.perf_counter() - b))
            else:
                page.view.show(pb, t)
                view.append(1e3 * (time.perf_counter() - b))
            poses.append(1e3 * (b - a))
            on_show.append(int(p.visible.sum()))
            time.sleep(max(0.0, FRAME_S - (time.perf_counter() - a)))  # at the loop's pace, as a tab sees it
        sent_mb = tab.received / 1e6
    finally:
        planner.stop()
    out: dict[str, Any] = {
        "robots": len(MODELS),
        "cubes_fed": len(outcome.main.run.cubes),
        "cubes_on_show": {"min": min(on_show), "median": float(np.median(on_show)), "max": max(on_show)},
        "frame": stats(frame),
        "cube_poses": stats(poses),
        "view_update": stats(view),
        "readout_and_curves_median_ms": float(np.median(frame) - np.median(view)),
        "budget_ms": 1e3 * FRAME_S,
        "sent_mb": sent_mb,
    }
    out["median_share_of_budget"] = out["frame"]["median_ms"] / out["budget_ms"]
    print(
        f"{args.frames} frames, {len(MODELS)} robots, cubes on show {min(on_show)}-{max(on_show)} "
        f"(median {np.median(on_show):.0f})"
    )
    for key in ("frame", "cube_poses", "view_update"):
        print(f"  {key:20s} median {out[key]['median_ms']:6.2f} ms  p95 {out[key]['p95_ms']:6.2f} ms")
    print(f"  readout and curves   median {out['readout_and_curves_median_ms']:6.2f} ms (frame - 3D update)")
    print(
        f"  a frame's median is {100 * out['median_share_of_budget']:.0f} % of the {out['budget_ms']:.0f} ms "
        f"budget; {sent_mb:.1f} MB sent to the tab"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
