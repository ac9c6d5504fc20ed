"""The posts (`sortcell post`): RAPID passes rapidchecker, G-code parses with pygcode, both re-timed from the text.

Nothing here reads the posts' own timeline: the RAPID module is re-timed from its `\\T` and `WaitTime`
arguments by a regex, the G-code from pygcode's words (F of a G93 move, P of a G4), and both are held to
the program's instructions, events, joint limits and trajectory, and to the golden files byte for byte.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pygcode import Line

from app.paths import SCENES_DIR
from app.programs.format import dumps_program
from app.programs.posts import post_program
from tests.golden.regenerate import arrival_order
from tests.golden.regenerate_posts import GOLDEN_POSTS, golden_program
from tests.support.cli import sortcell

TIME_TOL = 1e-3  # s per move: what the issue allows a re-timed move
DEG = 180.0 / math.pi


@pytest.fixture(scope="module")
def programs() -> dict[str, dict[str, Any]]:
    """target -> the program its golden post is made of (scara for rapid, gantry for gcode)."""
    return {target: golden_program(target) for target in GOLDEN_POSTS}


@pytest.fixture(scope="module")
def posts(programs) -> dict[str, str]:
    return {target: post_program(program, target) for target, program in programs.items()}


@pytest.fixture(scope="module")
def program_files(programs, tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("programs")
    out = {}
    for target, program in programs.items():
        out[target] = folder / f"{target}.json"
        out[target].write_text(dumps_program(program) + "\n")
    return out


def to_controller(program: dict[str, Any], q: np.ndarray) -> np.ndarray:
    """Joints in deg (revolute) and mm (prismatic)."""
    return np.array(
        [x * (DEG if k == "revolute" else 1000.0) for x, k in zip(q, program["robot"]["joint_types"], strict=True)]
    )


def controller_limits(program: dict[str, Any]) -> np.ndarray:
    lims = np.array(program["robot"]["limits"]["position"], dtype=float)
    return np.array([to_controller(program, lims[:, 0]), to_controller(program, lims[:, 1])]).T


# ---------------------------------------------------------------------------------------------- RAPID
TARGET_RE = re.compile(r"^\s*CONST jointtarget (\w+) := (\[\[[^\]]*\],\[[^\]]*\]\]);$")
MOVE_RE = re.compile(
    r"^\s*MoveAbsJ (\w+|\[\[[^\]]*\],\[[^\]]*\]\])\\NoEOffs, v\d+(?:\\T:=([0-9.]+))?, (fine|z\d+), tool0;$"
)
WAIT_RE = re.compile(r"^\s*WaitTime ([0-9.]+);$")
SETDO_RE = re.compile(r"^\s*SetDO doVacuum, ([01]);$")
NOTE_RE = re.compile(r"^\s*! (\d+) (\w+)")


def robax(literal: str) -> np.ndarray:
    return np.array([float(x) for x in literal[2:].split("]")[0].split(",")][:4])


def retime_rapid(text: str) -> dict[str, Any]:
    """The module read back: timed moves, waits, vacuum switches and instruction starts, from the text alone."""
    targets = {m[1]: robax(m[2]) for m in map(TARGET_RE.match, text.splitlines()) if m}
    main = text.split("WaitDI diConveyorTrigger, 1;\n", 1)[1]
    t, n_moves = 0.0, 0
    points, vacuum, starts, named = [], [], {}, []
    for line in main.splitlines():
        if m := MOVE_RE.match(line):
            assert m[2] is not None, f"an untimed move after t = 0: {line}"
            t += float(m[2])
            n_moves += 1
            where = targets[m[1]] if m[1] in targets else robax(m[1])
            points.append((t, where))
            if m[1] in targets:
                named.append((m[1], where))
        elif m := WAIT_RE.match(line):
            t += float(m[1])
        elif m := SETDO_RE.match(line):
            vacuum.append((t, m[1] == "1"))
        elif m := NOTE_RE.match(line):
            starts[int(m[1])] = t
    return {"total": t, "moves": n_moves, "points": points, "vacuum": vacuum, "starts": starts, "named": named}


def rapidchecker(*paths: Path) -> subprocess.CompletedProcess:
    """`python -m rapidchecker FILE...`, in the files' folder (it would read a rapidchecker.toml there: none)."""
    return subprocess.run(
        [sys.executable, "-m", "rapidchecker", *(p.name for p in paths)],
        capture_output=True,
        text=True,
        cwd=paths[0].parent,
        timeout=120,
    )


def test_the_rapid_module_passes_rapidchecker_and_a_broken_one_does_not(posts, tmp_path):
    good, broken = tmp_path / "SortCell.mod", tmp_path / "Broken.mod"
    good.write_text(posts["rapid"])
    broken.write_text(posts["rapid"].replace("SetDO doVacuum, 1;", "SetDO doVacuum, 1", 1))  # no semicolon
    run = rapidchecker(good, broken)
    assert run.returncode == 1  # the checker checks: the broken one, by line and column, and only that one
    assert "Broken.mod" in run.stdout and "SortCell.mod" not in run.stdout, run.stdout
    assert re.search(r"\d+:\d+ ", run.stdout), run.stdout
    run = rapidchecker(good)
    assert run.returncode == 0, run.stdout + run.stderr


def test_the_rapid_times_add_up_to_the_cycle_and_each_instruction_starts_on_time(programs, posts):
    program, got = programs["rapid"], retime_rapid(posts["rapid"])
    cycle = program["summary"]["cycle_time_s"]
    assert abs(got["total"] - cycle) <= TIME_TOL * got["moves"]
    assert abs(got["total"] - cycle) <= 0.5e-3 + 1e-9  # each time is a difference of rounded clock times
    assert len(got["starts"]) == len(program["instructions"])
    for ins in program["instructions"]:
        assert abs(got["starts"][ins["index"]] - ins["t"]) <= 0.5e-3 + 1e-9, ins
    events = [(e["t"], e["type"] == "grip") for e in program["events"]]
    assert [on for _, on in got["vacuum"]] == [on for _, on in events]
    assert all(abs(a - b) <= 0.5e-3 + 1e-9 for (a, _), (b, _) in zip(got["vacuum"], events, strict=True))


def test_the_rapid_targets_are_the_programs_in_degrees_and_mm_within_the_joint_limits(programs, posts):
    program, got = programs["rapid"], retime_rapid(posts["rapid"])
    lims = controller_limits(program)
    for _, q in got["points"]:
        assert np.all(q >= lims[:, 0] - 5e-4) and np.all(q <= lims[:, 1] + 5e-4), q
    by_index = {ins["index"]: ins for ins in program["instructions"]}
    for name, q in got["named"]:
        want = to_controller(program, np.array(by_index[int(name[2:])]["q"]))
        assert np.abs(q - want).max() <= 5e-4 + 1e-9, name
    movej = {ins["index"] for ins in program["instructions"] if ins["type"] == "MoveJ"}
    assert movej <= {int(name[2:]) for name, _ in got["named"]}  # every MoveJ goes to its own jointtarget


# --------------------------------------------------------------------------------------------- G-code
def retime_gcode(text: str) -> dict[str, Any]:
    """The G-code read back by pygcode: (time, X Y Z C) after every timed line, vacuum switches, starts."""
    mode, t, trigger, ended = None, 0.0, False, False
    here: dict[str, float] = {}
    points, vacuum, starts, moves = [], [], {}, 0
    for raw in text.splitlines():
        line = Line(raw)
        assert not ended, f"a line after M2: {raw}"
        words = {(w.letter, w.value) for w in line.block.words if w.letter in "GM"}
        value = {w.letter: w.value for w in line.block.words if w.letter not in "GM"}
        assert ("G", 0.0) not in words, raw
        if ("G", 93.0) in words:
            assert trigger, "G93 before the trigger"
            mode = 93
        if ("G", 94.0) in words:
            mode = 94
        if ("M", 66.0) in words:
            trigger = True
        if ("G", 1.0) in words:
            here.update({k: value[k] for k in "XYZC"})
            if mode == 93:
                t += 60.0 / value["F"]
                moves += 1
                points.append((t, [here[k] for k in "XYZC"]))
            else:
                assert not trigger, f"an untimed move after t = 0: {raw}"
        if ("G", 4.0) in words:
            t += value["P"]
            points.append((t, [here[k] for k in "XYZC"]))
        for code, on in ((62.0, True), (64.0, True), (63.0, False), (65.0, False)):
            if ("M", code) in words and trigger:
                vacuum.append((t, on))
        if ("M", 2.0) in words:
            ended = True
        if trigger and line.comment and (m := re.match(r"(\d+) \w+", line.comment.text)):
            starts[int(m[1])] = t
    assert ended, "no M2"
    return {"total": t, "moves": moves, "points": points, "vacuum": vacuum, "starts": starts}


def test_the_gcode_times_add_up_to_the_cycle_and_each_instruction_starts_on_time(programs, posts):
    program, got = programs["gcode"], retime_gcode(posts["gcode"])
    cycle = program["summary"]["cycle_time_s"]
    assert abs(got["total"] - cycle) <= TIME_TOL * got["moves"]
    assert abs(got["total"] - cycle) <= 1e-4  # 0.05 ms of rounding, and F to 4 decimals
    assert len(got["starts"]) == len(program["instructions"])
    for ins in program["instructions"]:
        assert abs(got["starts"][ins["index"]] - ins["t"]) <= 1e-4, ins
    events = [(e["t"], e["type"] == "grip") for e in program["events"]]
    assert [on for _, on in got["vacuum"]] == [on for _, on in events]
    assert all(abs(a - b) <= 1e-4 for (a, _), (b, _) in zip(got["vacuum"], events, strict=True))


def test_every_gcode_position_is_within_the_gantrys_joint_limits(programs, posts):
    program, got = programs["gcode"], retime_gcode(posts["gcode"])
    lims = controller_limits(program)
    lims[2] = -lims[2][::-1]  # Z is up: minus the quill
    for _, xyzc in got["points"]:
        assert np.all(np.array(xyzc) >= lims[:, 0] - 5e-4) and np.all(np.array(xyzc) <= lims[:, 1] + 5e-4), xyzc


def off_polyline(poly: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Each point's distance to the polyline through `poly` (rows are vertices)."""
    best = np.full(len(points), np.inf)
    for a, b in zip(poly[:-1], poly[1:], strict=True):
        ab = b - a
        share = np.clip((points - a) @ ab / (ab @ ab), 0.0, 1.0) if ab @ ab > 0 else np.zeros(len(points))
        best = np.minimum(best, np.linalg.norm(points - (a + share[:, None] * ab), axis=1))
    return best


def fine_motion(scene: str) -> tuple[Any, np.ndarray, np.ndarray]:
    """The golden plan of a shipped cell re-simulated every 1 ms (the program has 10 ms samples): problem, t, q."""
    from app.planning.problem import Problem
    from app.planning.schedule import simulate
    from app.world.scene_file import load_scene

    problem = Problem(load_scene(SCENES_DIR / scene))
    fine = simulate(problem, arrival_order(problem.scene), dt=0.001)
    return problem, np.asarray(fine.t), np.asarray(fine.q)


def test_the_gcode_follows_the_real_motion_within_half_a_millimetre(programs, posts):
    program, got = programs["gcode"], retime_gcode(posts["gcode"])
    _, t, q = fine_motion("gantry.json")
    times = np.array([0.0] + [at for at, _ in got["points"]])
    axes = np.array(
        [to_controller(program, np.array(program["trajectory"]["q"][0]))] + [p for _, p in got["points"]]
    )
    axes[0, 2] *= -1  # the start row in the G-code's terms too: Z is minus the quill
    keep = t <= times[-1]
    real = np.array([to_controller(program, row) for row in q[keep]]) * [1, 1, -1, 1]
    post = np.stack([np.interp(t[keep], times, axes[:, j]) for j in range(4)], axis=1)
    in_time = np.linalg.norm(post[:, :3] - real[:, :3], axis=1).max()  # where the G1 say the tool is at each ms
    on_path = off_polyline(axes[:, :3], real[:, :3]).max()
    print(f"\nG-code vs the 1 ms motion: {in_time:.3f} mm off in time, {on_path:.3f} mm off the path (X Y Z)")
    assert in_time < 0.5 and on_path < 0.25


def test_the_rapid_joint_moves_through_the_belt_moves_keep_the_tool_within_half_a_millimetre(programs, posts):
    """Each MoveAbsJ is a straight joint move; where the tool follows the belt they are 20 ms apart."""
    program, text = programs["rapid"], posts["rapid"]
    problem, t, q = fine_motion("scara.json")
    targets = {m[1]: robax(m[2]) for m in map(TARGET_RE.match, text.splitlines()) if m}
    scale = to_controller(program, np.ones(4))
    here, at, kind, worst = np.array(program["trajectory"]["q"][0]), 0.0, "", {}
    for line in text.split("WaitDI diConveyorTrigger, 1;\n", 1)[1].splitlines():
        if m := NOTE_RE.match(line):
            kind = m[2]
        elif m := WAIT_RE.match(line):
            at += float(m[1])
        elif m := MOVE_RE.match(line):
            goal = (targets[m[1]] if m[1] in targets else robax(m[1])) / scale
            span = (t >= at - 1e-9) & (t <= at + float(m[2]) + 1e-9)
            chord = here + np.linspace(0.0, 1.0, 50)[:, None] * (goal - here)
            tool = np.array([problem.kin.fk(row)[:3, 3] for row in q[span]]) * 1000
            path = np.array([problem.kin.fk(row)[:3, 3] for row in chord]) * 1000
            worst[kind] = max(worst.get(kind, 0.0), off_polyline(path, tool).max())
            here, at = goal, at + float(m[2])
    print(
        "\nRAPID: the tool off each straight joint move, vs the 1 ms motion (mm):",
        {k: round(v, 3) for k, v in worst.items()},
    )
    assert worst["MoveL"] < 0.5 and worst["Track"] < 0.5


# --------------------------------------------------------------------------------------------- golden
@pytest.mark.parametrize("target", sorted(GOLDEN_POSTS))
def test_the_posts_match_their_golden_files_byte_for_byte(posts, target):
    golden = GOLDEN_POSTS[target][1]
    assert posts[target].encode() == golden.read_bytes(), (
        f"{golden.name} differs: if the change is meant, run python -m tests.golden.regenerate_posts"
    )


# ----------------------------------------------------------------------------------------- the command
@pytest.mark.parametrize("target", sorted(GOLDEN_POSTS))
def test_sortcell_post_verifies_and_writes_the_golden_post(program_files, target, tmp_path):
    out = tmp_path / f"out{GOLDEN_POSTS[target][1].suffix}"
    run = sortcell("post", str(program_files[target]), "--target", target, "-o", str(out))
    assert run.returncode == 0, run.stderr
    assert out.read_bytes() == GOLDEN_POSTS[target][1].read_bytes()
    assert run.stdout.startswith(f"wrote {out}: {target}, ")


def bad_inputs(program_files: dict[str, Path], tmp_path: Path) -> dict[str, tuple[list[str], str]]:
    return {
        "rapid for the gantry": (
            [str(program_files["gcode"]), "--target", "rapid", "-o", str(tmp_path / "x.mod")],
            "--target rapid: robot gantry4 (joints prismatic, prismatic, prismatic, revolute) is not a SCARA",
        ),
        "gcode for the scara": (
            [str(program_files["rapid"]), "--target", "gcode", "-o", str(tmp_path / "x.ngc")],
            "--target gcode: robot scara4 (joints revolute, revolute, prismatic, revolute) is not a Cartesian",
        ),
        "a scene, not a program": (
            [str(SCENES_DIR / "scara.json"), "--target", "rapid", "-o", str(tmp_path / "x.mod")],
            "format 'sortcell.scene/1': not a robot program (sortcell.program/1) nor a cell manifest",
        ),
        "an output in a missing folder": (
            [str(program_files["rapid"]), "--target", "rapid", "-o", str(tmp_path / "missing" / "x.mod")],
            f"-o {tmp_path / 'missing' / 'x.mod'}: folder {tmp_path / 'missing'} does not exist",
        ),
    }


@pytest.mark.parametrize(
    "case",
    ["rapid for the gantry", "gcode for the scara", "a scene, not a program", "an output in a missing folder"],
)
def test_bad_input_is_one_line_and_exit_2_and_writes_nothing(program_files, tmp_path, case):
    args, says = bad_inputs(program_files, tmp_path)[case]
    run = sortcell("post", *args)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and run.stderr.startswith("sortcell: error: ") and says in run.stderr
    assert run.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_a_program_that_fails_verification_is_not_posted(programs, tmp_path):
    bad = json.loads(json.dumps(programs["rapid"]))
    bad["summary"]["total_value"] += 1.0  # what the verifier recomputes from the replay
    path = tmp_path / "bad.json"
    path.write_text(dumps_program(bad) + "\n")
    out = tmp_path / "bad.mod"
    run = sortcell("post", str(path), "--target", "rapid", "-o", str(out))
    assert run.returncode == 1
    assert "summary: total_value" in run.stdout
    assert run.stderr == f"sortcell: error: {path}: not posted: it fails verification (1 failed check)\n"
    assert not out.exists()


def test_a_cell_gets_one_module_per_robot_and_a_target_that_does_not_fit_writes_none(tmp_path):
    run = sortcell(
        "line", "--scene", str(SCENES_DIR / "line-2.json"), "--duration", "2", "-o", str(tmp_path / "run")
    )
    assert run.returncode == 0, run.stderr
    manifest = tmp_path / "run" / "cell.json"
    refused = sortcell("post", str(manifest), "--target", "gcode", "-o", str(tmp_path / "nc"))
    assert refused.returncode == 2 and "robot r1" in refused.stderr and refused.stderr.count("\n") == 1
    assert not (tmp_path / "nc").exists()
    run = sortcell("post", str(manifest), "--target", "rapid", "-o", str(tmp_path / "mod"))
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in (tmp_path / "mod").iterdir()) == ["r1.mod", "r2.mod"]
    checked = rapidchecker(tmp_path / "mod" / "r1.mod", tmp_path / "mod" / "r2.mod")
    assert checked.returncode == 0, checked.stdout
    for rid in ("r1", "r2"):
        text = (tmp_path / "mod" / f"{rid}.mod").read_text()
        assert text.startswith(f"MODULE SortCell_{rid}\n")
        program = json.loads((tmp_path / "run" / f"{rid}.json").read_text())
        assert abs(retime_rapid(text)["total"] - program["summary"]["cycle_time_s"]) <= 0.5e-3 + 1e-9
