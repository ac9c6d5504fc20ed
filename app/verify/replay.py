"""The verifier's FK replay of a program's trajectory: yourdfpy's URDF, the chain to the tool, every sample.

The tool's pose at one sample is yourdfpy's own FK; the tool's path over every sample at once walks the
same chain of URDF joints as yourdfpy parses them (the tests hold the two to each other). Nothing here
is the planner's kinematics (placo, app.world.kinematics).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy

from app.io.reading import check_regular_file
from app.programs.format import ProgramError
from app.verify.scene import Scene

TIME_TOL = 1e-6  # s: instruction and event times
JOINT_TYPES = ("fixed", "revolute", "continuous", "prismatic")  # what the replay can move


def joint_motion(joint: Any, value: np.ndarray) -> np.ndarray:
    """(M, 4, 4) motion of a yourdfpy joint at values (M,) rad or m: a turn about its axis, or a slide along it.

    A prismatic joint slides by value times its axis as written (yourdfpy does not normalise it); a
    revolute or continuous one turns about the axis's direction (Rodrigues: I + sin K + (1 - cos) K^2).
    """
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)  # URDF's default x
    motion = np.zeros((len(value), 4, 4))
    motion[:] = np.eye(4)
    if joint.type == "prismatic":
        motion[:, :3, 3] = value[:, None] * axis
        return motion
    x, y, z = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])  # k x, as a matrix
    c, s = np.cos(value)[:, None, None], np.sin(value)[:, None, None]
    motion[:, :3, :3] = np.eye(3) + s * K + (1.0 - c) * (K @ K)
    return motion


def child_poses(T_world_parent: np.ndarray, joint: Any, value: np.ndarray | None) -> np.ndarray:
    """(M, 4, 4) world poses of a joint's child link from its parent's (M, 4, 4); value None for a fixed joint."""
    T = T_world_parent @ (joint.origin if joint.origin is not None else np.eye(4))
    if joint.type == "fixed" or value is None:
        return T
    return T @ joint_motion(joint, value)


def chain(urdf: yourdfpy.URDF, base_link: str, tool_frame: str, names: list[str], source: str) -> list[Any]:
    """The URDF joints from base_link down to tool_frame, in that order (for FK of many samples at once)."""
    by_child = {j.child: j for j in urdf.robot.joints}
    joints, link = [], tool_frame
    while link != base_link:
        if link not in by_child:
            raise ProgramError(f"{source}: robot.tool_frame: {tool_frame!r} does not hang below {base_link!r}")
        joint = by_child[link]
        if joint.type not in JOINT_TYPES or joint.mimic is not None:
            kind = f"{joint.type}, mimic" if joint.mimic is not None else joint.type
            raise ProgramError(f"{source}: robot.urdf: joint {joint.name} ({kind}) is not supported")
        if joint.type != "fixed" and joint.name not in names:
            raise ProgramError(f"{source}: robot.joint_names: joint {joint.name} is missing")
        joints.append(joint)
        link = joint.parent
    return joints[::-1]


class Replay:
    """The trajectory of a program with FK of its samples and the cell it runs in.

    `spec` is the robot.json of the program's robot model and `urdf_path` that model's URDF: the
    program's limits are checked against them, never against what the program says of itself.
    """

    def __init__(
        self, data: dict[str, Any], scene: Scene, spec: dict[str, Any], urdf_path: Path, source: str
    ) -> None:
        rob = data["robot"]
        self.spec = spec
        check_regular_file(urdf_path, ProgramError)  # a FIFO would hang the parser
        try:
            self.urdf = yourdfpy.URDF.load(str(urdf_path), load_meshes=False, build_collision_scene_graph=False)
        except Exception as exc:  # yourdfpy raises many kinds; all mean "unusable URDF"
            raise ProgramError(f"{source}: robot.urdf: cannot load {rob['urdf']}: {exc}") from None
        if list(self.urdf.actuated_joint_names) != list(rob["joint_names"]):
            raise ProgramError(
                f"{source}: robot.joint_names: {rob['joint_names']} are not the actuated joints of "
                f"{rob['urdf']} ({list(self.urdf.actuated_joint_names)})"
            )
        self.base_link = rob.get("base_link", self.urdf.base_link)
        for key, link in (("tool_frame", rob["tool_frame"]), ("base_link", self.base_link)):
            if link not in self.urdf.link_map:
                raise ProgramError(f"{source}: robot.{key}: {link!r} is not a link of {rob['urdf']}")
        self.tool_frame = rob["tool_frame"]
        acc = self.spec.get("acceleration_limits")
        if (
            not isinstance(acc, list)
            or len(acc) != len(rob["joint_names"])
            or not all(
                isinstance(a, int | float) and not isinstance(a, bool) and math.isfinite(a) and a > 0 for a in acc
            )
        ):
            raise ProgramError(
                f"{source}: robot.model: acceleration_limits of {rob['model']!r} in its robot.json must be "
                f"{len(rob['joint_names'])} positive numbers"
            )
        self.acc_model = np.asarray(acc, dtype=float)
        self.cell = scene  # the cell the program runs in, as its scene describes it
        self.T_world_base = scene.T_world_base()
        self.names = list(rob["joint_names"])
        self.chain = chain(self.urdf, self.base_link, self.tool_frame, self.names, source)
        joints = {j.name: j for j in self.urdf.robot.joints}
        self.units = ["m" if joints[n].type == "prismatic" else "rad" for n in self.names]
        self.dt = float(data["trajectory"]["dt"])
        self.t = np.asarray(data["trajectory"]["t"], dtype=float)
        self.q = np.asarray(data["trajectory"]["q"], dtype=float)
        self.v_max = np.asarray(rob["limits"]["velocity"], dtype=float)
        self._pose: dict[int, np.ndarray] = {}

    def pose(self, q: np.ndarray) -> np.ndarray:
        """(4, 4) world pose of the tool frame (m) for joints q (n_joints,), by yourdfpy."""
        self.urdf.update_cfg(np.asarray(q, dtype=float))
        return self.T_world_base @ self.urdf.get_transform(self.tool_frame, self.base_link)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """(3,) m world position of the tool frame for joints q (n_joints,)."""
        return self.pose(q)[:3, 3]

    def tool_path(self) -> np.ndarray:
        """(M, 3) m world tool position at every trajectory sample, all at once.

        The same chain of URDF joints (as yourdfpy parses them) that `pose` walks one sample at a time,
        composed for every sample in one go; the tests hold it to yourdfpy's own FK.
        """
        T = np.broadcast_to(self.T_world_base, (len(self.q), 4, 4)).copy()
        for joint in self.chain:
            value = self.q[:, self.names.index(joint.name)] if joint.type != "fixed" else None
            T = child_poses(T, joint, value)
        return T[:, :3, 3]

    def _pose_at(self, n: int) -> np.ndarray:
        if n not in self._pose:
            self._pose[n] = self.pose(self.q[n])
        return self._pose[n]

    def tool(self, n: int) -> np.ndarray:
        """(3,) m world tool position at trajectory sample n (cached)."""
        return self._pose_at(n)[:3, 3]

    def tilt(self, n: int) -> float:
        """rad between the tool frame's z axis and world -z (straight down) at trajectory sample n."""
        return math.acos(min(1.0, max(-1.0, -float(self._pose_at(n)[2, 2]))))

    def index_at(self, t: float) -> int:
        """The first sample at or after time t (s), or the last sample when t is past the end."""
        return min(int(np.searchsorted(self.t, t - TIME_TOL)), len(self.t) - 1)

    def indices_within(self, t0: float, t1: float) -> np.ndarray:
        """Samples with t0 <= t <= t1 (s), within TIME_TOL."""
        return np.flatnonzero((self.t >= t0 - TIME_TOL) & (self.t <= t1 + TIME_TOL))
