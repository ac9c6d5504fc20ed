"""The verifier's own distance check between robots: coal on each URDF's shapes, posed by the verifier's FK.

`sortcell line -o` refuses a cell whose robots come too close by app.world.collision; verify checks
again with this module, which shares no code with that one, so a bug there cannot pass through the
same code twice. Each link's shapes are its <collision> elements, or its <visual> ones when it has
none (our URDFs carry visuals only): boxes, cylinders, spheres and meshes (trimesh reads them), each
a coal geometry. Every link is posed by app.verify.replay's joint motion, walked down the URDF's
tree from the robot's base at the cell's placement; a cube a robot carries rides on its tool as one
more shape. Only the closest approach below a threshold (the clearance) is wanted: each shape's
bounding sphere bounds every pair's distance from below, so coal is asked only about the pairs and
samples whose bound is below it, nearest bound first, until no bound is below the closest distance
found. Distances are signed, as coal gives them: negative where two shapes overlap. Between samples the
joints are taken to move linearly from one sample to the next: a bound on how far each shape can move
over an interval shows each shape pair clear there, or the interval is halved until it does (below).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import yourdfpy

from app.errors import SortCellError
from app.io.reading import check_regular_file
from app.verify.replay import JOINT_TYPES, child_poses
from app.verify.scene import base_pose

BOUND_BLOCK = 2048  # samples whose shape-pair bounds are computed at a time: bounded memory
COAL_BATCH = 512  # candidate pairs whose relative poses are computed at a time


class DistanceError(SortCellError):
    """A robot's URDF cannot be turned into shapes to measure (names the file and the link or joint)."""


@dataclass(frozen=True, kw_only=True)
class Shape:
    """One shape of a link: coal geometry at `T_link_shape` (4, 4) in the link's frame; its bounding sphere."""

    name: str  # "<link>:<kind><k>", k counting the link's elements from 0
    link: str
    geometry: Any  # a coal.CollisionGeometry
    T_link_shape: np.ndarray  # (4, 4)
    centre: np.ndarray  # (3,) m: bounding sphere centre in the shape's frame
    radius: float  # m


def _mesh(filename: str, scale: Any, folder: Path, source: str) -> tuple[Any, np.ndarray, float]:
    """A coal BVH of a mesh file (relative to the URDF's folder) and its bounding sphere (centre, radius)."""
    import trimesh  # only a robot with meshes needs it

    name = filename.removeprefix("file://")
    if "://" in name:
        raise DistanceError(f"{source}: mesh {filename!r}: use a path relative to the URDF, not a URI")
    path = Path(name) if Path(name).is_absolute() else folder / name
    check_regular_file(path, DistanceError)
    try:
        mesh: Any = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises many kinds; all mean "unusable mesh"
        raise DistanceError(f"{source}: mesh {filename!r}: cannot load {path}: {exc}") from None
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    if scale is not None:
        vertices = vertices * np.broadcast_to(np.asarray(scale, dtype=np.float64), (3,))
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if not len(vertices) or not len(faces):
        raise DistanceError(f"{source}: mesh {filename!r}: has no triangles")
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(np.ascontiguousarray(vertices))
    bvh.addTriangles(np.ascontiguousarray(faces))
    bvh.endModel()
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centre = (lo + hi) / 2
    return bvh, centre, float(np.linalg.norm(vertices - centre, axis=1).max())


def link_shapes(urdf: yourdfpy.URDF, folder: Path, source: str) -> list[Shape]:
    """Every link's shapes, links in the URDF's order, then each link's elements in its order."""
    shapes = []
    for link in urdf.robot.links:
        for k, element in enumerate(link.collisions or link.visuals):
            g, centre = element.geometry, np.zeros(3)
            if g.box is not None:
                edges = np.asarray(g.box.size, dtype=float)
                kind, geometry, radius = "box", coal.Box(*edges), float(np.linalg.norm(edges)) / 2
            elif g.cylinder is not None:
                r, length = float(g.cylinder.radius), float(g.cylinder.length)
                kind, geometry, radius = "cylinder", coal.Cylinder(r, length), math.hypot(r, length / 2)
            elif g.sphere is not None:
                r = float(g.sphere.radius)
                kind, geometry, radius = "sphere", coal.Sphere(r), r
            elif g.mesh is not None:
                kind = "mesh"
                geometry, centre, radius = _mesh(g.mesh.filename, g.mesh.scale, folder, source)
            else:
                kinds = "a box, cylinder, sphere or mesh"
                raise DistanceError(f"{source}: link {link.name}: geometry {k} is not {kinds}")
            shapes.append(
                Shape(
                    name=f"{link.name}:{kind}{k}",
                    link=link.name,
                    geometry=geometry,
                    T_link_shape=element.origin if element.origin is not None else np.eye(4),
                    centre=centre,
                    radius=radius,
                )
            )
    return shapes


class RobotBody:
    """A robot's shapes at its base placement, posed for joint samples q (M, n) by the verifier's FK.

    `joint_names` orders the columns of q; every joint the URDF moves must be among them.
    """

    def __init__(
        self,
        urdf_path: str | Path,
        *,
        base_xyz: Sequence[float],
        base_yaw: float,
        joint_names: Sequence[str],
        name: str,
    ) -> None:
        path = Path(urdf_path)
        source = str(path)
        check_regular_file(path, DistanceError)  # a FIFO would hang the parser
        try:
            urdf = yourdfpy.URDF.load(source, load_meshes=False, build_scene_graph=False)
        except Exception as exc:  # yourdfpy raises many kinds; all mean "unusable URDF"
            raise DistanceError(f"{source}: cannot load the URDF: {exc}") from None
        self.name = name
        self.joint_names = list(joint_names)
        self.T_world_base = base_pose(base_xyz, base_yaw)
        joints = urdf.robot.joints
        for j in joints:
            if j.type not in JOINT_TYPES or j.mimic is not None:
                raise DistanceError(f"{source}: joint {j.name} ({j.type}) is not supported")
            if j.type != "fixed" and j.name not in self.joint_names:
                raise DistanceError(f"{source}: joint_names: joint {j.name} is missing")
        children = {j.child for j in joints}
        roots = [link.name for link in urdf.robot.links if link.name not in children]
        if len(roots) != 1:
            raise DistanceError(f"{source}: the URDF has {len(roots)} root links, not one")
        self.root = roots[0]
        # the joints outward from the root, breadth first: every parent link is posed before its child
        self.joints: list[Any] = []
        frontier = [self.root]
        while frontier:
            below = [j for link in frontier for j in joints if j.parent == link]
            self.joints += below
            frontier = [j.child for j in below]
        self.shapes = link_shapes(urdf, path.parent, source)

    def link_poses(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World pose (M, 4, 4) of every link for joint samples q (M, n)."""
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != len(self.joint_names):
            raise DistanceError(f"{self.name}: q: shape {q.shape}, expected (M, {len(self.joint_names)})")
        poses = {self.root: np.broadcast_to(self.T_world_base, (len(q), 4, 4)).copy()}
        for j in self.joints:
            value = q[:, self.joint_names.index(j.name)] if j.type != "fixed" else None
            poses[j.child] = child_poses(poses[j.parent], j, value)
        return poses


@dataclass(frozen=True, kw_only=True)
class Carried:
    """What a robot's tool holds: at sample m cube[m] ("" for none) of edge[m] m at T_frame_cube[m] in `frame`."""

    frame: str  # the link the cube hangs from (the tool frame)
    cube: tuple[str, ...]  # (M,)
    edge: np.ndarray  # (M,) m, 0 where nothing is held
    T_frame_cube: np.ndarray  # (M, 4, 4)


@dataclass(frozen=True)
class Approach:
    """Where two robots come closest: signed distance (m), the sample, and the two shapes' names.

    `sample` is fractional where the approach lies between two samples (its time is sample * dt). With
    `unproven_until` set, nothing was found closer than the threshold but the stretch from `sample` to
    it could not be shown clear either (`_between_samples`): `distance` is then the lowest bound there.
    """

    distance: float
    sample: float
    shape_a: str
    shape_b: str
    unproven_until: float | None = None


@dataclass(frozen=True, kw_only=True)
class _Placed:
    """A robot's shapes at M samples, each fixed on a pose track (M, 4, 4), with bounding spheres and presence.

    A shape slot may take one of several geometries, sample by sample: the cube the tool holds is one
    slot, whichever cube it is (so a robot that sorts many cubes still has few slots to pair up).
    """

    names: list[list[str]]  # per slot, the name of each of its geometries
    geometries: list[list[Any]]  # per slot, its coal geometries
    which: list[np.ndarray | None]  # per slot, (M,) the geometry at each sample; None: always the first
    tracks: list[np.ndarray]  # per slot, the (M, 4, 4) world poses of the frame it is fixed in
    T_track_shape: list[np.ndarray]  # per slot (4, 4)
    centres: np.ndarray  # (M, S, 3) m: bounding sphere centres in the world
    radii: np.ndarray  # (M, S) m
    present: np.ndarray  # (M, S) bool: the carried cube only while one is held

    def poses(self, s: int, m: np.ndarray) -> np.ndarray:
        """(K, 4, 4) world poses of slot s at samples m (K,)."""
        return self.tracks[s][m] @ self.T_track_shape[s]

    def variant(self, s: int, m: int) -> int:
        """Which of slot s's geometries it has at sample m."""
        which = self.which[s]
        return 0 if which is None else int(which[m])


def placed_shapes(body: RobotBody, q: np.ndarray, carried: Carried | None) -> _Placed:
    """The body's shapes at joint samples q (M, n), and one slot for the cube it carries, present while held."""
    M = len(q)
    links = body.link_poses(q)
    names = [[s.name] for s in body.shapes]
    geometries = [[s.geometry] for s in body.shapes]
    which: list[np.ndarray | None] = [None for _ in body.shapes]
    tracks = [links[s.link] for s in body.shapes]
    T_track_shape = [s.T_link_shape for s in body.shapes]
    centres_local = [s.T_link_shape[:3, :3] @ s.centre + s.T_link_shape[:3, 3] for s in body.shapes]
    radii = [np.full(M, s.radius) for s in body.shapes]
    present = [np.ones(M, dtype=bool) for _ in body.shapes]
    if carried is not None:
        if carried.frame not in links:
            raise DistanceError(f"{body.name}: payload frame {carried.frame!r} is not a link")
        edge = np.asarray(carried.edge, dtype=float)
        held = sorted({(carried.cube[m], float(edge[m])) for m in np.flatnonzero(edge > 0).tolist()})
        index = {key: k for k, key in enumerate(held)}
        names.append([f"carried cube {cid} ({e * 1e3:.0f} mm)" for cid, e in held])
        geometries.append([coal.Box(e, e, e) for _, e in held])
        which.append(np.array([index.get((carried.cube[m], float(edge[m])), 0) for m in range(M)], dtype=int))
        tracks.append(links[carried.frame] @ carried.T_frame_cube)
        T_track_shape.append(np.eye(4))
        centres_local.append(np.zeros(3))
        radii.append(edge * math.sqrt(3) / 2)
        present.append(edge > 0)
    S = len(names)
    centres = np.empty((M, S, 3))
    for s in range(S):
        centres[:, s] = tracks[s][:, :3, :3] @ centres_local[s] + tracks[s][:, :3, 3]
    return _Placed(
        names=names,
        geometries=geometries,
        which=which,
        tracks=tracks,
        T_track_shape=T_track_shape,
        centres=centres,
        radii=np.stack(radii, axis=1) if S else np.zeros((M, 0)),
        present=np.stack(present, axis=1) if S else np.zeros((M, 0), dtype=bool),
    )


def _candidates(a: _Placed, b: _Placed, below: float) -> tuple[np.ndarray, ...]:
    """(sample, slot of a, slot of b, bound) of every pair whose sphere bound is below `below`, nearest first.

    Ties are ordered by sample, then by slot pair: the first of equally near pairs is the one named.
    """
    M, B = len(a.centres), b.radii.shape[1]
    found: list[tuple[np.ndarray, ...]] = []
    for m0 in range(0, M, BOUND_BLOCK):
        rows = slice(m0, min(m0 + BOUND_BLOCK, M))
        gap = a.centres[rows, :, None, :] - b.centres[rows, None, :, :]  # (m, A, B, 3)
        bound = np.sqrt(np.einsum("mabk,mabk->mab", gap, gap)) - (a.radii[rows, :, None] + b.radii[rows, None, :])
        near = (bound < below) & a.present[rows, :, None] & b.present[rows, None, :]
        m, i, j = np.nonzero(near)
        found.append((m + m0, i, j, bound[m, i, j]))
    if not found:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0)
    m, i, j, bound = (np.concatenate(x) for x in zip(*found, strict=True))
    order = np.lexsort((i * B + j, m, bound))
    return m[order], i[order], j[order], bound[order]


def _closest_at_samples(pa: _Placed, pb: _Placed, below: float) -> Approach | None:
    """Where two placed robots come closest at their samples, if closer than `below` m; the first of equals."""
    m_all, i_all, j_all, bound_all = _candidates(pa, pb, below)
    best: tuple[float, int, float, int] | None = None  # (distance, sample, bound, slot pair): the smallest
    best_names = ("", "")
    computers: dict[tuple[int, int, int, int], Any] = {}
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    identity, relative = coal.Transform3s(), coal.Transform3s()
    B = pb.radii.shape[1]
    for k0 in range(0, len(m_all), COAL_BATCH):
        if best is not None and bound_all[k0] > best[0]:
            break  # no pair left can come nearer than the nearest found
        m, i, j = m_all[k0 : k0 + COAL_BATCH], i_all[k0 : k0 + COAL_BATCH], j_all[k0 : k0 + COAL_BATCH]
        T_a = np.empty((len(m), 4, 4))
        T_b = np.empty((len(m), 4, 4))
        for s in np.unique(i).tolist():
            T_a[i == s] = pa.poses(s, m[i == s])
        for s in np.unique(j).tolist():
            T_b[j == s] = pb.poses(s, m[j == s])
        # shape b in shape a's frame: coal measures the pair at one relative pose
        T_ab = np.linalg.inv(T_a) @ T_b
        R, p = np.ascontiguousarray(T_ab[:, :3, :3]), np.ascontiguousarray(T_ab[:, :3, 3])
        for k, (mk, ik, jk) in enumerate(zip(m.tolist(), i.tolist(), j.tolist(), strict=True)):
            bound = float(bound_all[k0 + k])
            if best is not None and bound > best[0]:
                break
            va, vb = pa.variant(ik, mk), pb.variant(jk, mk)
            if (ik, va, jk, vb) not in computers:
                computers[ik, va, jk, vb] = coal.ComputeDistance(pa.geometries[ik][va], pb.geometries[jk][vb])
            relative.setRotation(R[k])
            relative.setTranslation(p[k])
            result.clear()
            computers[ik, va, jk, vb](identity, relative, request, result)
            key = (float(result.min_distance), mk, bound, ik * B + jk)
            if best is None or key < best:
                best, best_names = key, (pa.names[ik][va], pb.names[jk][vb])
    if best is None or best[0] >= below:
        return None
    return Approach(distance=best[0], sample=float(best[1]), shape_a=best_names[0], shape_b=best_names[1])


# ------------------------------------------------------------------------------------------ between samples
# A controller moves the joints linearly from one sample's setpoint to the next, so two arms can meet
# between samples though clear at both. Each shape's bound on how far its points move over an interval
# (motion_bounds) gives each shape pair a least distance over it (_between_samples); where that is under the
# threshold the interval is halved and its middle measured, until each piece is shown clear, a pose
# nearer than the threshold is found, or MAX_HALVINGS halvings leave a piece not shown clear.
MAX_HALVINGS = 12  # halvings of one interval; then a piece still not shown clear is reported, never passed


@dataclass(frozen=True, kw_only=True)
class Sweep:
    """`sweep`'s answer: where the robots come nearer than the threshold (None: nowhere), and the work done."""

    approach: Approach | None
    intervals: int  # sample intervals
    subdivided: int  # of them, those halved: some shape pair's bound from its ends was under the threshold
    evaluations: int  # shape pairs measured inside intervals (or at the end of one a cube is gripped in)


def _moving_chain(body: RobotBody, link: str) -> list[Any]:
    """The joints that move `link`, from the robot's base outwards."""
    by_child = {j.child: j for j in body.joints}
    chain = []
    while link in by_child:
        joint = by_child[link]
        if joint.type != "fixed":
            chain.append(joint)
        link = joint.parent
    return chain[::-1]


@dataclass(frozen=True, kw_only=True)
class _Spans:
    """A robot's shape slots over its M-1 sample intervals: where each is, how far it can move, what it is.

    A cube gripped or released inside an interval is carried over all of it, as held at the end that
    holds it (more body than there is, never less); `clash` marks intervals whose two ends hold different
    cubes, which one slot cannot stand for.
    """

    links: list[str]  # per slot, the link it rides on
    end: np.ndarray  # (M-1,) int: the sample whose carried cube (and its place on the tool) the interval has
    centres: tuple[np.ndarray, np.ndarray]  # (M-1, S, 3) m: bounding sphere centres at each interval's ends
    radii: np.ndarray  # (M-1, S) m
    present: np.ndarray  # (M-1, S) bool
    reach: np.ndarray  # (M-1, S) m: how far any point of the slot can move over the interval
    clash: np.ndarray  # (M-1,) bool


def motion_bounds(body: RobotBody, q: np.ndarray, carried: Carried | None, placed: _Placed) -> _Spans:
    """The body's slots over each sample interval, and for each a sound bound on how far its points move.

    Over an interval the joints move as q(s) = q_m + s (q_(m+1) - q_m), s from 0 to 1. A point x on a link
    that joints j_1 .. j_k move (base outwards) moves at dx/ds = sum_i dq_i u_i, where |u_i| is x's
    distance from joint i's axis if it turns, or the length of its axis as written if it slides. That
    distance is not changed by joints j_1 .. j_i (they carry x and the axis together, and joint i turns x
    about that very axis), only by those beyond i, at a rate of at most L_i = sum_(l > i) |dq_l| R_l; so
    over the interval it stays within min(r_i(0) + s L_i, r_i(1) + (1 - s) L_i) <= R_i = (r_i(0) + r_i(1) +
    L_i) / 2, where r_i(end) = the distance of the shape's bounding sphere centre from the axis plus the
    sphere's radius. From j_k (L_k = 0) inwards this gives the reach L_0 = sum_i |dq_i| R_i, and no point
    of the shape moves more than s L_0 over any part s of the interval.
    """
    M, S = len(q), len(placed.names)
    n = M - 1  # intervals: at least one (sweep sees to it)
    links = body.link_poses(q)
    slot_links = [s.link for s in body.shapes] + ([carried.frame] if carried is not None else [])
    present = placed.present[:-1] | placed.present[1:]
    centres = (placed.centres[:-1].copy(), placed.centres[1:].copy())
    radii = np.maximum(placed.radii[:-1], placed.radii[1:])
    first = np.arange(n)
    end, clash = first, np.zeros(n, dtype=bool)
    if carried is not None:
        s_cube = S - 1
        held = placed.present[:, s_cube]
        which = placed.which[s_cube]
        assert which is not None
        end = np.where(held[:-1], first, first + 1)
        clash = held[:-1] & held[1:] & (which[:-1] != which[1:])
        centre_on_tool = carried.T_frame_cube[end, :3, 3]
        T_tool = links[carried.frame]
        for k, rows in ((0, slice(0, n)), (1, slice(1, M))):
            centres[k][:, s_cube] = (
                np.einsum("mij,mj->mi", T_tool[rows, :3, :3], centre_on_tool) + T_tool[rows, :3, 3]
            )
    dq = np.abs(q[1:] - q[:-1])
    reach = np.zeros((n, S))
    for s, link in enumerate(slot_links):
        beyond = np.zeros(n)  # L_i of the joint at hand: what the joints beyond it can do
        for joint in reversed(_moving_chain(body, link)):
            axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
            if joint.type == "prismatic":
                R = np.full(n, float(np.linalg.norm(axis)))
            else:
                T = links[joint.child]  # the axis runs through the child's origin, fixed in the child's frame
                u = np.einsum("mij,j->mi", T[:, :3, :3], axis / np.linalg.norm(axis))
                r_end = []
                for k, rows in ((0, slice(0, n)), (1, slice(1, M))):
                    off = centres[k][:, s] - T[rows, :3, 3]
                    across = off - np.einsum("mi,mi->m", off, u[rows])[:, None] * u[rows]
                    r_end.append(np.linalg.norm(across, axis=1) + radii[:, s])
                R = (r_end[0] + r_end[1] + beyond) / 2
            beyond = beyond + dq[:, body.joint_names.index(joint.name)] * R
        reach[:, s] = beyond
    return _Spans(
        links=slot_links, end=end, centres=centres, radii=radii, present=present, reach=reach, clash=clash
    )


@dataclass(frozen=True, kw_only=True)
class _Side:
    """One robot of the pair as the check between samples needs it."""

    body: RobotBody
    q: np.ndarray  # (M, n)
    carried: Carried | None
    placed: _Placed
    spans: _Spans

    def poses(self, m: np.ndarray, s: np.ndarray, slots: np.ndarray) -> tuple[np.ndarray, list[int]]:
        """(K, 4, 4) world poses of slots (K,) at fractions s (K,) of intervals m (K,), and their geometries."""
        q_at = self.q[m] + s[:, None] * (self.q[m + 1] - self.q[m])
        links = self.body.link_poses(q_at)
        poses = np.empty((len(m), 4, 4))
        kinds = [0] * len(m)
        for slot in np.unique(slots).tolist():
            rows = slots == slot
            T_link = links[self.spans.links[slot]][rows]
            if slot < len(self.body.shapes):
                poses[rows] = T_link @ self.body.shapes[slot].T_link_shape
            else:  # the carried cube, as held at the end of its interval that holds it
                assert self.carried is not None
                e = self.spans.end[m[rows]]
                poses[rows] = T_link @ self.carried.T_frame_cube[e]
                for k, v in zip(np.flatnonzero(rows).tolist(), e.tolist(), strict=True):
                    kinds[k] = self.placed.variant(slot, v)
        return poses, kinds

    def name(self, slot: int, m: int) -> str:
        """The slot's name in interval m."""
        kind = self.placed.variant(slot, int(self.spans.end[m])) if slot >= len(self.body.shapes) else 0
        return self.placed.names[slot][kind]


class _Measure:
    """Shape pairs of two robots measured by coal inside sample intervals, the joints interpolated linearly."""

    def __init__(self, a: _Side, b: _Side) -> None:
        self.a, self.b = a, b
        self.computers: dict[tuple[int, int, int, int], Any] = {}
        self.count = 0  # pairs measured

    def __call__(self, m: np.ndarray, s: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """(K,) m: signed distance of slot i[k] of a and slot j[k] of b at fraction s[k] of interval m[k]."""
        T_a, kind_a = self.a.poses(m, s, i)
        T_b, kind_b = self.b.poses(m, s, j)
        T_ab = np.linalg.inv(T_a) @ T_b  # b in a's frame: coal measures the pair at one relative pose
        R, p = np.ascontiguousarray(T_ab[:, :3, :3]), np.ascontiguousarray(T_ab[:, :3, 3])
        request, result = coal.DistanceRequest(), coal.DistanceResult()
        identity, relative = coal.Transform3s(), coal.Transform3s()
        out = np.empty(len(m))
        for k, (ik, jk) in enumerate(zip(i.tolist(), j.tolist(), strict=True)):
            key = (ik, kind_a[k], jk, kind_b[k])
            if key not in self.computers:
                ga, gb = self.a.placed.geometries[ik][kind_a[k]], self.b.placed.geometries[jk][kind_b[k]]
                self.computers[key] = coal.ComputeDistance(ga, gb)
            relative.setRotation(R[k])
            relative.setTranslation(p[k])
            result.clear()
            self.computers[key](identity, relative, request, result)
            out[k] = result.min_distance
        self.count += len(m)
        return out


def _pairs_near(a: _Spans, b: _Spans, below: float) -> tuple[np.ndarray, ...]:
    """(interval, slot of a, slot of b, reach) of every pair whose bound from their spheres is under `below`.

    A pair's spheres are at least |c_a - c_b| - r_a - r_b apart at each end of the interval, so by the
    bound of `_between_samples` the pair needs coal only where that gives less than `below`.
    """
    n = len(a.reach)
    found: list[tuple[np.ndarray, ...]] = []
    skip = a.clash | b.clash  # reported whole, not measured
    for m0 in range(0, n, BOUND_BLOCK):
        rows = slice(m0, min(m0 + BOUND_BLOCK, n))
        apart = []
        for k in (0, 1):
            gap = a.centres[k][rows, :, None, :] - b.centres[k][rows, None, :, :]
            apart.append(np.sqrt(np.einsum("mabk,mabk->mab", gap, gap)))
        radii = a.radii[rows, :, None] + b.radii[rows, None, :]
        reach = a.reach[rows, :, None] + b.reach[rows, None, :]
        near = ((apart[0] + apart[1] - 2 * radii - reach) / 2 < below) & a.present[rows, :, None]
        near &= b.present[rows, None, :] & ~skip[rows, None, None]
        m, i, j = np.nonzero(near)
        found.append((m + m0, i, j, reach[m, i, j]))
    return tuple(np.concatenate(x) for x in zip(*found, strict=True))  # n >= 1 (sweep): one block at least


def _between_samples(measure: _Measure, below: float, max_halvings: int) -> tuple[Approach | None, int]:
    """The nearest pose under `below` m found between samples, else the first stretch not shown clear.

    Over an interval a pair of shapes whose points move at most R_a and R_b is, at part s of it, at least
    max(d_0 - s R, d_1 - (1 - s) R) >= (d_0 + d_1 - R) / 2 apart (R = R_a + R_b; shapes moved at most e
    come at most e nearer). With both ends at `below` or more (> 0) and that bound at `below` or more, no
    pose in between is nearer, nor can they pass through each other. Also returns how many intervals
    had to be halved.
    """
    sa, sb = measure.a.spans, measure.b.spans
    B = sb.reach.shape[1]
    # (distance, sample, pair order, slot of a, of b, interval): the interval names the pair (the cube held
    # at its end may not be the next interval's, though the sample is the same)
    found: list[tuple[float, float, int, int, int, int]] = []
    pieces: list[tuple[float, float, float, int, int]] = []  # (from, to, bound, slots): not shown clear
    clash = np.flatnonzero(sa.clash | sb.clash)
    pieces += [(float(m), float(m) + 1, -math.inf, 0, 0) for m in clash.tolist()]
    m_p, i_p, j_p, R_p = _pairs_near(sa, sb, below)
    lo, hi = np.zeros(len(m_p)), np.ones(len(m_p))
    d_lo, d_hi = measure(m_p, lo, i_p, j_p), measure(m_p, hi, i_p, j_p)
    keep = np.ones(len(m_p), dtype=bool)
    for side, d_end in ((0.0, d_lo), (1.0, d_hi)):  # under `below` only with a cube gripped inside the interval
        for k in np.flatnonzero(d_end < below).tolist():
            pair = (int(i_p[k] * B + j_p[k]), int(i_p[k]), int(j_p[k]))
            found.append((float(d_end[k]), float(m_p[k]) + side, *pair, int(m_p[k])))
        keep &= d_end >= below
    keep &= (d_lo + d_hi - R_p) / 2 < below
    m_p, i_p, j_p, R_p, lo, hi, d_lo, d_hi = (x[keep] for x in (m_p, i_p, j_p, R_p, lo, hi, d_lo, d_hi))
    subdivided = len(np.union1d(m_p, clash))
    for _ in range(max_halvings):
        if not len(m_p):
            break
        mid = (lo + hi) / 2
        d_mid = measure(m_p, mid, i_p, j_p)
        half = (hi - lo) / 2 * R_p  # each half's reach
        for k in np.flatnonzero(d_mid < below).tolist():
            pair = (int(i_p[k] * B + j_p[k]), int(i_p[k]), int(j_p[k]))
            found.append((float(d_mid[k]), float(m_p[k] + mid[k]), *pair, int(m_p[k])))
        left = np.flatnonzero((d_mid >= below) & ((d_lo + d_mid - half) / 2 < below))
        right = np.flatnonzero((d_mid >= below) & ((d_mid + d_hi - half) / 2 < below))
        lo, hi = np.concatenate([lo[left], mid[right]]), np.concatenate([mid[left], hi[right]])
        d_lo, d_hi = np.concatenate([d_lo[left], d_mid[right]]), np.concatenate([d_mid[left], d_hi[right]])
        both = np.concatenate([left, right])
        m_p, i_p, j_p, R_p = m_p[both], i_p[both], j_p[both], R_p[both]
    if found:
        distance, sample, _, i, j, m = min(found)
        approach = Approach(
            distance=distance, sample=sample, shape_a=measure.a.name(i, m), shape_b=measure.b.name(j, m)
        )
        return approach, subdivided
    bounds = (d_lo + d_hi - (hi - lo) * R_p) / 2
    rows = zip(m_p.tolist(), lo.tolist(), hi.tolist(), bounds.tolist(), i_p.tolist(), j_p.tolist(), strict=True)
    pieces += [(m + x, m + y, z, i, j) for m, x, y, z, i, j in rows]
    if not pieces:
        return None, subdivided
    pieces.sort()
    start, until, lowest, i, j = pieces[0]
    for x, y, z, _, _ in pieces[1:]:  # the first stretch, with every piece that continues it
        if x > until:
            break
        until, lowest = max(until, y), min(lowest, z)
    m = int(start)
    approach = Approach(
        distance=lowest,
        sample=start,
        shape_a=measure.a.name(i, m),
        shape_b=measure.b.name(j, m),
        unproven_until=until,
    )
    return approach, subdivided


def sweep(
    a: RobotBody,
    q_a: np.ndarray,
    b: RobotBody,
    q_b: np.ndarray,
    *,
    below: float,
    carried_a: Carried | None = None,
    carried_b: Carried | None = None,
    max_halvings: int = MAX_HALVINGS,
) -> Sweep:
    """`closest_approach`, with how much work it took (intervals subdivided, pairs measured between samples)."""
    q_a, q_b = np.asarray(q_a, dtype=float), np.asarray(q_b, dtype=float)
    if len(q_a) != len(q_b):
        raise DistanceError(f"{b.name}: q: {len(q_b)} samples for the {len(q_a)} of {a.name}")
    if not below > 0:
        raise DistanceError(f"below: {below} m: the check between samples needs a positive threshold")
    pa, pb = placed_shapes(a, q_a, carried_a), placed_shapes(b, q_b, carried_b)
    intervals = max(len(q_a) - 1, 0)
    at_samples = _closest_at_samples(pa, pb, below)
    if at_samples is not None or not intervals:
        return Sweep(approach=at_samples, intervals=intervals, subdivided=0, evaluations=0)
    side_a = _Side(body=a, q=q_a, carried=carried_a, placed=pa, spans=motion_bounds(a, q_a, carried_a, pa))
    side_b = _Side(body=b, q=q_b, carried=carried_b, placed=pb, spans=motion_bounds(b, q_b, carried_b, pb))
    measure = _Measure(side_a, side_b)
    approach, subdivided = _between_samples(measure, below, max_halvings)
    return Sweep(approach=approach, intervals=intervals, subdivided=subdivided, evaluations=measure.count)


def closest_approach(
    a: RobotBody,
    q_a: np.ndarray,
    b: RobotBody,
    q_b: np.ndarray,
    *,
    below: float,
    carried_a: Carried | None = None,
    carried_b: Carried | None = None,
    max_halvings: int = MAX_HALVINGS,
) -> Approach | None:
    """Where robots a and b come closer than `below` m (> 0): at joint samples q_a (M, n_a), q_b (M, n_b), or
    between two, joints moving linearly from one sample to the next.

    The samples first: the nearest approach there (the first of equals). If none, the intervals between
    them (`_between_samples`): the nearest pose found under `below` there (its sample fractional), else
    the first stretch that could not be shown clear in `max_halvings` halvings (`unproven_until` set).
    None when the two stay `below` apart at every instant. A cube a robot carries counts as part of it.
    """
    return sweep(
        a, q_a, b, q_b, below=below, carried_a=carried_a, carried_b=carried_b, max_halvings=max_halvings
    ).approach
