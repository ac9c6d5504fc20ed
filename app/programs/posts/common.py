"""What the posts share: a program read as a timeline of timed moves, dwells and vacuum switches.

Every target words the same timeline: each instruction becomes moves to joint positions (a MoveJ's
target, or the trajectory's own samples where the tool follows the belt), dwells and vacuum switches,
each with its start and end time in the program's clock. The posts read the program's plain JSON
(sortcell.program/1) and nothing else: not the planner, not the robot model, which the program carries
as far as a post needs it (joint names, types and limits).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.errors import Argument, SortCellError

MM_PER_M = 1000.0
DEG_PER_RAD = 180.0 / math.pi
END_GAP = 0.1  # of dt: a sample this close to an instruction's end is not a move's end of its own
TIME_TOL = 1e-9  # s: a sample this close to a move's end is its end, not inside it


class PostError(SortCellError):
    """A program cannot be posted: its robot does not fit the target, or it holds what no post words."""


@dataclass(frozen=True)
class Target:
    """A controller language and the robots it is written for: `joint_types` is the joint structure it fits."""

    name: str  # the --target value
    language: str
    robot_class: str  # says which robots fit, in words
    joint_types: tuple[str, ...]
    suffix: str  # of the file a cell's robot gets


@dataclass(frozen=True)
class Move:
    """The joints move to `q` (rad or m) from `t0` to `t1` s; `rest`: they stop there.

    `kind` is the type of the instruction the move is part of; `index` the instruction whose end `q` is
    (None for a trajectory sample inside an instruction).
    """

    t0: float
    t1: float
    q: np.ndarray
    rest: bool
    kind: str
    index: int | None


@dataclass(frozen=True)
class Dwell:
    """The joints hold still from `t0` to `t1` s."""

    t0: float
    t1: float


@dataclass(frozen=True)
class Vacuum:
    """Suction on (a grip) or off (a release) at `t` s."""

    t: float
    on: bool


@dataclass(frozen=True)
class Note:
    """Where the steps of instruction `index` begin; `text` says what it is."""

    index: int
    text: str


Step = Move | Dwell | Vacuum | Note


@dataclass(frozen=True)
class Timeline:
    """A program as steps from t = 0; `start_q` is where the joints are at t = 0 (the trajectory's first row)."""

    start_q: np.ndarray
    steps: tuple[Step, ...]
    cycle_time: float


@dataclass(frozen=True)
class Deviation:
    """How far the straight joint-space moves of a timeline depart from the program's trajectory, per joint.

    `in_time`: at each trajectory sample inside a move, the trajectory against the move run at constant
    speed (what G-code's inverse-time feed asks for). `on_path`: the same sample against the straight
    path at the point the move's lead joint (the one with most to travel for its speed limit) has
    reached: off the path whatever the speed along it (what a controller that shapes the speed itself,
    RAPID's `\\T`, follows). `between_samples`: |second difference| / 8 of the trajectory, how far a
    motion sampled every dt bows away from the chord between two samples at constant acceleration. rad
    or m.
    """

    in_time: np.ndarray
    on_path: np.ndarray
    between_samples: np.ndarray


# ------------------------------------------------------------------------------------------ the fit
def check_fit(program: dict[str, Any], target: Target, targets: Sequence[Target], source: str) -> None:
    """Refuse a program whose robot's joint structure is not the one `target` is for, naming one that fits."""
    robot = program["robot"]
    types = tuple(robot["joint_types"])
    if types == target.joint_types:
        return
    fits = [t for t in targets if t.joint_types == types]
    hint: tuple[str | Argument, ...] = (
        ("; ", Argument("target", fits[0].name), " fits it") if fits else ("; no post fits it",)
    )
    raise PostError(
        f"{source}: ",
        Argument("target", target.name),
        f": robot {robot['model']} (joints {', '.join(types)}) is not {target.robot_class} "
        f"(joints {', '.join(target.joint_types)})",
        *hint,
    )


# -------------------------------------------------------------------------------------- the timeline
def _sample_times(t: np.ndarray, t0: float, t1: float, step_s: float, dt: float) -> list[int]:
    """Every n-th trajectory sample inside (t0, t1), n = step_s / dt: their indices.

    n = 1 takes every sample but those within END_GAP dt of an end (no move of a few microseconds);
    otherwise the picks spread evenly, so that no piece is shorter than about n/2 samples.
    """
    gap = END_GAP * dt
    inside = np.flatnonzero((t > t0 + gap) & (t < t1 - gap))
    every = max(1, round(step_s / dt))
    pieces = max(1, round((len(inside) + 1) / every))
    return [int(inside[round(i * (len(inside) + 1) / pieces) - 1]) for i in range(1, pieces)]


def _describe(ins: dict[str, Any]) -> str:
    """An instruction in a few words: `MoveL approach, cube c1, 0.1200 s`."""
    head = f"{ins['type']} {ins['phase']}" if ins["type"] == "MoveL" and "phase" in ins else ins["type"]
    parts = [head]
    if "cube" in ins:
        parts.append(f"cube {ins['cube']}")
    if "bin" in ins:
        parts.append(f"bin {ins['bin']}")
    return ", ".join([*parts, f"{ins['duration']:.4f} s"])


def timeline(program: dict[str, Any], *, sample_movej: bool, step_s: float) -> Timeline:
    """The program's instructions as steps.

    MoveJ: one move to its target, or (`sample_movej`) moves through the trajectory's samples about every
    `step_s` s; MoveL and Track (the tool follows the belt): always through the samples. Wait: a dwell.
    Grip: vacuum on. Release: vacuum off, then a dwell for its duration. A move ends at rest at a MoveJ's
    target, at the end of a retreat, and before a dwell.
    """
    traj = program["trajectory"]
    t = np.asarray(traj["t"], dtype=float)
    q = np.asarray(traj["q"], dtype=float)
    dt = float(traj["dt"])
    instructions = program["instructions"]
    steps: list[Step] = []
    for n, ins in enumerate(instructions):
        kind, t0 = ins["type"], float(ins["t"])
        t1 = t0 + float(ins["duration"])
        steps.append(Note(int(ins["index"]), _describe(ins)))
        if kind in ("MoveJ", "MoveL", "Track"):
            if "q" not in ins:
                raise PostError(f"instructions[{n}].q: a {kind} needs its joint target")
            if t1 <= t0:
                continue
            following = instructions[n + 1]["type"] if n + 1 < len(instructions) else None
            rest = kind == "MoveJ" or ins.get("phase") == "retreat" or following in (None, "Wait", "Release")
            ks = _sample_times(t, t0, t1, step_s, dt) if kind != "MoveJ" or sample_movej else []
            for a, b in zip([None, *ks], ks, strict=False):
                steps.append(Move(t0 if a is None else float(t[a]), float(t[b]), q[b].copy(), False, kind, None))
            start = t0 if not ks else float(t[ks[-1]])
            steps.append(Move(start, t1, np.asarray(ins["q"], dtype=float), rest, kind, int(ins["index"])))
        elif kind == "Wait":
            steps.append(Dwell(t0, t1))
        elif kind == "Grip":
            steps.append(Vacuum(t0, True))
        elif kind == "Release":
            steps.append(Vacuum(t0, False))
            steps.append(Dwell(t0, t1))
        else:
            raise PostError(f"instructions[{n}].type: {kind!r} is no instruction a post knows")
    end = float(program["summary"]["cycle_time_s"])
    return Timeline(start_q=q[0].copy(), steps=tuple(steps), cycle_time=end)


def moves_of(tl: Timeline) -> list[tuple[Move, np.ndarray]]:
    """Each move with the joints it starts from."""
    out, here = [], tl.start_q
    for step in tl.steps:
        if isinstance(step, Move):
            out.append((step, here))
            here = step.q
    return out


def deviation(tl: Timeline, program: dict[str, Any], kinds: Collection[str] | None = None) -> Deviation:
    """How far the timeline's straight moves (of instructions of `kinds`, or all) depart from the trajectory.

    See Deviation; `between_samples` is the trajectory's own, whatever `kinds`.
    """
    t = np.asarray(program["trajectory"]["t"], dtype=float)
    q = np.asarray(program["trajectory"]["q"], dtype=float)
    v_max = np.asarray(program["robot"]["limits"]["velocity"], dtype=float)
    n = q.shape[1]
    in_time, on_path = np.zeros(n), np.zeros(n)
    for move, q0 in moves_of(tl):
        if kinds is not None and move.kind not in kinds:
            continue
        inside = (t > move.t0 + TIME_TOL) & (t < move.t1 - TIME_TOL)
        if not inside.any():
            continue
        dq = move.q - q0
        qs = q[inside]
        share = ((t[inside] - move.t0) / (move.t1 - move.t0))[:, None]
        in_time = np.maximum(in_time, np.abs(qs - (q0 + share * dq)).max(axis=0))
        lead = int(np.argmax(np.abs(dq) / v_max))
        if abs(dq[lead]) > 0.0:
            reached = ((qs[:, lead] - q0[lead]) / dq[lead])[:, None]
            on_path = np.maximum(on_path, np.abs(qs - (q0 + reached * dq)).max(axis=0))
    within = q[t <= tl.cycle_time + 1e-9]
    bows = np.abs(within[2:] - 2 * within[1:-1] + within[:-2]).max(axis=0) / 8 if len(within) > 2 else np.zeros(n)
    return Deviation(in_time=in_time, on_path=on_path, between_samples=bows)


# ------------------------------------------------------------------------------------------ wording
def joint_scales(program: dict[str, Any]) -> list[tuple[float, str]]:
    """Per joint, the factor from the program's unit to the controller's and its name: deg, or mm."""
    return [
        (DEG_PER_RAD, "deg") if kind == "revolute" else (MM_PER_M, "mm")
        for kind in program["robot"]["joint_types"]
    ]


def number(x: float, decimals: int) -> str:
    """`x` with `decimals` decimals, never "-0.000"."""
    return f"{round(float(x), decimals) + 0.0:.{decimals}f}"


def plain(text: Any, limit: int = 160) -> str:
    """Free text from the program for a comment: printable ASCII on one line, at most `limit` characters."""
    words = "".join(c if " " <= c <= "~" else " " for c in str(text)).split()
    line = " ".join(words)
    return line if len(line) <= limit else line[: limit - 3] + "..."


def facts(program: dict[str, Any]) -> dict[str, str]:
    """What a header says of the program: scene, robot, planner, value and cycle time, as plain text."""
    scene, summary, planner = program["scene"], program["summary"], program["planner"]
    seed = planner.get("seed")
    cubes = len(scene.get("cubes", []))
    return {
        "scene": plain(scene.get("name", "unnamed")),
        "description": plain(scene.get("description", "")),
        "robot": plain(program["robot"]["model"]),
        "planner": plain(f"{planner['name']} (seed {'none' if seed is None else seed})"),
        "value": f"{summary['total_value']:g} ({len(summary['picked'])} of {cubes} cubes picked)",
        "cycle": f"{float(summary['cycle_time_s']):.3f} s",
    }
