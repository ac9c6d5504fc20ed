"""Closed-form kinematics of the built-in robot classes: exact IK along a whole path at once, vectorised FK.

placo solves one target at a time by iteration, about 200 us each, and a line walks every new cube path
twice, a hundred targets a walk. SCARA (R R P R), the Cartesian gantry (P P P R) and the palletising arm
(base yaw, a planar two-link, the wrist kept level) have exact solutions, here in numpy over every target of
a path at once. Their constants are the URDF's joint origins and axes, read when the robot loads; a URDF
whose chain has not the structure its solver needs is refused then (`StructureMismatch`), so a user's robot
naming a solver it does not fit fails at once, not with wrong joints.

The walk (`walk`) reproduces placo's (app.world.kinematics): the valid solution nearest home where it
starts, then along the path the one nearest the pose extrapolated from the last two, out to the first
point out of reach at each end. Where placo's iterative answer is not the exact one, the point is placo's
to answer: near a singular boundary (full stretch, folded, a target on the base axis) placo converges
slowly and stops inside its 1e-7 m tolerance, up to 1e-3 rad off the exact joints, and it accepts targets
up to 1e-7 m past full stretch; a joint just past its limit placo holds at the limit, and may still accept
the target within its tolerance. Elsewhere the two differ by placo's own accuracy: 1e-12 rad for the SCARA
and the gantry away from the reach boundary, up to 1e-8 rad near it and up to 1e-7 rad for the arm, whose
placo solves stop short of the exact answer.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

IK_SOLVERS = ("scara", "cartesian", "palletiser", "placo")  # robot.json "ik"; "placo" is the default
STRUCTURE_TOL = 1e-9  # a URDF number this close to its structural value (0, or a unit axis) has it
# Near a singular boundary (an elbow stretched out or folded) placo converges slowly and stops inside its
# 1e-7 m tolerance. Worst of 20-40 random targets, its joints are off the exact ones on scara4 by 7.7e-4
# rad at full stretch, 1.7e-7 rad with the elbow 0.01 rad from it, 5.7e-8 at 0.02, 3.6e-10 at 0.03; on
# arm4, folded, by 2.5e-4 rad at 0.001 rad, 6.2e-7 at 0.01, 1.7e-7 at 0.02. With the elbow within this
# angle of one, placo answers.
ELBOW_BAND_RAD = 0.02
# placo accepts a target up to its 1e-7 m tolerance past full stretch; this far past, nothing reaches it.
BEYOND_M = 1e-6
AXIS_BAND_M = 1e-3  # a tool this close to the base's yaw axis (any yaw reaches it): placo answers
# A joint past its limit by at most this (rad or m) is held at the limit by placo, which may still accept
# the target within 1e-7 m: placo answers. Further past, neither finds it.
LIMIT_BAND = 1e-5
LIMIT_TOL = 1e-9  # placo's own "inside the limits" tolerance

PlacoIK = Callable[[int, "np.ndarray | None"], "np.ndarray | None"]  # (point index, seed) -> joints or None
Seeds = Callable[[int], list[np.ndarray]]  # point index -> placo's geometric seeds for its target


class StructureMismatch(ValueError):
    """A URDF's chain has not the structure a closed-form solver needs (the message says what differs)."""


@dataclass(frozen=True)
class ChainJoint:
    """One actuated joint from the URDF's root to the tool, with the fixed joints before it folded in."""

    name: str
    kind: str  # "R" (revolute, continuous) or "P" (prismatic)
    origin: np.ndarray  # (4, 4) parent frame -> this joint's frame at zero
    axis: np.ndarray  # (3,) in this joint's frame
    index: int  # its place in the robot's joint vector


def serial_chain(urdf: Any, tool_frame: str, joint_names: Sequence[str]) -> tuple[list[ChainJoint], np.ndarray]:
    """The actuated joints from the URDF's root to `tool_frame` in order, and the fixed (4, 4) after the last."""
    by_child = {j.child: j for j in urdf.robot.joints}
    path: list[Any] = []
    link = tool_frame
    while link in by_child and len(path) <= len(by_child):
        path.append(by_child[link])
        link = by_child[link].parent
    pending = np.eye(4)
    chain: list[ChainJoint] = []
    for j in reversed(path):
        origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        if j.mimic is not None:
            raise StructureMismatch(f"joint {j.name} mimics another")
        if j.type == "fixed":
            pending = pending @ origin
            continue
        if j.type not in ("revolute", "continuous", "prismatic") or j.name not in joint_names:
            raise StructureMismatch(f"joint {j.name} is {j.type}")
        axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        kind = "P" if j.type == "prismatic" else "R"
        chain.append(ChainJoint(j.name, kind, pending @ origin, axis, list(joint_names).index(j.name)))
        pending = np.eye(4)
    if len(chain) != len(joint_names):
        raise StructureMismatch(f"the tool hangs from {len(chain)} of the {len(joint_names)} joints")
    return chain, pending


def _kinds(chain: list[ChainJoint]) -> str:
    return ", ".join("prismatic" if j.kind == "P" else "revolute" for j in chain)


def _sign_along(v: np.ndarray, direction: np.ndarray) -> int:
    """+1 or -1 when `v` is the unit `direction` or its opposite, else 0."""
    for s in (1, -1):
        if np.abs(v - s * direction).max() <= STRUCTURE_TOL:
            return s
    return 0


def _yaw_only(R: np.ndarray) -> float | None:
    """The angle of a rotation about z, None when R turns z away."""
    if abs(R[2, 2] - 1.0) > STRUCTURE_TOL or np.abs(R[2, :2]).max() > STRUCTURE_TOL:
        return None
    return math.atan2(R[1, 0], R[0, 0])


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


Z = np.array([0.0, 0.0, 1.0])


class Solver:
    """A closed-form solver: every target of a path at once, each branch of the solution apart."""

    kind: str
    branches: int = 1
    wrapped: tuple[int, ...] = ()  # joint indices (robot order) of solved revolute joints: angles modulo 2 pi
    held: int | None = None  # a joint the tool's position does not depend on (a wrist yaw): kept where it is
    limit_slack = 0.0  # a solution this far past a limit is clipped to it (placo's own tolerance)
    limit_band = LIMIT_BAND  # past a limit by up to this more: placo answers (0: never)

    def solve(self, p: np.ndarray, hold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K, B, 4) joints per branch for targets p (K, 3) in the base frame (principal angles, the held
        joint at `hold`); (K,) out of reach; (K,) near a singular boundary (ELBOW_BAND_RAD, AXIS_BAND_M)."""
        raise NotImplementedError


class ScaraIK(Solver):
    """R R P R about vertical axes: two horizontal links, a vertical quill, a wrist yaw the position ignores."""

    kind = "scara"
    branches = 2

    def __init__(self, chain: list[ChainJoint], tail: np.ndarray) -> None:
        if [j.kind for j in chain] != ["R", "R", "P", "R"]:
            raise StructureMismatch(f"needs revolute, revolute, prismatic, revolute joints; found {_kinds(chain)}")
        betas, signs = [], []
        for j in chain:
            beta = _yaw_only(j.origin[:3, :3])
            sign = _sign_along(j.axis, Z)
            if beta is None or sign == 0:
                raise StructureMismatch(
                    f"joint {j.name} does not {'move along' if j.kind == 'P' else 'turn about'} z"
                )
            betas.append(beta)
            signs.append(sign)
        if np.abs(tail[:3, :3] @ Z + Z).max() > STRUCTURE_TOL:
            raise StructureMismatch("the tool's z axis does not point down")
        if np.abs(tail[:2, 3]).max() > STRUCTURE_TOL:
            raise StructureMismatch(f"the tool is off joint {chain[3].name}'s axis")
        t = [complex(j.origin[0, 3], j.origin[1, 3]) for j in chain]
        self.c1 = t[0]
        self.A1 = t[1]
        self.A2 = t[2] + cmath.exp(1j * betas[2]) * t[3]
        self.a1, self.a2 = abs(self.A1), abs(self.A2)
        if min(self.a1, self.a2) <= STRUCTURE_TOL:
            raise StructureMismatch("a horizontal link has zero length")
        self.z0 = float(sum(j.origin[2, 3] for j in chain) + tail[2, 3])
        self.betas, self.signs = betas, signs
        self.idx = [j.index for j in chain]
        self.wrapped = (self.idx[0], self.idx[1])
        self.held = self.idx[3]

    def solve(self, p: np.ndarray, hold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        W = p[:, 0] + 1j * p[:, 1] - self.c1
        rho = np.abs(W)
        a1, a2 = self.a1, self.a2
        c = (rho**2 - a1**2 - a2**2) / (2 * a1 * a2)
        far = (rho > a1 + a2 + BEYOND_M) | (rho < abs(a1 - a2) - BEYOND_M)
        near = (np.abs(c) >= math.cos(ELBOW_BAND_RAD)) & ~far
        elbow = np.arccos(np.clip(c, -1.0, 1.0))
        alpha = np.angle(self.A1) - np.angle(self.A2)
        q = np.empty((len(p), 2, 4))
        for b, e in enumerate((1.0, -1.0)):
            theta = e * elbow + alpha  # = beta2 + s2 q2
            psi = np.angle(W) - np.angle(self.A1 + np.exp(1j * theta) * self.A2)  # = beta1 + s1 q1
            q[:, b, self.idx[0]] = self.signs[0] * _wrap(psi - self.betas[0])
            q[:, b, self.idx[1]] = self.signs[1] * _wrap(theta - self.betas[1])
        q[:, :, self.idx[2]] = (self.signs[2] * (p[:, 2] - self.z0))[:, None]
        q[:, :, self.idx[3]] = hold
        return q, far, near


class CartesianIK(Solver):
    """P P P R: three independent prismatic axes, then a tool yaw about z that the position ignores."""

    kind = "cartesian"
    # placo takes the exact answer as its seed and refuses it past a limit by more than 1e-9: no band.
    limit_slack = LIMIT_TOL
    limit_band = 0.0

    def __init__(self, chain: list[ChainJoint], tail: np.ndarray) -> None:
        if [j.kind for j in chain] != ["P", "P", "P", "R"]:
            raise StructureMismatch(
                f"needs prismatic, prismatic, prismatic, revolute joints; found {_kinds(chain)}"
            )
        T = np.eye(4)
        axes = []
        for j in chain:
            T = T @ j.origin
            axes.append(T[:3, :3] @ j.axis)  # a prismatic joint does not turn what follows it
        A = np.array(axes[:3]).T
        if abs(np.linalg.det(A)) <= 1e-6:
            raise StructureMismatch("its three prismatic axes are not independent")
        if _sign_along(axes[3], Z) == 0:
            raise StructureMismatch(f"joint {chain[3].name} does not turn about z")
        local = chain[3].axis / np.linalg.norm(chain[3].axis)
        if np.linalg.norm(tail[:3, 3] - (tail[:3, 3] @ local) * local) > STRUCTURE_TOL:
            raise StructureMismatch(f"the tool is off joint {chain[3].name}'s axis")
        if np.abs((T @ tail)[:3, :3] @ Z + Z).max() > STRUCTURE_TOL:
            raise StructureMismatch("the tool's z axis does not point down")
        self.p0 = (T @ tail)[:3, 3]
        self.A_inv = np.linalg.inv(A)
        self.idx = [j.index for j in chain]
        self.held = self.idx[3]

    def solve(self, p: np.ndarray, hold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.empty((len(p), 1, 4))
        q[:, 0, self.idx[:3]] = (p - self.p0) @ self.A_inv.T
        q[:, 0, self.idx[3]] = hold
        none = np.zeros(len(p), dtype=bool)
        return q, none, none


class PalletiserIK(Solver):
    """Base yaw about z, then three parallel horizontal axes: a planar two-link and a wrist kept level."""

    kind = "palletiser"
    branches = 2

    def __init__(self, chain: list[ChainJoint], tail: np.ndarray) -> None:
        if [j.kind for j in chain] != ["R", "R", "R", "R"]:
            raise StructureMismatch(f"needs four revolute joints; found {_kinds(chain)}")
        j1, pitch = chain[0], chain[1:]
        beta1 = _yaw_only(j1.origin[:3, :3])
        s1 = _sign_along(j1.axis, Z)
        if beta1 is None or s1 == 0:
            raise StructureMismatch(f"joint {j1.name} does not turn about z")
        u = pitch[0].axis / np.linalg.norm(pitch[0].axis)
        if abs(u @ Z) > STRUCTURE_TOL:
            raise StructureMismatch(f"joint {pitch[0].name} does not turn about a horizontal axis")
        signs = [1]
        for j in pitch:
            if np.abs(j.origin[:3, :3] - np.eye(3)).max() > STRUCTURE_TOL:
                raise StructureMismatch(f"joint {j.name}'s origin turns its frame")
        for j in pitch[1:]:
            s = _sign_along(j.axis, u)
            if s == 0:
                raise StructureMismatch(f"joint {j.name} is not parallel to joint {pitch[0].name}")
            signs.append(s)
        f = np.cross(u, Z)  # the arm's forward direction in its plane

        def plane(v: np.ndarray) -> complex:
            return complex(v @ f, v @ Z)

        offsets = [j.origin[:3, 3] for j in pitch] + [tail[:3, 3]]
        if abs(sum(v @ u for v in offsets)) > STRUCTURE_TOL:
            raise StructureMismatch("the arm's plane does not pass through the base axis")
        down = tail[:3, :3] @ Z
        if abs(down @ u) > STRUCTURE_TOL:
            raise StructureMismatch("the tool cannot point down")
        self.phi = cmath.phase(plane(down)) + math.pi / 2  # total pitch that turns the tool's z straight down
        self.P2, self.T3, self.T4, self.Tt = (plane(v) for v in offsets)
        self.l3, self.l4 = abs(self.T3), abs(self.T4)
        if min(self.l3, self.l4) <= STRUCTURE_TOL:
            raise StructureMismatch("a link of the arm has zero length")
        self.c1 = complex(j1.origin[0, 3], j1.origin[1, 3])
        self.h1 = float(j1.origin[2, 3])
        self.f_angle = math.atan2(f[1], f[0])
        self.beta1, self.signs = beta1, [s1, *signs]
        self.idx = [j.index for j in chain]
        self.wrapped = tuple(self.idx)

    def solve(self, p: np.ndarray, hold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        D = p[:, 0] + 1j * p[:, 1] - self.c1
        rho = np.abs(D)
        W = rho + 1j * (p[:, 2] - self.h1) - self.P2 - cmath.exp(-1j * self.phi) * self.Tt
        w = np.abs(W)
        l3, l4 = self.l3, self.l4
        c = (w**2 - l3**2 - l4**2) / (2 * l3 * l4)
        far = (w > l3 + l4 + BEYOND_M) | (w < abs(l3 - l4) - BEYOND_M)
        near = ((np.abs(c) >= math.cos(ELBOW_BAND_RAD)) | (rho <= AXIS_BAND_M)) & ~far
        elbow = np.arccos(np.clip(c, -1.0, 1.0))
        delta = cmath.phase(self.T3 * self.T4.conjugate())
        psi = np.angle(D) - self.f_angle  # = beta1 + s1 q1
        q = np.empty((len(p), 2, 4))
        for b, e in enumerate((1.0, -1.0)):
            th3 = e * elbow - delta
            th2 = np.angle(self.T3 + np.exp(-1j * th3) * self.T4) - np.angle(W)
            th4 = self.phi - th2 - th3
            q[:, b, self.idx[0]] = self.signs[0] * _wrap(psi - self.beta1)
            q[:, b, self.idx[1]] = self.signs[1] * _wrap(th2)
            q[:, b, self.idx[2]] = self.signs[2] * _wrap(th3)
            q[:, b, self.idx[3]] = self.signs[3] * _wrap(th4)
        return q, far, near


def closed_form_solver(kind: str, urdf: Any, tool_frame: str, joint_names: Sequence[str]) -> Solver:
    """The closed-form solver `kind` (one of IK_SOLVERS but "placo") for this URDF; StructureMismatch if it
    does not fit."""
    chain, tail = serial_chain(urdf, tool_frame, joint_names)
    if kind == "scara":
        return ScaraIK(chain, tail)
    if kind == "cartesian":
        return CartesianIK(chain, tail)
    if kind == "palletiser":
        return PalletiserIK(chain, tail)
    raise ValueError(f"no closed-form solver {kind!r}")


# ------------------------------------------------------------------------------------------ the walk
class PathSolutions:
    """Every target of one path solved at once, and placo's choices among the solutions emulated.

    A placo solve started from a pose ends on the solution nearest it (branch and whole turns), or stalls
    when that one lies past a limit. `point` follows placo's `ik`: the warm start first, then each of its
    geometric seeds (`seeds(k)`), keeping the solution nearest the warm start (home without one).
    """

    def __init__(
        self,
        solver: Solver,
        p: np.ndarray,
        home: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        placo: PlacoIK,
        seeds: Seeds,
    ) -> None:
        self.solver, self.home, self.lower, self.upper = solver, home, lower, upper
        self.placo, self.seeds = placo, seeds
        self.jw = np.array(solver.wrapped, dtype=int)
        # limits inside one turn (with room for the band) hold one value of each angle, the principal one:
        # no turns to follow
        edge = np.pi - solver.limit_band
        self.turns = bool((lower[self.jw] < -edge).any() or (upper[self.jw] > edge).any())
        held = solver.held
        # placo clips its seed to the limits; a joint the position ignores keeps the seed's value, and every
        # seed of a walk holds it where home has it
        self.hold = 0.0 if held is None else float(np.clip(home[held], lower[held], upper[held]))
        self.q, self.far, near = solver.solve(p, self.hold)
        band = solver.limit_band
        if band > 0:
            # some branch, turned by whole turns or not, just past a limit: placo may hold it there and
            # accept the target within its tolerance
            below, above = lower - self.q, self.q - upper
            if self.turns:
                below[..., self.jw] %= 2 * np.pi
                above[..., self.jw] %= 2 * np.pi
            past = ((below > 0) & (below <= band)) | ((above > 0) & (above <= band))
            near |= past.any(axis=(1, 2))
        self.near = near
        self.plain = ~self.far & ~near  # the closed form answers here
        slack = solver.limit_slack
        # (K, B) the branch inside the limits, in its only value (without turns to follow)
        self.inside = np.asarray(((self.q >= lower - slack) & (self.q <= upper + slack)).all(axis=2))

    def point(self, k: int, seed: np.ndarray | None) -> np.ndarray | None:
        """What placo's `ik(p[k], seed)` gives: the warm start's solution, else the geometric seeds' nearest."""
        if self.near[k]:
            return self.placo(k, seed)
        if self.far[k] or not (self.turns or self.inside[k].any()):
            return None
        if seed is not None:
            q = self._from(k, seed)
            if q is not None:
                return q
        ref = self.home if seed is None else seed
        best, best_d = None, math.inf
        for start in self.seeds(k):
            q = self._from(k, start)
            if q is not None:
                d = float(np.linalg.norm(q - ref))
                if d < best_d:
                    best, best_d = q, d
        return best

    def _from(self, k: int, start: np.ndarray) -> np.ndarray | None:
        """The solution at k a placo solve from `start` ends on: the nearest one, None if past a limit."""
        s = np.minimum(np.maximum(start, self.lower), self.upper)
        cands = self.q[k]  # (B, 4)
        if self.turns:
            jw = self.jw
            cands = cands.copy()
            cands[:, jw] += 2 * np.pi * np.round((s[jw] - cands[:, jw]) / (2 * np.pi))
        q = cands[int(np.argmin(((cands - s) ** 2).sum(axis=1)))].copy()
        slack = self.solver.limit_slack
        if (q < self.lower - slack).any() or (q > self.upper + slack).any():
            return None
        return np.clip(q, self.lower, self.upper) if slack else q

    def run(self, q: np.ndarray, k: int, step: int, k_start: int) -> int:
        """Fill q from k (solved) in direction `step` while placo's warm start would stay on q[k]'s branch;
        the last index filled. One vectorised pass; the point that stops it is left to `point`."""
        ks = np.arange(k + 1, len(self.q)) if step > 0 else np.arange(k - 1, -1, -1)
        if len(ks) == 0:
            return k
        jw = self.jw
        here = self.q[k]  # (B, 4)
        gap = np.abs(here - q[k])
        gap[:, jw] = np.abs(_wrap(here[:, jw] - q[k][jw]))
        b = int(np.argmin(gap.sum(axis=1)))
        run = self.q[ks, b]
        if self.turns:  # whole turns followed from q[k], as a warm start does
            steps = _wrap(np.diff(run[:, jw], axis=0, prepend=q[k][None, jw]))
            run[:, jw] = q[k][jw] + np.cumsum(steps, axis=0)
        slack = self.solver.limit_slack
        ok = self.plain[ks] & (run >= self.lower - slack).all(axis=1) & (run <= self.upper + slack).all(axis=1)
        if slack:
            run = np.clip(run, self.lower, self.upper)
        if self.solver.branches > 1:
            # placo's warm start is the last pose extrapolated one step (plain from the walk's start point):
            # where the other branch lies nearer it, placo may converge there
            prev = np.concatenate([q[k][None], run[:-1]])
            prev2 = np.concatenate(
                [q[k - step][None] if (k - step - k_start) * step >= 0 else q[k][None], q[k][None], run[:-2]]
            )[: len(ks)]
            extrapolate = ((ks - 2 * step - k_start) * step >= 0)[:, None]
            seed = np.clip(np.where(extrapolate, 2 * prev - prev2, prev), self.lower, self.upper)
            d_run = ((run - seed) ** 2).sum(axis=1)
            for other in range(self.solver.branches):
                if other != b:
                    alt = self.q[ks, other]
                    alt[:, jw] = run[:, jw] + _wrap(alt[:, jw] - run[:, jw])
                    ok &= d_run <= ((alt - seed) ** 2).sum(axis=1)
        n = int(np.argmin(ok)) if not ok.all() else len(ks)
        q[ks[:n]] = run[:n]
        return int(ks[n - 1]) if n else k


def walk(
    solver: Solver,
    p_base: np.ndarray,
    k_start: int,
    home: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    placo: PlacoIK,
    seeds: Seeds,
) -> tuple[np.ndarray, int, int]:
    """placo's walk along targets p_base (K, 3) from k_start (app.world.kinematics), in closed form.

    Returns (q (K, 4) with NaN outside the reachable run, first, last), (0, -1) when nothing is reachable.
    `placo(k, seed)` answers the points the closed form leaves to it; `seeds(k)` are placo's geometric seeds.
    """
    path = PathSolutions(solver, p_base, home, lower, upper, placo, seeds)
    K = len(p_base)
    q = np.full((K, 4), np.nan)
    q0 = path.point(k_start, None)
    if q0 is None:
        # the closest point may be inside an inner hole of the workspace: look along the whole line
        for k in range(0, K, 5):
            q0 = path.point(k, None)
            if q0 is not None:
                k_start = k
                break
        else:
            return q, 0, -1
    q[k_start] = q0
    ends = []
    for step in (1, -1):
        k = k_start
        while True:
            k = path.run(q, k, step, k_start)
            nxt = k + step
            if not 0 <= nxt < K:
                break
            seed = 2 * q[k] - q[k - step] if (k - step - k_start) * step >= 0 else q[k]
            qn = path.point(nxt, seed)
            if qn is None:
                break
            q[nxt] = qn
            k = nxt
        ends.append(k)
    return q, ends[1], ends[0]


# ------------------------------------------------------------------------------------------------ FK
class ChainFK:
    """FK of every link origin of a URDF tree in numpy, many poses at once, in the root's frame (placo's)."""

    def __init__(self, urdf: Any, joint_names: Sequence[str], frames: Sequence[str]) -> None:
        joints = {j.child: j for j in urdf.robot.joints}
        # per joint, parent first: (parent slot, child slot, origin R, origin t, kind, axis terms, joint index)
        self.steps: list[tuple[int, int, np.ndarray | None, np.ndarray, str, tuple[np.ndarray, ...], int]] = []
        slots: dict[str, int] = {urdf.base_link: 0}
        names = list(joint_names)

        def slot(link: str) -> int:
            if link not in slots:
                if link not in joints:
                    raise StructureMismatch(f"link {link} is not connected to the root")
                j = joints[link]
                parent = slot(j.parent)
                if j.mimic is not None or j.type not in ("fixed", "revolute", "continuous", "prismatic"):
                    raise StructureMismatch(f"joint {j.name} ({j.type}) is not supported")
                origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
                axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
                turn = origin[:3, :3].copy()
                to = origin[:3, 3].copy()
                Ro = None if np.array_equal(turn, np.eye(3)) else turn  # most origins do not turn: no product
                if j.type == "prismatic":
                    terms: tuple[np.ndarray, ...] = (
                        axis if Ro is None else Ro @ axis,
                    )  # as yourdfpy: along the axis as written
                elif j.type == "fixed":
                    terms = ()
                else:  # Rodrigues: R(q) = I + sin q K + (1 - cos q) K^2 about the unit axis
                    x, y, z = axis / np.linalg.norm(axis)
                    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
                    terms = (np.stack([K.ravel(), (K @ K).ravel()]),)  # (2, 9): [sin q, 1 - cos q] @ it
                index = -1 if j.type == "fixed" else names.index(j.name)
                slots[link] = len(slots)
                self.steps.append(
                    (
                        parent,
                        slots[link],
                        Ro,
                        to,
                        "P" if j.type == "prismatic" else "F" if j.type == "fixed" else "R",
                        terms,
                        index,
                    )
                )
            return slots[link]

        self.frame_slots = [slot(f) for f in frames]
        self.n_slots = len(slots)

    def origins(self, qs: np.ndarray) -> np.ndarray:
        """(N, F, 3) m origins of the frames for joint vectors qs (N, 4), in the root's frame."""
        N = len(qs)
        sc = np.stack([np.sin(qs), 1.0 - np.cos(qs)], axis=2)  # (N, 4, 2)
        eye = np.eye(3).ravel()
        # a frame no joint has moved yet stays one (3, 3) rotation and (3,) origin for every pose
        R: list[np.ndarray] = [np.eye(3)] * self.n_slots
        t: list[np.ndarray] = [np.zeros(3)] * self.n_slots
        for parent, child, Ro, to, kind, terms, index in self.steps:
            Rp = R[parent]
            Rpo = Rp if Ro is None else Rp @ Ro
            t[child] = t[parent] + Rp @ to
            if kind == "P":
                t[child] = t[child] + (Rp @ terms[0]) * qs[:, index, None]
                R[child] = Rpo
            elif kind == "R":
                R[child] = Rpo @ (sc[:, index] @ terms[0] + eye).reshape(N, 3, 3)
            else:
                R[child] = Rpo
        return np.stack([np.broadcast_to(t[f], (N, 3)) for f in self.frame_slots], axis=1)
