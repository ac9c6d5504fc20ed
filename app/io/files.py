"""Atomic file output: a failed run never leaves a half-written file, and a finished one is readable by others.

Every file SortCell writes (programs, CSV, PNG, JSON) goes through `write_atomic`: a temporary file beside
the target, renamed into place in one step. `tempfile.mkstemp` creates it 0600, which a robot controller's
account could not read, so it gets the mode a plain `open()` would give: 0666 less the user's umask.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

from app.errors import SortCellError
from app.io.reading import file_kind


class OutputPathError(SortCellError):
    """An output path cannot take a file (a folder, a FIFO, a device, or in a missing or read-only folder)."""


_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process's umask, read without changing it where the kernel says it (Linux >= 4.7)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:  # os.umask can only be read by setting it: set and restore under a lock
        mask = os.umask(0o077)
        os.umask(mask)
    return mask


def check_output_path(path: str | Path, *, flag: str | None = None) -> None:
    """Refuse, naming the path as the user gave it, an output that cannot be written as a file."""
    where = f"{flag} {path}" if flag else str(path)
    target = Path(path)
    if str(path).endswith(("/", os.sep)) or target.is_dir():
        raise OutputPathError(f"{where}: is a folder; give a file name")
    _refuse_special(target, where)
    folder = target.parent  # "." for a bare name: a Path's parent is never empty
    if not folder.is_dir():
        raise OutputPathError(f"{where}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"{where}: folder {folder} is not writable")


def write_atomic(path: str | Path, write: Callable[[IO], None], *, binary: bool = False) -> None:
    """Call `write` on a temporary file beside `path`, then rename it into place in one step.

    The file ends up with mode 0666 & ~umask, as if `open(path, "w")` had created it.
    """
    path = Path(path)
    folder = path.parent  # "." for a bare name
    if not folder.is_dir():
        raise FileNotFoundError(f"{path}: folder {folder} does not exist")
    if path.is_dir():  # os.replace would fail naming the temporary file, not the path given
        raise IsADirectoryError(f"{path}: is a folder; give a file name")
    _refuse_special(path, str(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())
        with os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", newline="") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_png_atomic(path: str | Path, fig: Any, *, dpi: int = 110) -> None:
    """Write a matplotlib figure as PNG, atomically (`write_atomic`), then close it: every plot command's
    last step, so a figure never stays open in pyplot's registry after its file is written."""
    import matplotlib.pyplot as plt

    try:
        write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=dpi), binary=True)
    finally:
        plt.close(fig)


def _special_kind(path: Path) -> str | None:
    """What `path` is when it exists and is not a regular file ("a FIFO (named pipe)", "a folder"), else None:
    a rename into place would replace that node itself, not write into it."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):  # not there yet (the usual case), or not a usable path: left to the write
        return None
    return None if stat.S_ISREG(mode) else file_kind(mode)


def _refuse_special(path: Path, where: str) -> None:
    """Refuse an output that exists and is not a regular file (a FIFO, /dev/null)."""
    kind = _special_kind(path)
    if kind is not None:
        raise OutputPathError(f"{where}: is {kind}, not a regular file; give a file name")


def write_json_atomic(path: str | Path, data: Any) -> None:
    """Write `data` as indented JSON, atomically."""

    def dump(f: IO[str]) -> None:
        json.dump(data, f, indent=2)
        f.write("\n")

    write_atomic(path, dump)


def check_output_folder(path: str | Path, *, flag: str | None = None, names: Sequence[str] = ()) -> None:
    """Refuse, naming the path as the user gave it, an output folder that cannot be written, or one in which
    a file of `names` to be written is already something else (a folder, a FIFO): found before the work,
    not after it with part of the folder written."""
    where = f"{flag} {path}" if flag else str(path)
    target = Path(path)
    if target.is_symlink() and not target.exists():
        raise OutputPathError(f"{where}: is a link to nothing; give a folder")
    if target.exists() and not target.is_dir():
        raise OutputPathError(f"{where}: is a file; a several-robot run writes a folder (one program per robot)")
    _refuse_taken_names(target, names, where)
    parent = target.parent  # "." for a bare name
    if not parent.is_dir():
        raise OutputPathError(f"{where}: folder {parent} does not exist")
    if not os.access(target if target.is_dir() else parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{where}: is not writable")


def write_folder_atomic(path: str | Path, files: dict[str, str], *, last: str) -> None:
    """Write text files into a folder so that no reader ever sees part of the set.

    A new folder is filled beside its place and renamed into place in one step; into an existing one,
    each file is renamed in, `last` (the manifest naming the others) after every other file.
    """
    target = Path(path)
    parent = target.parent  # "." for a bare name
    _refuse_taken_names(target, list(files), str(target))  # before any file is written
    if target.is_symlink() and not target.exists():
        raise OutputPathError(f"{target}: is a link to nothing; give a folder")
    if not target.exists():
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent))
        try:
            os.chmod(tmp, 0o777 & ~current_umask())
            for name, text in files.items():
                _write_text(tmp / name, text)
            os.rename(tmp, target)
        except BaseException:
            for child in tmp.glob("*"):
                child.unlink(missing_ok=True)
            tmp.rmdir()
            raise
        return
    for name in [n for n in files if n != last] + [last]:
        _write_text(target / name, files[name])


def _refuse_taken_names(folder: Path, names: Sequence[str], where: str) -> None:
    for name in names:
        kind = _special_kind(folder / name)
        if kind is not None:
            raise OutputPathError(f"{where}: {name} in it is {kind}, not a file it can replace")


def _write_text(path: Path, text: str) -> None:
    def write(f: IO[str]) -> None:
        f.write(text)

    write_atomic(path, write)
