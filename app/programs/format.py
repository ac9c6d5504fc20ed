"""Robot programs (format sortcell.program/1): the file format, written as JSON and CSV, and loaded back.

A program is what a post-processor needs to drive a real controller: RoboDK-style instructions with
their start times and durations, the grip/release events and the joint trajectory sampled at a
uniform dt. This module never imports the planner nor the world model: `app.verify.program` loads
programs through it (`app.programs.compile` builds them from a simulation).
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import IO, Any

import numpy as np

from app.errors import SortCellError
from app.io.files import write_atomic
from app.io.strict_json import read_json, schema_error
from app.paths import SCHEMAS_DIR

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


# The trajectory's samples are most of a program (31,000 of them in 10 minutes of a line), and a JSON Schema
# pass over them took over 90 % of verify's time. So the schema checks everything else, with one stand-in
# sample in trajectory.t and .q, and the samples are checked here with numpy against the same schema's rules
# (read from it). A bad sample is then put to the schema alone, so its message is the schema pass's own.
_SAMPLE_KEYWORDS = {"type", "minItems", "maxItems", "items", "minimum", "maximum", "description"}
_STAND_IN: dict[str, Any] = {"t": 0.0, "q": [0.0]}  # one sample that keeps the rules of t and q


@cache
def _sample_rules() -> tuple[dict[str, Any], dict[str, Any]] | None:
    """The schema's rules of trajectory.t and .q, or None when they are not the kind the numpy check knows."""
    traj = json.loads(SCHEMA_PATH.read_text())["properties"]["trajectory"]["properties"]
    t_rule, q_rule = traj["t"], traj["q"]
    nodes = [t_rule, t_rule["items"], q_rule, q_rule["items"], q_rule["items"]["items"]]
    types = [node.get("type") for node in nodes]
    known = types == ["array", "number", "array", "array", "number"]
    return (t_rule, q_rule) if known and all(set(node) <= _SAMPLE_KEYWORDS for node in nodes) else None


def _numbers_within(values: list[Any], rule: dict[str, Any]) -> np.ndarray:
    """(N,) bool: which values are numbers (not booleans) within the rule's minimum and maximum."""
    ok = np.array([isinstance(v, int | float) and not isinstance(v, bool) for v in values], dtype=bool)
    if not ok.all():
        values = [v if good else 0.0 for v, good in zip(values, ok, strict=True)]
    try:
        x = np.asarray(values, dtype=float)
    except OverflowError:  # an integer no float holds: compared as it is
        return ok & np.array([rule["minimum"] <= v <= rule["maximum"] for v in values], dtype=bool)
    return ok & (x >= rule["minimum"]) & (x <= rule["maximum"])


def _first_bad_sample(
    traj: dict[str, Any], t_rule: dict[str, Any], q_rule: dict[str, Any]
) -> tuple[str, int] | None:
    """("t" or "q", index) of the sample the schema pass names first (the shallowest field, then by path)."""
    t, q = traj["t"], traj["q"]
    row_rule = q_rule["items"]
    lengths = np.array([len(row) if isinstance(row, list) else -1 for row in q])
    bad_rows = np.flatnonzero((lengths < row_rule["minItems"]) | (lengths > row_rule["maxItems"]))
    if len(bad_rows):  # trajectory.q[m] comes before trajectory.t[m], and both before trajectory.q[m][j]
        return "q", int(bad_rows[0])
    bad_t = np.flatnonzero(~_numbers_within(t, t_rule["items"]))
    if len(bad_t):
        return "t", int(bad_t[0])
    bad_values = np.flatnonzero(~_numbers_within([v for row in q for v in row], row_rule["items"]))
    if len(bad_values):
        return "q", int(np.searchsorted(np.cumsum(lengths), bad_values[0], side="right"))
    return None


def _schema_problem(data: Any) -> str | None:
    """program.schema.json's 'field: message' for `data` (None if it conforms), its samples checked by numpy."""
    traj = data.get("trajectory") if isinstance(data, dict) else None
    rules = _sample_rules()
    if rules is None or not isinstance(traj, dict):
        return schema_error(SCHEMA_PATH, data)

    def with_samples(**samples: list[Any]) -> dict[str, Any]:
        return {**data, "trajectory": {**traj, **samples}}

    stand_ins = {k: [_STAND_IN[k]] for k in ("t", "q") if isinstance(traj.get(k), list) and traj[k]}
    problem = schema_error(SCHEMA_PATH, with_samples(**stand_ins))
    if problem:
        return problem
    t_rule, q_rule = rules  # from here on trajectory.t and .q are arrays of at least one sample
    for key, rule in (("q", q_rule), ("t", t_rule)):  # trajectory.q before trajectory.t, as the schema pass
        if len(traj[key]) > rule["maxItems"]:
            return f"trajectory.{key}: must hold at most {rule['maxItems']} items, got {len(traj[key])}"
    bad = _first_bad_sample(traj, t_rule, q_rule)
    if bad is None:
        return None
    key, m = bad
    problem = schema_error(SCHEMA_PATH, with_samples(**(stand_ins | {key: [traj[key][m]]})))
    prefix = f"trajectory.{key}[0]"
    if problem is None or not problem.startswith(prefix):  # the two checks disagree: the whole schema pass decides
        return schema_error(SCHEMA_PATH, data)
    return f"trajectory.{key}[{m}]{problem[len(prefix) :]}"


def validate_program(data: Any, *, source: str = "<program>") -> None:
    """Check `data` against program.schema.json and for consistent shapes; raise ProgramError naming the field."""
    bad = _first_non_finite(data, "")
    if bad:
        raise ProgramError(f"{source}: {bad}: must be a finite number")
    problem = _schema_problem(data)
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
