"""Robot programs (format sortcell.program/1): compiled from a simulation, exported as JSON and CSV, loaded back.

A program is what a post-processor needs to drive a real controller: RoboDK-style instructions with
their start times and durations, the grip/release events and the joint trajectory sampled at a
uniform dt. This module never imports the planner: `app.verify.program` loads programs through it.
"""

from __future__ import annotations

import copy
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from app.errors import SortCellError
from app.io.files import write_atomic
from app.io.strict_json import read_json, schema_error
from app.paths import DATA_ROOT, SCHEMAS_DIR

if TYPE_CHECKING:
    from app.planning.schedule import Motion, Simulation

PROGRAM_FORMAT = "sortcell.program/1"
CELL_FORMAT = "sortcell.cell/1"  # a cell manifest naming several robots' programs (written by app.line.engine)
SCHEMA_PATH = SCHEMAS_DIR / "program.schema.json"
SCENE_SCHEMA_PATH = SCHEMAS_DIR / "scene.schema.json"  # the format of the embedded scene
INSTRUCTION_TYPES = ("MoveJ", "MoveL", "Track", "Grip", "Release", "Wait")


class ProgramError(SortCellError):
    """A program cannot be built, read or interpreted (names the file and the field)."""


@dataclass(frozen=True, kw_only=True)
class Instruction:
    """One instruction; `t` and `duration` in s, `q` (n_joints,) rad or m, `xyz` (3,) m world tool target."""

    type: str
    t: float
    duration: float
    q: tuple[float, ...] | None = None  # joints at the end of the instruction (MoveJ: the joint target)
    xyz: tuple[float, float, float] | None = None  # tool position at the end, by FK of q
    cube: str | None = None  # id of the cube being approached, gripped or carried
    bin: str | None = None  # material of the target bin
    tracking: bool | None = None  # MoveL only: the target moves with the belt
    phase: str | None = None  # MoveL only: "approach" or "retreat"

    def to_dict(self, index: int) -> dict[str, Any]:
        """Plain-JSON form; fields that are None are left out."""
        out: dict[str, Any] = {"index": index, "type": self.type, "t": self.t, "duration": self.duration}
        for key in ("q", "xyz", "cube", "bin", "tracking", "phase"):
            value = getattr(self, key)
            if value is not None:
                out[key] = list(value) if isinstance(value, tuple) else value
        return out


@dataclass(frozen=True, kw_only=True)
class ProgramEvent:
    """Suction on ("grip") or off ("release") at time `t` (s); `bin` is the material of the bin (release)."""

    type: str
    t: float
    cube: str
    bin: str | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": self.type, "t": self.t, "cube": self.cube}
        if self.bin is not None:
            out["bin"] = self.bin
        return out


@dataclass(frozen=True, kw_only=True)
class Program:
    """A compiled program. `t` (M,) s and `q` (M, n_joints) are the trajectory sampled every `dt` s.

    `robot`, `scene`, `planner` and `summary` are plain-JSON dicts; `to_dict` returns deep copies.
    """

    robot: dict[str, Any]
    scene: dict[str, Any]
    planner: dict[str, Any]
    summary: dict[str, Any]
    instructions: tuple[Instruction, ...]
    events: tuple[ProgramEvent, ...]
    dt: float
    t: np.ndarray
    q: np.ndarray

    @property
    def joint_names(self) -> list[str]:
        return list(self.robot["joint_names"])

    def to_dict(self) -> dict[str, Any]:
        """The program as plain JSON types (format sortcell.program/1)."""
        return {
            "format": PROGRAM_FORMAT,
            "robot": copy.deepcopy(self.robot),
            "scene": copy.deepcopy(self.scene),
            "planner": copy.deepcopy(self.planner),
            "summary": copy.deepcopy(self.summary),
            "instructions": [ins.to_dict(n) for n, ins in enumerate(self.instructions)],
            "events": [e.to_dict() for e in self.events],
            "trajectory": {"dt": self.dt, "t": self.t.tolist(), "q": self.q.tolist()},
        }


# ------------------------------------------------------------------------------------------ compiling
def _plain(value: Any, field: str) -> Any:
    """`value` with numpy scalars and arrays, tuples and paths turned into plain JSON types."""
    if isinstance(value, dict):
        return {str(k): _plain(v, f"{field}.{k}") for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_plain(v, f"{field}[{n}]") for n, v in enumerate(value)]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        if not math.isfinite(value):
            raise ProgramError(f"{field}: must be a finite number, got {value}")
        return float(value)
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, Path):
        return str(value)
    raise ProgramError(f"{field}: {type(value).__name__} cannot be written as JSON")


def _check_planner(planner: dict[str, Any]) -> dict[str, Any]:
    if not isinstance(planner, dict):
        raise ProgramError("planner: must be a dict with name, seed, params and plan_time_s")
    missing = [k for k in ("name", "seed", "params", "plan_time_s") if k not in planner]
    if missing:
        raise ProgramError(f"planner: missing {', '.join(missing)}")
    if not isinstance(planner["name"], str) or not planner["name"]:
        raise ProgramError(f"planner.name: must be a non-empty string, got {planner['name']!r}")
    seed = planner["seed"]
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)):
        raise ProgramError(f"planner.seed: must be an integer or None, got {seed!r}")
    if not isinstance(planner["params"], dict):
        raise ProgramError("planner.params: must be a dict")
    pt = planner["plan_time_s"]
    if isinstance(pt, bool) or not isinstance(pt, int | float) or not math.isfinite(pt) or pt < 0:
        raise ProgramError(f"planner.plan_time_s: must be a finite number >= 0, got {pt!r}")
    return _plain(planner, "planner")


def _robot_dict(sim: Simulation) -> dict[str, Any]:
    robot, placement = sim.problem.robot, sim.problem.scene.robot
    info = robot.to_dict()
    info["urdf"] = Path(os.path.relpath(robot.urdf_path, DATA_ROOT)).as_posix()
    info["base_link"] = robot.base_link
    info["joint_types"] = list(robot.joint_types)
    info["home_q"] = [float(x) for x in robot.home_q]
    info["base_xyz"] = [float(x) for x in placement.base_xyz]
    info["base_yaw"] = float(placement.base_yaw)
    order = ("model", "urdf", "base_link", "tool_frame", "joint_names", "joint_types", "home_q")
    out = {k: info[k] for k in (*order, "base_xyz", "base_yaw", "limits")}
    if sim.problem.motion != "trapezoid":
        # A jerk program names its profile and the jerk limits it keeps; a trapezoid program stays as it
        # was before profiles existed (no "motion" means trapezoid), so older programs read the same.
        out["motion"] = sim.problem.motion
        out["limits"]["jerk"] = [float(x) for x in sim.problem.profile_jerk_limits()]
    return _plain(out, "robot")


def _instructions(sim: Simulation) -> list[Instruction]:
    """Map the simulation's motions to instructions (MoveJ, Wait, MoveL, Grip + Track, Release)."""
    problem = sim.problem
    scene = problem.scene

    def tool_xyz(q: np.ndarray) -> tuple[float, float, float]:
        p = problem.kin.fk(q)[:3, 3]
        return (float(p[0]), float(p[1]), float(p[2]))

    def common(m: Motion) -> dict[str, Any]:
        return {
            "t": float(m.t0),
            "duration": float(m.t1 - m.t0),
            "cube": scene.cubes[m.cube].id if m.cube is not None else None,
            "bin": scene.bins[m.bin].material if m.bin is not None else None,
        }

    out: list[Instruction] = []
    for m in sim.motions:
        q1 = tuple(float(x) for x in m.q1)
        if m.kind == "MoveJ":
            out.append(Instruction(type="MoveJ", q=q1, xyz=tool_xyz(m.q1), **common(m)))
        elif m.kind == "Wait":
            out.append(Instruction(type="Wait", q=q1, **common(m)))
        elif m.kind in ("Approach", "Lift"):
            phase = "approach" if m.kind == "Approach" else "retreat"
            out.append(
                Instruction(type="MoveL", q=q1, xyz=tool_xyz(m.q1), tracking=True, phase=phase, **common(m))
            )
        elif m.kind == "Grip":
            q0 = tuple(float(x) for x in m.q0)
            grip = {**common(m), "duration": 0.0}
            out.append(Instruction(type="Grip", q=q0, xyz=tool_xyz(m.q0), **grip))
            out.append(Instruction(type="Track", q=q1, xyz=tool_xyz(m.q1), **common(m)))
        elif m.kind == "Release":
            out.append(Instruction(type="Release", q=q1, xyz=tool_xyz(m.q1), **common(m)))
        else:
            raise ProgramError(f"motion {m.kind!r} at t={m.t0:.3f} s has no instruction type")
    return out


def _check_taken_elsewhere(taken: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The cubes another robot of the cell grips, as summary.taken_elsewhere stores them (checked, plain)."""
    if not isinstance(taken, list):
        raise ProgramError("taken_elsewhere: must be a list of {cube, robot, t_grip}")
    out = []
    for k, entry in enumerate(taken):
        if not isinstance(entry, dict) or set(entry) != {"cube", "robot", "t_grip"}:
            raise ProgramError(f"taken_elsewhere[{k}]: must be a dict with exactly cube, robot and t_grip")
        for key in ("cube", "robot"):
            if not isinstance(entry[key], str) or not entry[key]:
                raise ProgramError(f"taken_elsewhere[{k}].{key}: must be a non-empty string, got {entry[key]!r}")
        t = entry["t_grip"]
        if isinstance(t, bool) or not isinstance(t, int | float | np.floating) or not math.isfinite(t) or t < 0:
            raise ProgramError(f"taken_elsewhere[{k}].t_grip: must be a finite time >= 0 s, got {t!r}")
        out.append({"cube": entry["cube"], "robot": entry["robot"], "t_grip": float(t)})
    return out


def compile_program(
    sim: Simulation, *, planner: dict[str, Any], taken_elsewhere: list[dict[str, Any]] | None = None
) -> Program:
    """Compile a simulated cycle into a Program.

    `planner` = {"name": str, "seed": int | None, "params": dict, "plan_time_s": float}, supplied by the
    caller and stored as it is (converted to plain JSON types). `taken_elsewhere`, in a cell of several
    robots, lists the cubes of the scene another robot grips, [{"cube": id, "robot": id, "t_grip": s}]:
    stored as summary.taken_elsewhere (verify then treats each as leaving the belt at t_grip).
    """
    problem, scene, decoded = sim.problem, sim.problem.scene, sim.decoded
    q = np.array(sim.q, dtype=float)
    t = np.array(sim.t, dtype=float)
    if q.ndim != 2 or q.shape[1] != len(problem.robot.joint_names) or len(t) != len(q):
        raise ProgramError(f"trajectory: q has shape {q.shape} for {len(t)} times")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(t))):
        raise ProgramError("trajectory: holds a NaN or infinite value")
    q.setflags(write=False)
    t.setflags(write=False)
    events = tuple(
        ProgramEvent(
            type=e.kind,
            t=float(e.t),
            cube=scene.cubes[e.cube].id,
            bin=scene.bins[e.bin].material if e.bin is not None else None,
        )
        for e in sim.events
    )
    per_material = {name: 0 for name in scene.materials}
    for pk in decoded.picks:
        per_material[scene.cubes[pk.cube].material] += 1
    summary = {
        "total_value": float(decoded.value),
        "picked": [scene.cubes[pk.cube].id for pk in decoded.picks],
        "cycle_time_s": float(decoded.cycle_time),
        "per_material": per_material,
        # A cube named twice in the order was picked the first time: only cubes never picked are skipped.
        "skipped": [
            {"cube": scene.cubes[i].id, "reason": why}
            for i, why in decoded.skipped
            if i not in {pk.cube for pk in decoded.picks}
        ],
    }
    if taken_elsewhere is not None:
        summary["taken_elsewhere"] = _check_taken_elsewhere(taken_elsewhere)
    return Program(
        robot=_robot_dict(sim),
        scene=_plain(scene.data, "scene"),
        planner=_check_planner(planner),
        summary=summary,
        instructions=tuple(_instructions(sim)),
        events=events,
        dt=float(sim.dt),
        t=t,
        q=q,
    )


# ------------------------------------------------------------------------------------------ writing
def dumps_program(value: Any, level: int = 0) -> str:
    """Indented JSON text of a program dict; a list of plain numbers or strings stays on one line (a q, a row)."""
    pad, inner = "  " * level, "  " * (level + 1)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{inner}{json.dumps(k)}: {dumps_program(v, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list) and any(isinstance(v, dict | list) for v in value):
        return "[\n" + ",\n".join(inner + dumps_program(v, level + 1) for v in value) + "\n" + pad + "]"
    return json.dumps(value, allow_nan=False)


def write_program_json(path: str | Path, program: Program) -> None:
    """Write the program as sortcell.program/1 JSON, atomically: a failed write leaves no file behind."""
    text = dumps_program(program.to_dict()) + "\n"

    def write(f: IO[str]) -> None:
        f.write(text)

    write_atomic(path, write)


CSV_JOINT_DECIMALS = 9  # joint values in the CSV: 1e-9 rad (or m), far below any controller's resolution


def _time_decimals(dt: float) -> int:
    """The fewest decimals (at most 9) that write every multiple of `dt` exactly: 2 for 0.05 s."""
    for d in range(10):
        if abs(round(dt, d) - dt) <= 1e-12 * max(1.0, dt):
            return d
    return 9


def write_trajectory_csv(path: str | Path, program: Program) -> None:
    """Write the trajectory as CSV, atomically: header `t,<joint names>`, one row per sample (s, rad or m).

    Sample n is at exactly n * dt, written as round(n * dt, 9) with the decimals dt needs (no float noise
    such as 0.35000000000000003); joint values have CSV_JOINT_DECIMALS decimals.
    """
    dt = float(program.dt)
    decimals = _time_decimals(dt)
    n = np.arange(len(program.t))
    if len(program.t) and not np.allclose(program.t, n * dt, rtol=0.0, atol=1e-9):
        raise ProgramError(f"{path}: trajectory.t is not sampled every trajectory.dt = {dt:g} s")
    qfmt = f"{{:.{CSV_JOINT_DECIMALS}f}}"

    def write(f: IO[str]) -> None:
        f.write(",".join(["t", *program.joint_names]) + "\n")
        for k, q in zip(n.tolist(), program.q.tolist(), strict=True):
            t = f"{round(k * dt, 9):.{decimals}f}"
            f.write(",".join([t, *(qfmt.format(round(x, 9) + 0.0) for x in q)]) + "\n")  # + 0.0: no "-0.000"

    write_atomic(path, write)


# ------------------------------------------------------------------------------------------ reading
def _first_non_finite(node: Any, field: str) -> str | None:
    if isinstance(node, dict):
        for k, v in node.items():
            bad = _first_non_finite(v, f"{field}.{k}" if field else k)
            if bad:
                return bad
    elif isinstance(node, list):
        if node and all(type(v) is float and math.isfinite(v) for v in node):  # fast path: rows of numbers
            return None
        for n, v in enumerate(node):
            bad = _first_non_finite(v, f"{field}[{n}]")
            if bad:
                return bad
    elif isinstance(node, float) and not math.isfinite(node):
        return field
    return None


def validate_program(data: Any, *, source: str = "<program>") -> None:
    """Check `data` against program.schema.json and for consistent shapes; raise ProgramError naming the field."""
    bad = _first_non_finite(data, "")
    if bad:
        raise ProgramError(f"{source}: {bad}: must be a finite number")
    problem = schema_error(SCHEMA_PATH, data)
    if problem:
        raise ProgramError(f"{source}: {problem}")
    problem = schema_error(SCENE_SCHEMA_PATH, data["scene"], root=("scene",))  # its ranges bound what verify sums
    if problem:
        raise ProgramError(f"{source}: {problem}")
    n = len(data["robot"]["joint_names"])
    limits = data["robot"]["limits"]
    for key in ("position", "velocity", "acceleration"):
        if len(limits[key]) != n:
            raise ProgramError(f"{source}: robot.limits.{key}: {len(limits[key])} entries for {n} joints")
    for j, (lo, hi) in enumerate(limits["position"]):
        if lo > hi:
            raise ProgramError(f"{source}: robot.limits.position[{j}]: lower limit {lo} above upper {hi}")
    traj = data["trajectory"]
    if len(traj["t"]) != len(traj["q"]):
        raise ProgramError(f"{source}: trajectory.q: {len(traj['q'])} samples for {len(traj['t'])} times")
    for m, row in enumerate(traj["q"]):
        if len(row) != n:
            raise ProgramError(f"{source}: trajectory.q[{m}]: {len(row)} values for {n} joints")
    for k, ins in enumerate(data["instructions"]):
        if "q" in ins and len(ins["q"]) != n:
            raise ProgramError(f"{source}: instructions[{k}].q: {len(ins['q'])} values for {n} joints")


def load_program(path: str | Path) -> dict[str, Any]:
    """Read and validate a program file; every problem raises one ProgramError naming the file and field."""
    data = read_json(path, ProgramError)
    validate_program(data, source=str(path))
    return data
