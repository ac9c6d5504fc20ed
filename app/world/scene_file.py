"""Scene files (sortcell.scene/2, reading /1 as batches): reading and validating one into the Scene model.

Validation here needs no kinematics; whether bins and cubes are within reach (and the camera upstream of
some of it) is checked when the problem is built. Plain ranges (coordinates, sizes, speed, values, counts)
are stated once, in scene.schema.json; the limits that relate two fields (a cube no wider than the belt,
the belt's travel time, bins clear of the belt and of each other) are checked here. Together they keep
every sum and product the planner forms finite, and every file is refused before any work when it breaks
one.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import RobotError, SceneError
from app.io.strict_json import json_field, read_json, schema_error, shown
from app.paths import ROBOTS_DIR, SCHEMAS_DIR
from app.world.robot import resolve_robot_dir
from app.world.scene import (
    BURST,
    CAMERA_BLIND,
    FAULT_FIELDS,
    FEED_QUANTUM,
    ON_BELT_TOL,
    ROBOT_STOP,
    Bin,
    Camera,
    Conveyor,
    Cube,
    Detection,
    Fault,
    Feed,
    Grip,
    Material,
    RobotPlacement,
    Scene,
    Sorting,
    Track,
)

SCENE_FORMAT = "sortcell.scene/2"  # what this version writes; it reads /1 files as batches
SCENE_FORMATS = ("sortcell.scene/1", "sortcell.scene/2")
SCHEMA_PATH = SCHEMAS_DIR / "scene.schema.json"
MIX_TOL = 1e-6  # a feed's material shares must sum to 1 within this
SHARES_TOL = 1e-9  # percent: the share rule's percentages must sum to 100 within this
CONFUSION_TOL = 1e-9  # each row of the camera's confusion must sum to 1 within this
# The fields of the objects that say how the camera, the gripper and the sorting err and weigh (checked before
# the schema, as a fault's are: the schema's own words for a field it does not know are poor).
OBJECT_FIELDS: dict[tuple[str, ...], tuple[str, ...]] = {
    ("camera",): ("at_m", "detection"),
    ("camera", "detection"): ("latency_s", "position_sigma_m", "miss_rate", "confusion", "score_concentration"),
    ("grip",): ("success",),
    ("sorting",): ("missort_penalty", "purity_target", "picking"),
}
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
    The steps run in this order so that a file with several faults is always refused for the same one.
    """
    _check_fault_fields(data, source)
    _check_object_fields(data, source)
    problem = schema_error(SCHEMA_PATH, data)
    if problem:
        raise SceneError(f"{source}: {problem}")
    _check_finite(data, source, "")
    where = source
    version = _check_format(data, where)
    entries = _robot_entries(data, version, where)
    models = _robot_models(entries, where, relative_to)
    conveyor = _conveyor(data["conveyor"], where)
    materials = _materials(data["materials"], where)
    robots = _robots(entries, models, materials, conveyor, where)
    shares = _shares(data, robots, where)
    binned = _binned_materials(data, entries, robots, materials, where)
    cubes = _cubes(data, materials, binned, conveyor, version, where)
    feed = _feed(data, materials, binned, conveyor, where)
    _check_bin_openings(entries, robots, cubes, feed, where)
    camera = _camera(data, conveyor, materials, binned, where)
    faults = _faults(data, robots, feed, camera, where)
    grip = _grip(data, robots, materials, where)
    sorting = _sorting(data, materials, where)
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
        value_unit=data.get("value_unit", "points"),
        shares=shares,
        faults=faults,
        grip=grip,
        sorting=sorting,
    )


@dataclass(frozen=True)
class _Entry:
    """One robot's part of the file: its field, its placement's data, its bins' data and their field."""

    field: str  # "robot" or "robots[n]"
    data: dict[str, Any]
    bins: list[dict[str, Any]]
    bins_field: str  # "bins" or "robots[n].bins"
    id: str


def _check_format(data: dict[str, Any], where: str) -> str:
    """The file's format: a sortcell.scene/1 file has no feed, camera, faults, grip nor sorting; a /2 needs cubes
    or a feed."""
    version: str = data["format"]
    if version == "sortcell.scene/1":
        for extra in ("feed", "camera", "faults", "grip", "sorting"):
            if extra in data:
                raise SceneError(
                    f"{where}: {extra}: a sortcell.scene/1 file has no {extra} (use sortcell.scene/2)"
                )
    elif "feed" not in data and "cubes" not in data:
        raise SceneError(f"{where}: cubes: a scene needs cubes or a feed")
    return version


def _robot_entries(data: dict[str, Any], version: str, where: str) -> list[_Entry]:
    """The robots of the file: `robot` and `bins` of a single-robot scene, or each entry of `robots`."""
    several = "robots" in data
    if several and version == "sortcell.scene/1":
        raise SceneError(f"{where}: robots: a sortcell.scene/1 file has one robot (use sortcell.scene/2)")
    if several:
        for extra in ("robot", "bins"):
            if extra in data:
                raise SceneError(
                    f"{where}: {extra}: a scene with robots gives each its placement and bins, not {extra}"
                )
        entries = [
            _Entry(
                field=f"robots[{n}]", data=e, bins=e["bins"], bins_field=f"robots[{n}].bins", id=e.get("id", "r1")
            )
            for n, e in enumerate(data["robots"])
        ]
    else:
        rob = data["robot"]
        entries = [_Entry(field="robot", data=rob, bins=data["bins"], bins_field="bins", id=rob.get("id", "r1"))]
    ids = [e.id for e in entries]
    for n, rid in enumerate(ids):
        if rid in ids[:n]:
            raise SceneError(f"{where}: robots[{n}].id: duplicate robot id {shown(rid)}")
    return entries


def _robot_models(entries: list[_Entry], where: str, relative_to: Path | None) -> list[str]:
    """Each robot's model as the Scene holds it: a folder name of robots/, or a user's folder by absolute path."""
    models: list[str] = []
    for e in entries:
        try:
            robot_dir = resolve_robot_dir(e.data["model"], relative_to=relative_to)
        except RobotError as exc:
            raise SceneError(f"{where}: {e.field}.model: {exc}") from None
        models.append(e.data["model"] if robot_dir == ROBOTS_DIR / e.data["model"] else str(robot_dir))
    return models


def _conveyor(conv: dict[str, Any], where: str) -> Conveyor:
    """The belt: horizontal, its direction a unit vector, and no cube on it for more than MAX_BELT_TRAVEL_S."""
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
    return conveyor


def _materials(data: dict[str, Any], where: str) -> dict[str, Material]:
    materials: dict[str, Material] = {}
    for name, m in data.items():
        rgb = color_rgb(m["color"])
        if rgb is None:
            raise SceneError(
                f"{where}: materials.{name}.color: unknown colour {shown(m['color'])} (use a name or #rrggbb)"
            )
        materials[name] = Material(name=name, value=float(m["value"]), color=m["color"], rgb=rgb)
    return materials


def _robots(
    entries: list[_Entry], models: list[str], materials: dict[str, Material], conveyor: Conveyor, where: str
) -> list[RobotPlacement]:
    """Each robot's placement and bins: one bin per known material, clear of the belt and of every other bin."""
    robots: list[RobotPlacement] = []
    every_bin: list[tuple[str, Bin]] = []  # (field, bin) of every robot: no two may overlap
    for e, model in zip(entries, models, strict=True):
        bins_field = e.bins_field
        bins: list[Bin] = []
        for b, bd in enumerate(e.bins):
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
                id=e.id,
                model=model,
                base_xyz=np.asarray(e.data["base_xyz"], float),
                base_yaw=float(e.data["base_yaw"]),
                bins=tuple(bins),
                track=_track(e, conveyor, where),
            )  # fmt: skip
        )
    return robots


def _track(e: _Entry, conveyor: Conveyor, where: str) -> Track | None:
    """A robot's tracking window: it opens before it closes, and opens on the belt."""
    track = e.data.get("track")
    if track is None:
        return None
    enter, exit_ = float(track["enter_m"]), float(track["exit_m"])
    if exit_ <= enter:
        raise SceneError(
            f"{where}: {e.field}.track.exit_m: {exit_:g} m is not downstream of enter_m ({enter:g} m): "
            "a window closes after it opens"
        )
    if enter >= conveyor.length:
        raise SceneError(
            f"{where}: {e.field}.track.enter_m: {enter:g} m is past the belt's end ({conveyor.length:g} m)"
        )
    return Track(enter_m=enter, exit_m=exit_)


def _shares(data: dict[str, Any], robots: list[RobotPlacement], where: str) -> dict[str, float] | None:
    """The share rule's percentages: one per robot of the scene, by id, summing to 100."""
    shares = data.get("shares")
    if shares is None:
        return None
    ids = [r.id for r in robots]
    for rid in shares:
        if rid not in ids:
            raise SceneError(
                f"{where}: shares.{rid}: no robot {shown(rid)} in the scene (robots: {', '.join(ids)})"
            )
    missing = [rid for rid in ids if rid not in shares]
    if missing:
        raise SceneError(f"{where}: shares: no share for robot {shown(missing[0])} (give every robot its percent)")
    total = float(sum(shares.values()))
    if abs(total - 100.0) > SHARES_TOL:
        raise SceneError(f"{where}: shares: the percentages sum to {total:g}, not 100")
    return {rid: float(shares[rid]) for rid in ids}


def _binned_materials(
    data: dict[str, Any],
    entries: list[_Entry],
    robots: list[RobotPlacement],
    materials: dict[str, Material],
    where: str,
) -> set[str]:
    """The materials every robot has a bin for; each robot of a line must have one for every material carried."""
    # Every robot sorts every material the line carries (a policy, not the layout, splits the work).
    binned = set.intersection(*({bn.material for bn in r.bins} for r in robots))
    carried = {cd["material"] for cd in data.get("cubes", [])}
    carried |= {m for m, share in data.get("feed", {}).get("mix", {}).items() if share > 0}
    for e, r in zip(entries, robots, strict=True):
        missing = sorted((carried & set(materials)) - {bn.material for bn in r.bins})
        if "robots" in data and missing:
            raise SceneError(
                f"{where}: {e.bins_field}: robot {r.id} has no bin for {shown(missing[0])} "
                "(each robot of a line has a bin for every material it carries)"
            )
    return binned


def _cubes(
    data: dict[str, Any],
    materials: dict[str, Material],
    binned: set[str],
    conveyor: Conveyor,
    version: str,
    where: str,
) -> list[Cube]:
    """The cubes at t = 0: unique ids, known and binned materials, on the belt (scene/2: or upstream of it)."""
    cubes: list[Cube] = []
    seen_ids: set[str] = set()
    for i, cd in enumerate(data.get("cubes", [])):
        field = f"cubes[{i}]"
        if cd["id"] in seen_ids:
            raise SceneError(f"{where}: {field}.id: duplicate cube id {shown(cd['id'])}")
        seen_ids.add(cd["id"])
        if cd["material"] not in materials:
            raise SceneError(f"{where}: {field}.material: unknown material {shown(cd['material'])}")
        if cd["material"] not in binned:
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
    return cubes


def _check_bin_openings(
    entries: list[_Entry], robots: list[RobotPlacement], cubes: list[Cube], feed: Feed | None, where: str
) -> None:
    """Every bin's opening takes the largest cube of its material, of the scene or of its feed."""
    for e, r in zip(entries, robots, strict=True):
        bins_field = e.bins_field
        for b, bn in enumerate(r.bins):
            largest = max((c.size for c in cubes if c.material == bn.material), default=0.0)
            if feed is not None and feed.mix.get(bn.material, 0.0) > 0:
                largest = max(largest, feed.size_m[1])
            if np.any(bn.size_xyz[:2] < largest):
                raise SceneError(
                    f"{where}: {bins_field}[{b}].size_xyz: the {bn.material} bin's opening ({bn.size_xyz[0]:g} x "
                    f"{bn.size_xyz[1]:g} m) is narrower than its largest cube ({largest:g} m)"
                )


def _camera(
    data: dict[str, Any], conveyor: Conveyor, materials: dict[str, Material], binned: set[str], where: str
) -> Camera | None:
    if "camera" not in data:
        return None
    at_m = float(data["camera"]["at_m"])
    if at_m > conveyor.length:
        raise SceneError(f"{where}: camera.at_m: {at_m:g} m is past the belt's end ({conveyor.length:g} m long)")
    return Camera(at_m=at_m, detection=_detection(data["camera"].get("detection", {}), materials, binned, where))


def _detection(dd: dict[str, Any], materials: dict[str, Material], binned: set[str], where: str) -> Detection:
    """The camera's errors (the schema has checked the ranges); without a confusion every label is right."""
    confusion = dd.get("confusion")
    return Detection(
        latency_s=float(dd.get("latency_s", 0.0)),
        position_sigma_m=float(dd.get("position_sigma_m", 0.0)),
        miss_rate=float(dd.get("miss_rate", 0.0)),
        confusion=None if confusion is None else _confusion(confusion, materials, binned, where),
        score_concentration=float(dd.get("score_concentration", 4.0)),
    )


def _confusion(
    rows: dict[str, dict[str, float]], materials: dict[str, Material], binned: set[str], where: str
) -> dict[str, dict[str, float]]:
    """Every material's full row, in the scene's order of materials: a row's own entry, if the file leaves it
    out, is what the others leave (so a sweep can vary one wrong label's rate alone); any other entry left
    out is 0; a row left out is the identity (always seen right). Each row of the file names known
    materials, sends a carried cube only to a material with a bin (it would have none to land in), and sums
    to 1 within CONFUSION_TOL (its own entry, when left out, at least 0)."""
    base = ("camera", "detection", "confusion")
    for true, row in rows.items():
        if true not in materials:
            raise SceneError(f"{where}: {json_field((*base, true))}: unknown material {shown(true)}")
        for seen, p in row.items():
            if seen not in materials:
                raise SceneError(f"{where}: {json_field((*base, true, seen))}: unknown material {shown(seen)}")
            if p > 0 and seen not in binned and true in binned:  # (a material without a bin is never carried)
                raise SceneError(f"{where}: {json_field((*base, true, seen))}: no bin for material {shown(seen)}")
        total = math.fsum(row.values())
        if true not in row and total <= 1.0 + CONFUSION_TOL:
            continue  # its own entry is the rest
        if abs(total - 1.0) > CONFUSION_TOL:
            raise SceneError(f"{where}: {json_field((*base, true))}: sums to {total:.12g}, not 1")
    full: dict[str, dict[str, float]] = {}
    for true in materials:
        row = dict(rows.get(true, {true: 1.0}))
        row.setdefault(true, max(0.0, 1.0 - math.fsum(row.values())))
        full[true] = {seen: float(row.get(seen, 0.0)) for seen in materials}
    return full


def _grip(
    data: dict[str, Any], robots: list[RobotPlacement], materials: dict[str, Material], where: str
) -> Grip | None:
    """grip.success for every robot and material: one probability for all, or per robot (one for all its
    materials, or per material); a robot or material the file leaves out succeeds always (1)."""
    if "grip" not in data:
        return None
    given = data["grip"]["success"]
    ids = [r.id for r in robots]
    if not isinstance(given, dict):
        given = dict.fromkeys(ids, given)
    for rid, per in given.items():
        if rid not in ids:
            raise SceneError(
                f"{where}: {json_field(('grip', 'success', rid))}: no robot {shown(rid)} in the scene "
                f"(robots: {', '.join(ids)})"
            )
        for m in per if isinstance(per, dict) else ():
            if m not in materials:
                raise SceneError(
                    f"{where}: {json_field(('grip', 'success', rid, m))}: unknown material {shown(m)}"
                )
    success: dict[str, dict[str, float]] = {}
    for rid in ids:
        per = given.get(rid, 1.0)
        success[rid] = {m: float(per.get(m, 1.0) if isinstance(per, dict) else per) for m in materials}
    return Grip(success=success)


def _sorting(data: dict[str, Any], materials: dict[str, Material], where: str) -> Sorting | None:
    """The sorting's penalties for every material (one for all, or per material; default the material's value),
    its purity targets (only those set) and its picking mode (default expected)."""
    if "sorting" not in data:
        return None
    sd = data["sorting"]
    for key in ("missort_penalty", "purity_target"):
        for m in sd.get(key) if isinstance(sd.get(key), dict) else ():
            if m not in materials:
                raise SceneError(f"{where}: {json_field(('sorting', key, m))}: unknown material {shown(m)}")
    penalty = sd.get("missort_penalty", {})
    if not isinstance(penalty, dict):
        penalty = dict.fromkeys(materials, penalty)
    missort_penalty = {m: float(penalty.get(m, mat.value)) for m, mat in materials.items()}
    purity = {m: float(x) for m, x in sd.get("purity_target", {}).items()}
    return Sorting(missort_penalty=missort_penalty, purity_target=purity, picking=sd.get("picking", "expected"))


def _check_fault_fields(data: Any, where: str) -> None:
    """A fault of a known type holds only that type's fields (read before the schema, whose own words for an
    unknown field are poor); everything else about the faults is the schema's."""
    faults = data.get("faults") if isinstance(data, dict) else None
    for n, entry in enumerate(faults if isinstance(faults, list) else []):
        kind = entry.get("type") if isinstance(entry, dict) else None
        if not isinstance(kind, str) or kind not in FAULT_FIELDS:
            continue
        for key in entry:
            if key != "type" and key not in FAULT_FIELDS[kind]:
                raise SceneError(
                    f"{where}: {json_field(('faults', n, key))}: not a field of a {kind} fault "
                    f"(its fields: type, {', '.join(FAULT_FIELDS[kind])})"
                )


def _check_object_fields(data: Any, where: str) -> None:
    """camera, camera.detection, grip and sorting hold only their own fields (before the schema, as a fault's)."""
    for path, fields in OBJECT_FIELDS.items():
        node = data
        for key in path:
            node = node.get(key) if isinstance(node, dict) else None
        for key in node if isinstance(node, dict) else ():
            if key not in fields:
                raise SceneError(
                    f"{where}: {json_field((*path, key))}: not a field of {'.'.join(path)} "
                    f"(its fields: {', '.join(fields)})"
                )


def _faults(
    data: dict[str, Any], robots: list[RobotPlacement], feed: Feed | None, camera: Camera | None, where: str
) -> tuple[Fault, ...]:
    """The run's faults, in the file's order: a span ends after it starts, a stopped robot is one of the scene,
    a blind camera is one the scene has, a burst draws from the scene's feed."""
    out: list[Fault] = []
    ids = [r.id for r in robots]
    for n, fd in enumerate(data.get("faults", [])):
        field, kind = f"faults[{n}]", fd["type"]
        if "from_s" in fd and not fd["to_s"] > fd["from_s"]:
            raise SceneError(f"{where}: {field}.to_s: {fd['to_s']:g} s is not after from_s ({fd['from_s']:g} s)")
        if kind == ROBOT_STOP and fd["robot"] not in ids:
            raise SceneError(
                f"{where}: {field}.robot: no robot {shown(fd['robot'])} in the scene (robots: {', '.join(ids)})"
            )
        if kind == CAMERA_BLIND and camera is None:
            raise SceneError(
                f"{where}: {field}: a camera-blind fault needs a camera, and the scene has none "
                "(its cubes are known when they enter the belt)"
            )
        if kind == BURST and feed is None:
            raise SceneError(f"{where}: {field}: a burst brings cubes of the feed, and the scene has no feed")
        out.append(
            Fault(
                kind=kind,
                robot=fd.get("robot"),
                from_s=float(fd["from_s"]) if "from_s" in fd else None,
                to_s=float(fd["to_s"]) if "to_s" in fd else None,
                at_s=float(fd["at_s"]) if "at_s" in fd else None,
                count=int(fd["count"]) if "count" in fd else None,
            )
        )
    return tuple(out)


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
        if rng_[0] > rng_[1]:  # said as such, not as a range without a whole millimetre
            ends = f"[{rng_[0]:g}, {rng_[1]:g}]"
            raise SceneError(f"{where}: feed.{name}: {ends}: the low end is above the high end")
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
