"""The command line as a user meets it: real subprocesses, exit codes, one-line errors."""

import json
import subprocess
import sys

import pytest

from app.paths import DEFAULT_SCENE


def sortcell(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "app", *args], capture_output=True, text=True, cwd=cwd)


def test_simulate_prints_the_schedule_of_the_paper_scene(tmp_path):
    out = sortcell("simulate", "--order", "c3,c1,c7", cwd=tmp_path)  # works from any folder
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("scene paper: robot arm4")
    assert [ln.split()[1] for ln in lines[2:5]] == ["c3", "c1", "c7"]
    assert lines[-1].startswith("total value ")


def test_scene_writes_the_same_file_for_the_same_seed(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert sortcell("scene", "--seed", "3", "--cubes", "12", "-o", str(a)).returncode == 0
    assert sortcell("scene", "--seed", "3", "--cubes", "12", "-o", str(b)).returncode == 0
    assert a.read_text() == b.read_text()
    assert len(json.loads(a.read_text())["cubes"]) == 12
    out = sortcell("simulate", "--scene", str(a), "--robot", "scara4")
    assert out.returncode == 0 and "robot scara4" in out.stdout


def _assert_one_line_error(out, *needles):
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    for n in needles:
        assert n in out.stderr


@pytest.mark.parametrize(
    "text, needle",
    [
        ("{not json", "not valid JSON"),
        (DEFAULT_SCENE.read_text().replace('"speed": 0.03', '"speed": NaN'), "NaN"),
        (DEFAULT_SCENE.read_text().replace('"model": "arm4"', '"model": "ur5"'), "robot.model"),
    ],
)
def test_a_broken_scene_file_gives_one_line_and_exit_code_2(tmp_path, text, needle):
    path = tmp_path / "bad.json"
    path.write_text(text)
    _assert_one_line_error(sortcell("simulate", "--scene", str(path)), str(path), needle)


def test_unknown_cube_ids_missing_files_and_bad_arguments_are_one_line_errors(tmp_path):
    _assert_one_line_error(sortcell("simulate", "--order", "c1,zz"), "'zz'")
    _assert_one_line_error(sortcell("simulate", "--scene", str(tmp_path / "nope.json")), "nope.json")
    _assert_one_line_error(sortcell("scene", "--seed", "x", "-o", "f.json"), "--seed")
    _assert_one_line_error(
        sortcell("scene", "--seed", "1", "--cubes", "0", "-o", str(tmp_path / "z.json")), "--cubes"
    )
    assert not (tmp_path / "z.json").exists()
    _assert_one_line_error(sortcell("simulate", "--robot", "ur5"), "ur5")
