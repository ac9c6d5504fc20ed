"""A line's layout from a few design numbers: robots (models), belt speed, feed rate and mix, camera.

Why it exists: the browser sets a line up from controls (issue 12), and a line is only worth running
when the line engine accepts it (every robot reaches the belt, no bodies overlap at rest, no arm passes
through another robot's bin). So this module turns those numbers into a sortcell.scene/2 dict that the
engine accepts, with no UI and no run: pure data in, pure data out (the base is never changed).

Placement rule: robot k keeps the base's placement k (and its bins) when the base has a k-th robot of
that model and every robot before it was kept too (or it still starts a gap after the one before).
Otherwise it stands as in its model's own cell (`app.world.scene.cell_for`): base and bins keep their offsets
from the belt's centre line, shifted along the belt so that its footprint starts `GAP_M` after the
previous robot's ends. A footprint is the stretch of belt (m along it) that the robot's base, its bins
and its arm sweep over (every link origin on the probe picks the engine itself uses,
`app.line.interlock.reach_stretch`), so footprints that do not overlap leave no bin of one robot where
another's arm goes, and no shared zone needs the interlock. The belt is lengthened so that the last
robot's footprint ends `END_MARGIN_M` before the belt's end.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from app.errors import SceneError
from app.io.strict_json import shown
from app.world.random_scene import cell_for
from app.world.robot import available_robots
from app.world.scene import Scene
from app.world.scene_file import SCENE_FORMAT, load_scene, scene_from_dict

MAX_ROBOTS = 4
# What a UI may offer (units: m/s, cubes/s); the camera's range is 0 to the belt's length (camera_range).
LAYOUT_RANGES: dict[str, tuple[float, float]] = {
    "robots": (1.0, float(MAX_ROBOTS)),
    "speed": (0.005, 1.0),
    "rate_per_s": (0.05, 10.0),
}
# m between one robot's footprint and the next's. Measured on line.json at 0.1 m/s over all nine pairs of
# models (run_line, greedy, 5 cubes): every pair passes from a gap of 0 on; at -0.05 m two gantries'
# frames overlap at rest. 0.05 m keeps bodies five times the collision clearance (app.world.collision, 10 mm)
# apart along the belt, and no two robots share a zone (the interlock never has to wait).
GAP_M = 0.05
END_MARGIN_M = 0.3  # m of belt left after the last robot's footprint
PROBE_BEFORE_M = 1.5  # m of probe belt upstream of a robot's base: its whole reach, for any model
PROBE_AFTER_M = 2.5  # m downstream (a gantry's frame reaches 1.2 m, tracking at 1 m/s adds some)


def camera_range(data: Mapping[str, Any]) -> tuple[float, float]:
    """m along the belt a camera may stand for a scene's data: from its start to its end."""
    return 0.0, float(data["conveyor"]["length"])


def line_layout(
    base: Mapping[str, Any],
    *,
    models: Sequence[str] | None = None,
    speed: float | None = None,
    rate_per_s: float | None = None,
    mix: Mapping[str, float] | None = None,
    camera_at_m: float | None = None,
) -> dict[str, Any]:
    """A new sortcell.scene/2 dict: the line of `base` (a scene's data) with the given design numbers.

    models: 1 to 4 names of robots/ (ids r1..rN, upstream to downstream); speed: m/s of the belt;
    rate_per_s: mean cubes fed per second; mix: material -> share (normalised to sum 1); camera_at_m:
    m along the belt. None keeps the base's. Raises SceneError naming the bad argument in one line.
    """
    if not isinstance(base, Mapping):
        raise SceneError(f"base: must be a scene's data (a mapping), got {shown(base)}")
    data: dict[str, Any] = copy.deepcopy(dict(base))
    base_scene = _load(data, "base")  # a broken base is the caller's problem, said as such
    changes: list[str] = []

    if speed is not None:
        data["conveyor"]["speed"] = _number("speed", speed, *LAYOUT_RANGES["speed"], "m/s")
        if data["conveyor"]["speed"] != base_scene.conveyor.speed:
            changes.append(f"belt {data['conveyor']['speed']:g} m/s")
    if (rate_per_s is not None or mix is not None) and "feed" not in data:
        which = "rate_per_s" if rate_per_s is not None else "mix"
        raise SceneError(f"{which}: the base scene has no feed to change")
    if rate_per_s is not None:
        data["feed"]["rate_per_s"] = _number("rate_per_s", rate_per_s, *LAYOUT_RANGES["rate_per_s"], "cubes/s")
        if base_scene.feed is None or data["feed"]["rate_per_s"] != base_scene.feed.rate_per_s:
            changes.append(f"{data['feed']['rate_per_s']:g} cubes/s")
    if mix is not None:
        data["feed"]["mix"] = _mix(mix, data["materials"])
        if base_scene.feed is None or data["feed"]["mix"] != base_scene.feed.mix:
            changes.append("mix " + ", ".join(f"{m} {s:.0%}" for m, s in data["feed"]["mix"].items()))
    if models is not None:
        wanted = _models(models)
        if wanted != [r.model for r in base_scene.robots]:
            if "feed" not in data:  # the footprints are measured on the feed's probe cubes
                raise SceneError(
                    "models: the base scene has no feed: robots are laid out along a line (a scene with a feed)"
                )
            _lay_out(data, wanted)
            changes.insert(0, f"{len(wanted)} robot{'s' * (len(wanted) > 1)}: {', '.join(wanted)}")
    if camera_at_m is not None:
        length = float(data["conveyor"]["length"])
        at = _number("camera_at_m", camera_at_m, 0.0, length, "m (the belt's length)")
        data["camera"] = {**data.get("camera", {}), "at_m": at}  # the camera moves; its errors stay its own
        if base_scene.camera is None or at != base_scene.camera.at_m:
            changes.append(f"camera at {at:g} m")
    if changes:
        data["name"] = f"{base_scene.name} ({'; '.join(changes)})"
        data["description"] = (
            f"{data.get('description', '')} Laid out from controls: {'; '.join(changes)}.".strip()
        )
    _load(data, "layout")  # the result must itself be a valid scene
    return data


# --------------------------------------------------------------------------------------------- arguments
def _number(name: str, value: Any, lo: float, hi: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SceneError(f"{name}: must be a finite number, got {shown(value)}")
    if not lo <= value <= hi:
        raise SceneError(f"{name}: must be from {lo:g} to {hi:g} {unit}, got {value:g}")
    return float(value)


def _models(models: Any) -> list[str]:
    if isinstance(models, str) or not isinstance(models, Sequence):
        raise SceneError(f"models: must be a list of robot names, got {shown(models)}")
    if not 1 <= len(models) <= MAX_ROBOTS:
        raise SceneError(f"models: a line has 1 to {MAX_ROBOTS} robots, got {len(models)}")
    known = available_robots()
    for n, m in enumerate(models):
        if m not in known:
            raise SceneError(f"models[{n}]: unknown robot {shown(m)} (known: {', '.join(known)})")
    return list(models)


def _mix(mix: Any, materials: Mapping[str, Any]) -> dict[str, float]:
    if not isinstance(mix, Mapping) or not mix:
        raise SceneError(f"mix: must map materials to shares, got {shown(mix)}")
    shares: dict[str, float] = {}
    for name, share in mix.items():
        if name not in materials:
            raise SceneError(f"mix: unknown material {shown(name)} (known: {', '.join(materials)})")
        if isinstance(share, bool) or not isinstance(share, int | float) or not math.isfinite(share):
            raise SceneError(f"mix.{name}: must be a finite number, got {shown(share)}")
        if share < 0:
            raise SceneError(f"mix.{name}: a share must be 0 or more, got {share:g}")
        shares[name] = float(share)
    total = sum(shares.values())
    if total <= 0:
        raise SceneError("mix: at least one share must be more than 0")
    shares = {k: v / total for k, v in shares.items()}
    last = max(shares, key=lambda k: shares[k])  # rounding to 1e-9 must still sum to 1 within MIX_TOL
    shares = {k: round(v, 9) for k, v in shares.items()}
    shares[last] = round(shares[last] + 1.0 - sum(shares.values()), 9)
    return shares


def _load(data: dict[str, Any], what: str) -> Scene:
    try:
        return scene_from_dict(data, source=what)
    except SceneError as exc:
        raise SceneError(" ".join(str(exc).split())) from None


# ----------------------------------------------------------------------------------------------- layout
def _belt_frame(conveyor: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(start (3,), along (3,) unit, across (3,) unit to the left) of a conveyor's data."""
    d = np.asarray(conveyor["direction"], float)
    d = d / np.linalg.norm(d)
    return np.asarray(conveyor["start_xyz"], float), d, np.cross([0.0, 0.0, 1.0], d)


def _in_belt(p_world: Sequence[float], conveyor: Mapping[str, Any]) -> tuple[float, float, float]:
    """(along, across, height above the belt top) m of a world point."""
    start, d, lat = _belt_frame(conveyor)
    p = np.asarray(p_world, float) - start
    return float(p @ d), float(p @ lat), float(p[2])


def _to_world(along: float, across: float, up: float, conveyor: Mapping[str, Any]) -> list[float]:
    start, d, lat = _belt_frame(conveyor)
    p = start + along * d + across * lat + np.array([0.0, 0.0, up])
    return [round(float(x), 6) for x in p]


def _entries(data: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Each robot of a scene's data as a robots[] entry (placement and bins)."""
    if "robots" in data:
        return [copy.deepcopy(e) for e in data["robots"]]
    return [copy.deepcopy(dict(data["robot"])) | {"bins": copy.deepcopy(data["bins"])}]


def _heading(conveyor: Mapping[str, Any]) -> float:
    d = np.asarray(conveyor["direction"], float)
    return math.atan2(float(d[1]), float(d[0]))


def _from_cell(model: str, conveyor: Mapping[str, Any]) -> tuple[dict[str, Any], float]:
    """A robot of `model` placed as in its own cell, in the frame of `conveyor`: (entry, its base's along)."""
    cell = load_scene(cell_for(model)).data
    entry = _entries(cell)[0]
    cell_conv = cell["conveyor"]

    def move(p: Sequence[float]) -> list[float]:
        return _to_world(*_in_belt(p, cell_conv), conveyor)

    out: dict[str, Any] = {"model": model, "base_xyz": move(entry["base_xyz"])}
    yaw = float(entry["base_yaw"]) + _heading(conveyor) - _heading(cell_conv)
    out["base_yaw"] = round(math.atan2(math.sin(yaw), math.cos(yaw)), 9)
    out["bins"] = [dict(b) | {"center_xyz": move(b["center_xyz"])} for b in entry["bins"]]
    return out, _in_belt(out["base_xyz"], conveyor)[0]


def _shifted(entry: Mapping[str, Any], by: float, conveyor: Mapping[str, Any]) -> dict[str, Any]:
    """`entry` moved `by` m along the belt."""
    _, d, _ = _belt_frame(conveyor)

    def move(p: Sequence[float]) -> list[float]:
        return [round(float(x), 6) for x in np.asarray(p, float) + by * d]

    out = copy.deepcopy(dict(entry))
    out["base_xyz"] = move(entry["base_xyz"])
    out["bins"] = [dict(b) | {"center_xyz": move(b["center_xyz"])} for b in entry["bins"]]
    return out


def footprint(entry: Mapping[str, Any], data: Mapping[str, Any]) -> tuple[float, float]:
    """[lo, hi] m along the belt of `data` that the robot `entry` covers: its base, its bins and the sweep
    of its arm over the engine's probe picks (on a belt long enough that neither end clips it): a line's, with
    a feed to probe with."""
    if data.get("feed") is None:
        raise SceneError("footprint: the scene has no feed to probe the robot's reach with")
    conveyor = data["conveyor"]
    base_along = _in_belt(entry["base_xyz"], conveyor)[0]
    rel = copy.deepcopy(dict(entry))
    rel.pop("id", None)
    # The footprint relative to the base does not change along the belt: compute it once per geometry.
    local = _shifted(rel, -base_along, conveyor)
    probe_conv = {k: conveyor[k] for k in ("start_xyz", "direction", "width", "speed")}
    key = json.dumps(
        {"robot": local, "conveyor": probe_conv, "materials": data["materials"], "feed": data.get("feed")},
        sort_keys=True,
    )
    lo, hi = _footprint_local(key)
    if math.isnan(lo):
        raise SceneError(
            f"models: the {entry['model']} reaches no part of the belt at {float(conveyor['speed']):g} m/s "
            "(a slower belt, or another robot)"
        )
    return base_along + lo, base_along + hi


@lru_cache(maxsize=256)
def _footprint_local(key: str) -> tuple[float, float]:
    """[lo, hi] m along the belt relative to the robot's base, for footprint's json key."""
    from app.line.engine import probe_cubes
    from app.line.interlock import reach_poses, reach_stretch
    from app.planning.problem import Problem, ProblemSettings

    spec = json.loads(key)
    conveyor = dict(spec["conveyor"])
    entry = spec["robot"]
    start, d, _ = _belt_frame(conveyor)
    conveyor["start_xyz"] = [float(x) for x in start - PROBE_BEFORE_M * d]
    conveyor["length"] = PROBE_BEFORE_M + PROBE_AFTER_M
    moved = entry  # its base stands at the real belt's start: PROBE_BEFORE_M along the probe belt
    probe: dict[str, Any] = {"format": SCENE_FORMAT, "name": "footprint", "robot": {k: moved[k] for k in
                             ("model", "base_xyz", "base_yaw")}, "bins": moved["bins"], "conveyor": conveyor,
                             "materials": spec["materials"]}  # fmt: skip
    probe["feed"] = dict(spec["feed"]) | {"rate_per_s": 0.05}  # line_layout lays out lines with a feed only
    scene = _load(probe, "footprint")
    pr = Problem(scene, settings=ProblemSettings(), cubes=probe_cubes(scene), drop_size=scene.max_cube_size)
    poses = reach_poses(pr)
    stretch = reach_stretch(pr, poses)
    if stretch is None:
        return math.nan, math.nan  # reaches no cube on the belt (footprint says which robot)
    body = _body_span(pr.robot.urdf_path, pr.robot.joint_names, moved, poses, conveyor)
    spans = [(0.0, 0.0), (stretch[0] - PROBE_BEFORE_M, stretch[1] - PROBE_BEFORE_M)]
    spans.append((body[0] - PROBE_BEFORE_M, body[1] - PROBE_BEFORE_M))
    for b in entry["bins"]:
        along = _in_belt(b["center_xyz"], spec["conveyor"])[0]
        half = 0.5 * float(np.hypot(b["size_xyz"][0], b["size_xyz"][1]))  # any yaw of the belt: the bin's circle
        spans.append((along - half, along + half))
    return min(s[0] for s in spans), max(s[1] for s in spans)


def _body_span(
    urdf_path: Any,
    joint_names: Sequence[str],
    entry: Mapping[str, Any],
    poses: np.ndarray,
    conveyor: Mapping[str, Any],
) -> tuple[float, float]:
    """[lo, hi] m along the belt that the robot's collision shapes cover at joint poses (M, 4): boxes and
    cylinders by their boxes' corners, spheres and meshes by their bounding spheres (a gantry's frame
    reaches past its links' origins)."""
    import coal

    from app.world.collision import Body

    body = Body(urdf_path, base_xyz=entry["base_xyz"], base_yaw=float(entry["base_yaw"]), joint_names=joint_names)
    start, d, _ = _belt_frame(conveyor)
    T = body.poses(poses)  # (M, S, 4, 4) world
    half = np.zeros((len(body.link_shapes), 3))
    ball = np.zeros(len(body.link_shapes))
    for n, shape in enumerate(body.link_shapes):
        g = shape.geometry
        if isinstance(g, coal.Box):
            half[n] = np.asarray(g.halfSide, float)
        elif isinstance(g, coal.Cylinder):
            half[n] = [g.radius, g.radius, g.halfLength]
        else:
            ball[n] = shape.radius
    centres = np.array([s.center_shape for s in body.link_shapes]).reshape(-1, 3)  # (S, 3) on each shape
    centre = T[..., :3, 3] + np.einsum("msij,sj->msi", T[..., :3, :3], centres)
    along = (centre - start) @ d  # (M, S)
    proj = np.abs(np.einsum("msji,j->msi", T[..., :3, :3], d))  # (M, S, 3): |R^T d|
    extent = np.einsum("msi,si->ms", proj, half) + ball[None]
    return float((along - extent).min()), float((along + extent).max())


def _lay_out(data: dict[str, Any], models: list[str]) -> None:
    """Place `models` along the belt of `data` (in place): kept placements, then cells a gap apart."""
    kept = _entries(data)
    conveyor = data["conveyor"]
    robots: list[dict[str, Any]] = []
    prev_hi: float | None = None
    all_kept = True
    for k, model in enumerate(models):
        entry: dict[str, Any] | None = None
        if k < len(kept) and kept[k]["model"] == model:
            entry = {"model": model, "base_xyz": kept[k]["base_xyz"], "base_yaw": kept[k]["base_yaw"],
                     "bins": kept[k]["bins"]}  # fmt: skip
            lo, hi = footprint(entry, data)
            if not (all_kept or prev_hi is None or lo >= prev_hi + GAP_M):
                entry = None
        if entry is None:
            all_kept = False
            entry, _ = _from_cell(model, conveyor)
            lo, hi = footprint(entry, data)
            if prev_hi is not None:  # the first robot keeps its cell's place from the belt start
                entry = _shifted(entry, prev_hi + GAP_M - lo, conveyor)
                lo, hi = footprint(entry, data)
        robots.append({"id": f"r{k + 1}"} | entry)
        prev_hi = hi
    assert prev_hi is not None
    conveyor["length"] = round(max(float(conveyor["length"]), prev_hi + END_MARGIN_M), 6)
    for key in ("robot", "bins"):
        data.pop(key, None)
    data["robots"] = robots
    data["format"] = SCENE_FORMAT
