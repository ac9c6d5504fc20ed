"""The RAPID post: a program as one ABB RAPID module for a SCARA of the IRB 910SC class.

Joint moves are `MoveAbsJ` to `jointtarget`s with a `\\T` time argument, so that the controller keeps the
program's timing while shaping each move's speed with its own acceleration profile; waits are `WaitTime`,
the vacuum a digital output, and the program's t = 0 a rising edge of the conveyor's trigger input. Where
the tool follows the belt (MoveL, Track) the module steps through the program's trajectory: a MoveAbsJ
to a sample about every STEP_S s, flying by the samples in between (zone z1). docs/post-rapid.md says
what a real controller does differently.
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
    name="rapid",
    language="ABB RAPID",
    robot_class="a SCARA of the ABB IRB 910SC class",
    joint_types=("revolute", "revolute", "prismatic", "revolute"),
    suffix=".mod",
)
STEP_S = 0.02  # s between the MoveAbsJ through a belt-following move (docs/post-rapid.md: why)
TIME_DECIMALS = 3  # \T and WaitTime to the ms, the resolution RAPID documents for WaitTime
JOINT_DECIMALS = 3  # 0.001 deg, 0.001 mm: far below the robot's repeatability, and exact in RAPID's num
VACUUM_OUTPUT = "doVacuum"
TRIGGER_INPUT = "diConveyorTrigger"
TIMED_SPEED = "v1000"  # a MoveAbsJ with \T moves in the time given: its speed data is not used
START_SPEED = "v200"  # to the start pose before t = 0, untimed
ZONE_THROUGH = "z0"  # fly by a trajectory sample, within 0.3 mm (ABB z0)
EXTERNAL_AXES = "[9E9,9E9,9E9,9E9,9E9,9E9]"  # no external axes
INDENT = "  "  # the indentation rapidchecker checks (two spaces a level)


def _robax(q: np.ndarray, scales: list[tuple[float, str]]) -> str:
    axes = [number(x * scale, JOINT_DECIMALS) for x, (scale, _) in zip(q, scales, strict=True)]
    axes += ["0"] * (6 - len(axes))  # rax_5, rax_6: a four-axis robot has none
    return f"[[{','.join(axes)}],{EXTERNAL_AXES}]"


def module_name(robot_id: str | None) -> str:
    """The module's name: SortCell, or SortCell_<robot id> for a robot of a cell (a RAPID identifier)."""
    if robot_id is None:
        return "SortCell"
    return ("SortCell_" + "".join(c if c.isalnum() else "_" for c in robot_id))[:32]


def post_rapid(program: dict[str, Any], *, module: str = "SortCell", step_s: float = STEP_S) -> str:
    """The RAPID module of a (verified, fitting) program, as text."""
    tl = timeline(program, sample_movej=False, step_s=step_s)
    scales = joint_scales(program)
    info = facts(program)
    joint_moves = deviation(tl, program, ("MoveJ",))
    belt_moves = deviation(tl, program, ("MoveL", "Track"))
    names = program["robot"]["joint_names"]
    dt = float(program["trajectory"]["dt"])

    def per_joint(values: np.ndarray) -> str:
        return ", ".join(f"{number(v * s, 3)} {unit}" for v, (s, unit) in zip(values, scales, strict=True))

    axes = ", ".join(
        f"rax_{j + 1} {plain(n)} [{u}]" for j, (n, (_, u)) in enumerate(zip(names, scales, strict=True))
    )
    body: list[str] = []
    declared: dict[int, str] = {}  # instruction index -> its jointtarget's value
    written = _robax(tl.start_q, scales)
    here = written
    for step in tl.steps:
        if isinstance(step, Note):
            body.append(f"! {step.index} {plain(step.text)}")
        elif isinstance(step, Move):
            d = round(step.t1, TIME_DECIMALS) - round(step.t0, TIME_DECIMALS)
            if d <= 0:
                continue
            goal = _robax(step.q, scales)
            if goal == here:  # the joints hold still: a MoveAbsJ of no distance would not take its \T
                body.append(f"WaitTime {number(d, TIME_DECIMALS)};")
                continue
            name = goal
            if step.index is not None:  # an instruction's own target is named; a sample is written out
                declared[step.index] = goal
                name = f"jt{step.index}"
            zone = "fine" if step.rest else ZONE_THROUGH
            body.append(f"MoveAbsJ {name}\\NoEOffs, {TIMED_SPEED}\\T:={number(d, TIME_DECIMALS)}, {zone}, tool0;")
            here = goal
        elif isinstance(step, Dwell):
            d = round(step.t1, TIME_DECIMALS) - round(step.t0, TIME_DECIMALS)
            if d > 0:
                body.append(f"WaitTime {number(d, TIME_DECIMALS)};")
        elif isinstance(step, Vacuum):
            body.append(f"SetDO {VACUUM_OUTPUT}, {1 if step.on else 0};")
    total = round(tl.cycle_time, TIME_DECIMALS)
    header = [
        f"! SortCell post for {TARGET.language}: {TARGET.robot_class} (sortcell post --target rapid)",
        f"! scene: {info['scene']}: {info['description']}" if info["description"] else f"! scene: {info['scene']}",
        f"! robot: {info['robot']}; {axes}",
        f"! planner: {info['planner']}; value {info['value']}; cycle time {info['cycle']}",
        f"! t = 0 s: the belt at the scene's start position, a rising edge of {TRIGGER_INPUT}",
        f"! vacuum: {VACUUM_OUTPUT} 1 at each grip, 0 at each release",
        f"! timing: the \\T of the MoveAbsJ and the WaitTime add up to {number(total, TIME_DECIMALS)} s",
        f"! MoveL and Track: MoveAbsJ through the trajectory about every {step_s:g} s, {ZONE_THROUGH} between",
        "! the trajectory off the straight joint path of each MoveAbsJ, at most",
        f"!   MoveJ: {per_joint(joint_moves.on_path)}",
        f"!   MoveL and Track: {per_joint(belt_moves.on_path)}",
        f"!   between two of its samples (every {dt:g} s): {per_joint(belt_moves.between_samples)}",
    ]
    lines = [f"MODULE {module}"]
    lines += [INDENT + h for h in header]
    lines.append(INDENT + f"CONST jointtarget jtStart := {written};")
    lines += [INDENT + f"CONST jointtarget jt{k} := {text};" for k, text in declared.items()]
    lines.append("")
    lines.append(INDENT + "PROC main()")
    start = [
        "! before t = 0: vacuum off, to the start pose at a moderate speed",
        f"SetDO {VACUUM_OUTPUT}, 0;",
        f"MoveAbsJ jtStart\\NoEOffs, {START_SPEED}, fine, tool0;",
        "! t = 0: the conveyor trigger's rising edge",
        f"WaitDI {TRIGGER_INPUT}, 0;",
        f"WaitDI {TRIGGER_INPUT}, 1;",
    ]
    lines += [INDENT * 2 + s for s in start + body]
    lines.append(INDENT + "ENDPROC")
    lines.append("ENDMODULE")
    return "\n".join(lines) + "\n"
