"""Rigid transforms shared by the IK side and the independent verifier (pure numpy, no solver)."""

from __future__ import annotations

import math

import numpy as np


def T_world_base_from(base_xyz: np.ndarray, base_yaw: float) -> np.ndarray:
    """(4, 4) pose of a robot base placed at `base_xyz` (m) turned by `base_yaw` (rad) about world z."""
    c, s = math.cos(base_yaw), math.sin(base_yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = base_xyz
    return T
