"""The cell folder's clearance check when a carried cube is what comes too near first: a gantry holding a cube
just over or beside a SCARA's forearm, against geometry worked by hand and the independent verifier
(app.verify.cell, its own code): the tests mutation testing asked for (docs/benchmarks.md, "Mutation testing")."""

from __future__ import annotations

import json
import re
from dataclasses import replace

import numpy as np
import pytest

from app.line.cell_folder import CellCheckFailed, cell_folder_texts, collisions
from app.line.engine import line_programs, run_line
from app.paths import SCENES_DIR
from app.programs.format import ProgramEvent
from app.verify.cell import check_cell_programs
from app.world.scene_file import scene_from_dict

# Hand-worked geometry (robots/scara4 and robots/gantry4 URDFs). r1, a scara4 at the origin held at
# q = (0, 0, 0.02, 0): its forearm (link2's box, 175 x 65 x 40 mm) lies along +x over x 0.225..0.4 m,
# y -0.0325..0.0325 m, z 0.255..0.295 m. g, a gantry4 at (-0.3, -0.12, 0): at q = (x, y, z, yaw) its tool is
# at (-0.3 + x, -0.12 + y, 0.40 - z) pointing down, turned by yaw; its cup (16 mm radius) ends at the tool.
# The cube g carries (f1, 21 mm) hangs under the tool, axis-aligned with the belt (+x) as gripped.
R1_STRETCHED = [0.0, 0.0, 0.02, 0.0]
R1_AWAY = [-1.5, 0.0, 0.02, 0.0]  # turned away from the gantry's tool
OVER = [0.61, 0.12, 0.08, 0.0]  # tool at (0.31, 0, 0.32): the cube's bottom 4 mm over the forearm's top
EDGE = 0.021
BESIDE_Y = 0.0325 + 0.002 + EDGE / 2  # the cube's face 2 mm beside the forearm's side face
BESIDE_Z = 0.40 - (0.295 - 0.003 + EDGE)  # its bottom 3 mm below the forearm's top, the cup 18 mm above it
GRIP, RELEASE = 2.1, 2.79  # samples of 20 ms: carried from sample 105 (2.100 s) to 139, released in 139..140
LINE = (
    r"collision: (\S+) and (\S+) come (-?\d+\.\d) mm apart at t=(\d+\.\d+) s "
    r"\((.+) of \S+, (.+) of \S+; min 10 mm\)"
)
CUBE = "carried cube f1 (21 mm)"


def on_forearm(at, depth="4.0"):
    """The one breach expected: r1's forearm and g's cube, `depth` mm apart at `at` s."""
    return [("r1", "g", depth, at, "link2:box0", CUBE)]


@pytest.fixture(scope="module")
def gantry_run():
    """line-2 with r2 a gantry whose frame spans r1 (as in tests/test_line_cell.py): a run and its programs."""
    data = json.loads((SCENES_DIR / "line-2.json").read_text())
    data["robots"][1] = {
        "id": "g", "model": "gantry4", "base_xyz": [-0.3, -0.12, 0.0], "base_yaw": 0.0,
        "bins": [
            {"material": m, "center_xyz": [x, y, 0.03], "size_xyz": [0.1, 0.1, 0.06]}
            for m, x, y in (("plastic", 0.3, 0.05), ("wood", 0.72, -0.05), ("metal", 0.7, 0.6))
        ],
    }  # fmt: skip
    run = run_line(scene_from_dict(data, source="gantry-over.json"), planner="greedy", count=3, seed=1)
    programs = line_programs(run)
    assert list(programs) == ["r1", "g"] and {c.id: c.size for c in run.scene.cubes}["f1"] == pytest.approx(EDGE)
    assert len(programs["r1"].q) > 200 and programs["g"].dt == programs["r1"].dt == 0.02
    return run, programs


def _held(program, rows, events=None):
    q = np.asarray(rows, dtype=float)
    if q.ndim == 1:
        q = np.repeat(q[None], len(program.q), axis=0)
    return replace(program, q=q, events=program.events if events is None else tuple(events))


def _carry(cube="f1", grip=GRIP, release=RELEASE, grip_type="grip", release_type="release"):
    return [ProgramEvent(type=grip_type, t=grip, cube=cube), ProgramEvent(type=release_type, t=release, cube=cube)]


def _verifier(scene_data, programs):
    """The verifier's collision lines (the events edited here break its claims check, which is not at issue)."""
    lines = check_cell_programs(scene_data, {rid: p.to_dict() for rid, p in programs.items()})
    return [line for line in lines if line.startswith("collision:")]


def _both(run, programs):
    """The line's own lines and the verifier's, each parsed into (pair, depth, time, shapes)."""
    ours = collisions(run, programs)
    theirs = _verifier(run.scene.data, programs)
    parsed = []
    for lines in (ours, theirs):
        assert len(lines) <= 1, lines
        found = [re.fullmatch(LINE, line) for line in lines]
        assert all(found), lines
        parsed.append([(m[1], m[2], m[3], round(float(m[4]), 3), m[5], m[6]) for m in found])
    assert parsed[0] == parsed[1], (ours, theirs)
    return parsed[0]


def _pair(run, programs, r1_rows, g_rows, events=None):
    g_events = _carry() if events is None else events
    return {"r1": _held(programs["r1"], r1_rows), "g": _held(programs["g"], g_rows, g_events)}


def test_a_cube_carried_4_mm_over_the_forearm_is_what_breaches_from_its_grip(gantry_run):
    run, programs = gantry_run
    pair = _pair(run, programs, R1_STRETCHED, OVER)
    assert collisions(run, pair) == [
        f"collision: r1 and g come 4.0 mm apart at t=2.100 s (link2:box0 of r1, {CUBE} of g; min 10 mm)"
    ]
    assert _both(run, pair) == on_forearm(2.1)
    with pytest.raises(CellCheckFailed):
        cell_folder_texts(run, pair)
    higher = _pair(run, programs, R1_STRETCHED, [0.61, 0.12, 0.08 - 0.026, 0.0])  # 30 mm over: clear
    assert _both(run, higher) == []
    assert _both(run, _pair(run, programs, R1_STRETCHED, OVER, events=[])) == []  # nothing carried: the cup 25 mm


def test_a_cube_is_carried_only_from_a_grip_to_a_release_of_that_cube(gantry_run):
    run, programs = gantry_run
    for events in (
        _carry(release=9.9)[:1],  # gripped, never released: not carried
        _carry()[1:],  # released, never gripped
        _carry(grip_type="GRIP"),
        [ProgramEvent(type="grip", t=GRIP, cube="f1"), ProgramEvent(type="release", t=RELEASE, cube="f2")],
    ):
        assert _both(run, _pair(run, programs, R1_STRETCHED, OVER, events)) == [], events
    two = [*_carry("f2", 0.5, 1.0), *_carry()]  # f2 (24 mm) carried earlier, away from r1
    q_g = np.repeat(np.array([OVER]), len(programs["g"].q), axis=0)
    q_g[:60, 1] = 0.7  # over y = 0.58 m until 1.2 s
    assert _both(run, _pair(run, programs, R1_STRETCHED, q_g, two)) == on_forearm(2.1)
    # the grip at 2.11 s: the first sample at or after it, 2.12 s; one at exactly a sample's time is that sample
    later = _carry(grip=2.11)
    assert _both(run, _pair(run, programs, R1_STRETCHED, OVER, later)) == on_forearm(2.12)
    exact = _carry(grip=2.0)
    assert _both(run, _pair(run, programs, R1_STRETCHED, OVER, exact)) == on_forearm(2.0)


@pytest.mark.parametrize(("arrives", "at"), [(138, 2.76), (139, 2.78), (140, 2.8), (141, None)])
def test_the_cube_counts_until_the_interval_of_its_release(gantry_run, arrives, at):
    """r1 turns under the cube at sample `arrives`: the release at 2.79 s lies between samples 139 and 140,
    so the cube still counts at 2.80 s and is gone at 2.82 s."""
    run, programs = gantry_run
    q_r1 = np.repeat(np.array([R1_AWAY]), len(programs["r1"].q), axis=0)
    q_r1[arrives:] = R1_STRETCHED
    want = [] if at is None else on_forearm(at)
    assert _both(run, _pair(run, programs, q_r1, OVER)) == want


def test_a_release_after_the_last_sample_carries_the_cube_to_the_end(gantry_run):
    """r1's program is the longer (M samples); g releases after both end: its cube still counts at the last."""
    run, programs = gantry_run
    M = len(programs["r1"].q)
    q_r1 = np.repeat(np.array([R1_AWAY]), M, axis=0)
    q_r1[M - 1 :] = R1_STRETCHED
    found = _both(run, _pair(run, programs, q_r1, OVER, _carry(release=99.0)))
    assert found == on_forearm(round((M - 1) * 0.02, 3))


@pytest.mark.parametrize(
    ("yaw_grip", "yaw_after", "depth", "at"),
    [(0.0, 0.0, "2.0", 2.1), (0.785398, 0.785398, "2.0", 2.1), (0.0, 0.785398, "-2.3", 2.12),
     (0.785398, 0.0, "-2.3", 2.12), (0.0, 1.570796, "2.0", 2.12)],
)  # fmt: skip
def test_the_cube_turns_with_the_tool_from_the_way_it_was_gripped(gantry_run, yaw_grip, yaw_after, depth, at):
    """Beside the forearm's side face, 2 mm off: gripped square to the belt, the cube stays 2 mm off while the
    tool keeps its yaw and comes 2 - (sqrt(2) - 1) * 10.5 = -2.3 mm into it once the tool turns 45 degrees
    relative to its grip (a quarter turn puts a face back, 2 mm off)."""
    run, programs = gantry_run
    q_g = np.repeat(np.array([[0.61, 0.12 + BESIDE_Y, BESIDE_Z, yaw_grip]]), len(programs["g"].q), axis=0)
    q_g[106:, 3] = yaw_after
    assert _both(run, _pair(run, programs, R1_STRETCHED, q_g)) == on_forearm(at, depth)


def test_the_carrying_robot_may_come_first_or_second_in_the_pair(gantry_run):
    run, programs = gantry_run
    pair = _pair(run, programs, R1_STRETCHED, OVER)
    first = replace(run, scene=replace(run.scene, robots=tuple(reversed(run.scene.robots))))
    reordered = {"g": pair["g"], "r1": pair["r1"]}
    assert collisions(first, reordered) == [
        f"collision: g and r1 come 4.0 mm apart at t=2.100 s ({CUBE} of g, link2:box0 of r1; min 10 mm)"
    ]
    data = {**run.scene.data, "robots": run.scene.data["robots"][::-1]}
    theirs = _verifier(data, reordered)
    assert theirs == [
        f"collision: g and r1 come 4.0 mm apart at t=2.10 s ({CUBE} of g, link2:box0 of r1; min 10 mm)"
    ]
    # both carry: r1 a cube (f2) of its own, far from g, changes nothing
    both = {**pair, "r1": _held(programs["r1"], R1_STRETCHED, _carry("f2", 0.5, 1.0))}
    assert _both(run, both) == on_forearm(2.1)


@pytest.mark.parametrize(("g_rows", "depth"), [([0.61, 0.12 + BESIDE_Y, BESIDE_Z, 0.0], "-0.5"), (OVER, "4.0")])
def test_the_cube_is_square_to_a_turned_belt_as_gripped(gantry_run, g_rows, depth):
    """The belt turned to (0.96, 0.28, 0), 16.3 degrees: gripped square to it, the cube beside the forearm (along
    x) reaches 2 - (0.96 + 0.28 - 1) * 10.5 = -0.5 mm into it; over it, its bottom stays flat, 4 mm over."""
    run, programs = gantry_run
    d = [0.96, 0.28, 0.0]
    turned = replace(run, scene=replace(run.scene, conveyor=replace(run.scene.conveyor, direction=np.array(d))))
    data = {**run.scene.data, "conveyor": {**run.scene.data["conveyor"], "direction": d}}
    pair = {
        rid: replace(p, scene={**p.scene, "conveyor": {**p.scene["conveyor"], "direction": d}})
        for rid, p in _pair(run, programs, R1_STRETCHED, g_rows).items()
    }
    (ours,) = collisions(turned, pair)
    assert (
        ours
        == f"collision: r1 and g come {depth} mm apart at t=2.100 s (link2:box0 of r1, {CUBE} of g; min 10 mm)"
    )
    assert check_cell_programs(data, {rid: p.to_dict() for rid, p in pair.items()}) == [
        f"collision: r1 and g come {depth} mm apart at t=2.10 s (link2:box0 of r1, {CUBE} of g; min 10 mm)"
    ]
