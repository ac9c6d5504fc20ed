"""The sortcell command as a user runs it: a subprocess of this Python, from the repository by default."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from app.paths import DATA_ROOT


def sortcell(*args: str, cwd: Path | str | None = DATA_ROOT, timeout: float = 600) -> subprocess.CompletedProcess:
    """`python -m app ARGS`: its exit code, stdout and stderr (text)."""
    return subprocess.run(
        [sys.executable, "-m", "app", *args], capture_output=True, text=True, cwd=cwd, timeout=timeout
    )
