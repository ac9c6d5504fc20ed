"""app/verify/program.py held to what its fast tests let pass: written to kill the mutants of the program
verifier that survived them (docs/benchmarks.md, "Mutation testing"). Each case takes a real program (the
gantry4 and arm4 standard cells picked in arrival order, the two-scara cell of tests/test_verify_cell.py),
makes one defect by hand (a joint moved at one sample, a bin or a cube moved, a robot folder that is not
there, an entry of summary.taken_elsewhere listed twice) and asks for the exact line, its numbers worked
out by hand: the gantry's prismatic joints move its tool by exactly their own change, so a joint offset is
the tool's offset. Every case takes about a second or less."""

import copy
import json
import shutil

import numpy as np
import pytest

from app.errors import SceneError
from app.paths import ROBOTS_DIR
from app.programs.format import ProgramError
from app.verify import verify_program
from tests.test_verify import paper_program_of
from tests.test_verify_cell import cell_programs
from tests.test_verify_vision import fail_grip, move_true_cube, quill_dip_during_the_track, with_camera_noise

# gantry4 (robots/gantry4/robot.urdf): x_travel along +x, y_travel along +y, z_quill along -z (a larger q
# lowers the tool), tool_yaw about z; its base stands at the origin, unturned, in scenes/gantry.json. The
# program picks c1 first: its Grip at t=0.98 s, then a Track of it to t=1.04 s (samples 98 to 104, dt 0.01 s).
X, Y, Z = 0, 1, 2
TRACK = range(99, 104)  # the Track's samples after its grip sample and before its last one


@pytest.fixture
def gantry():
    data = paper_program_of("gantry4")
    assert data["robot"]["joint_names"] == ["x_travel", "y_travel", "z_quill", "tool_yaw"]
    assert data["robot"]["base_xyz"] == [0.0, 0.0, 0.0] and data["robot"]["base_yaw"] == 0.0
    track = data["instructions"][4]
    assert (track["type"], track["cube"], track["t"], data["trajectory"]["dt"]) == ("Track", "c1", 0.98, 0.01)
    assert round((track["t"] + track["duration"]) / 0.01) == 104
    return data


def _failed_and_seen(data):
    """The gantry's grip of c1 failed under a camera that errs: its Track follows the seen centre."""
    with_camera_noise(data)
    fail_grip(data, "c1")
    assert verify_program(data) == []


def _track_lines(lines):
    return [x for x in lines if x.startswith("track: ")]


# ----------------------------------------------------------------------------------------------- model
def test_a_robot_folder_outside_the_repository_is_named_by_its_absolute_path_under_the_default_source(tmp_path):
    """robot.model an absolute folder without a robot.json: the error names that file by its own absolute
    path (it lies outside the repository), after the default source `<program>`."""
    data = paper_program_of()
    folder = tmp_path / "nobot"
    data["robot"]["model"] = str(folder)
    with pytest.raises(ProgramError) as caught:
        verify_program(data)
    assert str(caught.value) == f"<program>: robot.model: unknown robot {str(folder)!r} (no {folder}/robot.json)"


def test_a_reference_that_is_no_scene_is_named_by_the_default_reference_source():
    with pytest.raises(SceneError, match=r"^<scene>: \(top level\): missing the required fields name, conveyor"):
        verify_program(paper_program_of("gantry4"), reference={"format": "sortcell.scene/1"})


# ---------------------------------------------------------------------------------------------- events
def test_a_release_over_no_bin_names_the_tools_position_to_a_tenth_of_a_millimetre(gantry):
    """The metal bin moved 0.5 m downstream: c1's Release (q = [0.6, 0.71, 0.295, 0]) is over no bin. By hand,
    the gantry's tool is at x = 0.6, y = 0.71 and z = 0.72 (bridge) - 0.22 (quill mount) - 0.295 (quill)
    - 0.05 (wrist) - 0.05 (tool) = 0.105 m."""
    release = gantry["instructions"][7]
    assert (release["type"], release["cube"], release["bin"], release["q"]) == (
        "Release",
        "c1",
        "metal",
        [0.6, 0.71, 0.295, 0.0],
    )
    metal = next(b for b in gantry["scene"]["bins"] if b["material"] == "metal")
    metal["center_xyz"][0] += 0.5
    lines = verify_program(gantry)
    assert "release: c1 at t=1.488 s: the tool at (0.6000, 0.7100, 0.1050) m is not over the metal bin" in lines


# ------------------------------------------------------------------------------------------- the contact
def test_a_grip_off_the_cube_by_7_448_mm_is_named_as_7_4_mm(gantry):
    """The TRUE c1 7.448 mm further along the belt than the tool came down (a perfect camera: 2 mm allowed)."""
    move_true_cube(gantry, "c1", along=0.007448)
    lines = verify_program(gantry)
    assert "grip: c1 at t=0.980 s: the tool is 7.4 mm from the centre of the cube's top face (max 2 mm)" in lines


@pytest.mark.parametrize("n", [99, 101])
def test_a_track_after_a_failed_grip_that_strays_3_048_mm_sideways_is_named_as_a_3_0_mm_drift(gantry, n):
    """y_travel 3.048 mm off at one sample alone (the first after the grip, or a later one): the tool strays that
    much across the belt from where it met the face at the grip (t=0.98 s), following the seen centre."""
    _failed_and_seen(gantry)
    gantry["trajectory"]["q"][n][Y] += 0.003048
    assert _track_lines(verify_program(gantry)) == [
        f"track: instructions[4] (Track) of c1: at t={n / 100:.2f} s the tool drifts 3.0 mm from where it met the "
        "cube's face instead of following the belt (max 2 mm)"
    ]


def test_a_track_after_a_failed_grip_is_named_at_its_worst_sample_by_how_far_past_its_limit_it_is(gantry):
    """At t=1.00 s the quill is 5 mm up (3 mm past the 2 mm the face's height allows; the tool does not move
    across the belt: no drift), at t=1.02 s the tool is 3 mm across (1 mm past the 2 mm drift allowed). The
    line names the first, only with its height."""
    _failed_and_seen(gantry)
    q = gantry["trajectory"]["q"]
    q[100][Z] -= 0.005
    q[102][Y] += 0.003
    assert _track_lines(verify_program(gantry)) == [
        "track: instructions[4] (Track) of c1: at t=1.00 s the tool is 5.0 mm above the cube's top face (max 2 mm)"
    ]


def test_the_track_samples_of_the_two_defects_each_alone_are_named_by_their_own_words(gantry):
    """The two defects of the case above one at a time (so each sample alone is a defect the check sees)."""
    _failed_and_seen(gantry)
    for n, j, dq, words in (
        (100, Z, -0.005, "the tool is 5.0 mm above the cube's top face (max 2 mm)"),
        (102, Y, 0.003, "the tool drifts 3.0 mm from where it met the cube's face instead of following the belt"),
    ):
        data = copy.deepcopy(gantry)
        data["trajectory"]["q"][n][j] += dq
        lines = _track_lines(verify_program(data))
        assert len(lines) == 1 and lines[0].startswith(
            f"track: instructions[4] (Track) of c1: at t={n / 100:.2f} s "
        )
        assert words in lines[0], lines


# ------------------------------------------------------------------------------------- taken elsewhere
def test_a_cell_program_that_lists_no_cube_taken_elsewhere_is_replayed_in_its_cell_with_none_exempted():
    """r1 without a summary.taken_elsewhere list (older programs have none): it never goes near the cubes r2
    grips, so in its cell it is valid as it is."""
    program = cell_programs()["r1"]
    del program["summary"]["taken_elsewhere"]
    assert verify_program(program, in_cell=True) == []


def test_a_cube_listed_twice_as_taken_elsewhere_leaves_the_belt_at_its_first_entrys_t_grip():
    """A ghost cube around c1, 10 mm wider: r1 coming down onto c1 dips into it unless it has left the belt.
    Listed twice, first as taken at the start of c1's approach and then after c1's grip, it leaves the belt
    at the first (only the second listing is refused); the other way round, r1 dips into it."""
    program = cell_programs()["r1"]
    c1 = next(c for c in program["scene"]["cubes"] if c["id"] == "c1")
    program["scene"]["cubes"].append(
        {"id": "ghost", "material": "metal", "xyz": c1["xyz"], "size": c1["size"] + 0.01}
    )
    start = next(x["t"] for x in program["instructions"] if x.get("phase") == "approach" and x["cube"] == "c1")
    grip = next(e["t"] for e in program["events"] if e["type"] == "grip" and e["cube"] == "c1")
    early, late = start, grip + 0.1
    assert len(program["summary"]["taken_elsewhere"]) == 3
    for first, second in ((early, late), (late, early)):
        data = copy.deepcopy(program)
        data["summary"]["taken_elsewhere"] += [
            {"cube": "ghost", "robot": "r2", "t_grip": first},
            {"cube": "ghost", "robot": "r2", "t_grip": second},
        ]
        lines = verify_program(data, in_cell=True)
        again = (
            f"taken: summary.taken_elsewhere[4] (ghost by r2 at t={second:.3f} s): ghost is listed a second time"
        )
        assert lines[0] == again, lines
        dips = lines[1:]
        if first == early:
            assert dips == [], dips
        else:
            assert len(dips) == 1 and dips[0].startswith("clearance: ") and "cube ghost" in dips[0], dips


# ------------------------------------------------------------------------------- grips held to the cup
# gantry4's cup is 15 mm (its robot.json, read here as raw JSON), the gantry cell's cubes 25 mm: under a
# camera that errs a counted grip may be (25 - 15) / 2 = 5 mm off the true centre along and across the belt.
GANTRY_CUP = json.loads((ROBOTS_DIR / "gantry4" / "robot.json").read_text())["cup_diameter_m"]
GANTRY_TOL = (0.025 - GANTRY_CUP) / 2


def test_a_counted_grip_with_the_tool_3_048_mm_inside_the_cube_is_named_3_0_mm_below_its_top_face(gantry):
    with_camera_noise(gantry)
    move_true_cube(gantry, "c1", up=0.003048)
    lines = verify_program(gantry)
    assert "grip: c1 at t=0.980 s: the tool is 3.0 mm below the cube's top face (max 2 mm)" in lines, lines


@pytest.mark.parametrize("past, valid", [(0.5e-6, True), (1.5e-6, False)])
def test_the_cups_tolerance_has_a_micrometre_of_float_slack_and_no_more(gantry, past, valid):
    assert GANTRY_CUP == 0.015
    with_camera_noise(gantry)
    move_true_cube(gantry, "c1", along=GANTRY_TOL + past)
    lines = verify_program(gantry)
    line = (
        "grip: c1 at t=0.980 s: the tool is 5.0 mm along the belt from the centre of the cube's top face "
        "(max 5.0 mm: a 15 mm cup wholly on the 25 mm face)"
    )
    assert (lines == []) is valid and (line in lines) is not valid, lines


def test_a_grip_off_the_cup_names_its_offset_and_the_tolerance_to_a_tenth_of_a_millimetre(gantry):
    """The TRUE c1 25.098 mm wide (its tolerance (25.098 - 15) / 2 = 5.049 mm, named 5.0) and 5.548 mm further
    along the belt than the tool came down (named 5.5)."""
    with_camera_noise(gantry)
    next(c for c in gantry["scene"]["cubes"] if c["id"] == "c1")["size"] = 0.025098
    move_true_cube(gantry, "c1", along=0.005548)
    lines = verify_program(gantry)
    words = (
        "the tool is 5.5 mm along the belt from the centre of the cube's top face (max 5.0 mm: a 15 mm cup wholly "
        "on the 25.098 mm face)"
    )
    assert f"grip: c1 at t=0.980 s: {words}" in lines, lines


@pytest.mark.parametrize(
    "n_along, along, line",
    [
        (102, 0.0055, "at t=1.00 s the tool is 3.0 mm above the cube's top face (max 2 mm)"),
        (
            102,
            0.0065,
            "at t=1.02 s the tool is 6.5 mm along the belt from the centre of the cube's top face (max 5.0 mm: a "
            "15 mm cup wholly on the 25 mm face)",
        ),
        (
            100,
            0.0065,
            "at t=1.00 s the tool is 6.5 mm along the belt from the centre of the cube's top face (max 5.0 mm: a "
            "15 mm cup wholly on the 25 mm face); the tool is 3.0 mm above the cube's top face (max 2 mm)",
        ),
    ],
    ids=["height-worse", "along-worse", "both-at-once"],
)
def test_a_counted_track_is_named_at_its_worst_sample_by_how_far_past_its_limit_it_is(
    gantry, n_along, along, line
):
    """Under a camera that errs, after a grip that sealed: at t=1.00 s the quill is 3 mm up (1 mm past the 2 mm
    allowed); at t=1.02 s the tool is 5.5 mm (0.5 mm past the cup's 5 mm) or 6.5 mm (1.5 mm past) along the belt
    off the centre, or 6.5 mm at t=1.00 s too. The line names the sample further past its limit, with every
    way it misses there."""
    assert abs(GANTRY_TOL - 0.005) < 1e-12
    with_camera_noise(gantry)
    q = gantry["trajectory"]["q"]
    q[100][Z] -= 0.003
    q[n_along][X] += along
    assert _track_lines(verify_program(gantry)) == [f"track: instructions[4] (Track) of c1: {line}"]


# --------------------------------------------------------------------- taken elsewhere: the time limits
def _taken_r2(t_grip):
    """r2's program with c2 listed as gripped by r1 at t_grip (r2 really grips c2 at 15.22 s)."""
    program = cell_programs()["r2"]
    assert len(program["summary"]["taken_elsewhere"]) == 3
    program["summary"]["taken_elsewhere"].append({"cube": "c2", "robot": "r1", "t_grip": t_grip})
    return program, f"taken: summary.taken_elsewhere[3] (c2 by r1 at t={t_grip:.3f} s)"


@pytest.mark.parametrize("after, refused", [(0.0, True), (1e-6, True), (2e-6, False)])
def test_a_failed_grip_of_a_cube_taken_elsewhere_is_refused_from_a_microsecond_before_its_t_grip(after, refused):
    """r2's grip of c2 at 15.22 s failed; r1 is said to grip c2 at that time, 1 us later (the 1 us the times
    agree to: still refused) or 2 us later (r2 tried first)."""
    tf = 15.22
    t_grip = tf + after
    assert (tf + 1e-6) - 1e-6 == tf  # 1 us later is exactly at the limit
    program, where = _taken_r2(t_grip)
    fail_grip(program, "c2")
    assert next(e["t"] for e in program["events"] if e["type"] == "grip_failed") == tf
    lines = verify_program(program, in_cell=True)
    line = f"{where}: this program tries to grip c2 at t=15.220 s, after r1 gripped it"
    assert lines == ([line] if refused else []), lines


@pytest.mark.parametrize("after, refused", [(1e-6, True), (2e-6, False)])
def test_an_approach_onto_a_cube_taken_elsewhere_is_refused_from_a_microsecond_before_its_t_grip(after, refused):
    program = cell_programs()["r2"]
    k, start = next(
        (k, x["t"])
        for k, x in enumerate(program["instructions"])
        if x["type"] == "MoveL" and x.get("phase") == "approach" and x["cube"] == "c2"
    )
    assert (start + 1e-6) - 1e-6 == start  # 1 us later is exactly at the limit
    data, where = _taken_r2(start + after)
    lines = verify_program(data, in_cell=True)
    late = [x for x in lines if "starts an approach onto c2" in x]
    line = f"{where}: instructions[{k}] starts an approach onto c2 at t={start:.3f} s, after r1 gripped it"
    assert late == ([line] if refused else []), lines


def test_an_entry_naming_no_cube_of_the_scene_leaves_the_entries_after_it_checked():
    """An entry for a cube the scene does not hold (named by the names check), then one for c2, which r2 grips
    at 15.22 s itself: both are reported."""
    program, _ = _taken_r2(16.0)
    program["summary"]["taken_elsewhere"].insert(3, {"cube": "nowhere", "robot": "r1", "t_grip": 1.0})
    assert verify_program(program, in_cell=True) == [
        "names: summary.taken_elsewhere[3]: cube 'nowhere' is not in the scene",
        "taken: summary.taken_elsewhere[4] (c2 by r1 at t=16.000 s): this program grips c2 too, at t=15.220 s",
    ]


def test_a_cube_gripped_off_centre_hangs_off_the_tool_by_its_horizontal_offset_alone(gantry):
    """Under a camera that errs the TRUE c1 lies 2 mm further along the belt and 1.5 mm lower than the tool came
    down (a grip that counts: within the cup's 5 mm and the 2 mm of height). The metal bin moved along the belt
    so that c1's Release (tool at x = 0.6 m) has the tool 2.25 mm inside the square a centred cube may drop
    from: the cube hangs 2 mm off the tool (its 1.5 mm of height does not count), so it drops into the bin; one
    gripped 3 mm off does not."""
    for along, inside in ((0.002, True), (0.003, False)):
        data = copy.deepcopy(gantry)
        with_camera_noise(data)
        move_true_cube(data, "c1", along=along, up=-0.0015)
        metal = next(b for b in data["scene"]["bins"] if b["material"] == "metal")
        metal["center_xyz"][0] = 0.6 - (metal["size_xyz"][0] / 2 - 0.025 / 2) + 0.00225
        lines = verify_program(data)
        assert (lines == []) is inside, lines
        assert any(x.startswith("release: c1 at t=1.488 s: the tool at (") for x in lines) is not inside, lines


def test_a_release_with_the_hanging_cube_below_the_bins_rim_is_over_no_bin(gantry):
    """The metal bin raised 25 mm: its rim at 0.03 + 0.025 + 0.06 / 2 = 0.085 m, above the bottom of c1 hanging
    from the tool at its Release (0.105 - 0.025 = 0.080 m)."""
    metal = next(b for b in gantry["scene"]["bins"] if b["material"] == "metal")
    metal["center_xyz"][2] += 0.025
    lines = verify_program(gantry)
    assert "release: c1 at t=1.488 s: the tool at (0.6000, 0.7100, 0.1050) m is not over the metal bin" in lines


# ---------------------------------------------------------------------------------- instruction targets
def test_an_instructions_xyz_is_held_to_the_fk_of_its_q(gantry):
    gantry["instructions"][0]["xyz"][0] += 0.001234
    assert "timing: instructions[0] (MoveJ): xyz is 1.234 mm from the FK of its q" in verify_program(gantry)


def test_a_wait_holds_the_arm_still_at_its_q():
    """The gantry's first Wait (t=0.3755 s to 0.86 s) with y_travel 1 mm off at t=0.60 s."""
    data = paper_program_of("gantry4")
    wait = data["instructions"][1]
    assert (wait["type"], wait["t"] < 0.6 < wait["t"] + wait["duration"]) == ("Wait", True)
    data["trajectory"]["q"][60][Y] += 0.001
    lines = [x for x in verify_program(data) if x.startswith("timing: ")]
    assert lines == ["timing: instructions[1] (Wait) from t=0.376 s: the arm does not hold still at its q"]


def test_an_instructions_end_is_held_on_the_joint_furthest_past_its_own_allowance(gantry):
    """The first MoveJ ends at t1 = 0.3755 s, 4.5 ms before the sample it is held at (t=0.38 s): each joint may
    be off by 1e-6 + its velocity limit x 4.5 ms there. x_travel 1 mm past its 11.2 mm allowance, tool_yaw at
    0.9 of its 54 mrad: the line names x_travel, the joint past its allowance."""
    ins, t1 = gantry["instructions"][0], gantry["instructions"][0]["t"] + gantry["instructions"][0]["duration"]
    v = gantry["robot"]["limits"]["velocity"]
    assert (ins["type"], round(t1, 4), v[X], v[3]) == ("MoveJ", 0.3755, 2.5, 12.0)
    allowed = [1e-6 + vj * (0.38 - t1) for vj in v]
    q = gantry["trajectory"]["q"][38]
    assert q == ins["q"]  # the arm holds still there (the Wait after it)
    q[X] += allowed[X] + 0.001
    q[3] += 0.9 * allowed[3]
    lines = [x for x in verify_program(gantry) if "ends at" in x]
    assert lines == [
        f"timing: instructions[0] (MoveJ) ends at t=0.376 s with joint x_travel at {ins['q'][X]:.6f}, but the "
        f"trajectory has {q[X]:.6f} there"
    ]


# ------------------------------------------------------------------------- the belt and the tracking window
def _c1_along_at_grip(data):
    """m: c1's centre along the gantry cell's belt (+x) from its start at c1's grip (t=0.98 s), restated here."""
    belt, c1 = data["scene"]["conveyor"], data["scene"]["cubes"][0]
    assert c1["id"] == "c1" and belt["direction"] == [1.0, 0.0, 0.0]
    return c1["xyz"][0] - belt["start_xyz"][0] + belt["speed"] * 0.98


@pytest.mark.parametrize("late, refused", [(-0.5e-6, False), (1.5e-6, True)])
def test_a_grip_may_come_a_microsecond_after_its_cube_leaves_the_belt_and_no_later(gantry, late, refused):
    """The belt shortened so that c1 leaves it 0.5 us after its grip, or 1.5 us before it."""
    gantry["scene"]["conveyor"]["length"] = _c1_along_at_grip(gantry) - gantry["scene"]["conveyor"]["speed"] * late
    lines = [x for x in verify_program(gantry) if x.startswith("grip: c1 ")]
    assert lines == (["grip: c1 at t=0.980 s: the cube left the belt at t=0.980 s"] if refused else []), lines


@pytest.mark.parametrize(
    "edge, past, refused",
    [("enter", 0.5e-6, False), ("enter", 1.5e-6, True), ("exit", 0.5e-6, False), ("exit", 1.5e-6, True)],
)
def test_a_grip_may_lie_a_micrometre_outside_the_tracking_window_and_no_further(gantry, edge, past, refused):
    """A tracking window added to the gantry's robot whose edge lies 0.5 um or 1.5 um past c1 at its grip."""
    along = _c1_along_at_grip(gantry)
    enter, exit_ = (along + past, 10.0) if edge == "enter" else (0.0, along - past)
    gantry["scene"]["robot"]["track"] = {"enter_m": enter, "exit_m": exit_}
    lines = [x for x in verify_program(gantry) if x.startswith("grip: c1 ")]
    window = (
        f"the cube is {along:.3f} m along the belt, outside the robot's tracking window ({enter:g} to {exit_:g} m)"
    )
    assert lines == ([f"grip: c1 at t=0.980 s: {window}"] if refused else []), lines


# ------------------------------------------------------------------------------------ the robot model
@pytest.mark.parametrize(
    "side, limits, line",
    [
        ("lower", [-0.1, 1.2], "[-0.1, 1.2] is wider than the URDF's [0, 1.2]"),
        ("upper", [0.0, 1.3], "[0, 1.3] is wider than the URDF's [0, 1.2]"),
    ],
)
def test_position_limits_wider_than_the_urdfs_on_either_side_are_refused(gantry, side, limits, line):
    """gantry4's x_travel runs 0 to 1.2 m in its URDF."""
    gantry["robot"]["limits"]["position"][X] = limits
    assert verify_program(gantry) == [f"robot: limits.position of joint x_travel {line}"]


@pytest.fixture
def own_arm4(tmp_path, monkeypatch):
    """`own_arm4(edit_urdf, edit_spec)`: the paper's arm4 program on a copy of arm4 whose URDF text and robot.json
    dict are edited here, in a robots/ folder the verifier reads instead of the repository's."""

    def make(edit_urdf=lambda text: text, edit_spec=lambda spec: spec):
        robots = tmp_path / "robots"
        shutil.rmtree(robots, ignore_errors=True)
        shutil.copytree(ROBOTS_DIR / "arm4", robots / "arm4")
        urdf, spec = robots / "arm4" / "robot.urdf", robots / "arm4" / "robot.json"
        urdf.write_text(edit_urdf(urdf.read_text()))
        spec.write_text(json.dumps(edit_spec(json.loads(spec.read_text()))))
        monkeypatch.setattr("app.verify.program.ROBOTS_DIR", robots)
        data = paper_program_of()
        data["robot"]["urdf"] = str(urdf)
        return data

    return make


BASE_YAW_LIMIT = '<limit lower="-2.6" upper="2.6" velocity="2.0" effort="10"/>'


@pytest.mark.parametrize(
    "edit",
    [
        lambda t: t.replace('name="base_yaw" type="revolute"', 'name="base_yaw" type="continuous"').replace(
            BASE_YAW_LIMIT, ""
        ),
        lambda t: t.replace(BASE_YAW_LIMIT, BASE_YAW_LIMIT.replace('lower="-2.6" ', "")),
    ],
    ids=["no-limit", "no-lower-limit"],
)
def test_a_urdf_joint_without_both_position_limits_bounds_none_of_the_programs(own_arm4, edit):
    """arm4's base_yaw made a continuous joint without a <limit>, or its limit without a lower bound: the URDF
    bounds nothing there, so the program's own limits stand (its velocity is then unbounded by the URDF too)."""
    data = own_arm4(edit_urdf=edit)
    assert BASE_YAW_LIMIT not in (ROBOTS_DIR.parent / data["robot"]["urdf"]).read_text()
    assert verify_program(data) == []


def test_a_robot_json_without_tool_frame_and_base_link_means_tool_and_base_link(own_arm4):
    data = own_arm4(edit_spec=lambda spec: {k: v for k, v in spec.items() if k not in ("tool_frame", "base_link")})
    assert (data["robot"]["tool_frame"], data["robot"]["base_link"]) == ("tool", "base_link")
    assert verify_program(data) == []


def test_a_robot_json_naming_its_own_tool_frame_and_base_link_holds_the_program_to_those(own_arm4):
    """arm4's links `tool` and `base_link` renamed `suction` and `plinth` in its URDF and its robot.json: a program
    naming them is valid (the same FK)."""

    def rename(text):
        for old, new in (("tool", "suction"), ("base_link", "plinth")):
            text = text.replace(f'<link name="{old}"', f'<link name="{new}"')
            text = text.replace(f'<child link="{old}"/>', f'<child link="{new}"/>')
            text = text.replace(f'<parent link="{old}"/>', f'<parent link="{new}"/>')
        return text

    names = {"tool_frame": "suction", "base_link": "plinth"}
    data = own_arm4(edit_urdf=rename, edit_spec=lambda spec: spec | names)
    data["robot"]["tool_frame"], data["robot"]["base_link"] = "suction", "plinth"
    assert verify_program(data) == []


def test_a_program_posed_from_another_link_than_the_models_base_link_is_refused_naming_both():
    data = paper_program_of()
    data["robot"]["base_link"] = "turret"  # arm4's link above base_yaw
    lines = verify_program(data)
    assert lines[0] == "robot: base_link 'turret' is not the arm4 model's ('base_link')", lines


def test_a_robot_without_a_cup_diameter_is_valid_under_a_camera_that_does_not_err(own_arm4):
    """Neither arm4's robot.json nor the program gives the cup's diameter: a perfect camera needs none."""
    data = own_arm4(edit_spec=lambda spec: {k: v for k, v in spec.items() if k != "cup_diameter_m"})
    del data["robot"]["cup_diameter_m"]
    assert "camera" not in data["scene"]
    assert verify_program(data) == []


# ----------------------------------------------------------------------------------------------- jerk
ARM4_JERK = [160.0, 200.0, 200.0, 300.0]  # robots/arm4/robot.json's jerk_limits, restated
NO_JERK_MODEL = "robot: motion is jerk, but the arm4 model's robot.json has no valid jerk_limits"


def _as_jerk(data):
    """The paper's arm4 program claimed as jerk-limited motion within the model's jerk limits."""
    data["robot"]["motion"] = "jerk"
    data["robot"]["limits"]["jerk"] = list(ARM4_JERK)
    return data


@pytest.mark.parametrize(
    "jerk_limits",
    [None, "160", ARM4_JERK[:3], [*ARM4_JERK[:3], 0], [*ARM4_JERK[:3], -300.0], [*ARM4_JERK[:3], True]],
    ids=["missing", "not-a-list", "three", "zero", "negative", "boolean"],
)
def test_a_jerk_program_on_a_model_without_valid_jerk_limits_is_one_line(own_arm4, jerk_limits):
    def edit(spec):
        spec = {k: v for k, v in spec.items() if k != "jerk_limits"}
        return spec if jerk_limits is None else spec | {"jerk_limits": jerk_limits}

    data = _as_jerk(own_arm4(edit_spec=edit))
    lines = verify_program(data)
    assert NO_JERK_MODEL in lines, lines
    assert not any("jerk" in x for x in lines if x != NO_JERK_MODEL), lines


def test_a_models_jerk_limit_below_one_is_a_valid_limit(own_arm4):
    data = _as_jerk(own_arm4(edit_spec=lambda spec: spec | {"jerk_limits": [*ARM4_JERK[:3], 0.5]}))
    lines = verify_program(data)
    assert "robot: limits.jerk of joint wrist_pitch (300) is above the model's (0.5)" in lines, lines
    assert NO_JERK_MODEL not in lines


PLACEMENT = "robot: base_xyz/base_yaw differ from the scene's robot placement"


@pytest.mark.parametrize(
    "xyz, yaw, scene_yaw",
    [([0.01, 0.0, 0.0], 0.0, 0.0), ([0.0, 0.0, 0.0], 0.01, 0.0), ([0.0, 0.0, 0.0], -0.5, 0.5)],
    ids=["moved", "turned", "turned-the-other-way"],
)
def test_a_program_standing_elsewhere_than_its_scene_says_is_refused(gantry, xyz, yaw, scene_yaw):
    """The gantry's base at the origin, unturned, in its scene: the program's robot moved 10 mm, turned 10 mrad,
    or turned -0.5 rad where its scene turns it +0.5 rad."""
    gantry["robot"]["base_xyz"], gantry["robot"]["base_yaw"] = xyz, yaw
    gantry["scene"]["robot"]["base_yaw"] = scene_yaw
    lines = verify_program(gantry)
    assert PLACEMENT in lines, lines


def test_a_models_cup_diameter_of_zero_gives_none_and_the_programs_counts(own_arm4):
    """arm4's robot.json says its cup is 0 m across (no diameter): the program's 10 mm is not held to it."""
    data = own_arm4(edit_spec=lambda spec: spec | {"cup_diameter_m": 0})
    assert data["robot"]["cup_diameter_m"] == 0.01
    assert verify_program(data) == []


# --------------------------------------------------------------------------------------------- limits
@pytest.mark.parametrize("below, refused", [(0.5e-9, False), (1.5e-9, True)])
def test_the_velocity_tolerance_is_a_millionth_of_the_limit_plus_1e_9(below, refused):
    """The shoulder's velocity limit lowered so that the program's fastest shoulder sample (its first difference
    over dt, restated here) lies 0.5e-9 or 1.5e-9 rad/s past the limit x (1 + 1e-6)."""
    data = paper_program_of()
    j = data["robot"]["joint_names"].index("shoulder")
    q, dt = np.asarray(data["trajectory"]["q"], dtype=float), float(data["trajectory"]["dt"])
    worst = float(np.max(np.abs(np.diff(q, 1, axis=0)) / dt, axis=0)[j])
    assert 0.5 < worst < data["robot"]["limits"]["velocity"][j]
    data["robot"]["limits"]["velocity"][j] = (worst - below) / (1 + 1e-6)
    lines = [x for x in verify_program(data) if x.startswith("limits: ")]
    assert len(lines) == refused and all(x.startswith("limits: joint shoulder: velocity ") for x in lines), lines


# --------------------------------------------------------------------------------------------- names
def test_every_cube_and_bin_the_summarys_lists_name_must_be_in_the_scene():
    data = paper_program_of()
    s = data["summary"]
    s["taken_elsewhere"] = [{"cube": "nowhere", "robot": "r2", "t_grip": 1.0}]
    s["missorted"] = [{"cube": "nowhere", "bin": "glass"}]
    s["failed_grips"] = ["nowhere"]
    assert [x for x in verify_program(data) if x.startswith("names: ")] == [
        "names: summary.taken_elsewhere[0]: cube 'nowhere' is not in the scene",
        "names: summary.missorted[0]: cube 'nowhere' is not in the scene",
        "names: summary.missorted[0]: bin 'glass' is not a bin of the scene",
        "names: summary.failed_grips[0]: cube 'nowhere' is not in the scene",
    ]


# -------------------------------------------------------------------------------------------- timing
# The paper's arm4 program: sampled every 0.01 s from 0 to 19.69 s; its instructions end at 19.683 s (a Release).
def test_a_trajectory_that_does_not_start_at_0_is_named_by_its_first_time():
    data = paper_program_of()
    data["trajectory"]["t"][0] = 0.005
    lines = [x for x in verify_program(data) if x.startswith("timing: trajectory")]
    assert lines == [
        "timing: trajectory.t starts at 0.005 s, not 0",
        "timing: trajectory.t is not sampled every dt = 0.01 s",
    ]


def test_a_trajectory_of_two_samples_is_held_to_its_dt():
    data = paper_program_of(pick=False)
    assert data["instructions"] == [] and len(data["trajectory"]["t"]) == 1
    data["trajectory"]["t"].append(0.02)
    data["trajectory"]["q"].append(list(data["trajectory"]["q"][0]))
    assert "timing: trajectory.t is not sampled every dt = 0.01 s" in verify_program(data)


def test_a_trajectory_that_stops_short_of_the_instructions_end_is_named_by_its_last_time():
    data = paper_program_of()
    del data["trajectory"]["t"][-5:], data["trajectory"]["q"][-5:]
    assert data["trajectory"]["t"][-1] == 19.64
    lines = verify_program(data)
    assert "timing: trajectory ends at t=19.640 s, but the instructions end at t=19.683 s" in lines, lines


def test_a_trajectory_may_run_on_one_sample_past_the_instructions_end():
    """The last Release shortened to end at t=19.68 s, one dt before the last sample (19.69 s)."""
    data = paper_program_of()
    last = data["instructions"][-1]
    assert last["type"] == "Release" and data["trajectory"]["t"][-2:] == [19.68, 19.69]
    last["duration"] = 19.68 - last["t"]
    data["summary"]["cycle_time_s"] = last["t"] + last["duration"]
    assert verify_program(data) == []


# ---------------------------------------------------------------------------- events and their instructions
def test_a_release_without_its_event_after_a_failed_grip_leaves_the_instructions_after_it_checked():
    """c1's grip failed (its Release opens the cup empty, no event) and c7's grip event is gone too."""
    data = paper_program_of()
    fail_grip(data, "c1")
    data["events"] = [e for e in data["events"] if not (e["type"] == "grip" and e["cube"] == "c7")]
    k = next(k for k, x in enumerate(data["instructions"]) if x["type"] == "Grip" and x["cube"] == "c7")
    lines = verify_program(data)
    assert f"events: instructions[{k}] (Grip of c7 at t=17.600 s) has no matching event" in lines, lines


def test_a_release_is_excused_its_event_only_when_the_cubes_last_grip_up_to_its_own_time_failed():
    """c1's grip failed at 1.8 s, and a grip (sealed) of c1 is listed at its Release's very time: the Release
    then drops a cube, so it needs its release event."""
    data = paper_program_of()
    fail_grip(data, "c1")
    k, release = next(
        (k, x) for k, x in enumerate(data["instructions"]) if x["type"] == "Release" and x["cube"] == "c1"
    )
    data["events"].insert(1, {"type": "grip", "t": release["t"], "cube": "c1"})
    lines = verify_program(data)
    assert f"events: instructions[{k}] (Release of c1 at t={release['t']:.3f} s) has no matching event" in lines


def test_a_track_of_another_cube_than_the_failed_grips_is_held_to_its_cube_as_a_grip_is():
    """Under a camera that errs c1's grip failed; the Track that follows it renamed a Track of c2: it does not
    follow a failed grip of c2, so it must meet c2 (far upstream) as a grip does."""
    data = paper_program_of()
    with_camera_noise(data)
    fail_grip(data, "c1")
    track = data["instructions"][4]
    assert (track["type"], track["cube"]) == ("Track", "c1")
    track["cube"] = "c2"
    lines = verify_program(data)
    assert any(
        x.startswith("track: instructions[4] (Track) of c2: at t=") and "along the belt" in x for x in lines
    )


ORDER = "comes before the event listed ahead of it"


@pytest.mark.parametrize("earlier, out_of_order", [(0.0, False), (2e-6, True)])
def test_events_at_the_same_time_are_in_order_and_one_2_us_earlier_is_not(earlier, out_of_order):
    """c1's release event moved to its grip's time (1.8 s), or 2 us before it."""
    data = paper_program_of()
    assert data["events"][0] == {"type": "grip", "t": 1.8, "cube": "c1"} and data["events"][1]["type"] == "release"
    data["events"][1]["t"] = 1.8 - earlier
    lines = [x for x in verify_program(data) if ORDER in x]
    assert lines == ([f"events: events[1] (release: c1 at t=1.800 s) {ORDER}"] if out_of_order else []), lines


@pytest.mark.parametrize("past, late", [(0.0, False), (2e-6, True)])
def test_an_event_may_lie_one_dt_past_the_last_sample_and_no_further(past, late):
    """c7's release event (the last) moved to 19.70 s, one dt past the last sample (19.69 s), or 2 us more."""
    data = paper_program_of()
    assert data["trajectory"]["t"][-1] == 19.69 and data["events"][-1]["type"] == "release"
    data["events"][-1]["t"] = 19.69 + 0.01 + past
    lines = [x for x in verify_program(data) if "after the end of the trajectory" in x]
    assert len(lines) == late, lines


def test_a_grip_past_the_trajectorys_end_lends_no_offset_to_the_release_after_it():
    """Under a camera that errs, c1's grip event moved past the end (20 s), still listed before its release
    (3.809 s, in time, over the plastic bin): the grip is refused, and the release is judged where the tool is,
    for a cube hanging centred (no grip sample to measure an offset at)."""
    data = paper_program_of()
    with_camera_noise(data)
    data["events"][0]["t"] = 20.0
    lines = verify_program(data)
    assert "grip: c1 at t=20.000 s: after the end of the trajectory (t=19.690 s)" in lines, lines
    assert not any(x.startswith("release: c1 ") for x in lines), lines


# ------------------------------------------------------------------------------------ clearance, summary
def test_a_dip_of_19_94_mm_into_a_cube_on_the_belt_is_named_as_19_9_mm():
    """r1 of the two-scara cell: c1's grip failed (the cube stays on the belt) and scara4's quill (a prismatic
    joint: the tool moves by exactly its change) 19.94 mm lower while it tracks c1."""
    data = cell_programs()["r1"]
    fail_grip(data, "c1")
    quill_dip_during_the_track(data, "c1", 0.01994)
    dips = [x for x in verify_program(data, in_cell=True) if x.startswith("clearance: ")]
    assert (
        len(dips) == 1 and "(instructions[4] Track) the tool is 19.9 mm below the top face of cube c1" in dips[0]
    )


def test_a_summary_may_leave_out_a_material_it_sorted_none_of(gantry):
    assert gantry["summary"]["per_material"] == {"plastic": 0, "wood": 1, "metal": 3}
    del gantry["summary"]["per_material"]["plastic"]
    assert verify_program(gantry) == []


def test_a_summary_claiming_a_missort_the_replay_does_not_make_is_named_with_its_list(gantry):
    gantry["summary"]["missorted"] = [{"cube": "c1", "bin": "wood"}]
    assert "summary: missorted is [{'cube': 'c1', 'bin': 'wood'}], but the replay missorts []" in verify_program(
        gantry
    )
