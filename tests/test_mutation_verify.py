"""The verifier held to what its own fast tests let pass: written to kill the mutants of app/verify/ that
survived them (docs/benchmarks.md, "Mutation testing"). Each case takes a program, a cell folder, a line
scene or a robot model with one defect made here by hand (a field changed, a file broken, a sample moved, a
URDF joint added) and asks for the exact answer, worked out by hand (joint matrices, planning grids, a
burst's arrival, the lines a manifest's wrong fields give) or known without the verifier (a URDF with the
same tool frame leaves a valid program valid). Every case takes about a second or less."""

import copy
import json
import math
import shutil
from types import SimpleNamespace

import numpy as np
import pytest
import yourdfpy

from app.errors import SceneError
from app.paths import ROBOTS_DIR, SCENES_DIR
from app.programs.format import ProgramError
from app.verify import EXIT_INVALID, EXIT_MALFORMED, EXIT_VALID, verify_cell_file, verify_file, verify_program
from app.verify.cell import CellError, check_cell_programs, check_manifest, projection
from app.verify.line_scene import feed_stream, grid_dt, line_difference, read_line_scene
from app.verify.replay import joint_motion
from app.verify.scene import projection_of
from tests.test_verify import paper_program_of
from tests.test_verify_cell import cell_programs, cell_scene, manifest_of, write_run


@pytest.fixture
def paper_program():
    """A fresh copy of the paper scene's arm4 program in arrival order (tests.test_verify's)."""
    return paper_program_of()


def _write(folder, data, name="p.json"):
    path = folder / name
    path.write_text(json.dumps(data))
    return path


# -------------------------------------------------------------------------------------------- files.py
def test_verify_cell_file_reads_the_manifest_itself_when_not_given_it(tmp_path):
    path = write_run(tmp_path)
    assert verify_cell_file(path) == (EXIT_VALID, [])
    assert verify_cell_file(path, json.loads(path.read_text())) == (EXIT_VALID, [])


@pytest.mark.parametrize("text", ["{", None])
def test_verify_cell_file_exits_2_in_one_line_naming_an_unreadable_manifest(tmp_path, text):
    path = tmp_path / "cell.json"
    if text is not None:
        path.write_text(text)
    code, lines = verify_cell_file(path)
    assert code == EXIT_MALFORMED and len(lines) == 1 and lines[0].startswith(f"{path}: "), lines


@pytest.mark.parametrize("kind", ["program", "cell"])
def test_a_scene_file_that_is_no_json_is_exit_2_naming_it_for_a_program_and_for_a_cell(tmp_path, kind):
    scene = tmp_path / "scene.json"
    scene.write_text("{not json")
    path = _write(tmp_path, paper_program_of()) if kind == "program" else write_run(tmp_path)
    code, lines = verify_file(path, scene=scene)
    assert code == EXIT_MALFORMED and len(lines) == 1 and lines[0].startswith(f"{scene}: "), lines


# ------------------------------------------------------------------------------------------- replay.py
def test_the_last_sample_is_where_the_last_instruction_ends(paper_program):
    """The program ends on a Release (the arm holds still) a fraction of dt before its last sample. That sample
    moved by 15 mrad on the shoulder, more than its velocity limit allows in the 7 ms past the end, is off the
    instruction's q: index_at(t_end) must be the last sample, not the one before it (still on target). The
    sample past the end is no sample of the Release, so the arm still holds still there."""
    data = copy.deepcopy(paper_program)
    last, k, t = data["instructions"][-1], len(data["instructions"]) - 1, data["trajectory"]["t"]
    t1, q = last["t"] + last["duration"], last["q"][1]
    assert last["type"] == "Release" and t[-2] < t1 < t[-1] and 2.0 * (t[-1] - t1) < 0.015
    data["trajectory"]["q"][-1][1] += 0.015
    lines = verify_program(data)
    assert lines[1:] == [
        f"timing: instructions[{k}] (Release) ends at t={t1:.3f} s with joint shoulder at {q:.6f}, but the "
        f"trajectory has {q + 0.015:.6f} there",
    ]
    assert lines[0].startswith(f"limits: joint shoulder: acceleration 150 rad/s^2 at t={t[-3]:.2f} s"), lines


def _own_arm4(tmp_path, monkeypatch, edit_urdf):
    """A copy of arm4 in a robots/ folder the verifier reads instead of the repository's; its URDF's path."""
    robots = tmp_path / "robots"
    shutil.copytree(ROBOTS_DIR / "arm4", robots / "arm4")
    urdf = robots / "arm4" / "robot.urdf"
    urdf.write_text(edit_urdf(urdf.read_text()))
    monkeypatch.setattr("app.verify.program.ROBOTS_DIR", robots)
    return urdf


def test_a_model_whose_urdf_hangs_its_base_link_below_another_root_verifies_from_the_base_link(
    paper_program, tmp_path, monkeypatch
):
    """A user's copy of arm4 whose URDF puts a root link `world` 0.5 m under base_link (robot.json still names
    base_link): the program is as valid as with arm4, for the tool is posed from base_link (not the URDF's
    root) both one sample at a time and along the whole path."""
    head = '<link name="base_link">'
    world = (
        '<link name="world"/>\n  <joint name="world_mount" type="fixed"><parent link="world"/>'
        '<child link="base_link"/><origin xyz="0 0 -0.5" rpy="0 0 0"/></joint>\n  '
    )
    urdf = _own_arm4(tmp_path, monkeypatch, lambda t: t.replace(head, world + head))
    data = copy.deepcopy(paper_program)
    data["robot"]["urdf"] = str(urdf)
    assert yourdfpy.URDF.load(str(urdf), load_meshes=False).base_link == "world"
    assert verify_program(data) == []


def test_a_fixed_joint_without_an_origin_stands_for_no_offset(paper_program, tmp_path, monkeypatch):
    """arm4's tool hung from a new link `flange` (at tool_mount's origin) by a fixed joint with no <origin>:
    the same tool frame, so the same program is valid on it (an absent origin is the identity)."""

    def split(text):
        text = text.replace('<child link="tool"/>', '<child link="flange"/>')
        extra = (
            '<link name="flange"/>\n  <joint name="flange_tool" type="fixed">'
            '<parent link="flange"/><child link="tool"/></joint>'
        )
        return text.replace('<link name="tool"/>', extra + '\n  <link name="tool"/>')

    urdf = _own_arm4(tmp_path, monkeypatch, split)
    data = copy.deepcopy(paper_program)
    data["robot"]["urdf"] = str(urdf)
    assert yourdfpy.URDF.load(str(urdf), load_meshes=False).joint_map["flange_tool"].origin is None
    assert verify_program(data) == []


def test_a_tool_frame_that_does_not_hang_below_the_base_link_is_exit_2_naming_both(paper_program, tmp_path):
    data = copy.deepcopy(paper_program)
    data["robot"]["base_link"], data["robot"]["tool_frame"] = "wrist", "turret"
    path = _write(tmp_path, data)
    assert verify_file(path) == (
        EXIT_MALFORMED,
        [f"{path}: robot.tool_frame: 'turret' does not hang below 'wrist'"],
    )


MIMIC = '<joint name="tool_mount" type="fixed">'
PLANAR = '<joint name="wrist_pitch" type="revolute">'


@pytest.mark.parametrize(
    "old, new, kind",
    [
        (MIMIC, MIMIC + '<mimic joint="elbow"/>', "tool_mount (fixed, mimic)"),
        (PLANAR, PLANAR.replace("revolute", "planar"), "wrist_pitch (planar)"),
    ],
    ids=["fixed-mimic", "planar"],
)
def test_a_joint_the_replay_cannot_move_is_exit_2_named_with_its_kind(
    paper_program, tmp_path, monkeypatch, old, new, kind
):
    """A fixed joint cannot move, but a mimic element on it is still refused (and named a mimic); a planar
    joint (actuated, so among joint_names) is refused by its type alone."""
    urdf = _own_arm4(tmp_path, monkeypatch, lambda t: t.replace(old, new))
    data = copy.deepcopy(paper_program)
    data["robot"]["urdf"] = str(urdf)
    path = _write(tmp_path, data)
    assert verify_file(path) == (EXIT_MALFORMED, [f"{path}: robot.urdf: joint {kind} is not supported"])


@pytest.mark.parametrize("end", ["first", "last"])
def test_a_track_is_checked_from_its_very_first_sample_to_its_very_last(paper_program, end):
    """instructions[4] (Track) starts and ends exactly on a sample; the tool tilted 0.05 rad at one of those
    samples alone must be named by the track check, at that time."""
    data = copy.deepcopy(paper_program)
    track, dt = data["instructions"][4], data["trajectory"]["dt"]
    t = track["t"] if end == "first" else track["t"] + track["duration"]
    n = round(t / dt)
    assert track["type"] == "Track" and abs(t - n * dt) < 1e-9
    data["trajectory"]["q"][n][3] += 0.05
    lines = verify_program(data)
    assert any(
        x.startswith(f"track: instructions[4] (Track): at t={n * dt:.2f} s the tool's z axis is ") for x in lines
    )


@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
@pytest.mark.parametrize("axis", [None, (0.0, 0.0, 2.0)], ids=["no-axis", "axis-2z"])
def test_joint_motion_turns_about_the_axis_direction_and_slides_by_the_axis_as_written(kind, axis):
    """joint_motion against matrices worked by hand: no axis is the URDF's default x; a revolute joint turns
    about its axis's direction whatever its length, a prismatic one slides by value times the axis as written."""
    joint = SimpleNamespace(type=kind, axis=None if axis is None else np.array(axis))
    values = [math.pi / 2, 0.25]
    motion = joint_motion(joint, np.array(values))
    expected = np.tile(np.eye(4), (2, 1, 1))
    if kind == "revolute":  # about x: (y, z) turn; about z: (x, y) turn
        rows = slice(1, 3) if axis is None else slice(0, 2)
        for m, v in enumerate(values):
            expected[m, rows, rows] = [[math.cos(v), -math.sin(v)], [math.sin(v), math.cos(v)]]
    else:
        expected[:, 0 if axis is None else 2, 3] = np.array(values) * (1.0 if axis is None else 2.0)
    assert np.allclose(motion, expected, atol=1e-12)


# ----------------------------------------------------------------------------------------- line_scene.py
def test_a_program_is_compared_with_a_several_robot_scene_without_a_feed_as_a_line_scene(tmp_path):
    """The two-scara cell's scene (robots[], fixed cubes, no feed) as --scene for r1's program alone: it is a
    line scene (compared as r1's projection, which the program's scene is), so the only failure is the
    program's own taken_elsewhere, not an unreadable scene."""
    write_run(tmp_path)
    scene = _write(tmp_path, cell_scene(), "two-scara.json")
    code, lines = verify_file(tmp_path / "r1.json", scene=scene)
    assert code == EXIT_INVALID and len(lines) == 1 and lines[0].startswith("taken: summary.taken_elsewhere: "), (
        lines
    )


def _mixed_line() -> dict:
    """scenes/line-2.json with r1 an arm4 (a 0.1 s planning grid) beside r2, a scara4 (0.02 s)."""
    data = json.loads((SCENES_DIR / "line-2.json").read_text())
    data["robots"][0]["model"] = "arm4"
    return data


@pytest.mark.parametrize("several", [True, False], ids=["run-of-the-line", "run-of-r1-alone"])
def test_a_line_programs_stream_is_laid_on_the_finest_grid_of_its_runs_robots(several):
    """r1's program as a run of the whole line records planner.params.robot: its stream lies on the line's
    finest grid (scara4's 0.02 s); as a run of r1 alone (no params.robot), on arm4's own 0.1 s grid."""
    data = _mixed_line()
    line = read_line_scene(data, "mixed.json")
    assert line.grids == {"r1": 0.1, "r2": 0.02}
    grid = 0.02 if several else 0.1
    cubes = feed_stream(data, seed=4, count=12, grid_dt=grid)
    assert cubes != feed_stream(data, seed=4, count=12, grid_dt=0.12 - grid)  # the grids give other streams
    scene = {k: v for k, v in projection_of(data, "r1", "mixed.json", SceneError).items() if k != "feed"}
    params = {"line": True, "robot": "r1"} if several else {"line": True}
    program = {"scene": scene | {"cubes": cubes}, "planner": {"name": "greedy", "seed": 4, "params": params}}
    assert line_difference(program, line, seed=4) is None


def test_a_feed_mix_summing_to_1_within_its_tolerance_draws_the_stream_of_the_normalised_mix():
    """Shares 5e-7 over 1 in all (MIX_TOL allows 1e-6; numpy's choice would refuse them as probabilities):
    the stream is the one of the same shares summing to 1."""
    data = json.loads((SCENES_DIR / "line.json").read_text())
    exact = feed_stream(data, seed=3, count=30, grid_dt=0.1)
    data["feed"]["mix"] = {name: share * (1 + 5e-7) for name, share in data["feed"]["mix"].items()}
    assert feed_stream(data, seed=3, count=30, grid_dt=0.1) == exact


def test_a_burst_arrives_when_the_belt_has_run_its_time_less_every_stop_before_it():
    """Belt stops 1-2 s, 3-5 s and 4-5.5 s (overlapping), and 6.5-8 s (ending after it); a burst of one cube at
    7 s real time: the belt has stood 1 + 2.5 + 0.5 = 4 s of it, so the cube arrives at belt time 3 s, its
    centre 3 s x 0.03 m/s upstream of the belt's start at t = 0 (worked by hand; no Poisson cubes)."""
    data = json.loads((SCENES_DIR / "line.json").read_text())
    data["feed"]["rate_per_s"] = 0
    stops = [(1.0, 2.0), (3.0, 5.0), (4.0, 5.5), (6.5, 8.0)]
    data["faults"] = [{"type": "belt-stop", "from_s": a, "to_s": b} for a, b in stops]
    data["faults"].append({"type": "burst", "at_s": 7.0, "count": 1})
    (cube,) = feed_stream(data, seed=0, count=5, grid_dt=0.1)
    assert cube["xyz"][0] == pytest.approx(-0.45 - 3.0 * 0.03, abs=1e-12)


def _line_program(data, *, seed, count, grid=0.1, fixed=()):
    """What line_difference reads of a one-robot line run's program, assembled by hand from the line scene
    `data`: its scene (the line scene without its feed, its fixed cubes then `count` cubes of the stream of
    `seed` on `grid`) and its planner (a line run of seed `seed`)."""
    scene = {k: copy.deepcopy(v) for k, v in data.items() if k != "feed"}
    scene["cubes"] = [*fixed, *feed_stream(data, seed=seed, count=count, grid_dt=grid)]
    return {"scene": scene, "planner": {"name": "greedy", "seed": seed, "params": {"line": True}}}


FIXED_CUBE = {"id": "c1", "material": "wood", "xyz": [-0.3, 0.24, 0.035], "size": 0.03}


@pytest.mark.parametrize(
    "case",
    ["feed-seed", "no-cubes", "fixed-and-fed", "own-feed", "other-feed", "no-camera", "not-a-robot", "user-model"],
)
def test_line_difference_of_hand_assembled_line_programs(case, tmp_path):
    """scenes/line.json (arm4, a feed of seed 1, a camera, no fixed cubes) against programs assembled by hand:
    each agrees with it, or differs in the one way named."""
    data = json.loads((SCENES_DIR / "line.json").read_text())
    seed, count, expected = 1, 6, None
    if case == "fixed-and-fed":
        data["cubes"] = [FIXED_CUBE]
    if case == "user-model":  # a user's robot, by its folder's absolute path in both files
        shutil.copytree(ROBOTS_DIR / "arm4", tmp_path / "myarm")
        data["robot"]["model"] = str(tmp_path / "myarm")
    line = read_line_scene(data, "line.json")
    program = _line_program(data, seed=seed, count=0 if case == "no-cubes" else count, fixed=data.get("cubes", []))
    scene = program["scene"]
    if case in ("own-feed", "other-feed"):
        scene["feed"] = copy.deepcopy(data["feed"])
        if case == "other-feed":
            scene["feed"]["rate_per_s"] = 0.9
            expected = "scene: feed: the program's scene has a feed that is not line.json's"
    elif case == "no-camera":
        del scene["camera"]
        expected = "scene: camera: in line.json but not in the program"
    elif case == "not-a-robot":
        scene["robot"]["id"] = "r9"
        line = read_line_scene(json.loads((SCENES_DIR / "line-2.json").read_text()), "line-2.json")
        expected = "scene: robot.id: r9 in the program is not a robot of line-2.json (r1, r2)"
    assert line_difference(program, line) == expected  # seed None: the feed's own seed (1)


def test_line_difference_names_the_program_by_its_default_source_when_its_scene_is_no_scene():
    data = json.loads((SCENES_DIR / "line.json").read_text())
    program = _line_program(data, seed=1, count=2)
    program["scene"]["cubes"][0]["size"] = -1
    with pytest.raises(ProgramError, match=r"^<program>: scene: "):
        line_difference(program, read_line_scene(data, "line.json"))


def test_line_difference_names_the_fixed_cubes_alone_when_the_program_holds_no_stream_cube():
    data = json.loads((SCENES_DIR / "line.json").read_text())
    data["cubes"] = [FIXED_CUBE]
    moved = copy.deepcopy(FIXED_CUBE)
    moved["xyz"][1] = 0.25
    program = _line_program(data, seed=1, count=0, fixed=[moved])
    assert line_difference(program, read_line_scene(data, "line.json")) == (
        "scene: cubes[c1].xyz: [-0.3, 0.25, 0.035] in the program, [-0.3, 0.24, 0.035] in line.json (robot r1; "
        "its fixed cubes and its feed's stream of seed 1 on a 0.1 s grid: none)"
    )


def test_line_difference_lays_the_stream_on_the_grid_of_the_run_robots_it_is_given():
    """r1's program records no params.robot (its own 0.1 s grid), but the cell that checks it names the run's
    robots r1 and r2: the stream then lies on the finer 0.02 s grid."""
    data = _mixed_line()
    program = _line_program(data, seed=4, count=12, grid=0.02)
    program["scene"] = projection_of(data, "r1", "mixed.json", SceneError) | {"cubes": program["scene"]["cubes"]}
    del program["scene"]["feed"]
    line = read_line_scene(data, "mixed.json")
    assert line_difference(program, line, seed=4, run_robots=["r1", "r2"]) is None
    assert line_difference(program, line, seed=4) is not None  # on r1's own grid: another stream


def test_a_line_scene_whose_robot_scene_is_no_scene_raises_naming_the_file_and_robot():
    """Two bins of wood: read_line_scene reads robots and grids only; comparing a program with it reads the
    robot's scene, and refuses it naming the file and the robot."""
    data = json.loads((SCENES_DIR / "line.json").read_text())
    line = read_line_scene(data | {"bins": [*data["bins"], data["bins"][1]]}, "line.json")
    with pytest.raises(
        SceneError, match=r"^line\.json \(robot r1\): bins\[3\]\.material: a second bin for 'wood'"
    ):
        line_difference(_line_program(data, seed=1, count=2), line)


def _spec(approach, grip, release):
    return {"approach_time_s": approach, "grip_dwell_s": grip, "release_dwell_s": release}


@pytest.mark.parametrize(
    "times, grid",
    [
        ((0.5, 0.2, 0.2), 0.1),  # arm4: a 1.4 s pick, 0.14 s at most: 0.1
        ((0.3, 0.2, 0.2), 0.1),  # a 1.0 s pick: 0.1 is exactly a tenth
        ((0.1, 0.1, 0.3), 0.05),  # 0.6 s: 0.06 at most, 0.05 divides 0.1
        ((0.5, 0.25, 0.25), 0.05),  # 1.5 s: 0.15 at most, but 0.1 does not divide 0.25
    ],
)
def test_the_planning_grid_worked_by_hand_from_a_robots_times(times, grid):
    assert grid_dt(_spec(*times), "robot.json") == grid


@pytest.mark.parametrize(
    "spec, message",
    [
        ([], "r.json: approach_time_s: must be a positive number of seconds"),
        (_spec(True, 0.2, 0.2), "r.json: approach_time_s: must be a positive number of seconds"),
        (_spec(math.inf, 0.2, 0.2), "r.json: approach_time_s: must be a positive number of seconds"),
        (_spec(0.5, 0, 0.2), "r.json: grip_dwell_s: must be a positive number of seconds"),
        (
            _spec(0.5, 0.0123, 0.2),
            "r.json: approach_time_s and grip_dwell_s: no planning grid of 0.1, 0.05, 0.04, 0.02, 0.01, 0.005 s "
            "fits them (no line can run this robot)",
        ),
    ],
)
def test_a_robot_without_a_planning_grid_is_refused_naming_its_file_and_field(spec, message):
    with pytest.raises(SceneError) as caught:
        grid_dt(spec, "r.json")
    assert str(caught.value) == message


def _line_with_own_robot(tmp_path, edit_spec=None, text=None):
    """scenes/line.json in tmp_path naming a copy of arm4 by a folder relative to it; (its data, its path)."""
    shutil.copytree(ROBOTS_DIR / "arm4", tmp_path / "myarm")
    spec = tmp_path / "myarm" / "robot.json"
    if edit_spec is not None:
        spec.write_text(json.dumps(edit_spec(json.loads(spec.read_text()))))
    if text is not None:
        spec.write_text(text)
    data = json.loads((SCENES_DIR / "line.json").read_text())
    data["robot"]["model"] = "myarm"
    return data, str(tmp_path / "line.json")


def test_a_line_scenes_robot_folder_is_found_relative_to_the_scene_file(tmp_path):
    data, source = _line_with_own_robot(tmp_path)
    line = read_line_scene(data, source)
    assert line.models == {"r1": str((tmp_path / "myarm").resolve())} and line.grids == {"r1": 0.1}


@pytest.mark.parametrize(
    "edit, text, needle",
    [
        (lambda s: s | {"approach_time_s": 0}, None, "approach_time_s: must be a positive number of seconds"),
        (None, "{not json", ""),
    ],
    ids=["no-approach-time", "broken-json"],
)
def test_a_line_scenes_robot_json_that_is_unusable_is_refused_naming_it(tmp_path, edit, text, needle):
    data, source = _line_with_own_robot(tmp_path, edit, text)
    with pytest.raises(SceneError) as caught:
        read_line_scene(data, source)
    assert str(caught.value).startswith(f"{tmp_path / 'myarm' / 'robot.json'}: {needle}"), caught.value


def test_an_unknown_robot_is_named_by_its_first_60_characters(tmp_path):
    data = json.loads((SCENES_DIR / "line.json").read_text())
    data["robot"]["model"] = "x" * 70
    with pytest.raises(SceneError, match=f"robot.model: unknown robot '{'x' * 60}' \\(no robot.json"):
        read_line_scene(data, str(tmp_path / "line.json"))


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["feed"]["mix"].update(gold=0.0), "line.json: feed.mix.gold: not a material of the scene"),
        (lambda d: d["robots"][1].update(id="r1"), "line.json: robots[1].id: duplicate robot id 'r1'"),
    ],
)
def test_a_line_scene_with_a_feed_or_robots_that_cannot_be_read_is_refused_naming_the_field(edit, message):
    data = json.loads((SCENES_DIR / "line-2.json").read_text())
    edit(data)
    with pytest.raises(SceneError) as caught:
        read_line_scene(data, "line.json")
    assert str(caught.value) == message


def test_a_feed_whose_sizes_hold_exactly_one_millimetre_draws_cubes_of_that_size():
    data = json.loads((SCENES_DIR / "line.json").read_text())
    data["feed"]["size_m"] = [0.025, 0.025]
    read_line_scene(data, "line.json")
    assert {c["size"] for c in feed_stream(data, seed=2, count=20, grid_dt=0.1)} == {0.025}


# ----------------------------------------------------------------------------------------------- cell.py
def test_a_manifests_robots_and_totals_are_held_to_the_replays_one_line_per_field(tmp_path):
    """The two-scara cell (r1 sorts c1, c3, c5 worth 1 + 3 + 2 = 6 points, r2 c2, c4, c6 worth 2 + 1 + 3 = 6, no
    missorts) with a manifest wrong in every field it has: r1's picked, value, missorted and net_value, r2's
    model, and the totals (which are held to the robots' entries, and missorted and net_value to the replays)."""
    programs = cell_programs()
    manifest = manifest_of(programs)
    manifest["robots"][0] |= {"picked": 2, "value": 7, "missorted": 1, "net_value": 5}
    manifest["robots"][1] |= {"model": "arm4", "missorted": 0, "net_value": 6}
    manifest["totals"] = {"picked": 6, "value": 12, "missorted": 1, "net_value": 11}
    assert verify_file(write_run(tmp_path, programs, manifest)) == (
        EXIT_INVALID,
        [
            "cell: robots[0] (r1).picked is 2, but its program picks 3",
            "cell: robots[0] (r1).value is 7, but its program's is 6",
            "cell: robots[0] (r1).missorted is 1, but its program missorts 0",
            "cell: robots[0] (r1).net_value is 5, but its program's is 6",
            "cell: robots[1] (r2).model is 'arm4', but the scene's robot r2 is 'scara4'",
            "cell: totals.picked is 6, but the robots' picked add up to 5",
            "cell: totals.value is 12, but the robots' values add up to 13",
            "cell: totals.missorted is 1, but the robots' programs missort 0",
            "cell: totals.net_value is 11, but the robots' net values add up to 12",
        ],
    )


@pytest.mark.parametrize("against", [False, True], ids=["alone", "against-the-line-scene"])
def test_a_cell_programs_scene_that_is_no_scene_is_named_by_its_file(tmp_path, against):
    programs = cell_programs()
    programs["r1"]["scene"]["bins"].append(programs["r1"]["scene"]["bins"][1])  # a second wood bin
    path = write_run(tmp_path, programs)
    scene = _write(tmp_path, cell_scene(), "two-scara.json") if against else None
    assert verify_file(path, scene=scene) == (
        EXIT_MALFORMED,
        [f"{tmp_path / 'r1.json'}: scene: bins[3].material: a second bin for 'wood'"],
    )


@pytest.mark.parametrize(
    "tamper, message",
    [
        (lambda m: m["robots"][1].update(id="r1"), "robots[1].id: duplicate robot id 'r1'"),
        (
            lambda m: m["robots"][0].update(program="sub\\r1.json"),
            "robots[0].program: 'sub\\\\r1.json' must be a path inside the manifest's folder (no /, .. or \\)",
        ),
    ],
    ids=["duplicate-id", "backslash"],
)
def test_a_malformed_manifest_is_one_line_that_starts_with_its_path(tmp_path, tamper, message):
    programs = cell_programs()
    manifest = manifest_of(programs)
    tamper(manifest)
    path = write_run(tmp_path, programs, manifest)
    assert verify_file(path) == (EXIT_MALFORMED, [f"{path}: {message}"])


def test_check_manifest_names_a_broken_reference_scene_by_its_default_name(tmp_path):
    path = write_run(tmp_path)
    broken = {k: v for k, v in cell_scene().items() if k != "conveyor"}
    with pytest.raises(SceneError, match=r"^<scene>: "):
        check_manifest(path, json.loads(path.read_text()), reference=broken)


def test_a_manifest_asking_for_more_clearance_than_10_mm_is_checked_at_its_own(tmp_path):
    """r2 stands 1 m downstream of r1: clear at 10 mm, but not at the 900 mm this manifest asks for."""
    programs = cell_programs()
    manifest = manifest_of(programs) | {"clearance_m": 0.9}
    code, lines = verify_file(write_run(tmp_path, programs, manifest))
    assert code == EXIT_INVALID and len(lines) == 1, lines
    assert lines[0].startswith("collision: r1 and r2 come ") and lines[0].endswith("; min 900 mm)"), lines


def test_check_cell_programs_names_the_robot_whose_model_it_cannot_read():
    programs = cell_programs()
    programs["r2"]["robot"]["model"] = "no-such-robot"
    with pytest.raises(ProgramError, match=r"^r2: robot\.model: unknown robot 'no-such-robot'"):
        check_cell_programs(cell_scene(), programs)


def test_a_programs_scene_naming_another_model_than_the_cells_robot_is_one_line():
    programs = cell_programs()
    programs["r1"]["scene"]["robot"]["model"] = "arm4"
    assert "r1: scene: robot.model is 'arm4', but the cell's robot r1 is 'scara4'" in check_cell_programs(
        cell_scene(), programs
    )


@pytest.mark.parametrize("whose", ["cell", "program"])
def test_a_scene_of_the_cell_that_is_no_scene_is_refused_naming_whose_it_is(whose):
    """A second wood bin for r1: in the cell's scene (its projection for r1 is no scene), or in r1's program."""
    scene, programs = cell_scene(), cell_programs()
    bins = scene["robots"][0]["bins"] if whose == "cell" else programs["r1"]["scene"]["bins"]
    bins.append(dict(bins[1]))
    error, where = (CellError, r"scene \(projection for r1\)") if whose == "cell" else (ProgramError, "r1: scene")
    with pytest.raises(error, match=f"^{where}: bins\\[3\\]\\.material: a second bin for 'wood'"):
        check_cell_programs(scene, programs)


@pytest.mark.parametrize("call", ["projection", "check_cell_programs"])
def test_a_cells_scene_with_robots_it_cannot_project_is_refused_naming_the_scene(call):
    scene = cell_scene()
    if call == "projection":
        with pytest.raises(CellError, match=r"^scene: robots: no robot 'r9'$"):
            projection(scene, "r9")
    else:
        scene["robots"][1]["id"] = "r1"
        with pytest.raises(CellError, match=r"^scene: robots\[1\]\.id: duplicate robot id 'r1'$"):
            check_cell_programs(scene, cell_programs())


def test_a_cell_program_without_a_taken_elsewhere_list_misses_every_cube_the_other_robot_grips():
    programs = cell_programs()
    del programs["r1"]["summary"]["taken_elsewhere"]
    grips = {e["cube"]: e["t"] for e in programs["r2"]["events"] if e["type"] == "grip"}
    assert check_cell_programs(cell_scene(), programs) == [
        f"cell: r1: summary.taken_elsewhere misses {cube}, gripped by r2 at t={t:.3f} s"
        for cube, t in grips.items()
    ]
