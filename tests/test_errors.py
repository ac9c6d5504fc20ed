"""Library errors name a bad argument by its keyword; the command line words it as its flag."""

import ast
import pickle
import re
from pathlib import Path

import pytest

from app.errors import Argument, SceneError, SortCellError
from app.world.random_scene import random_scene_dict
from tests.support.cli import sortcell

APP = Path(__file__).resolve().parent.parent / "app"


def test_an_error_names_its_argument_by_keyword_and_a_front_end_by_its_flag():
    exc = SceneError(Argument("n_cubes", 250), ": cannot place that many cubes")
    assert str(exc) == "n_cubes=250: cannot place that many cubes"
    assert exc.worded({"n_cubes": "--cubes"}) == "--cubes 250: cannot place that many cubes"
    assert exc.worded({"seed": "--seed"}) == str(exc)  # a flag table without it leaves the keyword


def test_an_error_sent_from_a_worker_process_keeps_its_arguments():
    exc = pickle.loads(pickle.dumps(SortCellError(Argument("max_rows", 7), ": too many")))
    assert type(exc) is SortCellError and exc.worded({"max_rows": "--max-rows"}) == "--max-rows 7: too many"


def test_the_random_scene_library_names_n_cubes_and_the_command_line_names_cubes(tmp_path):
    with pytest.raises(SceneError, match=r"^n_cubes must be at most 200, got 201$"):
        random_scene_dict(seed=1, n_cubes=201)
    out = sortcell("scene", "--seed", "1", "--cubes", "201", "-o", str(tmp_path / "s.json"))
    assert out.returncode == 2 and out.stderr == "sortcell: error: --cubes must be at most 200, got 201\n"


def _flag_texts_in_raises(path: Path) -> list[str]:
    """String pieces naming a flag ('--x') inside the `raise` statements of a module."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Raise):
            for sub in ast.walk(node):
                text = sub.value if isinstance(sub, ast.Constant) else None
                if isinstance(text, str) and re.search(r"(^|\s)--\w", text):
                    found.append(f"{path.name}:{sub.lineno}: {sub.value!r}")
    return found


def test_no_library_error_names_a_command_line_flag():
    library = [p for p in APP.rglob("*.py") if p.relative_to(APP).parts[0] not in ("cli", "ui")]
    assert len(library) > 40
    assert [hit for p in library for hit in _flag_texts_in_raises(p)] == []


def test_the_flag_check_finds_a_flag_in_a_raise(tmp_path):
    planted = tmp_path / "m.py"
    planted.write_text('def f():\n    raise ValueError(f"--seed must be 0 or more, got {1}")\n')
    assert _flag_texts_in_raises(planted) == ["m.py:2: '--seed must be 0 or more, got '"]
