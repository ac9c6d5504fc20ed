"""Scene files (sortcell.scene/2, reading /1 as batches): loading, validation and random paper-like scenes.

A scene is pure data: where the arm stands, the belt, the bins, the cubes at t = 0 and (scene/2) a feed
of cubes that arrive later and a camera. Validation here needs no kinematics; whether bins and cubes are
within reach (and the camera upstream of some of it) is checked when the problem is built.
Plain ranges (coordinates, sizes, speed, values, counts) are stated once, in scene.schema.json; the
limits that relate two fields (a cube no wider than the belt, the belt's travel time, bins clear of the
belt and of each other) are checked here. Together they keep every sum and product the planner forms
finite, and every file is refused before any work when it breaks one.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import RobotError, SceneError
from app.io.strict_json import read_json, schema_error, shown
from app.paths import DEFAULT_SCENE, ROBOTS_DIR, SCENES_DIR, SCHEMAS_DIR
from app.world.robot import resolve_robot_dir

SCENE_FORMAT = "sortcell.scene/2"  # what this version writes; it reads /1 files as batches
SCENE_FORMATS = ("sortcell.scene/1", "sortcell.scene/2")
MIX_TOL = 1e-6  # a feed's material shares must sum to 1 within this
FEED_QUANTUM = 1e-3  # m: a feed's lateral offsets and sizes are whole millimetres (equal paths reuse IK)
SCHEMA_PATH = SCHEMAS_DIR / "scene.schema.json"
ON_BELT_TOL = 1e-3  # m: how far a cube's centre may sit off the belt's top surface or edges
# s: the longest a cube may ride the whole belt (length / speed). A batch cycle of more than an hour is
# not a cell but a mistake, and it bounds the planner's tables and a program's trajectory (samples).
MAX_BELT_TRAVEL_S = 3600.0

NAMED_COLORS: dict[str, tuple[float, float, float]] = {
    "green": (0.18, 0.70, 0.25),
    "blue": (0.15, 0.40, 0.90),
    "red": (0.88, 0.15, 0.15),
    "yellow": (0.95, 0.85, 0.15),
    "orange": (0.95, 0.55, 0.10),
    "purple": (0.55, 0.25, 0.75),
    "grey": (0.55, 0.55, 0.55),
    "gray": (0.55, 0.55, 0.55),
    "black": (0.08, 0.08, 0.08),
    "white": (0.95, 0.95, 0.95),
    "brown": (0.55, 0.35, 0.18),
}


def color_rgb(color: str) -> tuple[float, float, float] | None:
    """RGB in [0, 1] for a colour name or '#rrggbb'; None when it is neither."""
    if color.lower() in NAMED_COLORS:
        return NAMED_COLORS[color.lower()]
    if len(color) == 7 and color[0] == "#":
        try:
            return tuple(int(color[i : i + 2], 16) / 255.0 for i in (1, 3, 5))  # type: ignore[return-value]
        except ValueError:
            return None
    return None


@dataclass(frozen=True, kw_only=True)
class Material:
    name: str
    value: float
    color: str
    rgb: tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class Bin:
    material: str
    center_xyz: np.ndarray  # (3,) m, world: centre of the box
    size_xyz: np.ndarray  # (3,) m

    @property
    def top_z(self) -> float:
        return float(self.center_xyz[2] + self.size_xyz[2] / 2)


@dataclass(frozen=True, kw_only=True)
class RobotPlacement:
    """One robot of the cell: its model, where its base stands, and its own bins (one per material)."""

    id: str  # "r1" for the robot of a single-robot scene
    model: str
    base_xyz: np.ndarray  # (3,) m, world
    base_yaw: float  # rad about world z
    bins: tuple[Bin, ...]

    def bin_index(self, material: str) -> int:
        for b, bn in enumerate(self.bins):
            if bn.material == material:
                return b
        raise SceneError(f"robot {self.id}: no bin for material {material!r}")


@dataclass(frozen=True, kw_only=True)
class Conveyor:
    """A straight horizontal belt; `start_xyz` is the upstream end of its top surface, on the centre line."""

    start_xyz: np.ndarray  # (3,) m, world
    direction: np.ndarray  # (3,) unit, world
    length: float  # m
    width: float  # m
    speed: float  # m/s

    @property
    def lateral(self) -> np.ndarray:
        """(3,) unit vector across the belt, to the left of the direction of travel."""
        return np.cross([0.0, 0.0, 1.0], self.direction)

    @property
    def top_z(self) -> float:
        return float(self.start_xyz[2])

    @property
    def end_xyz(self) -> np.ndarray:
        return self.start_xyz + self.length * self.direction

    def along(self, p_world: np.ndarray) -> np.ndarray:
        """Distance (m) of points (..., 3) along the belt from its start."""
        return (np.asarray(p_world) - self.start_xyz) @ self.direction

    def across(self, p_world: np.ndarray) -> np.ndarray:
        """Signed distance (m) of points (..., 3) from the belt's centre line."""
        return (np.asarray(p_world) - self.start_xyz) @ self.lateral


@dataclass(frozen=True, kw_only=True)
class Cube:
    id: str
    material: str
    xyz: np.ndarray  # (3,) m, world: centre at t = 0
    size: float  # m, edge length


@dataclass(frozen=True, kw_only=True)
class Feed:
    """A seeded random stream of cubes entering at the belt start (app.world.feed draws it)."""

    rate_per_s: float  # mean arrivals per second (Poisson); 0: none
    mix: dict[str, float]  # material -> share, summing to 1
    lateral_m: tuple[float, float]  # m across the belt from its centre line, uniform in [low, high]
    size_m: tuple[float, float]  # m edge length, uniform in [low, high]
    seed: int


@dataclass(frozen=True, kw_only=True)
class Camera:
    """Where cubes become known: a cube is seen from when its centre passes `at_m` along the belt."""

    at_m: float


@dataclass(frozen=True, kw_only=True)
class Scene:
    """A validated cell. `data` is the scene exactly as its file has it (for export).

    A sortcell.scene/2 scene may carry a feed (then cubes may be empty) and a camera; its cubes may
    lie upstream of the belt start at t = 0 (they arrive later, on the same motion law), and it may
    hold one to four robots along the belt (`robots`), each with its own bins. `robot` and `bins` are
    the first robot's: the whole cell of a single-robot scene, one robot's part of a line's
    (`for_robot` gives the single-robot scene of each robot, which is what its problem and program use).
    """

    name: str
    source: str
    robots: tuple[RobotPlacement, ...]
    conveyor: Conveyor
    materials: dict[str, Material]
    cubes: tuple[Cube, ...]
    data: dict[str, Any]
    format: str = "sortcell.scene/1"
    feed: Feed | None = None
    camera: Camera | None = None

    @property
    def robot(self) -> RobotPlacement:
        return self.robots[0]

    @property
    def bins(self) -> tuple[Bin, ...]:
        return self.robots[0].bins

    @property
    def robot_ids(self) -> tuple[str, ...]:
        return tuple(r.id for r in self.robots)

    def for_robot(self, robot_id: str) -> Scene:
        """The single-robot scene of one robot of the cell: its placement and bins, every cube, belt and feed.

        Its `data` is a sortcell.scene/2 file with `robot` (carrying the id) and `bins`: the scene a
        robot's program embeds, valid on its own.
        """
        for r in self.robots:
            if r.id == robot_id:
                break
        else:
            raise SceneError(f"{self.source}: no robot with id {robot_id!r} (robots: {', '.join(self.robot_ids)})")
        if "robots" not in self.data:  # a single-robot file is its robot's own scene
            return self
        data = copy.deepcopy(self.data)
        entry = next(e for e in data.pop("robots") if e["id"] == robot_id)
        data["robot"] = {"id": entry["id"], "model": r.model, "base_xyz": entry["base_xyz"],
                         "base_yaw": entry["base_yaw"]}  # fmt: skip
        data["bins"] = entry["bins"]
        keys = ["format", "name", "description", "robot", "conveyor", "materials", "bins"]
        data = {k: data[k] for k in keys if k in data} | {k: v for k, v in data.items() if k not in keys}
        return replace(self, robots=(r,), data=data, source=f"{self.source} (robot {robot_id})")

    def with_robots(self, robot_ids: Sequence[str]) -> Scene:
        """The same line with only these robots (in the scene's order): what a subset of them sorts."""
        unknown = [rid for rid in robot_ids if rid not in self.robot_ids]
        if unknown:
            raise SceneError(
                f"--robots: no robot {unknown[0]!r} in {self.source} (robots: {', '.join(self.robot_ids)})"
            )
        if not robot_ids:
            raise SceneError("--robots: name at least one robot")
        if len(self.robots) == 1:
            return self
        data = copy.deepcopy(self.data)
        data["robots"] = [e for e in data["robots"] if e["id"] in set(robot_ids)]
        return scene_from_dict(data, source=self.source)

    def cube_index(self, cube_id: str) -> int:
        for i, c in enumerate(self.cubes):
            if c.id == cube_id:
                return i
        raise SceneError(f"{self.source}: no cube with id {cube_id!r}")

    def bin_index(self, material: str) -> int:
        """Index of the first robot's bin for `material` (the bin of a single-robot scene)."""
        for b, bn in enumerate(self.bins):
            if bn.material == material:
                return b
        raise SceneError(f"{self.source}: no bin for material {material!r}")

    def value_of(self, cube: Cube) -> float:
        return self.materials[cube.material].value

    def p_world_cube_of(self, cube: Cube, t: np.ndarray | float) -> np.ndarray:
        """Centre of `cube` (of this scene or of its feed) at time(s) t (s): (3,) or (N, 3) m.

        The one motion law of every cube, p(t) = xyz + speed * t * direction, while it rides the belt.
        """
        t = np.asarray(t, dtype=float)
        return cube.xyz + (self.conveyor.speed * t)[..., None] * self.conveyor.direction

    def p_world_top_of(self, cube: Cube, t: np.ndarray | float) -> np.ndarray:
        """Centre of `cube`'s top face at time(s) t while it rides the belt: where the tool touches it."""
        return self.p_world_cube_of(cube, t) + np.array([0.0, 0.0, cube.size / 2])

    def p_world_cube(self, i: int, t: np.ndarray | float) -> np.ndarray:
        """Centre of cube i at time(s) t (s) while it rides the belt: (3,) or (N, 3) m."""
        return self.p_world_cube_of(self.cubes[i], t)

    def p_world_top(self, i: int, t: np.ndarray | float) -> np.ndarray:
        """Centre of cube i's top face at time(s) t while it rides the belt: where the tool touches it."""
        return self.p_world_top_of(self.cubes[i], t)

    def p_world_cubes(self, t: float) -> np.ndarray:
        """(N, 3) m centres of every cube at time t, as if all still rode the belt."""
        p0 = np.array([c.xyz for c in self.cubes]).reshape(-1, 3)
        return p0 + self.conveyor.speed * float(t) * self.conveyor.direction

    @property
    def max_cube_size(self) -> float:
        """m: the largest cube the scene holds or will feed (the drop poses clear it)."""
        sizes = [c.size for c in self.cubes] + ([self.feed.size_m[1]] if self.feed is not None else [])
        return max(sizes)

    @property
    def camera_at_m(self) -> float:
        """m along the belt where cubes become known (no camera: at the belt start)."""
        return self.camera.at_m if self.camera is not None else 0.0

    def with_cubes(self, cubes: list[dict[str, Any]], *, name: str | None = None) -> Scene:
        """The same cell as a sortcell.scene/2 batch holding these cubes (plain dicts) and no feed."""
        data = copy.deepcopy(self.data)
        data["format"] = "sortcell.scene/2"
        data.pop("feed", None)
        data["cubes"] = cubes
        if name is not None:
            data["name"] = name
        return scene_from_dict(data, source=self.source)

    def leave_time(self, i: int) -> float:
        """Time (s) at which cube i's centre passes the belt's end and the cube is lost."""
        along0 = float(self.conveyor.along(self.cubes[i].xyz))
        return (self.conveyor.length - along0) / self.conveyor.speed

    def with_speed(self, speed: float) -> Scene:
        """The same cell with another belt speed (m/s), revalidated."""
        data = copy.deepcopy(self.data)
        data["conveyor"]["speed"] = speed
        return scene_from_dict(data, source=self.source)

    def with_robot(self, model: str) -> Scene:
        """The same single-robot cell with another robot model."""
        if len(self.robots) > 1:
            raise SceneError(f"{self.source}: robots: a several-robot line names each robot's model in the file")
        data = copy.deepcopy(self.data)
        data["robot"]["model"] = model
        return scene_from_dict(data, source=self.source)


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file; every problem raises SceneError naming the file and the field.

    A robot.model that names a folder of the user's own is resolved relative to the scene file.
    """
    return scene_from_dict(read_json(path, SceneError), source=str(path), relative_to=Path(path).parent)


def scene_from_dict(data: Any, *, source: str = "<scene>", relative_to: Path | None = None) -> Scene:
    """Validate a scene given as parsed JSON and build the frozen Scene.

    robot.model is a folder name of robots/ or a path to a user's robot folder, relative to
    `relative_to` (default the working directory); the Scene holds a user folder as an absolute path,
    so that the scene and the programs made from it name the same folder wherever they are written.
    """
    problem = schema_error(SCHEMA_PATH, data)
    if problem:
        raise SceneError(f"{source}: {problem}")
    _check_finite(data, source, "")
    where = source
    version = data["format"]
    if version == "sortcell.scene/1":
        for extra in ("feed", "camera"):
            if extra in data:
                raise SceneError(
                    f"{where}: {extra}: a sortcell.scene/1 file has no {extra} (use sortcell.scene/2)"
                )
    elif "feed" not in data and "cubes" not in data:
        raise SceneError(f"{where}: cubes: a scene needs cubes or a feed")

    several = "robots" in data
    if several and version == "sortcell.scene/1":
        raise SceneError(f"{where}: robots: a sortcell.scene/1 file has one robot (use sortcell.scene/2)")
    if several:
        for extra in ("robot", "bins"):
            if extra in data:
                raise SceneError(
                    f"{where}: {extra}: a scene with robots gives each its placement and bins, not {extra}"
                )
        entries = [(f"robots[{n}]", e, e["bins"], f"robots[{n}].bins") for n, e in enumerate(data["robots"])]
    else:
        entries = [("robot", data["robot"], data["bins"], "bins")]
    ids = [e.get("id", "r1") for _, e, _, _ in entries]
    for n, rid in enumerate(ids):
        if rid in ids[:n]:
            raise SceneError(f"{where}: robots[{n}].id: duplicate robot id {shown(rid)}")
    models: list[str] = []
    for field, rob, _, _ in entries:
        try:
            robot_dir = resolve_robot_dir(rob["model"], relative_to=relative_to)
        except RobotError as exc:
            raise SceneError(f"{where}: {field}.model: {exc}") from None
        models.append(rob["model"] if robot_dir == ROBOTS_DIR / rob["model"] else str(robot_dir))

    conv = data["conveyor"]
    direction = np.asarray(conv["direction"], float)
    norm = float(np.linalg.norm(direction))
    if norm < 1e-9:
        raise SceneError(f"{where}: conveyor.direction: must not be the zero vector")
    direction = direction / norm
    if abs(direction[2]) > 1e-6:
        raise SceneError(f"{where}: conveyor.direction: the belt must be horizontal (z component 0)")
    conveyor = Conveyor(
        start_xyz=np.asarray(conv["start_xyz"], float),
        direction=direction,
        length=float(conv["length"]),
        width=float(conv["width"]),
        speed=float(conv["speed"]),
    )
    travel = conveyor.length / conveyor.speed
    if travel > MAX_BELT_TRAVEL_S:
        raise SceneError(
            f"{where}: conveyor.speed: a cube rides the {conveyor.length:g} m belt for {travel:.0f} s at "
            f"{conveyor.speed:g} m/s, more than the {MAX_BELT_TRAVEL_S:.0f} s a cycle may last (length / speed)"
        )

    materials: dict[str, Material] = {}
    for name, m in data["materials"].items():
        rgb = color_rgb(m["color"])
        if rgb is None:
            raise SceneError(
                f"{where}: materials.{name}.color: unknown colour {shown(m['color'])} (use a name or #rrggbb)"
            )
        materials[name] = Material(name=name, value=float(m["value"]), color=m["color"], rgb=rgb)

    robots: list[RobotPlacement] = []
    every_bin: list[tuple[str, Bin]] = []  # (field, bin) of every robot: no two may overlap
    for (_, rob, bin_data, bins_field), rid, model in zip(entries, ids, models, strict=True):
        bins: list[Bin] = []
        for b, bd in enumerate(bin_data):
            if bd["material"] not in materials:
                raise SceneError(f"{where}: {bins_field}[{b}].material: unknown material {shown(bd['material'])}")
            if bd["material"] in {x.material for x in bins}:
                raise SceneError(f"{where}: {bins_field}[{b}].material: a second bin for {shown(bd['material'])}")
            bn = Bin(material=bd["material"], center_xyz=np.asarray(bd["center_xyz"], float),
                     size_xyz=np.asarray(bd["size_xyz"], float))  # fmt: skip
            _check_clear_of_belt(bn, conveyor, f"{where}: {bins_field}[{b}]")
            for earlier_field, earlier in every_bin:
                gap = (bn.size_xyz + earlier.size_xyz) / 2 - 1e-9
                if np.all(np.abs(bn.center_xyz - earlier.center_xyz) < gap):
                    raise SceneError(
                        f"{where}: {bins_field}[{b}].center_xyz: the {bn.material} bin overlaps the "
                        f"{earlier.material} bin ({earlier_field})"
                    )
            bins.append(bn)
            every_bin.append((f"{bins_field}[{b}]", bn))
        robots.append(
            RobotPlacement(
                id=rid,
                model=model,
                base_xyz=np.asarray(rob["base_xyz"], float),
                base_yaw=float(rob["base_yaw"]),
                bins=tuple(bins),
            )  # fmt: skip
        )
    # Every robot sorts every material the line carries (a policy, not the layout, splits the work).
    seen_bins = set.intersection(*({bn.material for bn in r.bins} for r in robots))
    carried = {cd["material"] for cd in data.get("cubes", [])}
    carried |= {m for m, share in data.get("feed", {}).get("mix", {}).items() if share > 0}
    for (_, _, _, bins_field), r in zip(entries, robots, strict=True):
        missing = sorted((carried & set(materials)) - {bn.material for bn in r.bins})
        if several and missing:
            raise SceneError(
                f"{where}: {bins_field}: robot {r.id} has no bin for {shown(missing[0])} "
                "(each robot of a line has a bin for every material it carries)"
            )

    cubes: list[Cube] = []
    seen_ids: set[str] = set()
    for i, cd in enumerate(data.get("cubes", [])):
        field = f"cubes[{i}]"
        if cd["id"] in seen_ids:
            raise SceneError(f"{where}: {field}.id: duplicate cube id {shown(cd['id'])}")
        seen_ids.add(cd["id"])
        if cd["material"] not in materials:
            raise SceneError(f"{where}: {field}.material: unknown material {shown(cd['material'])}")
        if cd["material"] not in seen_bins:
            raise SceneError(f"{where}: {field}.material: no bin for material {shown(cd['material'])}")
        cube = Cube(id=cd["id"], material=cd["material"], xyz=np.asarray(cd["xyz"], float), size=float(cd["size"]))
        if cube.size > conveyor.width:
            raise SceneError(
                f"{where}: {field}.size: cube {shown(cube.id)} ({cube.size:g} m) is wider than the belt "
                f"({conveyor.width:g} m)"
            )
        _check_on_belt(cube, conveyor, f"{where}: {field}.xyz", upstream=version == "sortcell.scene/2")
        cubes.append(cube)
    _check_no_overlap(cubes, conveyor, where)
    feed = _feed(data, materials, seen_bins, conveyor, where)
    for (_, _, _, bins_field), r in zip(entries, robots, strict=True):
        for b, bn in enumerate(r.bins):
            largest = max((c.size for c in cubes if c.material == bn.material), default=0.0)
            if feed is not None and feed.mix.get(bn.material, 0.0) > 0:
                largest = max(largest, feed.size_m[1])
            if np.any(bn.size_xyz[:2] < largest):
                raise SceneError(
                    f"{where}: {bins_field}[{b}].size_xyz: the {bn.material} bin's opening ({bn.size_xyz[0]:g} x "
                    f"{bn.size_xyz[1]:g} m) is narrower than its largest cube ({largest:g} m)"
                )
    camera = None
    if "camera" in data:
        camera = Camera(at_m=float(data["camera"]["at_m"]))
        if camera.at_m > conveyor.length:
            raise SceneError(
                f"{where}: camera.at_m: {camera.at_m:g} m is past the belt's end ({conveyor.length:g} m long)"
            )

    return Scene(
        name=data["name"],
        source=source,
        robots=tuple(robots),
        conveyor=conveyor,
        materials=materials,
        cubes=tuple(cubes),
        data=_with_models(data, models),
        format=version,
        feed=feed,
        camera=camera,
    )


def _with_models(data: dict[str, Any], models: list[str]) -> dict[str, Any]:
    """A copy of the scene's data naming each robot's model as resolved (a user's folder by absolute path)."""
    out = copy.deepcopy(data)
    for entry, model in zip(out["robots"] if "robots" in out else [out["robot"]], models, strict=True):
        entry["model"] = model
    return out


def _check_finite(node: Any, source: str, field: str) -> None:
    if isinstance(node, dict):
        for k, v in node.items():
            _check_finite(v, source, f"{field}.{k}" if field else k)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _check_finite(v, source, f"{field}[{i}]")
    elif isinstance(node, float) and not math.isfinite(node):
        raise SceneError(f"{source}: {field}: must be a finite number")


def _check_clear_of_belt(bn: Bin, conveyor: Conveyor, where: str) -> None:
    """A bin may not stand on or over the belt: its footprint, seen in the belt's frame, must miss it."""
    corners = bn.center_xyz + np.array([[sx, sy, 0.0] for sx in (-1, 1) for sy in (-1, 1)]) * bn.size_xyz / 2
    along, across = conveyor.along(corners), conveyor.across(corners)
    overlaps = along.max() > 0 and along.min() < conveyor.length
    overlaps &= across.max() > -conveyor.width / 2 and across.min() < conveyor.width / 2
    if overlaps and bn.center_xyz[2] + bn.size_xyz[2] / 2 > conveyor.top_z - 0.5:
        raise SceneError(f"{where}.center_xyz: the {bn.material} bin overlaps the belt")


def _check_no_overlap(cubes: list[Cube], conveyor: Conveyor, where: str) -> None:
    """No two cubes overlap (in the belt's frame, so also for cubes that arrive later): vectorised, since
    a line's run scene holds every cube it fed."""
    if len(cubes) < 2:
        return
    xyz = np.array([c.xyz for c in cubes])
    size = np.array([c.size for c in cubes])
    along, across = conveyor.along(xyz), conveyor.across(xyz)
    for i in range(1, len(cubes)):
        gap = (size[i] + size[:i]) / 2 - 1e-9
        hit = (np.abs(along[i] - along[:i]) < gap) & (np.abs(across[i] - across[:i]) < gap)
        if hit.any():
            j = int(np.argmax(hit))
            raise SceneError(
                f"{where}: cubes[{i}].xyz: cube {shown(cubes[i].id)} overlaps cube {shown(cubes[j].id)}"
            )


def _range(data: Any, where: str, lo: float, hi: float, what: str) -> tuple[float, float]:
    a, b = float(data[0]), float(data[1])
    if a > b:
        raise SceneError(f"{where}: [{a:g}, {b:g}]: the low end is above the high end")
    if a < lo or b > hi:
        raise SceneError(f"{where}: [{a:g}, {b:g}]: {what}")
    return a, b


def _feed(
    data: dict[str, Any], materials: dict[str, Material], binned: set[str], conveyor: Conveyor, where: str
) -> Feed | None:
    if "feed" not in data:
        return None
    fd = data["feed"]
    for name, share in fd["mix"].items():
        if name not in materials:
            raise SceneError(f"{where}: feed.mix.{name}: unknown material {shown(name)}")
        if name not in binned and share > 0:
            raise SceneError(f"{where}: feed.mix.{name}: no bin for material {shown(name)}")
    total = float(sum(fd["mix"].values()))
    if abs(total - 1.0) > MIX_TOL:
        raise SceneError(f"{where}: feed.mix: the shares sum to {total:.9g}, not 1")
    for name, rng_ in (("size_m", fd["size_m"]), ("lateral_m", fd["lateral_m"])):
        lo, hi = math.ceil(rng_[0] / FEED_QUANTUM - 1e-9), math.floor(rng_[1] / FEED_QUANTUM + 1e-9)
        if lo > hi:
            raise SceneError(f"{where}: feed.{name}: [{rng_[0]:g}, {rng_[1]:g}] holds no whole millimetre")
    size = _range(
        fd["size_m"],
        f"{where}: feed.size_m",
        0.005,
        conveyor.width,
        f"sizes must lie in [0.005, {conveyor.width:g}] m (the belt's width)",
    )
    half = conveyor.width / 2 - size[1] / 2 + ON_BELT_TOL
    lateral = _range(
        fd["lateral_m"], f"{where}: feed.lateral_m", -half, half,
        f"a cube of {size[1]:g} m must keep within {half:.4f} m of the belt's centre line",
    )  # fmt: skip
    rate = float(fd["rate_per_s"])
    # Cubes enter one after another with an along-belt gap of their mean size plus 1 mm (app.world.feed): a
    # rate above what the belt can carry so would only pile up arrivals that never enter.
    capacity = conveyor.speed / (size[0] + FEED_QUANTUM)
    if rate > capacity:
        raise SceneError(
            f"{where}: feed.rate_per_s: {rate:g} cubes/s cannot enter a {conveyor.speed:g} m/s belt one after "
            f"another (at most {capacity:.3g} cubes/s of {size[0]:g} m with 1 mm between them)"
        )
    return Feed(rate_per_s=rate, mix={k: float(v) for k, v in fd["mix"].items()}, lateral_m=lateral, size_m=size,
                seed=int(fd["seed"]))  # fmt: skip


def _check_on_belt(cube: Cube, conveyor: Conveyor, where: str, *, upstream: bool = False) -> None:
    """A cube rests on the belt at t = 0, or (scene/2, `upstream`) on its line upstream of the start."""
    along = float(conveyor.along(cube.xyz))
    across = float(conveyor.across(cube.xyz))
    if not ((-math.inf if upstream else -ON_BELT_TOL) <= along <= conveyor.length + ON_BELT_TOL):
        raise SceneError(
            f"{where}: cube {shown(cube.id)} is not on the belt ({along:.3f} m along a {conveyor.length:g} m belt)"
        )
    if abs(across) > conveyor.width / 2 - cube.size / 2 + ON_BELT_TOL:
        raise SceneError(
            f"{where}: cube {shown(cube.id)} hangs over the belt's edge ({across:+.3f} m from its centre line)"
        )
    dz = cube.xyz[2] - (conveyor.top_z + cube.size / 2)
    if abs(dz) > ON_BELT_TOL:
        raise SceneError(
            f"{where}: cube {shown(cube.id)} does not rest on the belt "
            f"(z must be {conveyor.top_z + cube.size / 2:.4f})"
        )


# ------------------------------------------------------------------------------------ random scenes
CUBE_SIZE = 0.025  # m, the paper's cubes
CUBE_SPACING = 0.035  # m of belt per cube in the paper's cell: the arm can sort about half of them
PAPER_CUBES = 9  # the paper's sets; their stretch of belt ends where the arm can already reach
MIN_GAP = 1.5  # centre-to-centre distance between cubes, in cube sizes
# The cell that suits each robot of robots/ (a scene of scenes/ made for it) and its belt per cube: the
# spacing lets the robot sort about half of nine cubes at that cell's belt speed.
ROBOT_CELLS: dict[str, tuple[str, float]] = {
    "arm4": ("paper.json", CUBE_SPACING),
    "scara4": ("scara.json", 0.04),
    "gantry4": ("gantry.json", 0.06),
}


def cell_for(robot: str | None) -> Path:
    """The scene file whose cell suits `robot`: its own for a robot of robots/, else the paper's."""
    if robot is not None and robot in ROBOT_CELLS:
        return SCENES_DIR / ROBOT_CELLS[robot][0]
    return DEFAULT_SCENE


def random_scene_dict(
    *,
    seed: int,
    n_cubes: int,
    robot: str | None = None,
    template: Scene | None = None,
    spacing: float | None = None,
) -> dict[str, Any]:
    """A paper-like scene: the cell of `template` (default: the cell that suits `robot`) with n random cubes.

    Cubes lie at random on a stretch of belt whose length grows with their number (`spacing` each,
    default the cell's own) and which ends where the nine-cube stretch ends; for more cubes the belt is
    lengthened upstream. In the paper's cell the arm sorts about half of them, whatever their number.
    `robot` replaces the template's robot (a user's folder keeps the paper's cell). Same seed, same scene.
    """
    if seed < 0:
        raise SceneError(f"--seed must be 0 or more, got {seed}")
    if n_cubes < 1:
        raise SceneError(f"--cubes must be at least 1, got {n_cubes}")
    if n_cubes > 200:
        raise SceneError(f"--cubes must be at most 200, got {n_cubes}")
    template = template if template is not None else load_scene(cell_for(robot))
    if spacing is None:
        spacing = ROBOT_CELLS.get(template.robot.model, ("", CUBE_SPACING))[1]
    if not spacing > 0:
        raise SceneError(f"spacing must be positive, got {spacing}")
    rng = np.random.default_rng(seed)
    conv = template.conveyor
    size = CUBE_SIZE
    half = conv.width / 2 - size / 2 - 0.002
    margin = 0.5 * size + 0.005
    stretch_end = margin + PAPER_CUBES * spacing  # along the template's belt
    stretch = n_cubes * spacing
    extra = max(0.0, stretch - (stretch_end - margin))  # belt added upstream
    start_xyz = conv.start_xyz - extra * conv.direction
    placed: list[tuple[float, float]] = []
    tries = 0
    while len(placed) < n_cubes:
        tries += 1
        if tries > 200_000:
            raise SceneError(f"--cubes {n_cubes}: cannot place that many cubes without overlap")
        a = rng.uniform(extra + stretch_end - stretch, extra + stretch_end)
        c = rng.uniform(-half, half)
        if all((a - a2) ** 2 + (c - c2) ** 2 >= (MIN_GAP * size) ** 2 for a2, c2 in placed):
            placed.append((a, c))
    placed.sort(key=lambda ac: -ac[0])  # c1 is the most downstream: it arrives first
    names = sorted(template.materials)
    data = copy.deepcopy(template.data)
    data["name"] = f"random-s{seed}-n{n_cubes}"
    data["description"] = f"Random paper-like scene: seed {seed}, {n_cubes} cubes, cell of {template.name}."
    if robot is not None:
        data["robot"]["model"] = robot
    data["conveyor"]["start_xyz"] = [round(float(x), 6) for x in start_xyz]
    data["conveyor"]["length"] = round(conv.length + extra, 6)
    data["cubes"] = []
    for k, (a, c) in enumerate(placed):
        p = start_xyz + a * conv.direction + c * conv.lateral
        p[2] = conv.top_z + size / 2
        data["cubes"].append(
            {
                "id": f"c{k + 1}",
                "material": str(names[int(rng.integers(len(names)))]),
                "xyz": [round(float(x), 5) for x in p],
                "size": size,
            }
        )
    scene = scene_from_dict(data, source=data["name"])  # a generated scene must itself be valid
    data["robot"]["model"] = scene.robot.model  # a user's robot folder as an absolute path
    return data
