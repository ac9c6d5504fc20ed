"""The wheel carries the whole package and its data, and every library the code imports is declared."""

import ast
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())
# import name -> distribution, where they differ; the standard library is sys.stdlib_module_names
DISTRIBUTION_OF = {"yaml": "pyyaml"}


def _subpackages() -> set[str]:
    return {
        ".".join(init.parent.relative_to(REPO).parts)
        for init in (REPO / "app").rglob("__init__.py")
        if "__pycache__" not in init.parts
    }


def test_the_wheel_lists_every_subpackage_of_app_and_the_two_data_folders():
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    assert listed - {"app.data.robots", "app.data.scenes"} == _subpackages()
    dirs = PYPROJECT["tool"]["setuptools"]["package-dir"]
    assert dirs == {"app.data.robots": "robots", "app.data.scenes": "scenes"}


def _imported_top_levels() -> set[str]:
    names = set()
    for path in (REPO / "app").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"app", "__future__"}


def _declared() -> set[str]:
    deps = PYPROJECT["project"]["dependencies"] + PYPROJECT["project"]["optional-dependencies"]["ray"]
    out = set()
    for spec in deps:
        name = spec.split(";")[0]
        for stop in "<>=!~[ ":
            name = name.split(stop)[0]
        out.add(name.lower())
    return out


def test_every_library_the_package_imports_is_declared():
    missing = {n for n in _imported_top_levels() if DISTRIBUTION_OF.get(n, n).lower() not in _declared()}
    assert not missing, f"imported by app/ but not in pyproject's dependencies: {sorted(missing)}"


@pytest.mark.parametrize("name", ["coal", "placo", "yourdfpy", "viser"])
def test_the_direct_imports_seen_include_the_ones_that_arrive_through_other_packages(name):
    assert name in _imported_top_levels()


def _private_imports(root: Path) -> list[str]:
    out = []
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in ("app", "tests"):
                out += [
                    f"{path.relative_to(REPO)}:{node.lineno}: {a.name} from {node.module}"
                    for a in node.names
                    if a.name.startswith("_")
                ]
    return out


@pytest.mark.parametrize("folder", ["app", "tests", "benchmarks"])
def test_no_module_imports_a_private_name_of_another(folder):
    assert _private_imports(REPO / folder) == []
