"""Files as another user or a robot controller meets them: modes from the umask, exact CSV text, no debris."""

import csv
import dataclasses
import os
import re
import stat
import subprocess
import sys

import numpy as np
import pytest

from app.io.files import OutputPathError, check_output_path, current_umask, write_atomic, write_json_atomic
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.programs.format import ProgramError, write_trajectory_csv
from tests.support.problems import paper_problem

PLANNER = {"name": "sequential", "seed": None, "params": {}, "plan_time_s": 0.0}


def _mode(path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.slow
@pytest.mark.parametrize("umask, expected", [(0o022, 0o644), (0o077, 0o600)])
def test_every_file_the_cli_writes_has_the_mode_the_umask_gives(tmp_path, umask, expected):
    def run(*args):
        out = subprocess.run(
            [sys.executable, "-m", "app", *args],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            preexec_fn=lambda: os.umask(umask),
        )
        assert out.returncode == 0, out.stderr

    run("scene", "--seed", "1", "-o", "scene.json")
    run("plan", "--planner", "greedy", "-o", "program.json", "--csv", "traj.csv")
    run("compare", "--sets", "1", "--planners", "sequential", "--json", "compare.json", "--plot", "fig2.png")
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == ["compare.json", "fig2.png", "program.json", "scene.json", "traj.csv"]  # and no temporaries
    for name in written:
        assert _mode(tmp_path / name) == expected, name


def test_an_atomic_write_gets_the_same_mode_as_a_plain_open(tmp_path):
    (tmp_path / "plain.txt").write_text("x")  # open() applies the umask itself: the independent reference
    write_atomic(tmp_path / "atomic.txt", lambda f: f.write("x"))
    write_atomic(tmp_path / "atomic.bin", lambda f: f.write(b"x"), binary=True)
    assert _mode(tmp_path / "atomic.txt") == _mode(tmp_path / "plain.txt")
    assert _mode(tmp_path / "atomic.bin") == _mode(tmp_path / "plain.txt")


def test_the_umask_is_read_without_changing_it():
    before = os.umask(0o027)
    try:
        assert current_umask() == 0o027
        assert current_umask() == 0o027  # reading twice did not change it
    finally:
        os.umask(before)


def test_a_folder_or_a_missing_folder_is_refused_naming_the_path_as_given(tmp_path):
    with pytest.raises(OutputPathError, match=f"^-o {re.escape(str(tmp_path))}: is a folder"):
        check_output_path(tmp_path, flag="-o")
    with pytest.raises(OutputPathError, match=r"^--csv nope/t\.csv: folder nope does not exist"):
        check_output_path("nope/t.csv", flag="--csv")
    with pytest.raises(OutputPathError, match="is a folder"):
        check_output_path("out/")
    check_output_path(tmp_path / "fine.json")  # a new file in an existing folder is fine


def test_writing_over_a_folder_fails_naming_it_and_leaves_nothing(tmp_path):
    folder = tmp_path / "taken"
    folder.mkdir()
    with pytest.raises(IsADirectoryError, match="taken: is a folder"):
        write_json_atomic(folder, {"a": 1})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"] and not any(folder.iterdir())


# ------------------------------------------------------------------------------------------ CSV
@pytest.fixture(scope="module")
def paper_program():
    problem = paper_problem()
    return compile_program(simulate(problem, ["c3", "c1", "c7"]), planner=PLANNER)


def _read(path):
    with path.open(newline="") as f:
        return list(csv.reader(f))


def test_csv_times_are_exact_multiples_of_dt_with_the_decimals_dt_needs(paper_program, tmp_path):
    assert paper_program.dt == 0.01
    path = tmp_path / "traj.csv"
    write_trajectory_csv(path, paper_program)
    rows = _read(path)[1:]
    assert len(rows) == len(paper_program.t) > 100
    for n, row in enumerate(rows):  # sample n at n hundredths of a second, written as a decimal
        assert row[0] == f"{n // 100}.{n % 100:02d}", n


@pytest.mark.parametrize("dt, decimals", [(0.05, 2), (0.1, 1), (0.025, 3), (1.0, 0)])
def test_csv_times_for_other_steps_have_no_float_noise(paper_program, tmp_path, dt, decimals):
    m = 40
    program = dataclasses.replace(paper_program, dt=dt, t=np.arange(m) * dt, q=paper_program.q[:m])
    path = tmp_path / "traj.csv"
    write_trajectory_csv(path, program)
    times = [row[0] for row in _read(path)[1:]]
    pattern = r"\d+" if decimals == 0 else rf"\d+\.\d{{{decimals}}}"
    assert all(re.fullmatch(pattern, t) for t in times), times[:5]
    assert [round(float(t) / dt) for t in times] == list(range(m))
    assert all(abs(float(t) - n * dt) < 1e-12 for n, t in enumerate(times))


def test_csv_joint_values_have_nine_decimals_and_read_back_within_half_a_nanoradian(paper_program, tmp_path):
    path = tmp_path / "traj.csv"
    write_trajectory_csv(path, paper_program)
    rows = _read(path)
    assert rows[0] == ["t", "base_yaw", "shoulder", "elbow", "wrist_pitch"]
    cells = [c for row in rows[1:] for c in row[1:]]
    assert all(re.fullmatch(r"-?\d+\.\d{9}", c) for c in cells)
    assert not any(c.startswith("-") and float(c) == 0.0 for c in cells)  # no "-0.000000000"
    q = np.array([row[1:] for row in rows[1:]], dtype=float)
    assert np.max(np.abs(q - paper_program.q)) <= 0.5e-9 + 1e-15


def test_a_trajectory_not_sampled_every_dt_is_refused(paper_program, tmp_path):
    t = paper_program.t.copy()
    t[5] += 0.003
    with pytest.raises(ProgramError, match="every trajectory.dt"):
        write_trajectory_csv(tmp_path / "traj.csv", dataclasses.replace(paper_program, t=t))
    assert list(tmp_path.iterdir()) == []
