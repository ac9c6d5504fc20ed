"""Random paper-like scenes: a cell of scenes/ with n random cubes on a stretch of belt (same seed, same scene).

In the paper's cell the arm sorts about half of the cubes, whatever their number; each robot of robots/
has the cell that suits it (`cell_for`).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import Argument, SceneError
from app.paths import DEFAULT_SCENE, SCENES_DIR
from app.world.scene import Scene
from app.world.scene_file import load_scene, scene_from_dict

CUBE_SIZE = 0.025  # m, the paper's cubes
CUBE_SPACING = 0.035  # m of belt per cube in the paper's cell: the arm can sort about half of them
PAPER_CUBES = 9  # the paper's sets; their stretch of belt ends where the arm can already reach
MIN_GAP = 1.5  # centre-to-centre distance between cubes, in cube sizes
# The cell that suits each robot of robots/ (a scene of scenes/ made for it) and its belt per cube: the
# spacing lets the robot sort about half of nine cubes at that cell's belt speed.
ROBOT_CELLS: dict[str, tuple[str, float]] = {
    "arm4": ("paper.json", CUBE_SPACING),
    "scara4": ("scara.json", 0.04),
    "gantry4": ("gantry.json", 0.06),
}


def cell_for(robot: str | None) -> Path:
    """The scene file whose cell suits `robot`: its own for a robot of robots/, else the paper's."""
    if robot is not None and robot in ROBOT_CELLS:
        return SCENES_DIR / ROBOT_CELLS[robot][0]
    return DEFAULT_SCENE


def random_scene_dict(
    *,
    seed: int,
    n_cubes: int,
    robot: str | None = None,
    template: Scene | None = None,
    spacing: float | None = None,
) -> dict[str, Any]:
    """A paper-like scene: the cell of `template` (default: the cell that suits `robot`) with n random cubes.

    Cubes lie at random on a stretch of belt whose length grows with their number (`spacing` each,
    default the cell's own) and which ends where the nine-cube stretch ends; for more cubes the belt is
    lengthened upstream. In the paper's cell the arm sorts about half of them, whatever their number.
    `robot` replaces the template's robot (a user's folder keeps the paper's cell). Same seed, same scene.
    """
    if seed < 0:
        raise SceneError(Argument("seed"), f" must be 0 or more, got {seed}")
    if n_cubes < 1:
        raise SceneError(Argument("n_cubes"), f" must be at least 1, got {n_cubes}")
    if n_cubes > 200:
        raise SceneError(Argument("n_cubes"), f" must be at most 200, got {n_cubes}")
    template = template if template is not None else load_scene(cell_for(robot))
    if spacing is None:
        spacing = ROBOT_CELLS.get(template.robot.model, ("", CUBE_SPACING))[1]
    if not spacing > 0:
        raise SceneError(f"spacing must be positive, got {spacing}")
    rng = np.random.default_rng(seed)
    conv = template.conveyor
    size = CUBE_SIZE
    half = conv.width / 2 - size / 2 - 0.002
    margin = 0.5 * size + 0.005
    stretch_end = margin + PAPER_CUBES * spacing  # along the template's belt
    stretch = n_cubes * spacing
    extra = max(0.0, stretch - (stretch_end - margin))  # belt added upstream
    start_xyz = conv.start_xyz - extra * conv.direction
    placed: list[tuple[float, float]] = []
    tries = 0
    while len(placed) < n_cubes:
        tries += 1
        if tries > 200_000:
            raise SceneError(Argument("n_cubes", n_cubes), ": cannot place that many cubes without overlap")
        a = rng.uniform(extra + stretch_end - stretch, extra + stretch_end)
        c = rng.uniform(-half, half)
        if all((a - a2) ** 2 + (c - c2) ** 2 >= (MIN_GAP * size) ** 2 for a2, c2 in placed):
            placed.append((a, c))
    placed.sort(key=lambda ac: -ac[0])  # c1 is the most downstream: it arrives first
    names = sorted(template.materials)
    data = copy.deepcopy(template.data)
    data["name"] = f"random-s{seed}-n{n_cubes}"
    data["description"] = f"Random paper-like scene: seed {seed}, {n_cubes} cubes, cell of {template.name}."
    if robot is not None:
        data["robot"]["model"] = robot
    data["conveyor"]["start_xyz"] = [round(float(x), 6) for x in start_xyz]
    data["conveyor"]["length"] = round(conv.length + extra, 6)
    data["cubes"] = []
    for k, (a, c) in enumerate(placed):
        p = start_xyz + a * conv.direction + c * conv.lateral
        p[2] = conv.top_z + size / 2
        data["cubes"].append(
            {
                "id": f"c{k + 1}",
                "material": str(names[int(rng.integers(len(names)))]),
                "xyz": [round(float(x), 5) for x in p],
                "size": size,
            }
        )
    scene = scene_from_dict(data, source=data["name"])  # a generated scene must itself be valid
    data["robot"]["model"] = scene.robot.model  # a user's robot folder as an absolute path
    return data
