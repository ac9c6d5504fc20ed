"""Inverse kinematics with placo and forward kinematics with yourdfpy, for a tool pointing straight down.

This is the only module that imports placo. IK works in the robot's base frame; callers pass world-frame
targets and the robot's placement in the world. FK uses a different library on purpose: it is the
independent check of everything the IK produced. A robot whose robot.json names a closed form
(app.world.closed_form) walks whole paths (`ik_along`) with it: the joints placo's walk finds, at a tenth
to a fiftieth of the time a path. Single targets (`ik`: the pick and place waypoints of a program) stay
placo's.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict

import numpy as np

from app.world.closed_form import ChainFK, StructureMismatch, closed_form_solver, walk
from app.world.frames import T_world_base_from
from app.world.robot import Robot

# Convergence thresholds: tight, because sampled trajectories are differentiated twice.
IK_POSITION_TOL = 1e-7  # m
IK_AXIS_TOL = 1e-6  # |z_tool - z_down|, about the angle in rad
IK_MAX_ITERATIONS = 40
# A target out of reach stalls the solver at a fixed error: after IK_STALL_AFTER steps, an error that has
# not halved over the last IK_STALL_WINDOW steps gives up. Converging solves shrink it far faster (by
# 1e-5 for arm4, 0.11 for scara4 at worst over four steps, and converge within 8 steps, measured over
# every solve of random 20-cube scenes of their cells); a stalled one used to run all 40 steps.
IK_STALL_AFTER = 8
IK_STALL_WINDOW = 4
TOOL_DOWN_WORLD = np.array([0.0, 0.0, -1.0])
# Solved (target in the base frame, warm start) -> joints, shared by every Kinematics of one robot model:
# least recently used first out, so memory stays bounded (about 30 MB) over a run of any length.
IK_MEMO_SIZE = 100_000
_IK_MEMO: OrderedDict[tuple[object, ...], np.ndarray | None] = OrderedDict()
# Walked paths (`ik_along`) by (model, start index, every target in the base frame) -> (first, reachable
# joints): a line's programs rebuild every cube's path the run already walked, a hundred IK lookups each.
# Bounded by the bytes of the joints held, least recently used first out.
PATH_MEMO_BYTES = 64 * 2**20
_PATH_MEMO: OrderedDict[tuple[object, ...], tuple[int, np.ndarray]] = OrderedDict()
_path_memo_bytes = 0
# Both memos are shared by every thread (the browser page plans and simulates in worker threads): every
# look-up and update of them holds this lock, the solves themselves do not (two threads may solve the
# same key at once; both find the same joints, and the memo keeps one).
_MEMO_LOCK = threading.Lock()


def clear_memos() -> None:
    """Forget every solved target and walked path, of every robot (a benchmark times solves from cold)."""
    global _path_memo_bytes
    with _MEMO_LOCK:
        _IK_MEMO.clear()
        _PATH_MEMO.clear()
        _path_memo_bytes = 0


class Kinematics:
    """IK and FK of one robot at one placement. Holds solver state, so use one instance per thread."""

    def __init__(self, robot: Robot, base_xyz: np.ndarray, base_yaw: float) -> None:
        self.robot = robot
        self.T_world_base = T_world_base_from(np.asarray(base_xyz, dtype=float), float(base_yaw))
        self._R_base_world = self.T_world_base[:3, :3].T
        self._p_world_base = self.T_world_base[:3, 3].copy()

        import placo  # here, not at import: a command that never solves IK should not pay for loading it
        import yourdfpy

        self._placo = placo.RobotWrapper(str(robot.urdf_path), placo.Flags.ignore_collisions)
        self._solver = placo.KinematicsSolver(self._placo)
        self._solver.mask_fbase(True)
        self._position_task = self._solver.add_position_task(robot.tool_frame, np.zeros(3))
        self._position_task.configure("tool_position", "soft", 1.0)
        # The tool's own z axis points out of the suction cup; align it with world down.
        self._axis_task = self._solver.add_axisalign_task(
            robot.tool_frame, np.array([0.0, 0.0, 1.0]), TOOL_DOWN_WORLD.copy()
        )
        self._axis_task.configure("tool_down", "soft", 1.0)

        self._model_key = (str(robot.directory), robot.name, robot.kinematic_type, robot.ik)
        self._urdf = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False, build_collision_scene_graph=False)
        if robot.kinematic_type == "cartesian":
            self._cartesian_seed_map()
        # checked when the robot loaded: a mismatch here is a Robot built by hand, and fails loudly
        self._closed = (
            None
            if robot.ik == "placo"
            else closed_form_solver(robot.ik, self._urdf, robot.tool_frame, robot.joint_names)
        )
        try:
            self._chain_fk: ChainFK | None = ChainFK(self._urdf, robot.joint_names, self._link_frames())
        except StructureMismatch:  # a joint numpy FK does not model (mimic, floating): placo's FK
            self._chain_fk = None

    # ----------------------------------------------------------------------------------------- IK
    def ik(self, p_world_tool: np.ndarray, q_seed: np.ndarray | None = None) -> np.ndarray | None:
        """Joint vector (4,) that puts the tool at `p_world_tool` (3,) m pointing down, or None.

        Tries `q_seed` first (a warm start keeps the same elbow branch along a path), then geometric
        seeds; of the seeds that converge within the joint limits it keeps the one closest to `q_seed`
        (or to home).
        """
        p_world_tool = np.asarray(p_world_tool, dtype=float)
        if p_world_tool.shape != (3,) or not np.isfinite(p_world_tool).all():
            raise ValueError(f"p_world_tool must be 3 finite numbers, got {p_world_tool!r}")
        p_base = self._R_base_world @ (p_world_tool - self._p_world_base)
        # Two robots of one model meet the same targets in their own base frames (a line's robots along
        # one belt see each cube on the same line, shifted): solve each (target, seed) once for all.
        # The key is plain floats (ndarray.round + tolist): a memo hit is most calls, and numpy's scalar
        # round trips cost more than the lookup.
        seed_key = () if q_seed is None else np.asarray(q_seed, dtype=float).round(9).tolist()
        key = (self._model_key, *p_base.round(9).tolist(), *seed_key)
        with _MEMO_LOCK:
            if key in _IK_MEMO:
                _IK_MEMO.move_to_end(key)
                hit = _IK_MEMO[key]
                return None if hit is None else hit.copy()
        q = self._ik_base(p_base, q_seed)
        with _MEMO_LOCK:
            _IK_MEMO[key] = None if q is None else q.copy()
            if len(_IK_MEMO) > IK_MEMO_SIZE:
                _IK_MEMO.popitem(last=False)
        return q

    def _ik_base(self, p_base: np.ndarray, q_seed: np.ndarray | None) -> np.ndarray | None:
        if self.robot.kinematic_type == "cartesian":
            # The geometric seed is the exact answer: one placo step confirms it (a warm start takes more).
            seed = self.geometric_seeds(p_base)[0]
            if q_seed is not None:
                seed[3] = float(np.asarray(q_seed, dtype=float)[3])
            tol = 1e-9
            if (seed[:3] < self.robot.q_lower[:3] - tol).any() or (seed[:3] > self.robot.q_upper[:3] + tol).any():
                return None  # the exact answer lies beyond an axis' travel: out of reach, no solve needed
            return self._solve_from(seed, p_base)
        if q_seed is not None:
            q = self._solve_from(np.asarray(q_seed, dtype=float), p_base)
            if q is not None:
                return q
        reference = self.robot.home_q if q_seed is None else np.asarray(q_seed, dtype=float)
        best, best_dist = None, math.inf
        for seed in self.geometric_seeds(p_base):
            q = self._solve_from(seed, p_base)
            if q is not None:
                dist = float(np.linalg.norm(q - reference))
                if dist < best_dist:
                    best, best_dist = q, dist
        return best

    def geometric_seeds(self, p_base: np.ndarray) -> list[np.ndarray]:
        """Starting joint vectors near the right answer: base yaw toward the target, both elbow branches."""
        yaw = math.atan2(p_base[1], p_base[0])
        home = self.robot.home_q
        if self.robot.kinematic_type == "scara":
            return [np.array([yaw - s * 0.6, s * 1.2, home[2], home[3]]) for s in (1.0, -1.0)]
        if self.robot.kinematic_type == "cartesian":
            q = home.copy()
            q[:3] = self._xyz_from_tool @ (p_base - self._p_base_tool_zero)
            return [q]
        return [
            np.array([yaw, 0.3, 0.6, -0.9]),
            np.array([yaw, 0.9, 0.1, -1.0]),
            np.array([yaw, -0.2, 1.4, -1.2]),
        ]

    def _cartesian_seed_map(self) -> None:
        """Tool position at q = 0 and the (3, 3) map from tool displacement to the three prismatic axes.

        For a Cartesian robot the tool moves linearly with x, y, z: FK at zero and at one unit along each
        axis gives the map exactly, so the seed is already the answer and placo only confirms it.
        """
        zero = np.zeros(4)
        self._p_base_tool_zero = self._fk_base(zero)[:3, 3]
        columns = [self._fk_base(np.eye(4)[j] * 0.1)[:3, 3] - self._p_base_tool_zero for j in range(3)]
        self._xyz_from_tool = np.linalg.inv(np.array(columns).T / 0.1)

    def _fk_base(self, q: np.ndarray) -> np.ndarray:
        self._urdf.update_cfg(q)
        return self._urdf.get_transform(self.robot.tool_frame, self.robot.base_link)

    def _solve_from(self, q0: np.ndarray, p_base: np.ndarray) -> np.ndarray | None:
        q0 = np.clip(q0, self.robot.q_lower, self.robot.q_upper)
        for name, value in zip(self.robot.joint_names, q0, strict=True):
            self._placo.set_joint(name, float(value))
        self._placo.update_kinematics()
        self._position_task.target_world = p_base
        frame = self.robot.tool_frame
        # Squared norms by hand: this loop is most of a scene's precompute time.
        pos_tol2, axis_tol2 = IK_POSITION_TOL**2, IK_AXIS_TOL**2
        errors: list[float] = []  # squared, in units of the tolerances
        for n in range(IK_MAX_ITERATIONS):
            try:
                self._solver.solve(True)
            except RuntimeError:  # placo's QPError: the step is infeasible from here
                return None
            self._placo.update_kinematics()
            T = self._placo.get_T_world_frame(frame)
            dp = T[:3, 3] - p_base
            dz = T[:3, 2] - TOOL_DOWN_WORLD
            e_pos, e_axis = float(dp @ dp), float(dz @ dz)
            if e_pos < pos_tol2 and e_axis < axis_tol2:
                # One more step once converged: quadratic convergence takes the error to ~1e-14, which
                # keeps twice-differentiated trajectories free of solver noise.
                self._solver.solve(True)
                self._placo.update_kinematics()
                q = np.array([self._placo.get_joint(n) for n in self.robot.joint_names])
                tol = 1e-9
                inside = bool((q >= self.robot.q_lower - tol).all() and (q <= self.robot.q_upper + tol).all())
                return q if inside else None
            errors.append(max(e_pos / pos_tol2, e_axis / axis_tol2))
            if n >= IK_STALL_AFTER and errors[-1] > 0.25 * errors[-1 - IK_STALL_WINDOW]:  # squared: halved
                return None
        return None

    def ik_along(self, p_world_tool: np.ndarray, k_start: int) -> np.ndarray:
        """IK along points (K, 3) m, walking out from index `k_start` with warm starts until IK fails.

        Returns (K, 4) joints, NaN outside the reachable run around k_start (all NaN when nothing around
        it is reachable). The reachable set along a straight line through the workspace is one interval;
        the walk finds it with one failure per end. A path walked before (same model, same targets in the
        base frame, same start) is answered from memory: every IK of its walk would be a memo hit. A robot
        with a closed form walks in one vectorised pass (app.world.closed_form.walk): the joints placo's walk
        finds, placo answering only the few points near a singular boundary or just past a limit.
        """
        global _path_memo_bytes
        points = np.asarray(p_world_tool, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or not 0 <= k_start < len(points):
            raise ValueError(f"points must be (K, 3) with 0 <= k_start < K, got {points.shape} and {k_start}")
        p_base_exact = (points - self._p_world_base) @ self._R_base_world.T
        key = (self._model_key, k_start, p_base_exact.round(9).tobytes())
        q = np.full((len(points), 4), np.nan)
        with _MEMO_LOCK:
            hit = _PATH_MEMO.get(key)
            if hit is not None:
                _PATH_MEMO.move_to_end(key)
        if hit is not None:
            first, q_reach = hit
            q[first : first + len(q_reach)] = q_reach
            return q
        if self._closed is None:
            first, last = self._walk(points, k_start, q)
        else:
            if not np.isfinite(points).all():
                raise ValueError(f"p_world_tool must be finite numbers, got {points!r}")
            home, lower, upper = self.robot.home_q, self.robot.q_lower, self.robot.q_upper
            q[:], first, last = walk(
                self._closed,
                p_base_exact,
                k_start,
                home,
                lower,
                upper,
                lambda k, seed: self.ik(points[k], seed),
                lambda k: self.geometric_seeds(p_base_exact[k]),
            )
        q_reach = q[first : last + 1].copy()
        with _MEMO_LOCK:
            # Another thread may have walked the same path meanwhile: its joints leave the count first.
            old = _PATH_MEMO.pop(key, None)
            if old is not None:
                _path_memo_bytes -= old[1].nbytes
            _PATH_MEMO[key] = (first, q_reach)
            _path_memo_bytes += q_reach.nbytes
            while _path_memo_bytes > PATH_MEMO_BYTES and _PATH_MEMO:
                _path_memo_bytes -= _PATH_MEMO.popitem(last=False)[1][1].nbytes
        return q

    def _walk(self, points: np.ndarray, k_start: int, q: np.ndarray) -> tuple[int, int]:
        """Fill q with the reachable run around k_start; its (first, last), or (0, -1) if there is none."""
        q0 = self.ik(points[k_start])
        if q0 is None:
            # The closest point may be inside an inner hole of the workspace: look along the whole line.
            for k in range(0, len(points), 5):
                q0 = self.ik(points[k])
                if q0 is not None:
                    k_start = k
                    break
            else:
                return 0, -1
        q[k_start] = q0
        last = k_start
        for k in range(k_start + 1, len(points)):
            # Warm start from the last pose extrapolated one step: IK then converges in one step, not two.
            qk = self.ik(points[k], 2 * q[k - 1] - q[k - 2] if k - 2 >= k_start else q[k - 1])
            if qk is None:
                break
            q[k], last = qk, k
        first = k_start
        for k in range(k_start - 1, -1, -1):
            qk = self.ik(points[k], 2 * q[k + 1] - q[k + 2] if k + 2 <= k_start else q[k + 1])
            if qk is None:
                break
            q[k], first = qk, k
        return first, last

    def ik_path(self, p_world_tool: np.ndarray, q_start: np.ndarray | None = None) -> np.ndarray:
        """IK along a densely sampled path (N, 3) m, each point warm-started from the last.

        Returns (N, 4) joint vectors, NaN rows where IK failed.
        """
        p_world_tool = np.asarray(p_world_tool, dtype=float)
        out = np.full((len(p_world_tool), 4), np.nan)
        q_prev = q_start
        for n, p in enumerate(p_world_tool):
            q = self.ik(p, q_prev)
            if q is not None:
                out[n] = q
                q_prev = q
        return out

    # ----------------------------------------------------------------------------------------- FK
    def fk(self, q: np.ndarray) -> np.ndarray:
        """(4, 4) world pose of the tool frame for joint vector `q` (4,), by yourdfpy."""
        q = np.asarray(q, dtype=float)
        if q.shape != (4,):
            raise ValueError(f"q must have shape (4,), got {q.shape}")
        self._urdf.update_cfg(q)
        T_base_tool = self._urdf.get_transform(self.robot.tool_frame, self.robot.base_link)
        return self.T_world_base @ T_base_tool

    def fk_positions(self, qs: np.ndarray) -> np.ndarray:
        """(N, 3) world tool positions for joint vectors (N, 4)."""
        qs = np.asarray(qs, dtype=float)
        return np.array([self.fk(q)[:3, 3] for q in qs]).reshape(len(qs), 3)

    def arm_points(self, qs: np.ndarray) -> np.ndarray:
        """(N, L, 3) m world origins of every link and the tool for joint vectors (N, 4).

        For the planner's own geometry (where an arm sweeps: the line's shared zones), so it is fast
        (numpy over every pose at once; placo, about 20 us a pose, for a URDF numpy does not model);
        yourdfpy's `fk` stays the independent check of the IK.
        """
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        if self._chain_fk is not None:  # the URDF's transforms in numpy, every pose at once
            out = self._chain_fk.origins(qs)
            return out @ self.T_world_base[:3, :3].T + self._p_world_base
        frames = self._link_frames()
        out = np.empty((len(qs), len(frames), 3))
        for n, q in enumerate(qs):
            for name, value in zip(self.robot.joint_names, q, strict=True):
                self._placo.set_joint(name, float(value))
            self._placo.update_kinematics()
            for m, frame in enumerate(frames):
                out[n, m] = self._placo.get_T_world_frame(frame)[:3, 3]
        # placo's world is the robot's base frame (IK targets are given in it)
        return (out.reshape(-1, 3) @ self.T_world_base[:3, :3].T + self._p_world_base).reshape(out.shape)

    def _link_frames(self) -> list[str]:
        if not hasattr(self, "_frames"):
            self._frames = [*self._urdf.link_map, self.robot.tool_frame]
        return self._frames

    def link_poses(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World (4, 4) pose of every link for `q`: what a viewer needs to draw the arm."""
        self._urdf.update_cfg(np.asarray(q, dtype=float))
        return {
            name: self.T_world_base @ self._urdf.get_transform(name, self.robot.base_link)
            for name in self._urdf.link_map
        }
