"""Where the built-in robots, scenes and JSON Schemas are: found through the package, never the working directory.

A wheel carries `robots/` and `scenes/` as package data under `app/data/`; a source checkout (an editable
install) finds them at the repository's top level, where the project keeps them. Robot paths written
into programs are relative to DATA_ROOT, so a program reads the same from either.
"""

from importlib import resources
from pathlib import Path

PACKAGE_DIR = Path(str(resources.files("app")))
SCHEMAS_DIR = PACKAGE_DIR / "schemas"


def _data_root() -> Path:
    packaged = PACKAGE_DIR / "data"
    return packaged if (packaged / "robots").is_dir() else PACKAGE_DIR.parent


DATA_ROOT = _data_root()
ROBOTS_DIR = DATA_ROOT / "robots"
SCENES_DIR = DATA_ROOT / "scenes"
DEFAULT_SCENE = SCENES_DIR / "paper.json"
