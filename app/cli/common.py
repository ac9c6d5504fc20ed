"""What every command checks before it works: output paths, robot names, one-robot scenes, list flags;
and SIGTERM taken as Ctrl-C where a command must clean up.

Each check names the flag the user typed, so a mistake is blamed on the flag and refused before any
scene is read or any planning starts: it costs no time and writes nothing.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from types import FrameType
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


Paths = str | Sequence[str] | None  # what an input flag holds: a path, several (--scenes), or nothing


def check_outputs(*, reads: Mapping[str, Paths] | None = None, **flags: str | None) -> None:
    """Refuse before any work an output that is a folder or lies in a missing folder, or that is the same
    file as an input (`reads`, flag -> path or paths) or as another output, naming the flags."""
    from app.io.files import check_output_path

    check_distinct(reads or {}, flags)
    for flag, target in flags.items():
        if target is not None and target != "-":
            check_output_path(target, flag=flag)


def check_distinct(reads: Mapping[str, Paths], writes: Mapping[str, str | None]) -> None:
    """Refuse before any work an output (flag -> path; None and - for stdout skipped) that is the same
    file as an input or as an earlier output: `--json` on the scene would overwrite it, `--json` and `-o`
    on one file would keep only the last write. One line naming both flags.

    Same file: the same inode where both exist (a hard link, a symlink, ./x and x), else the same path
    once resolved (an output not written yet).
    """
    inputs = [(f, p) for f, paths in reads.items() for p in ([paths] if isinstance(paths, str) else paths or ())]
    seen = list(inputs)
    for flag, target in writes.items():
        if target is None or target == "-":
            continue
        for other_flag, other in seen:
            if same_file(target, other):
                what = "an input" if (other_flag, other) in inputs else "another output"
                raise SortCellError(
                    f"{flag} {target}: is the same file as {other_flag} {other} ({what}); give another file"
                )
        seen.append((flag, target))


def same_file(a: str, b: str) -> bool:
    """Whether paths `a` and `b` name one file: one inode if both exist, else one resolved path."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):  # one of them does not exist (yet), or a NUL byte
        pass
    try:
        return os.path.realpath(a) == os.path.realpath(b)
    except (OSError, ValueError):
        return False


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


@dataclass
class Interrupt:
    """The signal that interrupted a `sigterm_as_ctrl_c` block (SIGINT unless SIGTERM came)."""

    signum: int = signal.SIGINT

    @property
    def exit_code(self) -> int:
        """128 + the signal's number, as a shell reports a command the signal ended: 130, 143."""
        return 128 + self.signum

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the command is, as Ctrl-C raises KeyboardInterrupt."""


def _importing(frame: FrameType | None) -> bool:
    """Whether the interrupted code runs inside an import (importlib's frames on its stack)."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


@contextmanager
def sigterm_as_ctrl_c() -> Iterator[Interrupt]:
    """While the block runs, SIGTERM (timeout, CI runners, systemd) interrupts it as Ctrl-C does.

    Why: on SIGTERM Python dies at once, without the clean-up a KeyboardInterrupt runs: a process pool's
    workers are left blocked on their task pipe forever and a sweep's results are not written. A forked
    worker inherits the handler; in it, the handler restores SIGTERM's default and ends the worker, so
    terminating a worker still ends it. Outside the main thread (no handler can be set there) nothing
    changes.
    """
    record = Interrupt()
    if threading.current_thread() is not threading.main_thread():
        yield record
        return
    owner = os.getpid()

    def on_sigterm(signum: int, frame: FrameType | None) -> None:
        # A forked worker dies as SIGTERM asks, not as the parent would; so does a process caught importing a
        # module, where libraries' import guards (trimesh's `except BaseException`) would swallow the
        # interrupt and leave modules half made. Its files are written whole or not at all either way.
        if os.getpid() != owner or _importing(frame):
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        record.signum = signum
        raise Terminated

    previous = signal.signal(signal.SIGTERM, on_sigterm)
    try:
        yield record
    finally:
        signal.signal(signal.SIGTERM, previous)
