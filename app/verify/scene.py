"""The verifier's own reading of a scene (sortcell.scene/1): the cell a program runs in, and how two differ.

The cell is read straight from the scene file format (its JSON Schema, nothing more): the planner's
scene model (app.world.scene, app.world.frames) is not used, so a bug there cannot hide itself by
passing through the same code twice. A several-robot scene (sortcell.scene/2 with robots[]) is read
here too, as far as one robot's part of it (its projection) goes. So are the fields that decide what
happens to the cubes rather than where they are: how the camera errs (camera.detection), how grips fail
(grip) and what a missort costs (sorting); a program's scene must carry the real ones, since its
position noise loosens the grip check and its penalties set its net value.
"""

from __future__ import annotations

import copy
import json
import math
import re
from dataclasses import dataclass
from dataclasses import field as default_field
from typing import Any

import numpy as np

from app.errors import SortCellError
from app.io.strict_json import schema_error
from app.paths import SCHEMAS_DIR

SCENE_SCHEMA = SCHEMAS_DIR / "scene.schema.json"  # the scene file format, sortcell.scene/1
SCENE_TOL = 1e-9  # m, m/s, rad, points: the program's scene against the real scene file (--scene)
ROBOT_ID = re.compile(r"[A-Za-z0-9_-]{1,32}")
MAX_ROBOTS = 4
MODEL_NAME = re.compile(r"[A-Za-z0-9_-]+")  # robot.model: a plain folder name of ROBOTS_DIR


def base_pose(base_xyz: Any, base_yaw: float) -> np.ndarray:
    """(4, 4) pose of a robot base: at base_xyz (3,) m, turned by base_yaw rad about world z."""
    c, s = math.cos(base_yaw), math.sin(base_yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = np.asarray(base_xyz, dtype=float)
    return T


@dataclass(frozen=True, kw_only=True)
class Scene:
    """The cell of a scene (sortcell.scene/1) as verify reads it: arrays in the world frame, m, s."""

    model: str
    base_xyz: np.ndarray  # (3,) m
    base_yaw: float  # rad about world z
    start: np.ndarray  # (3,) m: upstream end of the belt, top surface, centre line
    direction: np.ndarray  # (3,) unit: direction of travel
    lateral: np.ndarray  # (3,) unit: across the belt, to the left of the direction of travel
    length: float  # m
    width: float  # m
    speed: float  # m/s
    values: dict[str, float]  # material -> points
    bins: dict[str, tuple[np.ndarray, np.ndarray]]  # material -> (centre (3,) m, size (3,) m)
    ids: tuple[str, ...]
    materials: tuple[str, ...]  # of each cube
    p0: np.ndarray  # (N, 3) m: cube centres at t = 0
    size: np.ndarray  # (N,) m: cube edge lengths
    track: tuple[float, float] | None = None  # m along the belt: the robot's tracking window (enter, exit)
    position_sigma_m: float = 0.0  # m: camera.detection's noise on a seen centre; 0: the tool meets the truth
    penalties: dict[str, float] = default_field(default_factory=dict)  # material -> points lost per missort
    # What decides the cubes' outcomes, by field (camera.detection.*, grip.success, sorting.*), defaults filled
    # in: compared by scene_difference, not used by the checks beyond position_sigma_m and penalties.
    outcome_fields: dict[str, Any] = default_field(default_factory=dict)

    def index(self, cube_id: str) -> int | None:
        return self.ids.index(cube_id) if cube_id in self.ids else None

    def top(self, i: int, t: float) -> np.ndarray:
        """(3,) m centre of cube i's top face at time t (s) while the belt carries it."""
        return self.p0[i] + self.speed * t * self.direction + np.array([0.0, 0.0, self.size[i] / 2])

    def along(self, i: int, t: float) -> float:
        """m: how far cube i's centre is along the belt from its start at time t (s)."""
        return float((self.p0[i] - self.start) @ self.direction + self.speed * t)

    def leave_time(self, i: int) -> float:
        """s: when cube i's centre passes the belt's end, where it is lost."""
        return float((self.length - (self.p0[i] - self.start) @ self.direction) / self.speed)

    def penalty(self, material: str) -> float:
        """Points a cube of true material `material` costs when it lands in another material's bin."""
        return self.penalties.get(material, self.values.get(material, 0.0))

    def T_world_base(self) -> np.ndarray:
        """(4, 4) pose of the robot base: at base_xyz, turned by base_yaw about world z."""
        return base_pose(self.base_xyz, self.base_yaw)


def robots_of(scene: Any, source: str, error: type[SortCellError]) -> list[dict[str, Any]]:
    """The robots of a several-robot scene, checked for what a projection needs (ids unique, 1 to 4)."""
    robots = scene.get("robots") if isinstance(scene, dict) else None
    if not isinstance(robots, list) or not 1 <= len(robots) <= MAX_ROBOTS:
        raise error(f"{source}: robots: must be a list of 1 to {MAX_ROBOTS} robots")
    seen: set[str] = set()
    for k, rob in enumerate(robots):
        if not isinstance(rob, dict):
            raise error(f"{source}: robots[{k}]: must be an object")
        rid = rob.get("id")
        if not isinstance(rid, str) or not ROBOT_ID.fullmatch(rid):
            raise error(f"{source}: robots[{k}].id: must be 1 to 32 letters, digits, _ or -, got {rid!r}")
        if rid in seen:
            raise error(f"{source}: robots[{k}].id: duplicate robot id {rid!r}")
        seen.add(rid)
        for key in ("model", "base_xyz", "base_yaw", "bins"):
            if key not in rob:
                raise error(f"{source}: robots[{k}].{key}: missing")
    return robots


def projection_of(scene: dict[str, Any], robot_id: str, source: str, error: type[SortCellError]) -> dict[str, Any]:
    """The single-robot scene robot `robot_id`'s program embeds: the several-robot scene with "robots" replaced.

    The same dict without "robots" and "shares", with "robot": {"id", "model", "base_xyz", "base_yaw"} (and
    "track" if the robot has one) and "bins": that robot's bins, and of "faults" (if any) those of the whole
    line and the robot's own stops (another robot's "robot-stop" is left out); a "grip.success" given per robot
    keeps only this robot's entry. A deep copy.
    """
    robots = {r["id"]: r for r in robots_of(scene, source, error)}
    if robot_id not in robots:
        raise error(f"{source}: robots: no robot {robot_id!r}")
    rob = robots[robot_id]
    out = {k: copy.deepcopy(v) for k, v in scene.items() if k != "robots"}
    out["robot"] = {k: copy.deepcopy(rob[k]) for k in ("id", "model", "base_xyz", "base_yaw", "track") if k in rob}
    out.pop("shares", None)  # one robot's scene has the whole stream
    out["bins"] = copy.deepcopy(rob["bins"])
    if isinstance(out.get("faults"), list):  # another robot's stop is not this robot's fault
        others = [f for f in out["faults"] if isinstance(f, dict) and f.get("type") == "robot-stop"]
        out["faults"] = [f for f in out["faults"] if f not in others or f.get("robot") == robot_id]
    grip = out.get("grip")
    if isinstance(grip, dict) and isinstance(grip.get("success"), dict):  # another robot's gripper is not its own
        grip["success"] = {k: v for k, v in grip["success"].items() if k == robot_id}
    return out


def read_scene(data: Any, source: str, error: type[SortCellError]) -> Scene:
    """The cell a sortcell.scene/1 dict describes; `error` (naming `source` and the field) if it is no scene."""
    problem = schema_error(SCENE_SCHEMA, data)
    if problem:
        raise error(f"{source}: {problem}")

    def num(value: Any, field: str) -> np.ndarray:
        """`value` (a number or list of them) as floats; `error` naming `field` when one is not a finite float."""
        try:
            a = np.asarray(value, dtype=float)
        except (OverflowError, ValueError, TypeError):  # e.g. an integer of hundreds of digits
            a = np.array(math.inf)
        if not np.all(np.isfinite(a)):
            raise error(f"{source}: {field}: must be finite numbers")
        return a

    rob, conv = data["robot"], data["conveyor"]
    direction = num(conv["direction"], "conveyor.direction")
    norm = float(np.linalg.norm(direction))
    if not (1e-9 < norm < math.inf):
        raise error(f"{source}: conveyor.direction: must be a non-zero finite vector")
    direction = direction / norm
    if abs(direction[2]) > 1e-6:
        raise error(f"{source}: conveyor.direction: the belt must be horizontal (z component 0)")
    values = {name: float(num(m["value"], f"materials.{name}.value")) for name, m in data["materials"].items()}
    bins: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for b, bd in enumerate(data["bins"]):
        if bd["material"] not in values:
            raise error(f"{source}: bins[{b}].material: unknown material {bd['material']!r}")
        if bd["material"] in bins:
            raise error(f"{source}: bins[{b}].material: a second bin for {bd['material']!r}")
        bins[bd["material"]] = (
            num(bd["center_xyz"], f"bins[{b}].center_xyz"),
            num(bd["size_xyz"], f"bins[{b}].size_xyz"),
        )
    cubes = data.get("cubes", [])  # a sortcell.scene/2 may have none
    ids: list[str] = []
    for k, cd in enumerate(cubes):
        if cd["id"] in ids:
            raise error(f"{source}: cubes[{k}].id: duplicate cube id {cd['id']!r}")
        if cd["material"] not in bins:
            raise error(f"{source}: cubes[{k}].material: {cd['material']!r} has no bin in the scene")
        ids.append(cd["id"])
    return Scene(
        model=rob["model"],
        base_xyz=num(rob["base_xyz"], "robot.base_xyz"),
        base_yaw=float(num(rob["base_yaw"], "robot.base_yaw")),
        start=num(conv["start_xyz"], "conveyor.start_xyz"),
        direction=direction,
        lateral=np.array([-direction[1], direction[0], 0.0]),  # z x direction
        length=float(num(conv["length"], "conveyor.length")),
        width=float(num(conv["width"], "conveyor.width")),
        speed=float(num(conv["speed"], "conveyor.speed")),
        values=values,
        bins=bins,
        ids=tuple(ids),
        materials=tuple(cd["material"] for cd in cubes),
        p0=np.array([num(cd["xyz"], f"cubes[{k}].xyz") for k, cd in enumerate(cubes)]).reshape(-1, 3),
        size=np.array([float(num(cd["size"], f"cubes[{k}].size")) for k, cd in enumerate(cubes)]),
        track=None
        if "track" not in rob
        else (
            float(num(rob["track"]["enter_m"], "robot.track.enter_m")),
            float(num(rob["track"]["exit_m"], "robot.track.exit_m")),
        ),
        **_outcome_model(data, values, source, error),
    )


DETECTION_DEFAULTS = {"latency_s": 0.0, "position_sigma_m": 0.0, "miss_rate": 0.0, "score_concentration": 4.0}


def _outcome_model(
    data: dict[str, Any], values: dict[str, float], source: str, error: type[SortCellError]
) -> dict[str, Any]:
    """position_sigma_m, penalties and outcome_fields of a scene dict (its camera.detection, grip, sorting).

    A missort costs sorting.missort_penalty: one number for every material or one per material; a material
    it does not name (or a scene without it) costs its own value.
    """

    def section(node: Any, name: str) -> dict[str, Any]:
        if node is None:
            return {}
        if not isinstance(node, dict):
            raise error(f"{source}: {name}: must be an object")
        return node

    def points(x: Any, name: str) -> float:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x) or x < 0:
            raise error(f"{source}: {name}: must be a number >= 0, got {x!r}")
        return float(x)

    camera = section(data.get("camera"), "camera")
    detection = section(camera.get("detection"), "camera.detection")
    fields: dict[str, Any] = {}
    for key, default in DETECTION_DEFAULTS.items():
        x = detection.get(key, default)
        fields[f"camera.detection.{key}"] = points(x, f"camera.detection.{key}")
    fields["camera.detection.confusion"] = detection.get("confusion")
    fields["grip.success"] = section(data.get("grip"), "grip").get("success")
    sorting = section(data.get("sorting"), "sorting")
    given = sorting.get("missort_penalty")
    if given is None:
        penalties = dict(values)
    elif isinstance(given, dict):
        for name in given:
            if name not in values:
                raise error(f"{source}: sorting.missort_penalty.{name}: not a material of the scene")
        penalties = {
            name: points(given[name], f"sorting.missort_penalty.{name}") if name in given else value
            for name, value in values.items()
        }
    else:
        penalties = {name: points(given, "sorting.missort_penalty") for name in values}
    fields |= {f"sorting.missort_penalty.{name}": p for name, p in penalties.items()}
    fields["sorting.purity_target"] = sorting.get("purity_target", {})
    fields["sorting.picking"] = sorting.get("picking", "expected")
    return {
        "position_sigma_m": fields["camera.detection.position_sigma_m"],
        "penalties": penalties,
        "outcome_fields": fields,
    }


def _num(x: Any) -> str:
    if isinstance(x, np.ndarray):
        return "[" + ", ".join(_num(v) for v in x) + "]"
    return f"{x:.10g}"


def scene_difference(scene: Scene, real: Scene, real_name: str) -> str | None:
    """The first way a program's scene differs from the real scene `real_name`, as one line, or None."""

    def differ(a: Any, b: Any) -> bool:
        return bool(np.max(np.abs(np.asarray(a) - np.asarray(b))) > SCENE_TOL)  # both read as floats

    def line(field: str, mine: Any, theirs: Any) -> str:
        return f"scene: {field}: {_num(mine)} in the program, {_num(theirs)} in {real_name}"

    def missing(field: str, name: str, in_program: bool) -> str:
        where = (
            f"in the program but not in {real_name}" if in_program else f"in {real_name} but not in the program"
        )
        return f"scene: {field}: {name} is {where}"

    pairs: list[tuple[str, Any, Any]] = [
        ("robot.base_xyz", scene.base_xyz, real.base_xyz),
        ("robot.base_yaw", scene.base_yaw, real.base_yaw),
        ("conveyor.start_xyz", scene.start, real.start),
        ("conveyor.direction", scene.direction, real.direction),
        ("conveyor.length", scene.length, real.length),
        ("conveyor.width", scene.width, real.width),
        ("conveyor.speed", scene.speed, real.speed),
    ]
    for field, mine, theirs in pairs:
        if differ(mine, theirs):
            return line(field, mine, theirs)
    if (scene.track is None) != (real.track is None):
        return missing("robot.track", "a tracking window", in_program=scene.track is not None)
    if scene.track is not None and real.track is not None and differ(scene.track, real.track):
        return line("robot.track", np.array(scene.track), np.array(real.track))
    for group, mine_keys, their_keys in (
        ("materials", scene.values, real.values),
        ("bins", scene.bins, real.bins),
        ("cubes", scene.ids, real.ids),
    ):
        for name in mine_keys:
            if name not in their_keys:
                return missing(group, name, in_program=True)
        for name in their_keys:
            if name not in mine_keys:
                return missing(group, name, in_program=False)
    for name, value in scene.values.items():
        if differ(value, real.values[name]):
            return line(f"materials.{name}.value", value, real.values[name])
    for name, (center, size) in scene.bins.items():
        for key, mine, theirs in (
            ("center_xyz", center, real.bins[name][0]),
            ("size_xyz", size, real.bins[name][1]),
        ):
            if differ(mine, theirs):
                return line(f"bins[{name}].{key}", mine, theirs)
    for i, cid in enumerate(scene.ids):
        r = real.ids.index(cid)
        if scene.materials[i] != real.materials[r]:
            mine, theirs = scene.materials[i], real.materials[r]
            return f"scene: cubes[{cid}].material: {mine} in the program, {theirs} in {real_name}"
        for key, mine, theirs in (("xyz", scene.p0[i], real.p0[r]), ("size", scene.size[i], real.size[r])):
            if differ(mine, theirs):
                return line(f"cubes[{cid}].{key}", mine, theirs)
    for name, mine in scene.outcome_fields.items():
        theirs = real.outcome_fields.get(name)
        if not _same(mine, theirs):
            return f"scene: {name}: {_shown(mine)} in the program, {_shown(theirs)} in {real_name}"
    return None


def _same(a: Any, b: Any) -> bool:
    """Two plain-JSON values agree: numbers within SCENE_TOL, objects key by key, anything else equal."""
    if isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool | str):
        return not isinstance(b, bool) and abs(float(a) - float(b)) <= SCENE_TOL
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return bool(a == b)


def _shown(x: Any) -> str:
    """A value of an outcome field as a difference line shows it: a number as _num does, else compact JSON."""
    if isinstance(x, int | float) and not isinstance(x, bool):
        return _num(x)
    return "none" if x is None else json.dumps(x, separators=(",", ":"), sort_keys=True)
