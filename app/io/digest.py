"""Content digests (SHA-256): what a saved result was computed from, so that a rerun can tell it is stale.

A digest is of the content, never of a name or a modification time: a file edited back to what it was
is the same input, and a copy under another name with the same bytes is too.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path
from typing import Any

from app.io.reading import open_regular

CHUNK_BYTES = 1 << 20  # files are hashed a MB at a time, so a large mesh never sits whole in memory


def json_sha256(data: Any) -> str:
    """SHA-256 (hex) of parsed JSON as canonical text: sorted keys, no spaces, so the layout of the file
    does not count, only what it says."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def folder_sha256(folder: str | Path) -> str:
    """SHA-256 (hex) of every regular file below `folder` (linked folders followed once; names starting
    with a dot skipped: .git, editor swap files): each file's path relative to `folder`, size and bytes.

    OSError when a file cannot be read. Entries that are not regular files (a FIFO, a device, a link to
    nothing) are not opened, so they cannot hang it, and do not count.
    """
    root = Path(folder)
    files: list[tuple[str, Path]] = []
    seen: set[tuple[int, int]] = set()
    for here, dirs, names in os.walk(root, followlinks=True):
        st = os.stat(here)
        if (st.st_dev, st.st_ino) in seen:  # a link back up the tree: walked already
            dirs[:] = []
            continue
        seen.add((st.st_dev, st.st_ino))
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for name in names:
            path = Path(here) / name
            try:
                regular = not name.startswith(".") and stat.S_ISREG(os.stat(path).st_mode)
            except FileNotFoundError:  # a link to nothing: nothing to read
                regular = False
            if regular:
                files.append((path.relative_to(root).as_posix(), path))
    digest = hashlib.sha256()
    for rel, path in sorted(files):
        with open_regular(path) as f:
            size = os.fstat(f.fileno()).st_size
            digest.update(f"{rel}\0{size}\0".encode())
            while chunk := f.read(CHUNK_BYTES):
                digest.update(chunk)
    return digest.hexdigest()
