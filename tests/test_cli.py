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


def test_plan_prints_the_chosen_cubes_value_cycle_time_and_plan_time():
    out = sortcell("plan", "--planner", "exact")
    assert out.returncode == 0, out.stderr
    assert "planner exact" in out.stdout.splitlines()[0]
    last = out.stdout.splitlines()[-1]
    assert last.startswith("total value ") and "cycle time" in last and "plan time" in last


def test_plan_refuses_bad_ga_parameters_in_one_line():
    _assert_one_line_error(sortcell("plan", "--population", "0"), "population")
    _assert_one_line_error(sortcell("plan", "--mutation-rate", "2"), "mutation_rate")
    _assert_one_line_error(sortcell("plan", "--planner", "annealing"), "--planner")


def test_compare_prints_the_papers_tables_and_writes_json_and_a_plot(tmp_path):
    js, png = tmp_path / "c.json", tmp_path / "c.png"
    out = sortcell("compare", "--sets", "2", "--planners", "sequential,ga", "--json", str(js), "--plot", str(png))
    assert out.returncode == 0, out.stderr
    assert "Choice/Set" in out.stdout and "Total value" in out.stdout and "ratio to exact" in out.stdout
    data = json.loads(js.read_text())
    assert len(data["scenes"]) == 2
    for sc in data["scenes"]:
        assert sc["cubes"] == 9
        assert set(sc["results"]) == {"sequential", "ga", "exact"}
        assert sc["results"]["ga"]["value"] <= sc["results"]["exact"]["value"]
        assert isinstance(sc["results"]["ga"]["picked"], list) and sc["results"]["ga"]["plan_time_s"] > 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_exports_a_program_and_trajectory_that_verify_accepts(tmp_path):
    prog, csv = tmp_path / "program.json", tmp_path / "traj.csv"
    out = sortcell("plan", "--planner", "ga", "--seed", "3", "-o", str(prog), "--csv", str(csv))
    assert out.returncode == 0, out.stderr
    data = json.loads(prog.read_text())
    assert (
        data["format"] == "sortcell.program/1" and data["planner"]["name"] == "ga" and data["planner"]["seed"] == 3
    )
    assert csv.read_text().splitlines()[0] == "t," + ",".join(data["robot"]["joint_names"])
    ok = sortcell("verify", str(prog))
    assert ok.returncode == 0, ok.stdout + ok.stderr
    data["summary"]["total_value"] += 2
    tampered = tmp_path / "tampered.json"
    tampered.write_text(json.dumps(data))
    bad = sortcell("verify", str(tampered))
    assert bad.returncode == 1 and "summary" in bad.stdout


def test_verify_gives_one_line_and_exit_code_2_on_a_malformed_file(tmp_path):
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "sortcell.program/1"')
    _assert_one_line_error(sortcell("verify", str(broken)), str(broken))


def test_plan_writes_nothing_when_the_output_folder_is_missing(tmp_path):
    target = tmp_path / "missing" / "p.json"
    _assert_one_line_error(sortcell("plan", "-o", str(target)), "does not exist")
    assert not target.parent.exists()


def test_negative_seeds_a_missing_plot_folder_and_an_unusable_host_are_one_line_errors(tmp_path):
    _assert_one_line_error(sortcell("scene", "--seed", "-1", "-o", str(tmp_path / "s.json")), "--seed")
    _assert_one_line_error(sortcell("plan", "--seed", "-1"), "--seed")
    _assert_one_line_error(sortcell("compare", "--sets", "1000", "--plot", str(tmp_path / "no" / "f.png")), "no")
    _assert_one_line_error(sortcell("serve", "--host", "999.1.1.1", "--port", "0"), "cannot listen")
