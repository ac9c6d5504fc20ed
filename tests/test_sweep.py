"""`sortcell sweep`: the same rows on a process pool and on Ray, equal to direct line runs; resume, refusals."""

import copy
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import pytest

import app.experiments.sweep as sweep_mod
import app.experiments.sweep.engines as sweep_engines  # where the engines look up run_row
from app.cli.main import main
from app.experiments.sweep import SweepOptions, SweepSpec, check_rows, run_sweep, spec_from_dict, write_csv
from app.line.engine import run_line
from app.line.report import line_report
from app.paths import DATA_ROOT, ROBOTS_DIR, SCENES_DIR
from app.planning.problem import ProblemSettings
from app.world.scene_file import scene_from_dict
from tests.support.schemas import validation_errors

LINE = json.loads((SCENES_DIR / "line.json").read_text())
SPEC = {
    "format": "sortcell.sweep/1",
    "scene": "scenes/line.json",
    "count": 6,
    "seeds": [1, 2],
    "grid": {"planner": ["greedy"], "conveyor.speed": [0.03, 0.05], "feed.rate_per_s": [0.5, 1.0]},
}
T95_DF1 = 12.706204736174707  # Student's t, two-sided 95 %, one degree of freedom (tables)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
GENEROUS_S = 120  # what a subprocess gets to start, or to stop, before the test calls it hung


def _spec(data=None) -> SweepSpec:
    return spec_from_dict(copy.deepcopy(data or SPEC), source="spec.json", relative_to=DATA_ROOT)


def _write(tmp_path, data, name="spec.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return str(path)


@pytest.fixture(scope="module")
def local():
    """The small spec's results on a local pool of two workers."""
    return run_sweep(_spec(), SweepOptions(engine="local", workers=2)).results


@pytest.fixture(scope="module")
def ray_cluster():
    """One local Ray of 2 CPUs for the module (Ray starts slowly), shut down after."""
    try:
        import ray
    except ImportError:
        if os.environ.get("SORTCELL_REQUIRE_RAY") == "1":
            pytest.fail("Ray is required here (SORTCELL_REQUIRE_RAY=1): pip install -e '.[ray]'")
        pytest.skip("Ray is not installed (pip install -e '.[ray]')")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_rows_come_in_grid_order_then_seed_and_the_results_validate(local):
    keys = [(r["params"]["conveyor.speed"], r["params"]["feed.rate_per_s"], r["seed"]) for r in local["rows"]]
    assert keys == [
        (0.03, 0.5, 1), (0.03, 0.5, 2), (0.03, 1.0, 1), (0.03, 1.0, 2),
        (0.05, 0.5, 1), (0.05, 0.5, 2), (0.05, 1.0, 1), (0.05, 1.0, 2),
    ]  # fmt: skip
    assert all("kpi" in r and r["kpi"]["fed"] == 6 for r in local["rows"])
    assert validation_errors(local, "sweep-results") == []
    assert local["format"] == "sortcell.sweep-results/1" and local["spec"] == SPEC


@pytest.mark.slow
def test_ray_gives_the_same_rows_as_the_local_pool(local, ray_cluster):
    on_ray = run_sweep(_spec(), SweepOptions(engine="ray", workers=2)).results
    assert ray_cluster.is_initialized()  # the sweep joined the fixture's Ray and left it running
    assert on_ray["rows"] == local["rows"]
    assert on_ray == local


def test_a_row_is_the_kpi_of_the_line_run_with_its_params_and_seed(local):
    data = copy.deepcopy(LINE)
    data["conveyor"]["speed"] = 0.05
    data["feed"]["rate_per_s"] = 1.0
    run = run_line(scene_from_dict(data, source="by hand"), planner="greedy", seed=2, count=6)
    row = local["rows"][7]
    assert (row["params"], row["seed"]) == (
        {"planner": "greedy", "conveyor.speed": 0.05, "feed.rate_per_s": 1.0},
        2,
    )
    assert row["kpi"] == line_report(run, scene="by hand")["kpi"]


def test_a_row_is_what_sortcell_line_reports_for_the_same_scene_and_seed(local, tmp_path, capsys):
    data = copy.deepcopy(LINE)
    data["feed"]["rate_per_s"] = 0.5
    scene = _write(tmp_path, data, "scene.json")
    out = tmp_path / "r.json"
    assert (
        main(["line", "--scene", scene, "--count", "6", "--seed", "1", "--planner", "greedy", "--json", str(out)])
        == 0
    )
    assert local["rows"][0]["kpi"] == json.loads(out.read_text())["kpi"]


def test_the_summary_is_the_mean_and_t_interval_of_each_combinations_rows(local):
    assert [s["params"] for s in local["summary"]] == [
        {"planner": "greedy", "conveyor.speed": v, "feed.rate_per_s": r} for v in (0.03, 0.05) for r in (0.5, 1.0)
    ]
    for n, s in enumerate(local["summary"]):
        a, b = local["rows"][2 * n]["kpi"], local["rows"][2 * n + 1]["kpi"]
        assert (s["n"], s["failed"]) == (2, 0)
        for name in ("value", "recovery", "value_per_min", "sorted"):
            # two values: mean (a + b) / 2, sd |a - b| / sqrt(2), half-width t * sd / sqrt(2) = t |a - b| / 2
            assert s["kpi"][name]["mean"] == pytest.approx((a[name] + b[name]) / 2, rel=1e-12)
            assert s["kpi"][name]["ci95"] == pytest.approx(T95_DF1 * abs(a[name] - b[name]) / 2, rel=1e-9)
    assert any(s["kpi"]["value"]["ci95"] > 0 for s in local["summary"])  # the seeds do differ somewhere


def test_resume_keeps_finished_rows_and_runs_only_the_missing_and_failed_ones(local, tmp_path, monkeypatch):
    old = copy.deepcopy(local)
    old["rows"][0]["kpi"]["value"] = 999.0  # a kept row is not rerun: the tampered value survives
    del old["rows"][3]  # missing: runs
    old["rows"][4] = {
        "params": old["rows"][4]["params"],
        "seed": old["rows"][4]["seed"],
        "error": "boom",
    }  # reruns
    path = tmp_path / "results.json"
    path.write_text(json.dumps(old))
    ran, real = [], sweep_mod.run_row

    def counted(task):
        ran.append((task["params"]["conveyor.speed"], task["params"]["feed.rate_per_s"], task["seed"]))
        return real(task)

    monkeypatch.setattr(sweep_engines, "run_row", counted)
    outcome = run_sweep(_spec(), SweepOptions(workers=1), json_path=path)
    assert sorted(ran) == [(0.03, 1.0, 2), (0.05, 0.5, 2)]  # rows 3 and 5 of the full sweep
    assert (outcome.kept, outcome.ran) == (6, 2)
    written = json.loads(path.read_text())
    assert written == outcome.results
    assert written["rows"][0]["kpi"]["value"] == 999.0
    assert written["rows"][1:] == local["rows"][1:]


def test_resume_refuses_a_results_file_of_another_spec(local, tmp_path, capsys):
    path = tmp_path / "results.json"
    path.write_text(json.dumps(local))
    other = copy.deepcopy(SPEC) | {"seeds": [1, 3]}
    code = main(["sweep", "--spec", _write(tmp_path, other), "--json", str(path), "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "another spec" in err
    assert json.loads(path.read_text()) == local  # left as it was


def test_ctrl_c_leaves_the_rows_done_in_the_file_and_names_the_rest(local, tmp_path, monkeypatch, capsys):
    canned = iter(local["rows"][:2])

    def interrupted(task):
        row = next(canned, None)
        if row is None:
            raise KeyboardInterrupt
        return copy.deepcopy(row)

    monkeypatch.setattr(sweep_engines, "run_row", interrupted)
    path = tmp_path / "results.json"
    code = main(["sweep", "--spec", _write(tmp_path, SPEC), "--json", str(path), "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 130
    assert json.loads(path.read_text())["rows"] == local["rows"][:2]
    assert "6 rows not done" in err and "conveyor.speed=0.05, feed.rate_per_s=1.0, seed 2" in err


def test_a_bad_combination_is_an_error_row_and_the_others_finish(tmp_path, capsys):
    spec = {"format": "sortcell.sweep/1", "scene": "scenes/line.json", "count": 4, "seeds": [3],
            "grid": {"planner": ["greedy"], "feed.mix.metal": [0.2, 0.5]}}  # fmt: skip
    out = tmp_path / "r.json"
    code = main(["sweep", "--spec", _write(tmp_path, spec), "--json", str(out), "--workers", "1"])
    stdout = capsys.readouterr().out
    rows = json.loads(out.read_text())["rows"]
    assert code == 1
    assert "kpi" in rows[0] and rows[0]["kpi"]["fed"] == 4
    assert "feed.mix: the shares sum to 1.3, not 1" in rows[1]["error"]
    assert "failed: planner=greedy, feed.mix.metal=0.5, seed 3:" in stdout
    summary = json.loads(out.read_text())["summary"]
    assert [(s["n"], s["failed"]) for s in summary] == [(1, 0), (0, 1)]
    assert summary[0]["kpi"]["value"]["ci95"] is None  # one seed: no interval
    assert summary[1]["kpi"] == {}


def test_robots_as_an_axis_runs_the_first_n_robots_or_the_ids_given():
    spec = {"format": "sortcell.sweep/1", "scene": "scenes/line-2.json", "count": 3, "seeds": [1],
            "grid": {"planner": ["greedy"], "robots": [1, ["r2"]]}}  # fmt: skip
    rows = run_sweep(_spec(spec), SweepOptions(workers=1)).results["rows"]
    assert len(rows) == 2 and all("kpi" in r for r in rows)
    data = json.loads((SCENES_DIR / "line-2.json").read_text())
    for row, ids in zip(rows, (["r1"], ["r2"]), strict=True):
        scene = scene_from_dict(data, source="by hand").with_robots(ids)
        run = run_line(scene, planner="greedy", seed=1, count=3)
        assert row["kpi"] == line_report(run, scene="by hand")["kpi"]


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"grid": {"conveyor.sped": [0.03]}}, 'grid["conveyor.sped"]: unknown key'),
        ({"grid": {}}, "grid: must have at least 1 entries, got 0"),
        ({"grid": {"conveyor.speed": []}}, 'grid["conveyor.speed"]: must hold at least 1 items, got 0'),
        ({"grid": {"conveyor.speed": [0.03, "fast"]}}, 'grid["conveyor.speed"]: "fast" is not a number'),
        ({"grid": {"planner": ["greedy", "fastest"]}}, 'grid.planner: unknown planner "fastest"'),
        ({"grid": {"robots": [2]}}, "grid.robots: 2 robots: the scene has 1"),
        ({"seeds": []}, "seeds: must hold at least 1 items, got 0"),
        ({"seeds": [1, 1.5]}, "seeds[1]: must be a whole number, got 1.5"),
        ({"duration": 60}, "give exactly one of count"),
        ({"colour": "red"}, "colour"),
        ({"scene": "scenes/nowhere.json"}, "cannot read"),
    ],
)
def test_a_bad_spec_is_refused_in_one_line_before_any_row_runs(tmp_path, capsys, monkeypatch, change, words):
    monkeypatch.setattr(sweep_engines, "run_row", lambda task: pytest.fail("a row ran"))
    out = tmp_path / "r.json"
    code = main(["sweep", "--spec", _write(tmp_path, SPEC | change), "--json", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("sortcell: error: ")
    assert words in err, err
    assert not out.exists()


def test_a_spec_of_too_many_rows_is_refused_saying_the_count_and_how_to_raise_the_cap(tmp_path, capsys):
    many = SPEC | {"seeds": list(range(100)), "grid": {"conveyor.speed": [0.01 + i / 1000 for i in range(101)]}}
    code = main(["sweep", "--spec", _write(tmp_path, many)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert (
        "10,100 rows (101 combinations x 100 seeds)" in err
        and "cap of 10,000" in err
        and "--max-rows 10100" in err
    )
    spec = _spec()  # 8 rows: a cap of 8 is just inside, 7 just past
    check_rows(spec, 8)
    with pytest.raises(sweep_mod.SweepError, match="8 rows"):
        check_rows(spec, 7)


def test_engine_ray_without_ray_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "ray", None)  # import ray raises ImportError
    code = main(["sweep", "--spec", _write(tmp_path, SPEC), "--engine", "ray"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "pip install -e '.[ray]'" in err


def test_csv_has_one_line_per_row_and_the_plot_is_a_png(local, tmp_path):
    path = tmp_path / "r.csv"
    write_csv(path, local)
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    assert head[:4] == ["planner", "conveyor.speed", "feed.rate_per_s", "seed"] and head[-1] == "error"
    assert len(lines) == 1 + 8
    first = dict(zip(head, lines[1].split(","), strict=True))
    assert (first["conveyor.speed"], first["seed"]) == ("0.03", "1")
    assert float(first["value"]) == local["rows"][0]["kpi"]["value"]
    assert float(first["per_material.metal.sorted"]) == local["rows"][0]["kpi"]["per_material"]["metal"]["sorted"]
    png = tmp_path / "p.png"
    sweep_mod.plot_sweep(png, local, kpi="value_per_min", axis=sweep_mod.plot_axis_default(_spec()))
    assert png.read_bytes()[:8] == PNG_MAGIC
    assert sweep_mod.plot_axis_default(_spec()) == "conveyor.speed"  # the first numeric key, not planner
    assert not math.isnan(local["summary"][0]["kpi"]["value_per_min"]["mean"])


def test_a_ray_that_cannot_be_joined_is_one_line_not_a_traceback(tmp_path, capsys, monkeypatch):
    ray = pytest.importorskip("ray") if os.environ.get("SORTCELL_REQUIRE_RAY") != "1" else __import__("ray")
    # no cluster runs for this process to join (or, if the module's Ray runs, ray.init refuses a second one)
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    code = main(["sweep", "--spec", _write(tmp_path, SPEC), "--engine", "ray", "--address", "auto"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--address auto: cannot join Ray: " in err


def test_an_address_where_nothing_listens_is_named_before_ray_is_asked(tmp_path, capsys):
    with socket.socket() as probe:  # a port that was free a moment ago: nothing listens there now
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    code = main(["sweep", "--spec", _write(tmp_path, SPEC), "--engine", "ray", "--address", f"127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert f"--address 127.0.0.1:{port}: nothing answers at 127.0.0.1:{port} (Connection refused)" in err


@pytest.mark.parametrize(
    ("address", "host_port"),
    [
        ("10.0.0.5:6379", ("10.0.0.5", 6379)),
        ("ray://head.example:10001", ("head.example", 10001)),
        ("[::1]:6379", ("::1", 6379)),
        ("auto", None),
        ("local", None),
        ("head:port", None),
    ],
)
def test_only_an_explicit_host_and_port_is_checked_before_ray(address, host_port):
    assert sweep_mod.ray_host_port(address) == host_port


def test_a_combination_that_fails_the_same_way_for_every_seed_is_one_line():
    rows = [
        {"params": {"conveyor.speed": 0.01}, "seed": 1, "error": "too fast a feed"},
        {"params": {"conveyor.speed": 0.01}, "seed": 2, "error": "too fast a feed"},
        {"params": {"conveyor.speed": 0.02}, "seed": 1, "kpi": {}},
        {"params": {"conveyor.speed": 0.02}, "seed": 2, "error": "another reason"},
    ]
    assert sweep_mod.failed_rows({"rows": rows}) == [
        "conveyor.speed=0.01, seeds 1, 2: too fast a feed",
        "conveyor.speed=0.02, seed 2: another reason",
    ]


# --------------------------------------------------------------------- resume: the inputs and the rows kept
def _canned_rows(monkeypatch, kpi):
    """run_row replaced by one that records each row asked for and returns it with `kpi` (a real row's)."""
    ran = []

    def canned(task):
        ran.append((json.dumps(task["params"]), task["seed"]))
        return {"params": dict(task["params"]), "seed": task["seed"], "kpi": copy.deepcopy(kpi)}

    monkeypatch.setattr(sweep_engines, "run_row", canned)
    return ran


def _scene_spec(tmp_path, scene_data):
    """scene.json (the data, indented) and spec.json naming it: 2 rows."""
    (tmp_path / "scene.json").write_text(json.dumps(scene_data, indent=2))
    spec = {"format": "sortcell.sweep/1", "scene": "scene.json", "count": 6, "seeds": [1],
            "grid": {"planner": ["greedy"], "feed.rate_per_s": [0.5, 1.0]}}  # fmt: skip
    return _write(tmp_path, spec)


def test_results_record_digests_of_the_scene_and_of_its_robots_folder(local):
    assert set(local["inputs"]) == {"scene", "robots"} and set(local["inputs"]["robots"]) == {"arm4"}
    for digest in (local["inputs"]["scene"], local["inputs"]["robots"]["arm4"]):
        assert len(digest) == 64 and set(digest) <= set("0123456789abcdef")
    broken = copy.deepcopy(local) | {"inputs": {"scene": "not a digest", "robots": {}}}
    assert validation_errors(broken, "sweep-results") != []


def test_editing_the_scene_reruns_every_row_and_a_new_layout_of_the_same_scene_keeps_them(
    local, tmp_path, monkeypatch, capsys
):
    ran = _canned_rows(monkeypatch, local["rows"][0]["kpi"])
    spec = _scene_spec(tmp_path, LINE)
    out = tmp_path / "r.json"
    argv = ["sweep", "--spec", spec, "--json", str(out), "--workers", "1"]
    assert main(argv) == 0 and len(ran) == 2
    (tmp_path / "scene.json").write_text(json.dumps(dict(reversed(list(LINE.items())))))  # same scene, new text
    assert main(argv) == 0 and len(ran) == 2  # kept: nothing ran
    assert "2 kept from" in capsys.readouterr().out
    edited = copy.deepcopy(LINE)
    edited["conveyor"]["speed"] = 0.05
    (tmp_path / "scene.json").write_text(json.dumps(edited, indent=2))
    assert main(argv) == 0 and len(ran) == 4  # both rows ran again
    said = capsys.readouterr().out
    assert f"none kept from {out}: the scene changed since its rows were computed, so every row ran again" in said
    assert main(argv) == 0 and len(ran) == 4  # the rewritten file is of the edited scene: kept
    assert validation_errors(json.loads(out.read_text()), "sweep-results") == []


def test_editing_a_file_of_the_robots_folder_reruns_every_row(local, tmp_path, monkeypatch):
    ran = _canned_rows(monkeypatch, local["rows"][0]["kpi"])
    shutil.copytree(ROBOTS_DIR / "arm4", tmp_path / "myarm")
    data = copy.deepcopy(LINE)
    data["robot"]["model"] = "myarm"  # the user's folder, relative to the scene
    spec_path = _scene_spec(tmp_path, data)
    out = tmp_path / "r.json"
    assert run_sweep(sweep_mod.load_spec(spec_path), SweepOptions(workers=1), json_path=out).ran == 2
    (tmp_path / "myarm" / ".notes").write_text("hidden files do not count")
    assert run_sweep(sweep_mod.load_spec(spec_path), SweepOptions(workers=1), json_path=out).kept == 2
    urdf = tmp_path / "myarm" / "robot.urdf"
    urdf.write_text(urdf.read_text().replace('velocity="', 'velocity="0', 1))  # 2.0 -> 02.0: new bytes count
    again = run_sweep(sweep_mod.load_spec(spec_path), SweepOptions(workers=1), json_path=out)
    assert (again.kept, again.ran) == (0, 2) and len(ran) == 4
    assert again.stale == f"robot {(tmp_path / 'myarm').resolve()} changed since its rows were computed"


def test_a_results_file_that_does_not_record_its_inputs_reruns_every_row(local, tmp_path, monkeypatch):
    ran = _canned_rows(monkeypatch, local["rows"][0]["kpi"])
    old = copy.deepcopy(local)
    del old["inputs"]
    path = tmp_path / "results.json"
    path.write_text(json.dumps(old))
    outcome = run_sweep(_spec(), SweepOptions(workers=1), json_path=path)
    assert (outcome.kept, outcome.ran, len(ran)) == (0, 8, 8)
    assert outcome.stale == "the file does not record the inputs its rows were computed from"
    assert json.loads(path.read_text())["inputs"] == local["inputs"]


def test_a_kept_row_that_is_not_a_line_reports_kpi_runs_again_and_the_sweep_says_why(
    local, tmp_path, monkeypatch, capsys
):
    old = copy.deepcopy(local)
    old["rows"][0]["kpi"]["value"] = "abc"  # the results schema alone lets this through
    old["rows"][5]["kpi"]["per_material"]["wood"]["recovery"] = 1.5  # a share past 1
    path = tmp_path / "results.json"
    path.write_text(json.dumps(old))
    assert validation_errors(old, "sweep-results") == []
    ran, real = [], sweep_mod.run_row

    def counted(task):
        ran.append((task["params"]["conveyor.speed"], task["params"]["feed.rate_per_s"], task["seed"]))
        return real(task)

    monkeypatch.setattr(sweep_engines, "run_row", counted)
    code = main(["sweep", "--spec", _write(tmp_path, SPEC), "--json", str(path), "--workers", "1"])
    said = capsys.readouterr().out
    assert code == 0
    assert sorted(ran) == [(0.03, 0.5, 1), (0.05, 0.5, 2)]  # rows 0 and 5
    assert f"6 kept from {path}, 2 run; 2 malformed rows of {path} ran again" in said
    assert '(rows[0].kpi.value: must be a number, got "abc")' in said
    assert json.loads(path.read_text()) == local  # the rows run again are the real ones


# ------------------------------------------------------------------------------------- SIGTERM on a pool
def _workers(pid):
    """{pid: start time} of the live forks of `pid` (children with its command line: a pool's workers), from
    /proc."""
    out = {}
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmdline = f.read()
    except OSError:
        return out
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    same = f.read() == cmdline
            except OSError:  # gone while we looked
                continue
            if int(fields[1]) == pid and fields[0] != "Z" and same:
                out[int(entry)] = fields[19]
    return out


def _alive(pid, start):
    """Whether process `pid` (started at `start`, so not a later process given its number) still runs."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return fields[0] != "Z" and fields[19] == start


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads the process table from /proc")
def test_sigterm_to_a_pool_sweep_ends_it_like_ctrl_c_with_no_worker_left(tmp_path):
    spec = SPEC | {"count": 5000, "seeds": [1, 2, 3, 4]}  # rows of minutes: none finishes before the signal
    out = tmp_path / "r.json"
    stderr = tmp_path / "stderr.txt"  # a file, not a pipe: orphans holding a pipe open would block reading it
    with stderr.open("w") as err_file:
        proc = subprocess.Popen(
            [sys.executable, "-m", "app", "sweep", "--spec", _write(tmp_path, spec), "--workers", "2",
             "--json", str(out)],
            cwd=DATA_ROOT, stdout=subprocess.DEVNULL, stderr=err_file,
        )  # fmt: skip
    workers: dict[int, str] = {}
    try:
        deadline = time.monotonic() + GENEROUS_S
        while len(workers) < 2 and proc.poll() is None and time.monotonic() < deadline:
            workers = _workers(proc.pid)
            time.sleep(0.05)
        assert len(workers) == 2, (workers, proc.poll())  # the pool's two workers are up
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=GENEROUS_S)
        err = stderr.read_text()
        assert proc.returncode == 128 + signal.SIGTERM, (proc.returncode, err)
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("sortcell: interrupted by SIGTERM: 16 rows not done: "), err
        assert lines[0].endswith(f"; wrote {out}: the 0 rows done, rerun to finish"), err
        assert validation_errors(json.loads(out.read_text()), "sweep-results") == []
        deadline = time.monotonic() + GENEROUS_S
        while any(_alive(p, s) for p, s in workers.items()) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert [p for p, s in workers.items() if _alive(p, s)] == []  # no orphan left on its pipe
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for p, s in workers.items():  # without the fix the orphans would block forever: end them here
            if _alive(p, s):
                os.kill(p, signal.SIGKILL)


def test_a_motion_axis_gives_each_row_the_cube_log_of_its_own_profile_counted_by_hand():
    """motion is a grid axis (a run_line argument, not a scene field): each row's counts, values and rates
    are recomputed here from the cube log of a run made by hand with that profile, not from the report,
    and the two profiles' rows differ (the axis takes effect)."""
    data = {**SPEC, "count": 8, "seeds": [3], "grid": {"planner": ["greedy"], "motion": ["trapezoid", "jerk"]}}
    data["scene"] = "scenes/line-scara.json"
    rows = run_sweep(_spec(data), SweepOptions(engine="local", workers=1)).results["rows"]
    assert [r["params"]["motion"] for r in rows] == ["trapezoid", "jerk"]
    scene = scene_from_dict(json.loads((SCENES_DIR / "line-scara.json").read_text()), source="line-scara.json")
    for row in rows:
        run = run_line(
            scene, planner="greedy", seed=3, count=8, settings=ProblemSettings(motion=row["params"]["motion"])
        )
        done = [c for c in run.cubes if c.outcome == "sorted"]
        span = max([c.t_outcome for c in run.cubes] + [f for r in run.robots for f in r.finishes])
        k = row["kpi"]
        assert (k["fed"], k["sorted"]) == (len(run.cubes), len(done))
        assert k["value"] == pytest.approx(sum(c.value for c in done))
        assert k["picks_per_min"] == pytest.approx(60 * len(done) / span)
        assert k["busy_s"] == pytest.approx(sum(c.t_busy_s for c in done))
    assert rows[0]["kpi"]["busy_s"] != rows[1]["kpi"]["busy_s"]  # each row ran its own profile
