"""The program's instruction list as the page shows it, with the instruction running at playback time t marked."""

from __future__ import annotations

import bisect

from app.programs.format import Instruction, Program


def describe(ins: Instruction) -> str:
    """One instruction in words, e.g. 'MoveL approach (tracking) c3' or 'Release c3 into metal'."""
    kind = ins.type
    if ins.type == "MoveL" and ins.phase:
        kind += f" {ins.phase}" + (" (tracking)" if ins.tracking else "")
    what = []
    if ins.cube:
        lead = {"MoveJ": "" if ins.bin else "to ", "Wait": "for "}.get(ins.type, "")
        what.append(lead + ins.cube)
    if ins.bin:
        what.append(("into " if ins.type == "Release" else "to bin ") + ins.bin)
    return " ".join([kind, *what])


def current_instruction(program: Program, t: float) -> int:
    """Index of the instruction running at time t (s): the last one that started at or before t; -1 before any."""
    starts = [ins.t for ins in program.instructions]
    return bisect.bisect_right(starts, t + 1e-9) - 1


def listing_markdown(program: Program, t: float | None = None) -> str:
    """The instruction list as a markdown table; the row running at time t (if given) is marked ▶ and bold."""
    now = current_instruction(program, t) if t is not None else -2
    rows = ["| | # | start (s) | takes (s) | instruction |", "|---|---:|---:|---:|---|"]
    for n, ins in enumerate(program.instructions):
        text = describe(ins)
        mark = "▶" if n == now else ""
        if n == now:
            text = f"**{text}**"
        rows.append(f"| {mark} | {n} | {ins.t:.2f} | {ins.duration:.2f} | {text} |")
    return "\n".join(rows)
