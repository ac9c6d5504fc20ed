"""What the commands read and write: only regular files are read (a FIFO never hangs a command), and no output
may be the same file as an input or as another output (refused before any work, naming both flags)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time

import pytest

from app.cli.common import same_file
from app.cli.main import main
from app.paths import DATA_ROOT, ROBOTS_DIR, SCENES_DIR

FIFO_TIMEOUT_S = 120  # a refusal takes about 2 s; a command still running after this has hung on the FIFO
SPEC = {
    "format": "sortcell.sweep/1",
    "scene": "scene.json",
    "count": 2,
    "seeds": [1],
    "grid": {"planner": ["greedy"]},
}


def _refused_in_one_line(code: int, err: str) -> str:
    lines = err.splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("sortcell: error: "), (code, err)
    assert "Traceback" not in err
    return lines[0]


# ------------------------------------------------------------------------------- outputs on inputs
@pytest.fixture
def files(tmp_path):
    """A line scene, a sweep spec naming it, and the bytes of each (so a test can see nothing was written)."""
    scene = tmp_path / "scene.json"
    shutil.copy(SCENES_DIR / "line.json", scene)
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(SPEC))
    return {
        "dir": tmp_path,
        "scene": scene,
        "spec": spec,
        "bytes": {scene: scene.read_bytes(), spec: spec.read_bytes()},
    }


OVERLAPS = [  # (argv with {scene}, {spec}, {a}, {dir}; the two flags the refusal must name)
    (["plan", "--scene", "{paper}", "-o", "{paper}"], ("-o", "--scene")),
    (["plan", "--scene", "{paper}", "--csv", "{paper}"], ("--csv", "--scene")),
    (["plan", "--scene", "{paper}", "-o", "{a}", "--csv", "{dir}/./a.json"], ("--csv", "-o")),
    (["line", "--scene", "{scene}", "--count", "2", "--json", "{scene}"], ("--json", "--scene")),
    (["line", "--scene", "{scene}", "--count", "2", "-o", "{scene}"], ("-o", "--scene")),
    (["line", "--scene", "{scene}", "--count", "2", "--json", "{a}", "-o", "{a}"], ("-o", "--json")),
    (["line", "--scene", "{scene}", "--count", "2", "--json", "{a}", "--plot", "{a}"], ("--plot", "--json")),
    (["compare", "--scenes", "{paper}", "{scene}", "--json", "{scene}"], ("--json", "--scenes")),
    (["compare", "--sets", "1", "--json", "{a}", "--plot", "{a}"], ("--json", "--plot")),
    (["sweep", "--spec", "{spec}", "--csv", "{spec}"], ("--csv", "--spec")),
    (["sweep", "--spec", "{spec}", "--json", "{spec}"], ("--json", "--spec")),
    (["sweep", "--spec", "{spec}", "--csv", "{scene}"], ("--csv", "the scene of --spec")),
    (["sweep", "--spec", "{spec}", "--json", "{a}", "--csv", "{a}"], ("--csv", "--json")),
    (["post", "{scene}", "--target", "rapid", "-o", "{scene}"], ("-o", "program")),
]


@pytest.mark.parametrize("argv, flags", OVERLAPS)
def test_an_output_on_an_input_or_on_another_output_is_refused_naming_both_flags(
    files, tmp_path, capsys, argv, flags
):
    paper = tmp_path / "paper.json"
    shutil.copy(SCENES_DIR / "paper.json", paper)
    files["bytes"][paper] = paper.read_bytes()
    names = {
        "scene": files["scene"],
        "spec": files["spec"],
        "paper": paper,
        "a": tmp_path / "a.json",
        "dir": tmp_path,
    }
    args = [a.format(**names) for a in argv]
    line = _refused_in_one_line(main(args), capsys.readouterr().err)
    first, second = flags
    assert f"error: {first} " in line and f"is the same file as {second} " in line, line
    for path, before in files["bytes"].items():
        assert path.read_bytes() == before  # nothing was overwritten
    assert not (tmp_path / "a.json").exists()  # nor written


def test_a_hard_link_or_a_symlink_to_the_scene_is_the_same_file(tmp_path, capsys):
    paper = tmp_path / "paper.json"
    shutil.copy(SCENES_DIR / "paper.json", paper)
    os.link(paper, tmp_path / "hard.json")
    (tmp_path / "soft.json").symlink_to(paper)
    for other in ("hard.json", "soft.json"):
        line = _refused_in_one_line(
            main(["plan", "--scene", str(paper), "-o", str(tmp_path / other)]), capsys.readouterr().err
        )
        assert f"-o {tmp_path / other}: is the same file as --scene {paper}" in line
    assert paper.read_text() == (SCENES_DIR / "paper.json").read_text()


def test_same_file_is_one_inode_or_one_resolved_path_and_nothing_else(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text("{}")
    b.write_text("{}")  # same bytes, another file
    os.link(a, tmp_path / "hard.json")
    assert same_file(str(a), str(tmp_path / "hard.json"))
    assert same_file(str(a), f"{tmp_path}/./a.json")
    assert same_file(str(tmp_path / "new.json"), f"{tmp_path}/sub/../new.json")  # neither exists yet
    assert not same_file(str(a), str(b))
    assert not same_file(str(a), str(tmp_path / "new.json"))


def test_distinct_outputs_beside_their_input_are_written(tmp_path, capsys):
    paper = tmp_path / "paper.json"
    shutil.copy(SCENES_DIR / "paper.json", paper)
    code = main(["plan", "--scene", str(paper), "--planner", "greedy", "-o", str(tmp_path / "p.json"),
                 "--csv", str(tmp_path / "p.csv")])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert (tmp_path / "p.json").is_file() and (tmp_path / "p.csv").is_file()


def test_an_output_that_is_a_fifo_is_refused_and_left_as_it_is(tmp_path, capsys):
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    line = _refused_in_one_line(
        main(["plan", "--scene", str(SCENES_DIR / "paper.json"), "-o", str(fifo)]), capsys.readouterr().err
    )
    assert line == f"sortcell: error: -o {fifo}: is a FIFO (named pipe), not a regular file; give a file name"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # not replaced by a regular file


# ----------------------------------------------------------------------------------- FIFOs as inputs
def _cell_with_a_fifo_program(folder):
    """cell.json listing r1.json, a FIFO, and r2.json (the verifier reads r1 first)."""
    scene = json.loads((SCENES_DIR / "line-2.json").read_text())
    robots = [{"id": r["id"], "model": r["model"], "program": f"{r['id']}.json", "picked": 0, "value": 0}
              for r in scene["robots"]]  # fmt: skip
    manifest = {"format": "sortcell.cell/1", "scene": scene, "policy": "coordinated", "planner": "greedy",
                "seed": 1, "clearance_m": 0.01, "robots": robots, "totals": {"picked": 0, "value": 0}}  # fmt: skip
    (folder / "cell.json").write_text(json.dumps(manifest))
    os.mkfifo(folder / "r1.json")
    (folder / "r2.json").write_text("{}")
    return folder / "cell.json", folder / "r1.json"


def _fifo_case(kind, tmp):
    """(argv, the FIFO) for one kind of file a command reads, the FIFO in its place."""
    fifo = tmp / "fifo.json"
    if kind == "cell program (verify)":
        manifest, fifo = _cell_with_a_fifo_program(tmp)
        return ["verify", str(manifest)], fifo
    if kind == "cell program (post)":
        manifest, fifo = _cell_with_a_fifo_program(tmp)
        return ["post", str(manifest), "--target", "rapid", "-o", str(tmp / "posted")], fifo
    if kind == "spec's scene":
        os.mkfifo(tmp / "scene.json")
        (tmp / "spec.json").write_text(json.dumps(SPEC))
        return ["sweep", "--spec", str(tmp / "spec.json"), "--workers", "1"], tmp / "scene.json"
    if kind == "sweep results (--json)":
        shutil.copy(SCENES_DIR / "line.json", tmp / "scene.json")
        (tmp / "spec.json").write_text(json.dumps(SPEC))
        os.mkfifo(fifo)
        return ["sweep", "--spec", str(tmp / "spec.json"), "--workers", "1", "--json", str(fifo)], fifo
    os.mkfifo(fifo)
    return {
        "scene (plan)": ["plan", "--scene", str(fifo)],
        "scene (simulate)": ["simulate", "--scene", str(fifo)],
        "scene (line)": ["line", "--scene", str(fifo), "--count", "2"],
        "scenes (compare)": ["compare", "--scenes", str(fifo)],
        "program (verify)": ["verify", str(fifo)],
        "program (post)": ["post", str(fifo), "--target", "rapid"],
        "sweep spec": ["sweep", "--spec", str(fifo)],
    }[kind], fifo


FIFO_KINDS = [
    "scene (plan)",
    "scene (simulate)",
    "scene (line)",
    "scenes (compare)",
    "program (verify)",
    "program (post)",
    "cell program (verify)",
    "cell program (post)",
    "sweep spec",
    "spec's scene",
    "sweep results (--json)",
]


@pytest.mark.parametrize("kind", FIFO_KINDS)
def test_a_fifo_where_a_file_is_read_is_refused_in_one_line_without_hanging(tmp_path, kind):
    argv, fifo = _fifo_case(kind, tmp_path)
    out = subprocess.run(
        [sys.executable, "-m", "app", *argv], capture_output=True, text=True, cwd=DATA_ROOT, timeout=FIFO_TIMEOUT_S
    )
    line = _refused_in_one_line(out.returncode, out.stderr)
    assert f"{fifo}: is a FIFO (named pipe), not a regular file" in line, line


def test_a_fifo_as_a_user_robot_folders_robot_json_is_refused_in_one_line_without_hanging(tmp_path):
    folder = tmp_path / "myarm"
    folder.mkdir()
    shutil.copy(ROBOTS_DIR / "arm4" / "robot.urdf", folder / "robot.urdf")
    os.mkfifo(folder / "robot.json")
    scene = json.loads((SCENES_DIR / "paper.json").read_text())
    scene["robot"]["model"] = "myarm"
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    out = subprocess.run(
        [sys.executable, "-m", "app", "plan", "--scene", str(tmp_path / "scene.json")],
        capture_output=True, text=True, cwd=DATA_ROOT, timeout=FIFO_TIMEOUT_S,
    )  # fmt: skip
    line = _refused_in_one_line(out.returncode, out.stderr)
    assert f"{folder / 'robot.json'}" in line, line  # the robot loader's own words: not a usable robot.json


def test_a_fifo_as_a_user_robots_urdf_is_refused_in_one_line_by_the_planner_and_the_verifier(tmp_path):
    """The URDF is read by the robot model (strict XML, then yourdfpy), and by the verifier's replay of a
    program naming the folder: a FIFO there hung both."""
    folder = tmp_path / "myarm"
    shutil.copytree(ROBOTS_DIR / "arm4", folder)
    scene = json.loads((SCENES_DIR / "paper.json").read_text())
    scene["robot"]["model"] = str(folder)
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    program = tmp_path / "p.json"
    made = subprocess.run(
        [sys.executable, "-m", "app", "plan", "--scene", str(tmp_path / "scene.json"), "--planner", "greedy",
         "-o", str(program)], capture_output=True, text=True, cwd=DATA_ROOT, timeout=600,
    )  # fmt: skip
    assert made.returncode == 0, made.stderr
    (folder / "robot.urdf").unlink()
    os.mkfifo(folder / "robot.urdf")
    for argv in (["plan", "--scene", str(tmp_path / "scene.json")], ["verify", str(program)]):
        cmd = [sys.executable, "-m", "app", *argv]
        out = subprocess.run(cmd, capture_output=True, text=True, cwd=DATA_ROOT, timeout=FIFO_TIMEOUT_S)
        line = _refused_in_one_line(out.returncode, out.stderr)
        assert f"{folder / 'robot.urdf'}: is a FIFO (named pipe), not a regular file" in line, (argv, line)


def test_a_run_folder_whose_manifest_name_is_taken_by_a_folder_is_refused_before_the_run(tmp_path):
    """-o into a folder where cell.json is a folder: refused before the run, and no program is written
    (it used to write every program, then fail on the manifest)."""
    (tmp_path / "run" / "cell.json").mkdir(parents=True)
    out = subprocess.run(
        [sys.executable, "-m", "app", "line", "--scene", str(SCENES_DIR / "line-2.json"), "--duration", "5",
         "-o", str(tmp_path / "run")], capture_output=True, text=True, cwd=DATA_ROOT, timeout=600,
    )  # fmt: skip
    line = _refused_in_one_line(out.returncode, out.stderr)
    assert "cell.json in it is a folder, not a file it can replace" in line, line
    assert out.stdout == "" and sorted(p.name for p in (tmp_path / "run").iterdir()) == ["cell.json"]


def test_writing_a_folder_over_a_name_that_is_not_a_file_writes_nothing(tmp_path):
    from app.io.files import OutputPathError, write_folder_atomic

    (tmp_path / "cell.json").mkdir()
    with pytest.raises(OutputPathError, match="cell.json in it is a folder"):
        write_folder_atomic(tmp_path, {"r1.json": "{}", "cell.json": "{}"}, last="cell.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cell.json"]


def _sigterm_handled(pid: int) -> bool:
    with open(f"/proc/{pid}/status") as f:
        caught = int(next(line for line in f if line.startswith("SigCgt")).split()[1], 16)
    return bool(caught & (1 << (signal.SIGTERM - 1)))


@pytest.mark.parametrize("after_s", [0.0, 5.0])
def test_sigterm_stops_any_command_as_ctrl_c_does_and_leaves_no_file(tmp_path, after_s):
    """A long `sortcell line` sent SIGTERM (timeout, CI runners, systemd): it ends with 143 (128 + 15), no
    traceback and no report written. A SIGTERM that comes while a module is still being imported ends it
    at once as SIGTERM's default does (-15), since libraries' import guards would swallow an interrupt."""
    out = tmp_path / "r.json"
    p = subprocess.Popen(
        [sys.executable, "-m", "app", "line", "--scene", str(SCENES_DIR / "line.json"), "--duration", "20000",
         "--json", str(out)], cwd=DATA_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        t0 = time.monotonic()
        while not _sigterm_handled(p.pid) and time.monotonic() - t0 < FIFO_TIMEOUT_S:
            time.sleep(0.02)
        time.sleep(after_s)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=FIFO_TIMEOUT_S)
    finally:
        p.kill()
    assert p.returncode in ((-signal.SIGTERM, 128 + signal.SIGTERM) if after_s == 0 else (128 + signal.SIGTERM,))
    assert "Traceback" not in err and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("make", "extra", "says"),
    [
        (lambda tmp: (tmp / "run").symlink_to(tmp / "nowhere"), [], "-o {run}: is a link to nothing"),
        (lambda tmp: (tmp / "run").mkdir(), ["--json", "{run}/cell.json"],
         "-o (cell.json) {run}/cell.json: is the same file as --json {run}/cell.json (another output)"),
    ],
)  # fmt: skip
def test_a_run_folder_that_cannot_take_the_runs_files_is_refused_before_the_run(tmp_path, make, extra, says):
    """-o as a dangling link (it gave a traceback after the run), and --json on a file the folder gets
    (the manifest silently replaced the report): one line, before the run, nothing written."""
    make(tmp_path)
    run = str(tmp_path / "run")
    argv = ["line", "--scene", str(SCENES_DIR / "line-2.json"), "--count", "3", "-o", run]
    argv += [a.format(run=run) for a in extra]
    out = subprocess.run([sys.executable, "-m", "app", *argv], capture_output=True, text=True, cwd=DATA_ROOT,
                         timeout=FIFO_TIMEOUT_S)  # fmt: skip
    line = _refused_in_one_line(out.returncode, out.stderr)
    assert says.format(run=run) in line, line
    assert out.stdout == "" and (not (tmp_path / "run").is_dir() or list((tmp_path / "run").iterdir()) == [])
