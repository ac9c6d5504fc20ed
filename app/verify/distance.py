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
found. Distances are signed, as coal gives them: negative where two shapes overlap.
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
    """Where two robots come closest: signed distance (m), the sample, and the two shapes' names."""

    distance: float
    sample: int
    shape_a: str
    shape_b: str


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


def _placed(body: RobotBody, q: np.ndarray, carried: Carried | None) -> _Placed:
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


def closest_approach(
    a: RobotBody,
    q_a: np.ndarray,
    b: RobotBody,
    q_b: np.ndarray,
    *,
    below: float,
    carried_a: Carried | None = None,
    carried_b: Carried | None = None,
) -> Approach | None:
    """Where robots a and b come closest, if closer than `below` m: at joint samples q_a (M, n_a), q_b (M, n_b).

    None when no two shapes come within `below`. Of equally close approaches the first sample's is
    given. A cube a robot carries counts as part of it.
    """
    if len(q_a) != len(q_b):
        raise DistanceError(f"{b.name}: q: {len(q_b)} samples for the {len(q_a)} of {a.name}")
    pa, pb = _placed(a, q_a, carried_a), _placed(b, q_b, carried_b)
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
    return Approach(distance=best[0], sample=best[1], shape_a=best_names[0], shape_b=best_names[1])
