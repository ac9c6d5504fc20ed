"""What every command checks before it works: output paths, robot names, one-robot scenes, list flags.

Each check names the flag the user typed, so a mistake is blamed on the flag and refused before any
scene is read or any planning starts: it costs no time and writes nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.errors import SortCellError

if TYPE_CHECKING:
    from app.world.scene import Scene


def check_robot(robot: str | None) -> None:
    """Blame an unknown --robot on the flag, before the scene file is read."""
    if robot is None:
        return
    from app.errors import RobotError
    from app.world.robot import resolve_robot_dir

    try:  # a folder of robots/, or the user's own robot folder relative to the working directory
        resolve_robot_dir(robot)
    except RobotError as exc:
        raise SortCellError(f"--robot: {exc}") from None


def check_outputs(**flags: str | None) -> None:
    """Refuse before any work an output that is a folder or lies in a missing folder, naming the flag."""
    from app.io.files import check_output_path

    for flag, target in flags.items():
        if target is not None and target != "-":
            check_output_path(target, flag=flag)


def load_cell(scene_path: str, robot: str | None) -> Scene:
    """The scene of a one-robot cell, with its robot model replaced by `robot` if given (--robot)."""
    from app.world.scene_file import load_scene

    check_robot(robot)
    scene = load_scene(scene_path)
    one_robot(scene, scene_path)
    return scene.with_robot(robot) if robot else scene


def one_robot(scene: Scene, scene_path: str) -> None:
    """Refuse a several-robot scene where a command plans one robot's cell (it runs as a line)."""
    if len(scene.robots) > 1:
        raise SortCellError(
            f"{scene_path}: holds {len(scene.robots)} robots ({', '.join(scene.robot_ids)}): a several-robot "
            "cell runs as a line (sortcell line --scene ...)"
        )


def seed(text: str) -> int:
    """argparse type: a whole number, 0 or more."""
    value = int(text)
    if value < 0:
        raise ValueError(text)
    return value


seed.__name__ = "seed (a whole number, 0 or more)"  # what argparse names in its one-line error


def csv_list(text: str) -> list[str]:
    """The items of a comma-separated flag (c3,c1,c7), blanks dropped."""
    return [x.strip() for x in text.split(",") if x.strip()]
