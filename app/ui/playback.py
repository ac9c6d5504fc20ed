"""Playback of a planned cycle: the arm's joints and every cube's pose at any time t, from arrays alone.

Cubes ride the belt until gripped, follow the tool (by FK of the sampled trajectory) until released,
fall into a slot of their bin, and cubes nobody picks vanish when they pass the belt's end. Everything
that needs kinematics is computed once, when the playback is built (in the planning worker), so the
playback loop only indexes arrays and never touches the problem's non-thread-safe solvers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.problem import Problem
from app.simulate import Event, Simulation

GRAVITY = 9.81  # m/s^2: a released cube drops freely into its bin
BIN_WALL = 0.004  # m: wall and floor thickness of the drawn bins (cubes rest on the floor)
SLOT_PITCH = 1.15  # slot spacing in a bin, in cube sizes
END_MARGIN = 1.0  # s: the playback runs this long past the last thing that happens

BELT, CARRIED, FALLING, IN_BIN, GONE = "belt", "carried", "falling", "in_bin", "gone"


def wxyz_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) wxyz of a rotation matrix (3, 3)."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    wxyz = np.array(q)
    wxyz /= np.linalg.norm(wxyz)
    return wxyz if wxyz[0] >= 0 else -wxyz


@dataclass(frozen=True, kw_only=True)
class CubePoses:
    """Every cube at one instant: state (BELT, CARRIED, FALLING, IN_BIN, GONE), centre (N, 3) m, wxyz (N, 4)."""

    state: tuple[str, ...]
    p_world: np.ndarray
    wxyz: np.ndarray

    @property
    def visible(self) -> np.ndarray:
        return np.array([s != GONE for s in self.state], dtype=bool)


@dataclass(frozen=True, kw_only=True)
class Carry:
    """One picked cube's journey: gripped at t_grip, released at t_release over `bin`, resting at `slot`."""

    cube: int
    bin: int
    t_grip: float
    t_release: float
    slot: np.ndarray  # (3,) m: its resting centre in the bin
    p_release: np.ndarray  # (3,) m: its centre when the tool lets go
    R_release: np.ndarray  # (3, 3): its orientation from then on
    t_land: float


def bin_slots(problem: Problem, b: int, count: int) -> np.ndarray:
    """Resting centres (count, 3) m of the first `count` cubes dropped into bin b: a grid, layer on layer."""
    bn = problem.scene.bins[b]
    size = max(c.size for c in problem.scene.cubes)
    pitch = SLOT_PITCH * size
    inner = bn.size_xyz[:2] - 2 * BIN_WALL
    cols = max(1, int(inner[0] // pitch))
    rows = max(1, int(inner[1] // pitch))
    bottom = float(bn.center_xyz[2] - bn.size_xyz[2] / 2 + BIN_WALL)
    # Fill from the middle outwards, so a few cubes sit where the tool lets them go.
    cells = sorted(
        ((r, c) for r in range(rows) for c in range(cols)),
        key=lambda rc: (abs(rc[0] - (rows - 1) / 2) + abs(rc[1] - (cols - 1) / 2), rc),
    )
    out = np.zeros((count, 3))
    for k in range(count):
        layer, cell = divmod(k, len(cells))
        r, c = cells[cell]
        out[k] = [
            bn.center_xyz[0] + (c - (cols - 1) / 2) * pitch,
            bn.center_xyz[1] + (r - (rows - 1) / 2) * pitch,
            bottom + size / 2 + layer * size,
        ]
    return out


class Playback:
    """Where the arm and the cubes are at any time of one cycle; `sim` None means no plan (the belt alone)."""

    def __init__(self, problem: Problem, sim: Simulation | None) -> None:
        scene = problem.scene
        self.n_cubes = len(scene.cubes)
        self._scene = scene
        self._leave = np.array([scene.leave_time(i) for i in range(self.n_cubes)])
        self.sizes = np.array([c.size for c in scene.cubes])
        if sim is None:
            self.t = np.zeros(1)
            self.q = problem.robot.home_q[None, :].copy()
            self.dt = 0.01
        else:
            self.t, self.q, self.dt = np.asarray(sim.t), np.asarray(sim.q), float(sim.dt)
        self.carries: dict[int, Carry] = {}
        self._p_tool: dict[int, np.ndarray] = {}  # sample index -> tool position, carry intervals only
        self._R_tool: dict[int, np.ndarray] = {}
        self._R_grip: dict[int, np.ndarray] = {}  # cube -> tool orientation when it was gripped
        if sim is not None:
            self._build_carries(problem, sim)
        last = max([float(self.t[-1]), *(c.t_land for c in self.carries.values())])
        unpicked = [self._leave[i] for i in range(self.n_cubes) if i not in self.carries]
        self.t_end = float(max([last, *unpicked]) + END_MARGIN)

    def _build_carries(self, problem: Problem, sim: Simulation) -> None:
        grips = {e.cube: e.t for e in sim.events if e.kind == "grip"}
        releases: list[tuple[Event, int]] = []  # each release with the bin it drops into
        for e in sim.events:
            if e.kind == "release":
                assert e.bin is not None, "simulate() gives every release its bin"
                releases.append((e, int(e.bin)))
        per_bin: dict[int, int] = {}
        for _, b in releases:
            per_bin[b] = per_bin.get(b, 0) + 1
        slots = {b: bin_slots(problem, b, n) for b, n in per_bin.items()}
        used = dict.fromkeys(per_bin, 0)
        for e, b in sorted(releases, key=lambda eb: eb[0].t):
            i = e.cube
            t_grip = grips[i]
            for n in range(self._index(t_grip), self._index(e.t) + 2):
                n = min(n, len(self.q) - 1)
                if n not in self._p_tool:
                    T = problem.kin.fk(self.q[n])
                    self._p_tool[n], self._R_tool[n] = T[:3, 3].copy(), T[:3, :3].copy()
            R_grip = self._R_grip[i] = self._R_tool[self._index(t_grip)]
            p_rel = self._carried_position(i, e.t)
            R_rel = self._R_tool[self._index(e.t)] @ R_grip.T
            slot = slots[b][used[b]]
            used[b] += 1
            drop = max(0.0, float(p_rel[2] - slot[2]))
            self.carries[i] = Carry(
                cube=i,
                bin=b,
                t_grip=float(t_grip),
                t_release=float(e.t),
                slot=slot,
                p_release=p_rel,
                R_release=R_rel,
                t_land=float(e.t) + math.sqrt(2.0 * drop / GRAVITY),
            )

    # ----------------------------------------------------------------------------------------- queries
    def _index(self, t: float) -> int:
        """Sample index at or just before time t (s), clamped to the trajectory."""
        return int(np.clip(math.floor(t / self.dt + 1e-9), 0, len(self.t) - 1))

    def q_at(self, t: float) -> np.ndarray:
        """Joints (4,) at time t (s): linear between samples, held at the ends."""
        if len(self.t) == 1 or t <= 0:
            return self.q[0].copy()
        n = self._index(t)
        if n >= len(self.t) - 1:
            return self.q[-1].copy()
        w = (t - self.t[n]) / self.dt
        return (1.0 - w) * self.q[n] + w * self.q[n + 1]

    def tool_position(self, t: float) -> np.ndarray:
        """Tool position (3,) m at time t inside a carry interval (FK of the samples, linear between)."""
        n = self._index(t)
        a = self._p_tool[n]
        b = self._p_tool.get(n + 1, a)
        w = float(np.clip((t - n * self.dt) / self.dt, 0.0, 1.0))
        return (1.0 - w) * a + w * b

    def _carried_position(self, i: int, t: float) -> np.ndarray:
        """Centre of cube i held by the tool: half its size below the suction cup, along the tool's z axis."""
        R = self._R_tool[self._index(t)]
        return self.tool_position(t) + R[:, 2] * self.sizes[i] / 2

    def cube_poses(self, t: float) -> CubePoses:
        """Every cube's state, centre and orientation at time t (s)."""
        n = self.n_cubes
        p = self._scene.p_world_cubes(t)
        wxyz = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        state = [BELT] * n
        for i in range(n):
            c = self.carries.get(i)
            if c is None or t < c.t_grip:
                if t >= self._leave[i]:
                    state[i] = GONE
                continue
            if t < c.t_release:
                state[i] = CARRIED
                p[i] = self._carried_position(i, t)
                wxyz[i] = wxyz_from_matrix(self._R_tool[self._index(t)] @ self._R_grip[i].T)
                continue
            wxyz[i] = wxyz_from_matrix(c.R_release)
            if t < c.t_land:
                state[i] = FALLING
                tau = t - c.t_release
                u = tau / (c.t_land - c.t_release)
                p[i, :2] = (1.0 - u) * c.p_release[:2] + u * c.slot[:2]
                p[i, 2] = c.p_release[2] - 0.5 * GRAVITY * tau**2
            else:
                state[i] = IN_BIN
                p[i] = c.slot
        return CubePoses(state=tuple(state), p_world=p, wxyz=wxyz)
