"""Where the robots/ and scenes/ folders are: resolved from the package, never from the working directory."""

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
ROBOTS_DIR = REPO_ROOT / "robots"
SCENES_DIR = REPO_ROOT / "scenes"
DEFAULT_SCENE = SCENES_DIR / "paper.json"
