"""The 3D cell in one browser tab: URDF arm, belt with its pickable window, coloured bins and the cubes."""

from __future__ import annotations

import math

import numpy as np
import trimesh
import viser
from viser.extras import ViserUrdf

from app.problem import Problem
from app.scene import Scene
from app.ui.playback import BIN_WALL, Playback

ROOT = "/cell"
BELT_RGB = (60, 62, 68)
WINDOW_RGB = (255, 200, 40)
FLOOR_RGB = (235, 235, 232)
CAMERA_POSITION = (0.40, -0.55, 0.72)  # m: from the bins' side, over the arm, towards the belt
CAMERA_LOOK_AT = (0.17, 0.06, 0.0)


def rgb255(rgb: tuple[float, float, float]) -> tuple[int, int, int]:
    return (round(255 * rgb[0]), round(255 * rgb[1]), round(255 * rgb[2]))


def yaw_wxyz(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion wxyz of a turn by `yaw` rad about world z."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def pickable_segments(problem: Problem) -> np.ndarray:
    """(N, 2, 3) m: for each cube, the stretch of belt its centre covers while it can be met (first and last
    feasible contact), on the belt's surface: the pickable window, cube by cube."""
    scene = problem.scene
    out = np.zeros((problem.n_cubes, 2, 3))
    for i in range(problem.n_cubes):
        t0, t1 = problem.pickable_interval(i)
        out[i] = scene.p_world_cube(i, np.array([t0, t1]))
    out[..., 2] = scene.conveyor.top_z + 0.001
    return out


def window_extent(scene: Scene, segments: np.ndarray) -> tuple[float, float]:
    """Along-belt distances (m) from the belt's start between which some cube can be met."""
    along = scene.conveyor.along(segments.reshape(-1, 3))
    return float(along.min()), float(along.max())


class CellView:
    """The scene nodes of one client's cell; `draw` (re)builds them for a cell, `show` poses them at time t."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self.client = client
        self._root: viser.FrameHandle | None = None
        self._urdf: ViserUrdf | None = None
        self._cubes: viser.BatchedMeshHandle | None = None
        self._sizes = np.zeros(0)
        scene = client.scene
        # The default environment map stalls software WebGL for seconds; a hemisphere light is enough.
        scene.configure_environment_map(hdri=None)
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.add_light_hemisphere(
            "/light", sky_color=(255, 255, 255), ground_color=(120, 110, 100), intensity=1.4
        )
        client.camera.position = CAMERA_POSITION
        client.camera.look_at = CAMERA_LOOK_AT

    def draw(self, problem: Problem) -> None:
        """Replace whatever is drawn by the cell of `problem`, cubes at their t = 0 positions."""
        scene = problem.scene
        with self.client.atomic():
            if self._root is not None:
                self._root.remove()
            self._root = self.client.scene.add_frame(ROOT, show_axes=False)
            self._draw_floor(scene)
            self._draw_belt(scene, pickable_segments(problem))
            self._draw_bins(scene)
            self._draw_robot(problem)
            self._draw_cubes(scene)

    def _draw_floor(self, scene: Scene) -> None:
        self.client.scene.add_grid(
            f"{ROOT}/floor",
            width=1.6,
            height=1.2,
            cell_size=0.05,
            section_size=0.25,
            plane_color=FLOOR_RGB,
            plane_opacity=1.0,
            position=(0.05, 0.0, -0.0005),
        )

    def _draw_belt(self, scene: Scene, segments: np.ndarray) -> None:
        conv = scene.conveyor
        yaw = math.atan2(conv.direction[1], conv.direction[0])
        mid = conv.start_xyz + conv.direction * conv.length / 2
        self.client.scene.add_box(
            f"{ROOT}/belt",
            color=BELT_RGB,
            dimensions=(conv.length, conv.width, conv.top_z),
            position=(mid[0], mid[1], conv.top_z / 2),
            wxyz=yaw_wxyz(yaw),
        )
        end = conv.end_xyz
        half = conv.lateral * conv.width / 2
        self.client.scene.add_line_segments(
            f"{ROOT}/belt_end",
            points=np.array([[end - half, end + half]]) + [0.0, 0.0, 0.001],
            colors=(200, 40, 40),
            thickness=0.004,
        )
        lo, hi = window_extent(scene, segments)
        centre = conv.start_xyz + conv.direction * (lo + hi) / 2
        self.client.scene.add_box(
            f"{ROOT}/window",
            color=WINDOW_RGB,
            dimensions=(hi - lo, conv.width, 0.002),
            position=(centre[0], centre[1], conv.top_z + 0.0005),
            wxyz=yaw_wxyz(yaw),
            opacity=0.35,
        )
        colors = np.array([rgb255(scene.materials[c.material].rgb) for c in scene.cubes], dtype=np.uint8)
        self.client.scene.add_line_segments(
            f"{ROOT}/window_per_cube",
            points=segments,
            colors=np.repeat(colors[:, None, :], 2, axis=1),
            thickness=0.003,
        )
        self.client.scene.add_label(
            f"{ROOT}/window_label",
            "pickable window",
            position=(centre[0], centre[1] + conv.width / 2 + 0.01, conv.top_z + 0.01),
            font_screen_scale=0.7,
        )

    def _draw_bins(self, scene: Scene) -> None:
        for b, bn in enumerate(scene.bins):
            rgb = rgb255(scene.materials[bn.material].rgb)
            sx, sy, sz = (float(v) for v in bn.size_xyz)
            cx, cy, cz = (float(v) for v in bn.center_xyz)
            bottom, w = cz - sz / 2, BIN_WALL
            name = f"{ROOT}/bins/{b}"
            self.client.scene.add_box(
                f"{name}/floor", color=rgb, dimensions=(sx, sy, w), position=(cx, cy, bottom + w / 2)
            )
            for k, (dx, dy, ex, ey) in enumerate(
                (
                    (sx / 2 - w / 2, 0, w, sy),
                    (-sx / 2 + w / 2, 0, w, sy),
                    (0, sy / 2 - w / 2, sx, w),
                    (0, -sy / 2 + w / 2, sx, w),
                )
            ):
                self.client.scene.add_box(
                    f"{name}/wall{k}",
                    color=rgb,
                    dimensions=(ex, ey, sz),
                    position=(cx + dx, cy + dy, cz),
                    opacity=0.75,
                )
            value = scene.materials[bn.material].value
            self.client.scene.add_label(
                f"{name}/label",
                f"{bn.material} ({value:g})",
                position=(cx, cy - sy / 2, bottom + sz + 0.01),
                font_screen_scale=0.7,
            )

    def _draw_robot(self, problem: Problem) -> None:
        placement = problem.scene.robot
        x, y, z = (float(v) for v in placement.base_xyz)
        self.client.scene.add_frame(
            f"{ROOT}/robot",
            show_axes=False,
            position=(x, y, z),
            wxyz=yaw_wxyz(placement.base_yaw),
        )
        self._urdf = ViserUrdf(self.client, problem.robot.urdf_path, root_node_name=f"{ROOT}/robot")
        self._urdf.update_cfg(problem.robot.home_q)

    def _draw_cubes(self, scene: Scene) -> None:
        box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
        n = len(scene.cubes)
        self._sizes = np.array([c.size for c in scene.cubes], dtype=np.float32)
        colors = np.array([rgb255(scene.materials[c.material].rgb) for c in scene.cubes], dtype=np.uint8)
        self._cubes = self.client.scene.add_batched_meshes_simple(
            f"{ROOT}/cubes",
            vertices=box.vertices,
            faces=box.faces,
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
            batched_positions=np.array([c.xyz for c in scene.cubes]),
            batched_scales=self._sizes,
            batched_colors=colors,
            flat_shading=True,
            lod="off",
        )

    def show(self, playback: Playback, t: float) -> None:
        """Pose the arm and the cubes at playback time t (s); cubes that are gone are shrunk to nothing."""
        if self._urdf is None or self._cubes is None:
            return
        poses = playback.cube_poses(t)
        with self.client.atomic():
            self._urdf.update_cfg(playback.q_at(t))
            self._cubes.batched_positions = poses.p_world.astype(np.float32)
            self._cubes.batched_wxyzs = poses.wxyz.astype(np.float32)
            self._cubes.batched_scales = np.where(poses.visible, self._sizes, 0.0).astype(np.float32)
