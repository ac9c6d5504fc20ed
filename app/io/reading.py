"""Reading a file a user named: only a regular file, never a FIFO or a device, so no read can hang.

Opening a FIFO for reading blocks until some process opens it for writing, which may be never; a
character device such as /dev/zero or a terminal never ends. So every file SortCell reads is opened
without blocking, checked to be a regular file on the open descriptor (not on the name, which could be
swapped between a check and the open) and refused otherwise. `check_regular_file` is for a library that
opens the path itself (a URDF parser, a mesh loader): call it just before handing the path over.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import BinaryIO

from app.errors import SortCellError


class NotRegularFileError(OSError):
    """The path names something other than a regular file (a FIFO, a device, a folder, a socket)."""

    def __init__(self, path: str | Path, kind: str) -> None:
        super().__init__(f"{path}: is {kind}, not a regular file")
        self.kind = kind


def file_kind(mode: int) -> str:
    """'a FIFO', 'a folder', 'a character device' ... for an st_mode, as a message names it."""
    kinds = (
        (stat.S_ISREG, "a regular file"),
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "not a file")


def open_regular(path: str | Path) -> BinaryIO:
    """`path` opened for binary reading; NotRegularFileError (an OSError) unless it is a regular file.

    O_NONBLOCK makes the open of a FIFO return at once instead of waiting for a writer; the descriptor's
    own fstat then decides, and a regular file is read as usual (the flag has no effect on one).
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise NotRegularFileError(path, file_kind(mode))
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def check_regular_file(path: str | Path, error: type[SortCellError]) -> None:
    """Raise `error` ('<path>: is a FIFO (named pipe), not a regular file') unless `path` is a regular file.

    For a path another library will open: a missing or unreadable file is left to that library's own
    message (this check only keeps it from hanging).
    """
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return
    if not stat.S_ISREG(mode):
        raise error(f"{path}: is {file_kind(mode)}, not a regular file")
