"""The command line as a user meets it: real subprocesses, exit codes, one-line errors."""

import json
import re
import subprocess
import sys

import pytest

from app.paths import DEFAULT_SCENE
from tests.support.cli import sortcell


def test_simulate_prints_the_schedule_of_the_paper_scene(tmp_path):
    out = sortcell("simulate", "--order", "c3,c1,c7", cwd=tmp_path)  # works from any folder
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("scene paper: robot arm4")
    assert [ln.split()[1] for ln in lines[2:5]] == ["c3", "c1", "c7"]
    assert lines[-1].startswith("total value ")


@pytest.mark.slow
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


@pytest.mark.slow
def test_unknown_cube_ids_missing_files_and_bad_arguments_are_one_line_errors(tmp_path):
    _assert_one_line_error(sortcell("simulate", "--order", "c1,zz"), "'zz'")
    _assert_one_line_error(sortcell("simulate", "--scene", str(tmp_path / "nope.json")), "nope.json")
    _assert_one_line_error(sortcell("scene", "--seed", "x", "-o", "f.json"), "--seed")
    _assert_one_line_error(
        sortcell("scene", "--seed", "1", "--cubes", "0", "-o", str(tmp_path / "z.json")), "--cubes"
    )
    assert not (tmp_path / "z.json").exists()
    _assert_one_line_error(sortcell("simulate", "--robot", "ur5"), "ur5")


@pytest.mark.slow
def test_plan_prints_the_chosen_cubes_value_cycle_time_and_plan_time():
    out = sortcell("plan", "--planner", "exact")
    assert out.returncode == 0, out.stderr
    assert "planner exact" in out.stdout.splitlines()[0]
    last = out.stdout.splitlines()[-1]
    assert last.startswith("total value ") and "cycle time" in last and "plan time" in last


@pytest.mark.slow
def test_plan_refuses_bad_ga_parameters_in_one_line():
    _assert_one_line_error(sortcell("plan", "--population", "0"), "population")
    _assert_one_line_error(sortcell("plan", "--mutation-rate", "2"), "mutation_rate")
    _assert_one_line_error(sortcell("plan", "--planner", "annealing"), "--planner")


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_negative_seeds_a_missing_plot_folder_and_an_unusable_host_are_one_line_errors(tmp_path):
    _assert_one_line_error(sortcell("scene", "--seed", "-1", "-o", str(tmp_path / "s.json")), "--seed")
    _assert_one_line_error(sortcell("plan", "--seed", "-1"), "--seed")
    _assert_one_line_error(sortcell("compare", "--sets", "1000", "--plot", str(tmp_path / "no" / "f.png")), "no")
    _assert_one_line_error(sortcell("serve", "--host", "999.1.1.1", "--port", "0"), "cannot listen")


# ------------------------------------------------------------------------------- outputs refused early
@pytest.mark.slow
@pytest.mark.parametrize(
    "args, given",
    [
        (("scene", "--seed", "1", "-o", "out"), "-o out: is a folder"),
        (("scene", "--seed", "1", "-o", "nowhere/s.json"), "-o nowhere/s.json: folder nowhere does not exist"),
        (("plan", "-o", "out/"), "-o out/: is a folder"),
        (("plan", "-o", "p.json", "--csv", "nowhere/t.csv"), "--csv nowhere/t.csv: folder nowhere"),
        (("compare", "--sets", "3", "--plot", "out"), "--plot out: is a folder"),
        (("compare", "--sets", "3", "--json", "nowhere/c.json"), "--json nowhere/c.json: folder nowhere"),
    ],
)
def test_an_output_that_is_a_folder_or_in_a_missing_folder_is_refused_before_any_work(tmp_path, args, given):
    (tmp_path / "out").mkdir()
    out = sortcell(*args, cwd=tmp_path)
    _assert_one_line_error(out, given)
    assert ".tmp" not in out.stderr  # names the path the user gave, not an internal temporary file
    assert out.stdout == ""  # nothing was planned or printed
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["out"]  # nothing written anywhere


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [
        ("simulate",),
        ("plan",),
        ("scene", "--seed", "1", "-o", "s.json"),
        ("compare", "--sets", "2"),
        ("compare", "--scenes", str(DEFAULT_SCENE)),
    ],
)
def test_an_unknown_robot_is_blamed_on_the_flag_in_every_subcommand(tmp_path, args):
    out = sortcell(*args, "--robot", "ur5", cwd=tmp_path)
    _assert_one_line_error(out, "--robot: unknown robot 'ur5' (known: arm4, gantry4, scara4")
    assert "robot.model" not in out.stderr and "paper.json" not in out.stderr
    assert out.stdout == "" and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("order", [",,", "", " , "])
def test_an_empty_pick_order_is_refused(order):
    out = sortcell("simulate", "--order", order)
    _assert_one_line_error(out, "--order")
    assert out.stdout == ""


def test_help_opens_with_what_the_tool_does_for_a_user():
    out = sortcell("--help")
    assert out.returncode == 0
    lines = out.stdout.splitlines()
    first = lines[lines.index("") + 1]  # the description follows the usage line
    assert first.startswith("Plan which cubes a robot beside a moving conveyor should pick, and in what order")
    opening = " ".join(lines[: lines.index("") + 8])
    for what in ("robot program", "verify", "compare", "browser"):
        assert what in opening, what
    assert "thin shell" not in out.stdout and "library functions" not in out.stdout


# ------------------------------------------------------------------------------- tables that line up
LONG = {"plastic": "polyethylene_terephthalate", "wood": "wood", "metal": "aluminium_alloy"}


@pytest.fixture(scope="module")
def long_names_scene(tmp_path_factory):
    """The paper scene with ids and material names of very different lengths."""
    data = json.loads(DEFAULT_SCENE.read_text())
    data["materials"] = {LONG[k]: v for k, v in data["materials"].items()}
    for b in data["bins"]:
        b["material"] = LONG[b["material"]]
    for n, c in enumerate(data["cubes"]):
        c["material"] = LONG[c["material"]]
        c["id"] = f"cube_from_the_second_feeder_{n}" if n % 3 == 0 else f"c{n}"
    path = tmp_path_factory.mktemp("long") / "long.json"
    path.write_text(json.dumps(data))
    return path, data


def _column_edges(header: str) -> dict[str, tuple[int, int]]:
    return {m.group(): (m.start(), m.end()) for m in re.finditer(r"\S+", header)}


def _check_row(line: str, edges: dict, left: dict, right: dict) -> int:
    """Left-aligned cells start under their header, right-aligned ones end under it; returns cells checked."""
    for col, text in left.items():
        assert line.find(text, edges[col][0]) == edges[col][0], (col, text, line)
    for col, text in right.items():
        start = edges[col][1] - len(text)
        assert line[start : edges[col][1]] == text and line[start - 1 : start] in ("", " "), (col, text, line)
    return len(left) + len(right)


@pytest.mark.slow
def test_the_schedule_table_lines_up_with_long_ids_and_material_names(long_names_scene):
    path, data = long_names_scene
    ids = [c["id"] for c in data["cubes"]]
    out = sortcell("simulate", "--scene", str(path), "--order", ",".join(ids))
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    edges = _column_edges(lines[1])
    assert list(edges) == ["#", "cube", "material", "colour", "value", "contact_s", "release_s", "bin", "status"]
    colours = {k: v["color"] for k, v in data["materials"].items()}
    checked = sorted_rows = 0
    for cube, line in zip(data["cubes"], lines[2:-1], strict=True):
        m = cube["material"]
        left = {"cube": cube["id"], "material": m, "colour": colours[m]}
        right = {"value": f"{data['materials'][m]['value']:g}"}
        if line.lstrip()[0] != "-":
            left["bin"] = m
            cells = line.split()
            right["contact_s"], right["release_s"] = cells[5], cells[6]
            left["status"] = "sorted"
            sorted_rows += 1
        else:
            left["status"] = "skipped:"
        checked += _check_row(line, edges, left, right)
    assert sorted_rows >= 2 and checked >= 9 * 5


@pytest.mark.slow
def test_the_plan_table_lines_up_with_long_ids_and_material_names(long_names_scene):
    path, data = long_names_scene
    out = sortcell("plan", "--scene", str(path), "--planner", "greedy")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    edges = _column_edges(lines[1])
    assert list(edges) == ["#", "cube", "colour", "material", "value", "contact_s"]
    by_id = {c["id"]: c for c in data["cubes"]}
    rows = lines[2:-1]
    assert len(rows) >= 3 and any(len(r.split()[1]) > 20 for r in rows)  # a long id among the picks
    for n, line in enumerate(rows):
        cube = by_id[line.split()[1]]
        m = cube["material"]
        left = {"cube": cube["id"], "colour": data["materials"][m]["color"], "material": m}
        right = {"#": str(n + 1), "value": f"{data['materials'][m]['value']:g}", "contact_s": line.split()[-1]}
        _check_row(line, edges, left, right)


# ------------------------------------------------------------------------------- compare without exact
@pytest.mark.slow
def test_compare_goes_on_where_exact_refuses_and_says_over_how_many_scenes_it_measured(tmp_path):
    big = tmp_path / "big.json"
    assert sortcell("scene", "--seed", "4", "--cubes", "70", "-o", str(big)).returncode == 0  # > 62 cubes
    js = tmp_path / "c.json"
    out = sortcell("compare", "--scenes", str(DEFAULT_SCENE), str(big), "--planners", "sequential,exact",
                   "--json", str(js))  # fmt: skip
    assert out.returncode == 0, out.stderr
    summary = out.stdout[out.stdout.index("planner ") :].splitlines()
    seq = next(ln for ln in summary if ln.startswith("sequential"))
    assert seq.count("(n=1)") == 2  # ratio and share over the one scene exact answered
    exact = next(ln for ln in summary if ln.startswith("exact"))
    assert "1 (1 refused)" in exact
    assert "exact refused 1 of 2 sets (2)" in out.stdout
    exact_table = out.stdout[out.stdout.index("exact\nChoice/Set") :].split("\n\n")[0].splitlines()
    assert exact_table[-1].split()[-1] == "refused"
    data = json.loads(js.read_text())
    assert data["scenes"][0]["results"]["exact"]["status"] == "ok"
    refused = data["scenes"][1]["results"]["exact"]
    assert refused["status"] == "refused" and "70 cubes" in refused["reason"]
    assert data["scenes"][1]["results"]["sequential"]["value"] > 0
    assert data["summary"]["sequential"]["ratio_scenes"] == 1 and data["summary"]["exact"]["scenes"] == 1


@pytest.mark.slow
def test_compare_without_exact_asked_for_still_finishes_on_scenes_too_large_for_it():
    out = sortcell("compare", "--sets", "1", "--cubes", "150", "--planners", "sequential")
    assert out.returncode == 0, out.stderr
    assert "(n=0)" in out.stdout and "exact refused 1 of 1 sets" in out.stdout


def test_a_reader_that_stops_early_gets_no_traceback():
    # `sortcell scene ... -o - | head -1`: the pipe closes while the scene is still being printed. The pipe
    # is shrunk to one page so that the 200-cube scene (about 20 kB) cannot fit in it.
    import fcntl
    import os

    read_end, write_end = os.pipe()
    fcntl.fcntl(write_end, fcntl.F_SETPIPE_SZ, 4096)
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "scene", "--seed", "1", "--cubes", "200", "-o", "-"],
        stdout=write_end,
        stderr=subprocess.PIPE,
        text=True,
    )
    os.close(write_end)
    with os.fdopen(read_end) as reader:
        assert reader.readline().strip() == "{"
    assert proc.stderr is not None
    stderr = proc.stderr.read()
    assert proc.wait(timeout=120) == 141
    assert "Traceback" not in stderr and "BrokenPipeError" not in stderr
