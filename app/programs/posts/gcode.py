"""The G-code post: a program as RS-274/NGC, as LinuxCNC reads it, for a Cartesian gantry of the gantry4 class.

Every move is a G1 in inverse-time feed (G93), whose F makes it last exactly its duration: F = 60 / s.
A G1 runs at constant speed, and a controller adds its own acceleration to a move that starts from rest, so
one G1 per MoveJ would stretch every MoveJ; the post therefore steps through the program's trajectory, a G1
to each sample (every dt), for MoveJ, MoveL and Track alike, and the controller's blending (G64) runs them
through. Waits and the release dwell are G4 P (seconds), the vacuum a digital output, t = 0 a rising edge
of a digital input; no G0 (a rapid has no time of its own). docs/post-gcode.md says what LinuxCNC does
differently.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.programs.posts.common import (
    Dwell,
    Move,
    Note,
    Target,
    Vacuum,
    deviation,
    facts,
    joint_scales,
    number,
    plain,
    timeline,
)

TARGET = Target(
    name="gcode",
    language="G-code (RS-274/NGC as LinuxCNC reads it)",
    robot_class="a Cartesian gantry of the gantry4 class",
    joint_types=("prismatic", "prismatic", "prismatic", "revolute"),
    suffix=".ngc",
)
# axis letter and sign per joint: x, y travel as X, Y; the quill moves the tool down, RS-274's +Z is up (away
# from the work), so Z = -quill; the tool yaw turns about z, which is RS-274's C
AXES = (("X", 1.0), ("Y", 1.0), ("Z", -1.0), ("C", 1.0))
TIME_DECIMALS = 4  # s: G4 P and the durations the F words stand for, to 0.1 ms
FEED_DECIMALS = 4  # F = 60/s: 4 decimals keep a 1 s move's time to 1e-6 s
POSITION_DECIMALS = 3  # mm (1 um) and deg
VACUUM_OUTPUT = 0  # motion.digital-out-00
TRIGGER_INPUT = 0  # motion.digital-in-00
TRIGGER_TIMEOUT_S = 3600  # M66 needs one; after it LinuxCNC goes on with #5399 = -1 (docs/post-gcode.md)
START_FEED_MM_MIN = 3000  # to the start pose before t = 0, untimed (G94)
BLEND_TOLERANCE_MM = 0.01  # G64 P: the sampled G1 run through each other, within 10 um of every sample


def comment(text: str) -> str:
    """An RS-274 comment: parentheses inside become brackets (a comment cannot hold them), semicolons commas.

    LinuxCNC reads a semicolon inside parentheses as text, but pygcode (and other readers) as the start of
    a comment to the end of the line: none is written.
    """
    return "(" + plain(text, 200).replace("(", "[").replace(")", "]").replace(";", ",") + ")"


def axis_words(q: np.ndarray, scales: list[tuple[float, str]]) -> str:
    """X Y Z C words of a joint vector (mm, deg)."""
    return " ".join(
        f"{letter}{number(x * scale * sign, POSITION_DECIMALS)}"
        for x, (letter, sign), (scale, _) in zip(q, AXES, scales, strict=True)
    )


def post_gcode(program: dict[str, Any], *, step_s: float | None = None) -> str:
    """The G-code of a (verified, fitting) program, as text; `step_s` defaults to the trajectory's dt."""
    dt = float(program["trajectory"]["dt"])
    step = dt if step_s is None else step_s
    tl = timeline(program, sample_movej=True, step_s=step)
    scales = joint_scales(program)
    info = facts(program)
    dev = deviation(tl, program)
    names = program["robot"]["joint_names"]

    here = axis_words(tl.start_q, scales)
    start = here
    # first pass: the motion lines, with each vacuum switch left open until the next motion line is known
    lines: list[str | Vacuum] = []
    n_moves = n_dwells = 0
    for s in tl.steps:
        if isinstance(s, Note):
            lines.append(comment(f"{s.index} {s.text}"))
        elif isinstance(s, Move | Dwell):
            d = round(s.t1, TIME_DECIMALS) - round(s.t0, TIME_DECIMALS)
            if d <= 0:
                continue
            goal = axis_words(s.q, scales) if isinstance(s, Move) else here
            if goal == here:  # no distance: LinuxCNC would skip a G1 of zero length, and its time with it
                lines.append(f"G4 P{number(d, TIME_DECIMALS)}")
                n_dwells += 1
            else:
                lines.append(f"G1 {goal} F{number(60.0 / d, FEED_DECIMALS)}")
                n_moves += 1
                here = goal
        elif isinstance(s, Vacuum):
            lines.append(s)
    body: list[str] = []
    for n, line in enumerate(lines):
        if isinstance(line, Vacuum):
            nxt = next((x for x in lines[n + 1 :] if isinstance(x, str) and x.startswith("G")), "")
            # M62/M63 switch at the start of the next move without breaking the blend (the tool is on the
            # moving belt at a grip); M64/M65 wait for the motion to finish, right before a dwell
            code = ("M62" if line.on else "M63") if nxt.startswith("G1") else ("M64" if line.on else "M65")
            body.append(f"{code} P{VACUUM_OUTPUT} " + comment("vacuum on" if line.on else "vacuum off"))
        else:
            body.append(line)

    def per_axis(values: np.ndarray) -> str:
        return " ".join(
            f"{letter} {number(v * scale, 3)} {unit}"
            for v, (letter, _), (scale, unit) in zip(values, AXES, scales, strict=True)
        )

    mapping = ", ".join(
        f"{letter} = {'-' if sign < 0 else ''}{plain(n)} [{unit}]"
        for n, (letter, sign), (_, unit) in zip(names, AXES, scales, strict=True)
    )
    total = round(tl.cycle_time, TIME_DECIMALS)
    header = [
        f"SortCell post for {TARGET.language}: {TARGET.robot_class} [sortcell post --target gcode]",
        f"scene: {info['scene']}: {info['description']}" if info["description"] else f"scene: {info['scene']}",
        f"robot: {info['robot']}; {mapping}; +Z is up",
        f"planner: {info['planner']}; value {info['value']}; cycle time {info['cycle']}",
        f"t = 0 s: the belt at the scene's start position, a rising edge of digital input {TRIGGER_INPUT}",
        f"vacuum: digital output {VACUUM_OUTPUT}, on at each grip, off at each release",
        f"timing: G93, a G1 lasts 60/F s, a G4 P s: {n_moves} G1 and {n_dwells} G4 add up to "
        f"{number(total, TIME_DECIMALS)} s; no G0",
        f"every move steps through the trajectory's samples, about every {step:g} s",
        f"a G1 off the trajectory at its samples: {per_axis(dev.in_time)}",
        f"the trajectory off the chord between two samples: {per_axis(dev.between_samples)}",
    ]
    out = [comment(h) for h in header]
    out += [
        "G21 G90 G17 G40 G49 G54 G94 " + comment("mm, absolute, no offsets, feed in mm/min"),
        f"G64 P{BLEND_TOLERANCE_MM:g} " + comment("blend: the sampled moves run through each other"),
        f"M65 P{VACUUM_OUTPUT} " + comment("before t = 0: vacuum off"),
        f"G1 {start} F{START_FEED_MM_MIN} " + comment("to the start pose, untimed"),
        f"M66 P{TRIGGER_INPUT} L1 Q{TRIGGER_TIMEOUT_S} " + comment("t = 0: the conveyor trigger's rising edge"),
        "G93 " + comment("inverse time: each G1 lasts 60/F s"),
        *body,
        "G94 " + comment("feed back in mm/min"),
        "M2",
    ]
    return "\n".join(out) + "\n"
