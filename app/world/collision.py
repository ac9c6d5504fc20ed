"""Robot-robot and robot-box distances by a real collision library (coal) on the URDFs' own geometry.

Several robots along one belt must never come within CLEARANCE_M of each other, and a robot's bin must
not lie where another robot's body passes. This room answers both from the URDF alone: every link's
collision geometry (its <visual> primitives when a link has no <collision>: our URDFs carry visuals
only), posed by a vectorised FK of the URDF's kinematic tree, with coal computing the distance of every
shape pair that matters. Nothing here hand-codes a distance between primitives; numpy only bounds each
pair from below by bounding spheres, so coal is asked about the few pairs per sample that can be the
nearest. The line checks its own layouts and runs with it; the verifier has its own distance check
(app.verify.distance), so "line -o refuses, and verify checks again" is two independent checks.

A cube a robot carries (a Payload: from its grip to its release, rigid on the tool) is measured as part
of that robot's body.

Samples are not the motion: two arms clear at two samples can cross in between. `swept_clearance` checks
every instant, under the controller's model of the motion between samples (joints moving linearly from
one sample's setpoint to the next): a sound bound on how far each shape can move over an interval
(`motion_reach`) bounds the distance inside it from the distances at its ends, and intervals the bound cannot
show clear are halved and measured again.

Distances are signed, as coal gives them: positive apart, 0 touching, negative when the shapes overlap
(the penetration depth). A mesh is a BVH of its triangles: coal measures its surface, so a mesh wholly
inside another shape reads as the depth of its triangles there, not of its volume.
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

CLEARANCE_M = 0.010  # m: robots never come closer than this to each other
PREFILTER_BLOCK = 2048  # samples whose shape-pair bounds are computed at a time (bounded memory)
_JOINT_TYPES = ("fixed", "revolute", "continuous", "prismatic")


class CollisionError(SortCellError):
    """A robot's URDF cannot be turned into collision bodies (names the file and the link or joint)."""


# ------------------------------------------------------------------------------------------------ FK
def rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations by `angle` (M,) rad about the unit `axis` (3,) (Rodrigues)."""
    x, y, z = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def through_joint(T_world_parent: np.ndarray, joint: Any, value: np.ndarray | None) -> np.ndarray:
    """(M, 4, 4) world pose of a yourdfpy joint's child link from its parent's (M, 4, 4) and its value.

    `value` (M,) rad or m, None for a fixed joint. A prismatic joint moves along its axis as yourdfpy
    does (not normalised); a revolute or continuous one turns about it.
    """
    origin = joint.origin if joint.origin is not None else np.eye(4)
    T = T_world_parent @ origin
    if joint.type == "fixed" or value is None:
        return T
    M = len(value)
    axis = np.asarray(joint.axis if joint.axis is not None else [1.0, 0.0, 0.0], dtype=float)
    motion = np.broadcast_to(np.eye(4), (M, 4, 4)).copy()
    if joint.type == "prismatic":
        motion[:, :3, 3] = value[:, None] * axis
    else:
        motion[:, :3, :3] = rotations(axis, value)
    return T @ motion


def T_world_base_of(base_xyz: Sequence[float], base_yaw: float) -> np.ndarray:
    """(4, 4) pose of a robot base at `base_xyz` (3,) m turned by `base_yaw` rad about world z."""
    c, s = math.cos(base_yaw), math.sin(base_yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = np.asarray(base_xyz, dtype=float)
    return T


# -------------------------------------------------------------------------------------------- shapes
@dataclass(frozen=True, kw_only=True)
class Shape:
    """One collision shape of a link: coal geometry at `T_link_shape` (4, 4); its bounding sphere."""

    name: str  # "<link>:<kind><k>", k counting the link's shapes from 0
    link: str
    geometry: Any  # a coal.CollisionGeometry
    T_link_shape: np.ndarray  # (4, 4)
    center_shape: np.ndarray  # (3,) m: bounding sphere centre in the shape's frame
    radius: float  # m: bounding sphere radius


def _mesh_geometry(filename: str, scale: Any, folder: Path, source: str) -> tuple[Any, np.ndarray, float]:
    """A coal BVH of a mesh file (relative to the URDF's folder) and its bounding sphere (centre, radius)."""
    import trimesh  # only robots with meshes need it

    name = filename.removeprefix("file://")
    if "://" in name:
        raise CollisionError(f"{source}: mesh {filename!r}: use a path relative to the URDF, not a URI")
    path = (folder / name) if not Path(name).is_absolute() else Path(name)
    check_regular_file(path, CollisionError)
    try:
        mesh: Any = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises many kinds; all mean "unusable mesh"
        raise CollisionError(f"{source}: mesh {filename!r}: cannot load {path}: {exc}") from None
    factor = np.ones(3) if scale is None else np.broadcast_to(np.asarray(scale, dtype=np.float64), (3,))
    vertices = np.asarray(mesh.vertices, dtype=np.float64) * factor
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if not len(vertices) or not len(faces):
        raise CollisionError(f"{source}: mesh {filename!r}: has no triangles")
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(np.ascontiguousarray(vertices))
    bvh.addTriangles(np.ascontiguousarray(faces))
    bvh.endModel()
    center = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
    return bvh, center, float(np.max(np.linalg.norm(vertices - center, axis=1)))


def _shapes_of(urdf: yourdfpy.URDF, folder: Path, source: str) -> tuple[Shape, ...]:
    shapes = []
    for link in urdf.robot.links:
        elements = link.collisions if link.collisions else link.visuals
        for k, el in enumerate(elements):
            g = el.geometry
            center = np.zeros(3)
            if g.box is not None:
                size = np.asarray(g.box.size, dtype=float)
                geom, kind, radius = coal.Box(*size), "box", float(np.linalg.norm(size) / 2)
            elif g.cylinder is not None:
                r, length = float(g.cylinder.radius), float(g.cylinder.length)
                geom, kind, radius = coal.Cylinder(r, length), "cylinder", math.hypot(r, length / 2)
            elif g.sphere is not None:
                geom, kind, radius = coal.Sphere(float(g.sphere.radius)), "sphere", float(g.sphere.radius)
            elif g.mesh is not None:
                geom, center, radius = _mesh_geometry(g.mesh.filename, g.mesh.scale, folder, source)
                kind = "mesh"
            else:
                kinds = "a box, cylinder, sphere or mesh"
                raise CollisionError(f"{source}: link {link.name}: geometry {k} is not {kinds}")
            shapes.append(
                Shape(
                    name=f"{link.name}:{kind}{k}",
                    link=link.name,
                    geometry=geom,
                    T_link_shape=el.origin if el.origin is not None else np.eye(4),
                    center_shape=center,
                    radius=radius,
                )
            )
    return tuple(shapes)


@dataclass(frozen=True, kw_only=True)
class Payload:
    """Cubes a body carries: at sample m cube[m] of edge size[m] (m) at T_frame_cube[m] (4, 4) in link `frame`.

    size 0 (and cube "") where nothing is carried. `min_distance` measures them as part of the body.
    """

    frame: str  # the link the cube hangs from (the tool frame)
    size: np.ndarray  # (M,) m
    T_frame_cube: np.ndarray  # (M, 4, 4)
    cube: tuple[str, ...]  # (M,) the carried cube's id, for the failure line


class Body:
    """A robot's collision body: its URDF's shapes, placed at a base pose, posed for joint samples q (M, n).

    `joint_names` orders the columns of q (default: the URDF's actuated joints in its own order); every
    actuated joint must be among them.
    """

    def __init__(
        self,
        urdf_path: str | Path,
        *,
        base_xyz: Sequence[float],
        base_yaw: float,
        joint_names: Sequence[str] | None = None,
        name: str = "",
    ) -> None:
        path = Path(urdf_path)
        source = str(path)
        check_regular_file(path, CollisionError)  # a FIFO would hang the parser
        try:
            urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False)
        except Exception as exc:  # yourdfpy raises many kinds; all mean "unusable URDF"
            raise CollisionError(f"{source}: cannot load the URDF: {exc}") from None
        self.name = name
        self.urdf_path = path
        self.joint_names = list(joint_names) if joint_names is not None else list(urdf.actuated_joint_names)
        self.T_world_base = T_world_base_of(base_xyz, base_yaw)
        for j in urdf.robot.joints:
            if j.type not in _JOINT_TYPES or j.mimic is not None:
                raise CollisionError(f"{source}: joint {j.name} ({j.type}) is not supported")
            if j.type != "fixed" and j.name not in self.joint_names:
                raise CollisionError(f"{source}: joint_names: joint {j.name} is missing")
        # joints in an order where every parent link is posed before its child
        children: dict[str, list[Any]] = {}
        for j in urdf.robot.joints:
            children.setdefault(j.parent, []).append(j)
        roots = [lk.name for lk in urdf.robot.links if lk.name not in {j.child for j in urdf.robot.joints}]
        if len(roots) != 1:
            raise CollisionError(f"{source}: the URDF has {len(roots)} root links, not one")
        order, todo = [], [roots[0]]
        while todo:
            link = todo.pop()
            for j in children.get(link, []):
                order.append(j)
                todo.append(j.child)
        self._joints = order
        self._root = roots[0]
        self.link_shapes = _shapes_of(urdf, path.parent, source)
        self._T_link_shape = np.array([s.T_link_shape for s in self.link_shapes]).reshape(-1, 4, 4)
        self._centers = np.array([s.center_shape for s in self.link_shapes]).reshape(-1, 3)
        self.radii = np.array([s.radius for s in self.link_shapes])

    def fixed_links(self) -> set[str]:
        """The links no joint moves: the root and what hangs from it by fixed joints only."""
        out = {self._root}
        for j in self._joints:  # parents before children
            if j.type == "fixed" and j.parent in out:
                out.add(j.child)
        return out

    def _q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            q = q[None, :]
        if q.ndim != 2 or q.shape[1] != len(self.joint_names):
            who = self.name or self.urdf_path
            raise CollisionError(f"{who}: q: shape {q.shape}, expected (M, {len(self.joint_names)})")
        return q

    def link_poses(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World pose (M, 4, 4) of every link for joint samples q (M, n) (or one sample (n,))."""
        q = self._q(q)
        poses = {self._root: np.broadcast_to(self.T_world_base, (len(q), 4, 4)).copy()}
        for j in self._joints:
            value = q[:, self.joint_names.index(j.name)] if j.type != "fixed" else None
            poses[j.child] = through_joint(poses[j.parent], j, value)
        return poses

    def poses(self, q: np.ndarray) -> np.ndarray:
        """(M, S, 4, 4) world transform of every shape of `link_shapes` for joint samples q (M, n)."""
        links = self.link_poses(q)
        M = len(next(iter(links.values())))
        if not self.link_shapes:
            return np.zeros((M, 0, 4, 4))
        T_link = np.stack([links[s.link] for s in self.link_shapes], axis=1)  # (M, S, 4, 4)
        return T_link @ self._T_link_shape[None]

    def _posed(self, q: np.ndarray, payload: Payload | None = None) -> _Posed:
        """The shapes at joint samples q (M, n): their links' poses and bounding spheres, shape poses on demand.

        A payload adds one shape slot: the cube carried at each sample, absent where none is.
        """
        links = self.link_poses(q)
        names = list(dict.fromkeys(s.link for s in self.link_shapes))
        M = len(next(iter(links.values())))
        poses = [links[n] for n in names]
        shapes: list[tuple[str, Any, int, np.ndarray, np.ndarray, float]] = [
            (s.name, s.geometry, names.index(s.link), s.T_link_shape, s.center_shape, s.radius)
            for s in self.link_shapes
        ]
        variants: dict[int, tuple[np.ndarray, list[Any], list[str]]] = {}
        present = np.ones((M, len(shapes) + (payload is not None)), dtype=bool)
        if payload is not None:
            who = self.name or self.urdf_path
            if payload.frame not in links:
                raise CollisionError(f"{who}: payload frame {payload.frame!r} is not a link")
            size = np.asarray(payload.size, dtype=float)
            if size.shape != (M,) or np.asarray(payload.T_frame_cube).shape != (M, 4, 4) or len(payload.cube) != M:
                raise CollisionError(f"{who}: payload: size, T_frame_cube and cube must hold {M} samples")
            # one shape slot whose cube changes from pick to pick; its sphere is the largest cube's
            keys = sorted({(payload.cube[m], float(size[m])) for m in np.flatnonzero(size > 0).tolist()})
            which = {key: k for k, key in enumerate(keys)}
            index = np.array([which.get((payload.cube[m], float(size[m])), 0) for m in range(M)], dtype=int)
            geoms = [coal.Box(edge, edge, edge) for _, edge in keys]
            labels = [f"carried cube {cid} ({edge * 1e3:.0f} mm)" for cid, edge in keys]
            variants[len(shapes)] = (index, geoms, labels)
            poses.append(links[payload.frame] @ payload.T_frame_cube)
            present[:, len(shapes)] = size > 0  # nothing carried: the slot's pairs are left out
            radius = float(size.max()) * math.sqrt(3) / 2
            shapes.append(
                ("carried cube", geoms[0] if geoms else None, len(poses) - 1, np.eye(4), np.zeros(3), radius)
            )
        T_links = np.stack(poses, axis=1) if poses else np.zeros((M, 0, 4, 4))
        centres = np.empty((M, len(shapes), 3))
        for k, (_, _, li, T_ls, c_shape, _) in enumerate(shapes):
            c_link = T_ls[:3, :3] @ c_shape + T_ls[:3, 3]
            centres[:, k] = T_links[:, li, :3, :3] @ c_link + T_links[:, li, :3, 3]
        return _Posed(
            names=[x[0] for x in shapes],
            present=present,
            geoms=[x[1] for x in shapes],
            variants=variants,
            T_links=T_links,
            link_of=np.array([x[2] for x in shapes], dtype=int),
            T_link_shape=np.array([x[3] for x in shapes]).reshape(-1, 4, 4),
            centres=centres,
            radii=np.array([x[5] for x in shapes], dtype=float),
        )


@dataclass(frozen=True, kw_only=True)
class _Posed:
    """A set of shapes at M samples: link poses (M, L, 4, 4), each shape's link and pose on it, spheres."""

    names: list[str]
    present: np.ndarray  # (M, S) bool: the shape is there at that sample (a carried cube only while carried)
    geoms: list[Any]
    variants: dict[
        int, tuple[np.ndarray, list[Any], list[str]]
    ]  # shape -> per-sample geometry (M,), geometries, names
    T_links: np.ndarray  # (M, L, 4, 4) world
    link_of: np.ndarray  # (S,) index into T_links' links
    T_link_shape: np.ndarray  # (S, 4, 4)
    centres: np.ndarray  # (M, S, 3) m world bounding sphere centres
    radii: np.ndarray  # (S,) m

    def geometry(self, s: int, m: int) -> Any:
        """The coal geometry of shape s at sample m."""
        return self.variants[s][1][self.variants[s][0][m]] if s in self.variants else self.geoms[s]

    def name(self, s: int, m: int) -> str:
        """The name of shape s at sample m."""
        return self.variants[s][2][self.variants[s][0][m]] if s in self.variants else self.names[s]

    def T(self, m: np.ndarray, s: np.ndarray) -> np.ndarray:
        """(K, 4, 4) world pose of shape s[k] at sample m[k]."""
        return self.T_links[m, self.link_of[s]] @ self.T_link_shape[s]


# --------------------------------------------------------------------------------------------- distances
def _nearest(a: _Posed, b: _Posed, exact_below: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample the signed distance (M,) m between the nearest shapes of two sets, and their indices.

    Each pair's bounding spheres bound its distance from below; per sample, pairs are asked of coal
    in order of that bound until the next bound is no smaller than the best distance found (or than
    `exact_below`, m, one for all samples or (M,) one each), so the answer is exact wherever it is
    below `exact_below` and elsewhere a lower bound no smaller than it.
    """
    M, A, B = len(a.centres), len(a.radii), len(b.radii)
    exact_below = np.broadcast_to(np.asarray(exact_below, dtype=float), (M,))
    d = np.full(M, math.inf)
    ia, ib = np.zeros(M, dtype=int), np.zeros(M, dtype=int)
    if not (M and A and B):
        return d, ia, ib
    lower = np.empty((M, A * B))  # each pair's sphere bound, in blocks of samples: bounded memory
    radii = (a.radii[:, None] + b.radii[None, :]).reshape(A * B)
    for m0 in range(0, M, PREFILTER_BLOCK):
        block = slice(m0, m0 + PREFILTER_BLOCK)
        gap = a.centres[block, :, None, :] - b.centres[block, None, :, :]
        bound = np.sqrt(np.einsum("mabk,mabk->mab", gap, gap)) - radii.reshape(A, B)
        bound[~(a.present[block, :, None] & b.present[block, None, :])] = math.inf  # a shape not there
        lower[block] = bound.reshape(-1, A * B)
    nearest_bound = np.argmin(lower, axis=1)
    ia[:], ib[:] = np.divmod(nearest_bound, B)
    d[:] = lower[np.arange(M), nearest_bound]  # a lower bound, replaced below wherever it is under exact_below
    rows = np.flatnonzero(d < exact_below)  # only these samples need coal at all
    limit = exact_below[rows]
    order = np.argsort(lower[rows], axis=1, kind="stable")
    sorted_lower = np.take_along_axis(lower[rows], order, axis=1)
    best = np.full(len(rows), math.inf)  # the nearest exact distance found so far, per row
    fixed = [[i not in a.variants and j not in b.variants for j in range(B)] for i in range(A)]
    computers = [
        [coal.ComputeDistance(ga, gb) if fixed[i][j] else None for j, gb in enumerate(b.geoms)]
        for i, ga in enumerate(a.geoms)
    ]
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    identity, tf = coal.Transform3s(), coal.Transform3s()
    for rank in range(A * B):
        todo = np.flatnonzero(sorted_lower[:, rank] < np.minimum(best, limit))
        if not len(todo):
            break
        i_all, j_all = np.divmod(order[todo, rank], B)
        m_all = rows[todo]
        # shape b in shape a's frame: one transform to hand to coal per pair
        T_rel = np.linalg.inv(a.T(m_all, i_all)) @ b.T(m_all, j_all)
        R_rel, p_rel = np.ascontiguousarray(T_rel[:, :3, :3]), np.ascontiguousarray(T_rel[:, :3, 3])
        found = np.empty(len(todo))
        for k, (i, j, m) in enumerate(zip(i_all.tolist(), j_all.tolist(), m_all.tolist(), strict=True)):
            tf.setRotation(R_rel[k])
            tf.setTranslation(p_rel[k])
            result.clear()
            if fixed[i][j]:
                computers[i][j](identity, tf, request, result)
            else:  # a carried cube: the geometry of the cube carried at this sample
                coal.distance(a.geometry(i, m), identity, b.geometry(j, m), tf, request, result)
            found[k] = result.min_distance
        better = found < best[todo]
        best[todo[better]] = found[better]
        ia[m_all[better]], ib[m_all[better]] = i_all[better], j_all[better]
    # Where the best exact distance is at or above exact_below, the pairs never asked are bounded by their
    # spheres at exact_below or more: the smaller of the two is a true lower bound, no smaller than exact_below.
    far = best >= limit
    unasked = np.where(sorted_lower >= limit[:, None], sorted_lower, math.inf).min(axis=1, initial=math.inf)
    d[rows] = np.where(far, np.minimum(best, unasked), best)
    return d, ia, ib


def min_distance(
    a: Body,
    q_a: np.ndarray,
    b: Body,
    q_b: np.ndarray,
    *,
    exact_below: float = math.inf,
    payload_a: Payload | None = None,
    payload_b: Payload | None = None,
) -> tuple[np.ndarray, tuple[str, str]]:
    """Per sample the smallest signed distance (M,) m between any shape of `a` and any of `b`.

    q_a (M, n_a) and q_b (M, n_b) are the two robots' joints at the same M instants; a payload is the
    cubes a robot carries, measured as part of it. Also returns the names of the shape pair (of a, of
    b) at the sample where the two come closest. Negative on overlap. A distance is exact where it is
    below `exact_below` (m); where it is not, the value returned is a lower bound no smaller than
    `exact_below` (a clearance check needs no more, and skips coal there).
    """
    q_a, q_b = a._q(q_a), b._q(q_b)
    if len(q_a) != len(q_b):
        raise CollisionError(f"q_b: {len(q_b)} samples for the {len(q_a)} of q_a")
    posed_a, posed_b = a._posed(q_a, payload_a), b._posed(q_b, payload_b)
    d, ia, ib = _nearest(posed_a, posed_b, exact_below)
    if not len(d) or not posed_a.names or not posed_b.names:
        return d, ("", "")
    m = int(np.argmin(d))
    return d, (posed_a.name(int(ia[m]), m), posed_b.name(int(ib[m]), m))


def distance_to_frame(a: Body, q_a: np.ndarray, b: Body) -> tuple[np.ndarray, tuple[str, str]]:
    """Per sample of a's joints q_a (M, n_a) the smallest signed distance (M,) m from a to b's frame: the
    shapes of b's links that no joint moves (its base, column or gantry frame), which stand where b stands
    whatever b does. Also the names of the nearest pair (of a, of b). Negative where a passes through it."""
    q_a = a._q(q_a)
    posed_a = a._posed(q_a)
    posed_b = b._posed(np.zeros((len(q_a), len(b.joint_names))))
    standing = b.fixed_links()
    moving = [k for k, s in enumerate(b.link_shapes) if s.link not in standing]
    posed_b.present[:, moving] = False  # the links b's joints move are the interlock's concern, not this
    d, ia, ib = _nearest(posed_a, posed_b, 0.0)
    if not len(d) or len(moving) == len(b.link_shapes):
        return np.full(len(q_a), math.inf), ("", "")
    m = int(np.argmin(d))
    return d, (posed_a.name(int(ia[m]), m), posed_b.name(int(ib[m]), m))


def bodies_overlap_at(a: Body, q_a: np.ndarray, b: Body, q_b: np.ndarray, *, clearance: float = 0.0) -> bool:
    """True when the two bodies at one pose each (q_a (n_a,), q_b (n_b,)) are closer than `clearance` m.

    With the default 0 it answers "do the two robots' bodies overlap (or touch) at rest".
    """
    d, _ = min_distance(a, np.atleast_2d(q_a), b, np.atleast_2d(q_b))
    return bool(d[0] <= clearance)


def distance_to_box(
    body: Body, q: np.ndarray, center_xyz: Sequence[float], size_xyz: Sequence[float]
) -> np.ndarray:
    """(M,) m signed distance from the body at joint samples q (M, n) to a world-aligned box (a bin).

    `center_xyz` (3,) m and `size_xyz` (3,) m full edge lengths. Negative where the body passes through it.
    """
    size = np.asarray(size_xyz, dtype=float)
    if size.shape != (3,) or not np.all(size > 0):
        raise CollisionError(f"size_xyz: must be three positive lengths, got {list(size_xyz)}")
    center = np.asarray(center_xyz, dtype=float)
    if center.shape != (3,):
        raise CollisionError(f"center_xyz: must be three numbers, got {list(center_xyz)}")
    q = body._q(q)
    M = len(q)
    T_box = np.broadcast_to(np.eye(4), (M, 1, 4, 4)).copy()
    T_box[:, 0, :3, 3] = center
    box = _Posed(
        names=["box"],
        present=np.ones((M, 1), dtype=bool),
        variants={},
        geoms=[coal.Box(*size)],
        T_links=T_box,
        link_of=np.zeros(1, dtype=int),
        T_link_shape=np.eye(4)[None],
        centres=T_box[:, :, :3, 3],
        radii=np.array([float(np.linalg.norm(size) / 2)]),
    )
    d, _, _ = _nearest(body._posed(q), box, math.inf)
    return d


# ------------------------------------------------------------------------------------- between samples
MAX_HALVINGS = 12  # halvings of one sample interval before a stretch not shown clear is reported unproven


@dataclass(frozen=True, kw_only=True)
class Breach:
    """Two bodies closer than a clearance at one instant (proven), or a stretch not shown clear (not proven).

    `at` and `until` count samples, fractional between two (times are at * dt). Proven: the bodies are
    `distance` m apart at `at` (== until), `shapes` the nearest pair there. Not proven: over [at, until]
    the bound stayed under the clearance after MAX_HALVINGS halvings; `distance` is the lowest bound
    there (-inf where nothing could be measured), `shapes` the nearest pair at its ends.
    """

    distance: float
    at: float
    until: float
    shapes: tuple[str, str]
    proven: bool


@dataclass(frozen=True, kw_only=True)
class SweptClearance:
    """`swept_clearance`'s answer: the breach (None: clear at every instant) and what the proof took."""

    breach: Breach | None
    intervals: int  # sample intervals checked
    subdivided: int  # of them, those whose first bound could not show them clear
    evaluations: int  # poses measured between samples


def _moving_joints(body: Body) -> dict[str, list[Any]]:
    """Per link, the joints that move it, from the root outwards (fixed joints left out)."""
    chains: dict[str, list[Any]] = {body._root: []}
    for j in body._joints:  # parents before children
        chains[j.child] = chains[j.parent] + ([] if j.type == "fixed" else [j])
    return chains


@dataclass(frozen=True, kw_only=True)
class _Held:
    """Per sample interval (M-1 of them), which end's carried cube rides on the tool throughout it.

    A cube gripped or released between two samples is counted as carried over the whole interval, from
    the end that holds it: more body than there is, never less. `clash`: each end holds a different cube
    (a release and the next grip within one interval), which one slot cannot stand for.
    """

    end: np.ndarray  # (M-1,) int: the sample whose cube (and its pose on the tool) the interval carries
    changes: np.ndarray  # (M-1,) bool: the two ends do not carry the same thing
    clash: np.ndarray  # (M-1,) bool


def held_cubes(payload: Payload | None, M: int) -> _Held:
    m = np.arange(max(M - 1, 0))
    if payload is None:
        return _Held(end=m, changes=np.zeros(len(m), dtype=bool), clash=np.zeros(len(m), dtype=bool))
    size, cube = np.asarray(payload.size, dtype=float), np.asarray(payload.cube, dtype=object)
    held0, held1 = size[:-1] > 0, size[1:] > 0
    same = (cube[:-1] == cube[1:]) & (size[:-1] == size[1:])
    return _Held(
        end=np.where(held0, m, m + 1),
        changes=(held0 != held1) | (held0 & held1 & ~same),
        clash=held0 & held1 & ~same,
    )


def _payload_rows(payload: Payload | None, held: _Held, m: np.ndarray) -> Payload | None:
    """The payload at rows within intervals m (K,): each interval's carried cube, posed as at its end."""
    if payload is None:
        return None
    e = held.end[m]
    cube = tuple(payload.cube[k] for k in e.tolist())
    return Payload(
        frame=payload.frame, size=np.asarray(payload.size)[e], T_frame_cube=payload.T_frame_cube[e], cube=cube
    )


def motion_reach(body: Body, q: np.ndarray, payload: Payload | None, held: _Held) -> np.ndarray:
    """(M-1, S) m: over each sample interval, how far any point of each shape can move (a sound bound).

    Shapes as `link_shapes`, then the carried cube (0 where neither end carries one).

    Between samples m and m+1 the joints move linearly, q(s) = q_m + s dq, s in [0, 1]. A point x of a
    shape on a link moved by joints j_1 .. j_k (root outwards) then has velocity
        dx/ds = sum_i dq_i v_i,   |v_i| = rho_i(s), the distance of x from joint i's axis (revolute),
                                  |v_i| = |axis_i| (prismatic: URDF axes are not normalised),
    so |x(s) - x(s')| <= |s - s'| L with L = sum_i |dq_i| R_i and R_i >= rho_i(s) for all s (R_i = |axis_i|
    for a prismatic joint). rho_i is not changed by joints j_1 .. j_i (they carry x and axis i together,
    and joint i turns x about its own axis), only by j_(i+1) .. j_k, whose sum L_i = sum_(l > i) |dq_l| R_l
    bounds its rate; so rho_i(s) <= min(rho_i(0) + s L_i, rho_i(1) + (1 - s) L_i) <= R_i with
        R_i = (rho_i(0) + rho_i(1) + L_i) / 2,   rho_i(end) <= |centre - axis_i|_perp + radius
    (the shape's bounding sphere at that end), computed from j_k (L_k = 0) inwards. The carried cube is a
    shape on the tool frame.
    """
    M = len(q)
    if M < 2:
        return np.zeros((0, len(body.link_shapes) + (payload is not None)))
    links = body.link_poses(q)
    chains = _moving_joints(body)
    dq = np.abs(np.diff(q, axis=0))  # (M-1, n)
    tracks: list[tuple[str, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []  # link, c0, c1, radius, present
    for s in body.link_shapes:
        c_link = s.T_link_shape[:3, :3] @ s.center_shape + s.T_link_shape[:3, 3]
        c = links[s.link][:, :3, :3] @ c_link + links[s.link][:, :3, 3]
        tracks.append((s.link, c[:-1], c[1:], np.full(M - 1, s.radius), np.ones(M - 1, dtype=bool)))
    if payload is not None:
        e = held.end
        T_frame = links[payload.frame]
        p_local = np.asarray(payload.T_frame_cube)[e, :3, 3]  # the cube's centre on the tool, from its end
        c0 = np.einsum("mij,mj->mi", T_frame[:-1, :3, :3], p_local) + T_frame[:-1, :3, 3]
        c1 = np.einsum("mij,mj->mi", T_frame[1:, :3, :3], p_local) + T_frame[1:, :3, 3]
        size = np.asarray(payload.size, dtype=float)
        radius = np.maximum(size[:-1], size[1:]) * math.sqrt(3) / 2
        tracks.append((payload.frame, c0, c1, radius, radius > 0))
    reach = np.zeros((M - 1, len(tracks)))
    for k, (link, c0, c1, radius, present) in enumerate(tracks):
        inner = np.zeros(M - 1)  # L_i: the bound of the joints outward of the one at hand
        for j in reversed(chains[link]):
            axis = np.asarray(j.axis if j.axis is not None else [1.0, 0.0, 0.0], dtype=float)
            if j.type == "prismatic":
                R = np.full(M - 1, float(np.linalg.norm(axis)))
            else:
                T = links[j.child]  # the joint's axis passes through its child's origin, fixed in its frame
                w = T[:, :3, :3] @ (axis / np.linalg.norm(axis))
                o = T[:, :3, 3]
                rho = []
                for c, rows in ((c0, slice(0, M - 1)), (c1, slice(1, M))):
                    r = c - o[rows]
                    r -= np.einsum("mk,mk->m", r, w[rows])[:, None] * w[rows]
                    rho.append(np.linalg.norm(r, axis=1) + radius)
                R = (rho[0] + rho[1] + inner) / 2
            inner = inner + dq[:, body.joint_names.index(j.name)] * R
        reach[:, k] = np.where(present, inner, 0.0)
    return reach


def _between(
    a: Body,
    q_a: np.ndarray,
    pay_a: Payload | None,
    held_a: _Held,
    b: Body,
    q_b: np.ndarray,
    pay_b: Payload | None,
    held_b: _Held,
    where: tuple[np.ndarray, np.ndarray],
    exact_below: np.ndarray,
) -> tuple[np.ndarray, tuple[_Posed, _Posed, np.ndarray, np.ndarray]]:
    """Distances (K,) m at `where` = (intervals m (K,), fractions s (K,) of them), joints interpolated linearly.

    Exact below exact_below (K,) m, a lower bound no smaller than it elsewhere; each interval carries its
    cube (_Held). Also the posed shapes and each row's nearest pair, to name them.
    """
    m, s = where
    w = s[:, None]
    qa = (1.0 - w) * q_a[m] + w * q_a[m + 1]
    qb = (1.0 - w) * q_b[m] + w * q_b[m + 1]
    pa, pb = a._posed(qa, _payload_rows(pay_a, held_a, m)), b._posed(qb, _payload_rows(pay_b, held_b, m))
    d, ia, ib = _nearest(pa, pb, exact_below)
    return d, (pa, pb, ia, ib)


def swept_clearance(
    a: Body,
    q_a: np.ndarray,
    b: Body,
    q_b: np.ndarray,
    *,
    clearance: float = CLEARANCE_M,
    payload_a: Payload | None = None,
    payload_b: Payload | None = None,
    max_halvings: int = MAX_HALVINGS,
) -> SweptClearance:
    """Whether bodies a and b keep `clearance` m apart at every instant, between samples as well as at them.

    q_a (M, n_a) and q_b (M, n_b) are the two bodies' joints at the same M samples; a payload is the cubes
    a body carries. The motion between two samples is the controller's: joints interpolated linearly.
    The samples are measured first (the closest one under the clearance is the breach, as `min_distance`
    finds it). Then each interval: where no point of a moves more than R_a over it, nor of b more than
    R_b (`motion_reach`), the distance at part s of it is at least d_m - s R and at least d_(m+1) - (1 - s) R
    (R = R_a + R_b: shapes moved at most e come at most e nearer), so at least (d_m + d_(m+1) - R) / 2
    anywhere in it. An interval whose bound is under the clearance is halved (each half has half the
    reach) and its middle measured, again and again, until each piece is shown clear, a pose under the
    clearance is found (a proven breach: the nearest found is reported, at its fractional sample), or
    `max_halvings` halvings leave a piece not shown clear (a breach not proven: never passed). The
    clearance must be positive: then two shapes cannot pass through each other unseen either.
    """
    q_a, q_b = a._q(q_a), b._q(q_b)
    if len(q_a) != len(q_b):
        raise CollisionError(f"q_b: {len(q_b)} samples for the {len(q_a)} of q_a")
    if not clearance > 0:
        raise CollisionError(f"clearance: must be positive, got {clearance}")
    M = len(q_a)
    held_a, held_b = held_cubes(payload_a, M), held_cubes(payload_b, M)
    # (M-1,) m: the bodies' largest reach, each over its shapes (a pair's is at most the sum)
    reach_a = motion_reach(a, q_a, payload_a, held_a).max(axis=1, initial=0.0)
    reach = reach_a + motion_reach(b, q_b, payload_b, held_b).max(axis=1, initial=0.0)
    around = np.maximum(np.append(reach, 0.0), np.insert(reach, 0, 0.0))  # per sample, its intervals' largest
    posed_a, posed_b = a._posed(q_a, payload_a), b._posed(q_b, payload_b)
    d, ia, ib = _nearest(posed_a, posed_b, clearance + around)
    if M and float(d.min()) < clearance:
        m = int(np.argmin(d))
        names = (posed_a.name(int(ia[m]), m), posed_b.name(int(ib[m]), m))
        breach = Breach(distance=float(d[m]), at=float(m), until=float(m), shapes=names, proven=True)
        return SweptClearance(breach=breach, intervals=max(M - 1, 0), subdivided=0, evaluations=0)
    if M < 2:
        return SweptClearance(breach=None, intervals=0, subdivided=0, evaluations=0)

    def measure(m: np.ndarray, s: np.ndarray, exact_below: np.ndarray) -> tuple[np.ndarray, Any]:
        return _between(a, q_a, payload_a, held_a, b, q_b, payload_b, held_b, (m, s), exact_below)

    def names_at(posed: Any, k: int) -> tuple[str, str]:
        pa, pb, i, j = posed
        return pa.name(int(i[k]), k), pb.name(int(j[k]), k)

    found: list[Breach] = []
    evaluations = 0
    d0, d1 = d[:-1].copy(), d[1:].copy()
    # where a cube is gripped or released between two samples, the interval carries it at both ends
    changes = np.flatnonzero(held_a.changes | held_b.changes)
    for end, dist in ((0.0, d0), (1.0, d1)):
        if len(changes):
            got, posed = measure(changes, np.full(len(changes), end), clearance + reach[changes])
            evaluations += len(changes)
            dist[changes] = got
            for k in np.flatnonzero(got < clearance).tolist():
                at = float(changes[k]) + end
                found.append(
                    Breach(distance=float(got[k]), at=at, until=at, shapes=names_at(posed, k), proven=True)
                )
    clash = held_a.clash | held_b.clash
    bound = (d0 + d1 - reach) / 2
    todo = np.flatnonzero((bound < clearance) & ~clash & (np.minimum(d0, d1) >= clearance))
    subdivided = len(todo) + int(clash.sum())
    unproven: list[tuple[float, float, float]] = [
        (float(m), float(m) + 1, -math.inf) for m in np.flatnonzero(clash)
    ]
    m_p, lo, hi = todo, np.zeros(len(todo)), np.ones(len(todo))
    d_lo, d_hi = d0[todo], d1[todo]
    for _ in range(max_halvings):
        if not len(m_p):
            break
        mid = (lo + hi) / 2
        half = (hi - lo) / 2 * reach[m_p]  # each half's reach
        d_mid, posed = measure(m_p, mid, clearance + half)
        evaluations += len(m_p)
        close = d_mid < clearance
        for k in np.flatnonzero(close).tolist():
            at = float(m_p[k] + mid[k])
            found.append(Breach(distance=float(d_mid[k]), at=at, until=at, shapes=names_at(posed, k), proven=True))
        left = ~close & ((d_lo + d_mid - half) / 2 < clearance)
        right = ~close & ((d_mid + d_hi - half) / 2 < clearance)
        m_p = np.concatenate([m_p[left], m_p[right]])
        lo, hi = np.concatenate([lo[left], mid[right]]), np.concatenate([mid[left], hi[right]])
        d_lo, d_hi = np.concatenate([d_lo[left], d_mid[right]]), np.concatenate([d_mid[left], d_hi[right]])
    if found:
        breach = min(found, key=lambda x: (x.distance, x.at))
        return SweptClearance(breach=breach, intervals=M - 1, subdivided=subdivided, evaluations=evaluations)
    bounds = (d_lo + d_hi - (hi - lo) * reach[m_p]) / 2
    unproven += [(float(m + x), float(m + y), float(z)) for m, x, y, z in zip(m_p, lo, hi, bounds, strict=True)]
    if not unproven:
        return SweptClearance(breach=None, intervals=M - 1, subdivided=subdivided, evaluations=evaluations)
    unproven.sort()
    start, until, lowest = unproven[0]
    for x, y, z in unproven[1:]:  # the first stretch, with the pieces that continue it
        if x > until:
            break
        until, lowest = max(until, y), min(lowest, z)
    ends = np.array([start, until])
    m_end = np.minimum(np.floor(ends), M - 2).astype(int)
    dist, posed = measure(m_end, ends - m_end, np.full(2, math.inf))
    breach = Breach(
        distance=lowest, at=start, until=until, shapes=names_at(posed, int(np.argmin(dist))), proven=False
    )
    return SweptClearance(breach=breach, intervals=M - 1, subdivided=subdivided, evaluations=evaluations)
