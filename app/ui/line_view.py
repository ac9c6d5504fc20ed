"""The line's view: where the camera stands so that the whole line (belt, bins, every robot) is in sight on the
canvas, whatever the number of robots (the page fits it after every layout change). The control panel and the
line's dashboard are docked beside the canvas, so none of it is covered."""

from __future__ import annotations

import math

import numpy as np

from app.world.collision import Body
from app.world.robot import load_robot
from app.world.scene import Scene

VIEW_ELEVATION = math.radians(50.0)  # the view looks down at the line from the robots' side of the belt
VIEW_MARGIN = 0.05  # of each half of the canvas left free at its edges
LABEL_PX = 100  # px free right of the line: the 3D labels (a bin's "plastic (1)") run right of their anchor
DEFAULT_FOV, DEFAULT_ASPECT = 0.873, 1.6  # rad, width / height: for a tab that has not reported its own
DEFAULT_WIDTH_PX = 800.0  # the canvas's width, likewise


def line_view_spheres(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """What a view of the whole line must hold, as spheres (centres (N, 3), radii (N,), m): the belt's corners
    down to the floor, every bin's corners, and every shape of every robot at home (the bounding spheres of
    its URDF's shapes, posed as app.world.collision poses them)."""
    conv = scene.conveyor
    half = conv.lateral * conv.width / 2
    # the belt's corners, on its top surface and at its foot on the floor
    points = [end + s * half + [0.0, 0.0, z] for end in (conv.start_xyz, conv.end_xyz) for s in (-1, 1)
              for z in (-conv.top_z, 0.0)]  # fmt: skip
    for r in scene.robots:
        for b in r.bins:
            points += [b.center_xyz + (np.array(c) - 0.5) * b.size_xyz for c in np.ndindex(2, 2, 2)]
    centres, radii = [np.array(points, float)], [np.zeros(len(points))]
    for r in scene.robots:
        robot = load_robot(r.model)
        body = Body(
            robot.urdf_path, base_xyz=[float(x) for x in r.base_xyz], base_yaw=r.base_yaw,
            joint_names=robot.joint_names,
        )  # fmt: skip
        T = body.poses(robot.home_q[None])[0]  # (S, 4, 4) world, each shape of the robot at home
        on_shape = np.array([s.center_shape for s in body.link_shapes]).reshape(-1, 3)
        centres.append(T[:, :3, 3] + np.einsum("sij,sj->si", T[:, :3, :3], on_shape))
        radii.append(np.asarray(body.radii, float))
    return np.concatenate(centres), np.concatenate(radii)


def view_axes(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, forward) unit vectors of the line's view: from the robots' side of the belt, across it,
    looking down at VIEW_ELEVATION."""
    conv = scene.conveyor
    across = float(np.mean([conv.across(np.asarray(r.base_xyz)) for r in scene.robots]))
    horizontal = conv.lateral if across < 0 else -conv.lateral  # from the robots towards the belt
    forward = math.cos(VIEW_ELEVATION) * horizontal + np.array([0.0, 0.0, -math.sin(VIEW_ELEVATION)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, forward), forward


def view_window(fov: float, aspect: float, width_px: float | None = None) -> tuple[float, float, float, float]:
    """(x_lo, x_hi, y_lo, y_hi): the slopes (x / z, y / z in camera axes) of the edges of the part of the
    canvas a fitted view fills: all of it but VIEW_MARGIN at each edge and, on a canvas `width_px` wide,
    LABEL_PX more on the right (at most a third of the canvas)."""
    ty = math.tan(fov / 2)
    tx = ty * aspect
    right = VIEW_MARGIN if width_px is None else min(VIEW_MARGIN + 2 * LABEL_PX / width_px, 2 / 3)
    return (
        -tx * (1 - VIEW_MARGIN),
        tx * (1 - right),
        -ty * (1 - VIEW_MARGIN),
        ty * (1 - VIEW_MARGIN),
    )


def fit_view(
    scene: Scene,
    spheres: tuple[np.ndarray, np.ndarray],
    *,
    fov: float,
    aspect: float,
    width_px: float | None = None,
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Camera position and look-at point (m) that hold every sphere in the view (view_axes) inside
    view_window (`fov`: the vertical field of view, rad; `aspect`: the canvas's width / height; `width_px`:
    its width, for the labels' room).

    Each edge of the window is a plane through the camera; a sphere at X of radius r is inside the edge of
    slope t on axis k when (X_k - a_k) <= t (X_c - c) - r sqrt(1 + t^2) (the far edge; the near one
    mirrored), with (a, c) the camera's own coordinates. Each pair of edges gives the nearest c it allows;
    the camera takes the farther of the two and is centred between the other pair."""
    centres, radii = spheres
    axes = view_axes(scene)
    X = np.stack([centres @ v for v in axes], axis=1)  # (N, 3): right, up, forward
    x_lo, x_hi, y_lo, y_hi = view_window(fov, aspect, width_px)

    def bounds(k: int, lo: float, hi: float) -> tuple[float, float, float]:
        """On axis k: the nearest c (along forward) both edges allow, and the terms A_hi, A_lo of the
        camera's coordinate there: a - hi c >= A_hi and a - lo c <= A_lo."""
        A_hi = float(np.max(X[:, k] - hi * X[:, 2] + radii * math.hypot(1.0, hi)))
        A_lo = float(np.min(X[:, k] - lo * X[:, 2] - radii * math.hypot(1.0, lo)))
        return (A_hi - A_lo) / (lo - hi), A_hi, A_lo

    c_x, ax_hi, ax_lo = bounds(0, x_lo, x_hi)
    c_y, ay_hi, ay_lo = bounds(1, y_lo, y_hi)
    c = min(c_x, c_y)  # as far back as the tighter pair of edges needs
    a = (ax_hi + x_hi * c + ax_lo + x_lo * c) / 2
    b = (ay_hi + y_hi * c + ay_lo + y_lo * c) / 2
    right, up, forward = axes
    eye = a * right + b * up + c * forward
    depth = (float(X[:, 2].min()) + float(X[:, 2].max())) / 2 - c  # orbit about the line's middle depth
    look = eye + depth * forward
    return (float(eye[0]), float(eye[1]), float(eye[2])), (float(look[0]), float(look[1]), float(look[2]))
