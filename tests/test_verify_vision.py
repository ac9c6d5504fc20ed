"""The verifier's side of a camera that errs: failed grips, grips held to the cup's tolerance, missorts.

The programs here are real ones (the paper's arm4 cell picked in arrival order, and the two-scara cell of
tests/test_verify_cell.py) edited by hand into what a line with an erring camera writes: a grip turned into
a `grip_failed` with its release dropped, the embedded scene's TRUE cube moved a few mm off the tool (the
trajectory went to the seen pose) or relabelled (the cube was seen as the bin's material), and the summary
rewritten from hand-computed numbers. Each check is shown to bite: the honest edit passes and a tampered
one is refused with the line the check gives.
"""

import copy
import json
import math
import shutil

import pytest

from app.paths import ROBOTS_DIR
from app.verify import EXIT_INVALID, EXIT_VALID, verify_file, verify_program
from app.verify.cell import check_cell_programs
from tests.support.schemas import validator_for
from tests.test_verify import paper_program_of
from tests.test_verify_cell import ORDERS, cell_programs, cell_scene, manifest_of, write_run

SIGMA = 0.002  # m: the camera's position noise in the edited scenes (any value > 0 switches the check)
# The paper's cubes are 25 mm; arm4's cup, from its robot.json (read here as raw JSON): the tolerance per
# axis is (25 - cup) / 2 mm, 7.5 mm for a 10 mm cup.
ARM4_CUP = json.loads((ROBOTS_DIR / "arm4" / "robot.json").read_text())["cup_diameter_m"]
PAPER_CUBE = 0.025
ARM4_TOL = (PAPER_CUBE - ARM4_CUP) / 2


@pytest.fixture(scope="module")
def paper():
    data = paper_program_of()
    assert verify_program(data) == []
    assert data["summary"]["picked"] == ["c1", "c2", "c3", "c4", "c7"] and data["summary"]["total_value"] == 8
    assert [c["size"] for c in data["scene"]["cubes"]] == [PAPER_CUBE] * 9
    return data


def _cube(data, cid):
    return next(c for c in data["scene"]["cubes"] if c["id"] == cid)


def _event(data, kind, cid):
    return next(e for e in data["events"] if e["type"] == kind and e["cube"] == cid)


def _value(data, material):
    return data["scene"]["materials"][material]["value"]


def fail_grip(data, cid):
    """Turn the grip of `cid` into a grip_failed, drop its release, and take it out of the summary's counts."""
    grip = _event(data, "grip", cid)
    grip["type"], grip["bin"] = "grip_failed", None
    data["events"].remove(_event(data, "release", cid))
    material, s = _cube(data, cid)["material"], data["summary"]
    s["picked"].remove(cid)
    s["total_value"] -= _value(data, material)
    s["per_material"][material] -= 1
    s.setdefault("failed_grips", []).append(cid)


def with_camera_noise(data, sigma=SIGMA):
    """The program's scene as a line with an erring camera writes it: sortcell.scene/2 with camera.detection."""
    data["scene"]["format"] = "sortcell.scene/2"
    data["scene"]["camera"] = {"at_m": 0.0, "detection": {"position_sigma_m": sigma}}


def move_true_cube(data, cid, along=0.0, across=0.0, up=0.0):
    """Move the TRUE cube `cid` (the paper's belt runs along +x, +y is across it): the tool went to a seen one."""
    xyz = _cube(data, cid)["xyz"]
    xyz[0] += along
    xyz[1] += across
    xyz[2] += up


def _uncount(data, cid):
    """The summary of a program whose grip of `cid` did not count (not picked, not sorted)."""
    material, s = _cube(data, cid)["material"], data["summary"]
    s["picked"].remove(cid)
    s["total_value"] -= _value(data, material)
    s["per_material"][material] -= 1


# ------------------------------------------------------------------------------------------ failed grips
def test_a_failed_grip_with_no_release_and_the_summary_counting_it_as_failed_verifies(paper):
    for cid in paper["summary"]["picked"]:
        data = copy.deepcopy(paper)
        fail_grip(data, cid)
        assert verify_program(data) == [], cid
    data = copy.deepcopy(paper)
    fail_grip(data, "c1")
    assert data["summary"]["total_value"] == 8 - 1 and data["summary"]["failed_grips"] == ["c1"]
    release = next(x for x in data["instructions"] if x["type"] == "Release" and x["cube"] == "c1")
    assert release["bin"] == "plastic"  # the pick's Release is still there: the cup opens empty at the bin


def test_a_release_after_a_failed_grip_is_a_release_of_nothing(paper):
    data = copy.deepcopy(paper)
    fail_grip(data, "c1")
    data["events"].insert(1, {"type": "release", "t": _release_time(paper, "c1"), "cube": "c1", "bin": "plastic"})
    lines = verify_program(data)
    assert f"release: c1 at t={_release_time(paper, 'c1'):.3f} s: released while carrying nothing" in lines, lines


def _release_time(data, cid):
    return _event(data, "release", cid)["t"]


def test_only_the_release_of_a_failed_grip_may_go_without_an_event(paper):
    data = copy.deepcopy(paper)
    data["events"].remove(_event(data, "release", "c7"))  # c7's grip sealed: its Release must drop it
    k = next(k for k, x in enumerate(data["instructions"]) if x["type"] == "Release" and x["cube"] == "c7")
    t = data["instructions"][k]["t"]
    lines = verify_program(data)
    assert f"events: instructions[{k}] (Release of c7 at t={t:.3f} s) has no matching event" in lines, lines
    assert "grip: c7 is gripped but never released" in lines


def test_a_grip_failed_event_pairs_with_a_grip_instruction_at_its_time(paper):
    data = copy.deepcopy(paper)
    fail_grip(data, "c1")
    _event(data, "grip_failed", "c1")["t"] += 2e-6  # past the 1 us events and instructions agree to
    lines = verify_program(data)
    assert "events: grip_failed of c1 at t=1.800 s has no Grip instruction for it at that time" in lines, lines
    k = next(k for k, x in enumerate(data["instructions"]) if x["type"] == "Grip" and x["cube"] == "c1")
    assert f"events: instructions[{k}] (Grip of c1 at t=1.800 s) has no matching event" in lines


def test_a_failed_grip_must_come_down_onto_the_cubes_top_face_pointing_down(paper):
    for up, fails in ((0.0015, False), (0.003, True)):  # the TRUE cube lower than the tool: within 2 mm, past it
        data = copy.deepcopy(paper)
        fail_grip(data, "c1")
        move_true_cube(data, "c1", up=-up)
        lines = verify_program(data)
        line = f"grip_failed: c1 at t=1.800 s: the tool is {up * 1e3:.1f} mm above the cube's top face (max 2 mm)"
        assert (line in lines) is fails and (lines == []) is not fails, lines
    data = copy.deepcopy(paper)
    fail_grip(data, "c1")
    n = round(_event(data, "grip_failed", "c1")["t"] / data["trajectory"]["dt"])
    data["trajectory"]["q"][n][data["robot"]["joint_names"].index("wrist_pitch")] += math.radians(1.2)
    lines = verify_program(data)
    assert "grip_failed: c1 at t=1.800 s: the tool's z axis is 1.20 deg from straight down (max 1 deg)" in lines


def test_a_failed_grip_needs_no_horizontal_aim_the_tool_went_to_the_seen_cube(paper):
    data = copy.deepcopy(paper)
    with_camera_noise(data)
    fail_grip(data, "c1")
    move_true_cube(data, "c1", along=ARM4_TOL + 0.0015)  # outside the cup's tolerance: why it failed
    assert verify_program(data) == []


def test_a_failed_grip_needs_its_cube_still_on_the_belt(paper):
    data = copy.deepcopy(paper)
    fail_grip(data, "c7")
    g, belt = _event(data, "grip_failed", "c7"), data["scene"]["conveyor"]
    belt["length"] = _cube(data, "c7")["xyz"][0] - belt["start_xyz"][0] + belt["speed"] * (g["t"] - 0.1)
    lines = verify_program(data)
    assert any(x.startswith("grip_failed: c7 at t=17.600 s: the cube left the belt at t=17.500 s") for x in lines)

    data = copy.deepcopy(paper)  # this program's own grip took it off the belt before
    fail_grip(data, "c2")
    grip_c1 = _event(data, "grip", "c1")
    for x in (_event(data, "grip_failed", "c2"), *(x for x in data["instructions"] if x.get("cube") == "c2")):
        x["cube"] = "c1"
    data["summary"]["failed_grips"] = ["c1"]
    lines = verify_program(data)
    expected = (
        f"grip_failed: c1 at t=5.800 s: c1 is no longer on the belt: this program gripped it at "
        f"t={grip_c1['t']:.3f} s"
    )
    assert expected in lines, lines


def test_a_failed_grip_needs_the_cube_inside_the_tracking_window_and_a_free_cup(paper):
    data = copy.deepcopy(paper)
    fail_grip(data, "c2")
    along = _cube(data, "c2")["xyz"][0] - data["scene"]["conveyor"]["start_xyz"][0] + 0.03 * 5.8  # at its grip
    for enter, inside in ((along - 0.001, True), (along + 0.001, False)):
        data["scene"]["robot"]["track"] = {"enter_m": enter, "exit_m": 0.95}
        lines = verify_program(data)
        window = [x for x in lines if x.startswith("grip_failed: c2 ") and "tracking window" in x]
        assert (window == []) is inside, lines
        if not inside:
            assert window[0].startswith(f"grip_failed: c2 at t=5.800 s: the cube is {along:.3f} m along the belt")
    data = copy.deepcopy(paper)
    fail_grip(data, "c2")
    data["events"].remove(_event(data, "release", "c1"))
    lines = verify_program(data)
    assert "grip_failed: c2 at t=5.800 s: gripped while still carrying c1" in lines, lines


def test_the_summary_counts_a_failed_grip_as_failed_not_as_picked(paper):
    data = copy.deepcopy(paper)
    fail_grip(data, "c1")
    honest = copy.deepcopy(data)
    data["summary"]["failed_grips"] = []
    assert verify_program(data) == ["summary: failed_grips is [], but the replay's failed grips are ['c1']"]
    del data["summary"]["failed_grips"]
    assert verify_program(data) == ["summary: failed_grips is absent, but the replay's failed grips are ['c1']"]
    data = copy.deepcopy(honest)
    data["summary"]["picked"].insert(0, "c1")
    data["summary"]["total_value"] += 1
    lines = verify_program(data)
    assert "summary: total_value is 8, but the cubes really sorted are worth 7" in lines
    assert any(x.startswith("summary: picked is ['c1', 'c2', ") for x in lines), lines
    data = copy.deepcopy(paper)
    data["summary"]["failed_grips"] = ["c1"]  # a grip that sealed, claimed to have failed
    assert verify_program(data) == ["summary: failed_grips is ['c1'], but the replay's failed grips are []"]


def quill_dip_during_the_track(data, cid, depth):
    """Lower scara4's quill by `depth` m at the Track's samples after its grip sample (the grip itself stays)."""
    j = data["robot"]["joint_names"].index("quill_z")
    grip = next(x for x in data["instructions"] if x["type"] == "Grip" and x["cube"] == cid)
    wait = next(x for x in data["instructions"] if x["type"] == "Wait" and x["cube"] == cid)
    down = math.copysign(1.0, grip["q"][j] - wait["q"][j])  # the approach comes down onto the cube
    track = next(x for x in data["instructions"] if x["type"] == "Track" and x["cube"] == cid)
    dt = data["trajectory"]["dt"]
    for n in range(round(track["t"] / dt) + 1, round((track["t"] + track["duration"]) / dt)):
        data["trajectory"]["q"][n][j] += down * depth


def test_a_failed_grip_leaves_its_cube_on_the_belt_for_the_clearance_check():
    # The same 1 mm dip of the tool while tracking: once the cup sealed the cube hangs from the tool (exempt);
    # after a failed grip the cube is still on the belt and the tool is inside it.
    for failed in (False, True):
        data = cell_programs()["r1"]
        if failed:
            fail_grip(data, "c1")
        quill_dip_during_the_track(data, "c1", 0.001)
        lines = verify_program(data, in_cell=True)
        dips = [x for x in lines if x.startswith("clearance: ") and "cube c1" in x]
        assert (dips != []) is failed, lines
        if failed:
            assert "(instructions[4] Track) the tool is 1.0 mm below the top face of cube c1" in dips[0]


def test_a_failed_grip_track_follows_the_seen_cube_along_the_belt(paper):
    data = copy.deepcopy(paper)
    with_camera_noise(data)
    fail_grip(data, "c1")
    move_true_cube(data, "c1", along=0.009)
    track = next(x for x in data["instructions"] if x["type"] == "Track" and x["cube"] == "c1")
    dt, j = data["trajectory"]["dt"], data["robot"]["joint_names"].index("base_yaw")
    for n in range(round(track["t"] / dt) + 1, round((track["t"] + track["duration"]) / dt)):
        data["trajectory"]["q"][n][j] += 0.01  # ~3 mm sideways at the tool, 0.3 m from the base axis
    lines = verify_program(data)
    assert any(
        x.startswith("track: instructions[4] (Track) of c1: at t=") and "the tool drifts" in x for x in lines
    )


# ------------------------------------------------------------------------------------ the cup's tolerance
@pytest.mark.parametrize(
    "along, across, valid",
    [
        (ARM4_TOL - 0.0005, 0.0, True),
        (ARM4_TOL + 0.0005, 0.0, False),
        (0.0, -(ARM4_TOL - 0.0005), True),
        (0.0, -(ARM4_TOL + 0.0005), False),
        (ARM4_TOL - 0.0005, ARM4_TOL - 0.0005, True),  # 9.9 mm off the centre: per axis, not a radius
    ],
    ids=["along-inside", "along-past", "across-inside", "across-past", "both-inside"],
)
def test_a_counted_grip_under_camera_noise_is_held_per_axis_to_the_cups_tolerance(paper, along, across, valid):
    data = copy.deepcopy(paper)
    with_camera_noise(data)
    move_true_cube(data, "c1", along=along, across=across)
    lines = verify_program(data)
    if valid:
        assert lines == []
        return
    axis, off = ("along", along) if along else ("across", across)
    words = (
        f"the tool is {abs(off) * 1e3:.1f} mm {axis} the belt from the centre of the cube's top face "
        f"(max {ARM4_TOL * 1e3:.1f} mm: a {ARM4_CUP * 1e3:g} mm cup wholly on the 25 mm face)"
    )
    assert f"grip: c1 at t=1.800 s: {words}" in lines, lines
    assert any(x.startswith("track: instructions[4] (Track) of c1: at t=") and words in x for x in lines)
    assert "summary: total_value is 8, but the cubes really sorted are worth 7" in lines  # the grip does not count


def test_the_same_grip_off_by_7_mm_without_camera_noise_is_held_to_2_mm(paper):
    data = copy.deepcopy(paper)
    move_true_cube(data, "c1", along=0.007)
    lines = verify_program(data)
    assert "grip: c1 at t=1.800 s: the tool is 7.0 mm from the centre of the cube's top face (max 2 mm)" in lines
    with_camera_noise(data)
    assert verify_program(data) == []
    with_camera_noise(data, sigma=0.0)  # a detection that does not err is a perfect camera
    assert verify_program(data) != []


def test_a_counted_grip_under_camera_noise_is_held_vertically_to_2_mm(paper):
    for down, valid in ((0.0015, True), (0.003, False)):
        data = copy.deepcopy(paper)
        with_camera_noise(data)
        move_true_cube(data, "c1", up=-down)
        lines = verify_program(data)
        line = f"grip: c1 at t=1.800 s: the tool is {down * 1e3:.1f} mm above the cube's top face (max 2 mm)"
        assert (lines == []) is valid and (line in lines) is not valid, lines


def test_a_grip_off_the_cup_is_refused_even_when_the_summary_does_not_count_it(paper):
    data = copy.deepcopy(paper)
    with_camera_noise(data)
    move_true_cube(data, "c1", along=ARM4_TOL + 0.0005)
    _uncount(data, "c1")  # the summary is right that the grip cannot count ...
    lines = verify_program(data)
    assert [x.split(":")[0] for x in lines] == ["track", "grip"], lines  # ... but it is a grip_failed, not a grip
    fail_grip_event_only(data, "c1")
    assert verify_program(data) == []


def fail_grip_event_only(data, cid):
    """fail_grip for a program whose summary already leaves `cid` out of its counts."""
    grip = _event(data, "grip", cid)
    grip["type"], grip["bin"] = "grip_failed", None
    data["events"].remove(_event(data, "release", cid))
    data["summary"].setdefault("failed_grips", []).append(cid)


def test_a_cube_gripped_off_centre_hangs_off_the_tool_over_its_bin(paper):
    # The plastic bin moved so that c1's release has the tool 3 mm inside the square a centred cube may drop
    # from (half the bin less half the cube): a cube gripped 7 mm off-centre hangs 7 mm off it, 4 mm past.
    for along, inside in ((0.0, True), (0.007, False)):
        data = copy.deepcopy(paper)
        with_camera_noise(data)
        move_true_cube(data, "c1", along=along)
        release = next(x for x in data["instructions"] if x["type"] == "Release" and x["cube"] == "c1")
        plastic = next(b for b in data["scene"]["bins"] if b["material"] == "plastic")
        plastic["center_xyz"][0] = release["xyz"][0] - (plastic["size_xyz"][0] / 2 - PAPER_CUBE / 2) + 0.003
        lines = verify_program(data)
        t = _release_time(data, "c1")
        assert (lines == []) is inside, lines
        assert any(x.startswith(f"release: c1 at t={t:.3f} s: the tool at (") for x in lines) is not inside


def test_the_cup_is_the_robot_models_and_a_program_cannot_bring_its_own(paper):
    data = copy.deepcopy(paper)
    assert data["robot"]["cup_diameter_m"] == ARM4_CUP  # compile writes the model's
    with_camera_noise(data)
    data["robot"]["cup_diameter_m"] = 0.005  # would allow (25 - 5) / 2 = 10 mm
    move_true_cube(data, "c1", along=0.009)
    lines = verify_program(data)
    assert f"robot: cup_diameter_m 0.005 m is not the arm4 model's ({ARM4_CUP:g} m)" in lines
    assert any(x.startswith("grip: c1 at t=1.800 s: the tool is 9.0 mm along the belt") for x in lines), lines


@pytest.fixture
def arm4_without_a_cup(tmp_path, monkeypatch):
    """A robots/ folder whose arm4 has no cup_diameter_m, read by the verifier instead of the repository's."""
    robots = tmp_path / "robots"
    shutil.copytree(ROBOTS_DIR / "arm4", robots / "arm4")
    spec = json.loads((robots / "arm4" / "robot.json").read_text())
    del spec["cup_diameter_m"]
    (robots / "arm4" / "robot.json").write_text(json.dumps(spec))
    monkeypatch.setattr("app.verify.program.ROBOTS_DIR", robots, raising=False)
    return robots


def test_without_the_cup_from_the_model_the_programs_own_counts_and_without_either_one_line(
    paper, arm4_without_a_cup
):
    data = copy.deepcopy(paper)
    data["robot"]["urdf"] = str(arm4_without_a_cup / "arm4" / "robot.urdf")
    with_camera_noise(data)
    move_true_cube(data, "c1", along=0.009)
    data["robot"]["cup_diameter_m"] = 0.005  # no model's to hold it to: (25 - 5) / 2 = 10 mm
    assert verify_program(data) == []
    del data["robot"]["cup_diameter_m"]
    lines = verify_program(data)
    assert lines[0] == (
        "robot: cup_diameter_m: the camera errs (scene camera.detection.position_sigma_m 0.002 m), so grips are "
        "held to the cup's tolerance, but neither the program's robot nor the arm4 model's robot.json gives the "
        "cup's diameter"
    )
    assert "grip: c1 at t=1.800 s: the tool is 9.0 mm from the centre of the cube's top face (max 2 mm)" in lines


# ------------------------------------------------------------------------------------------------ missorts
def missort(data, cid, true_material):
    """Relabel the TRUE cube `cid` (it was seen as the material of the bin it goes to) and recount honestly."""
    cube, s = _cube(data, cid), data["summary"]
    bin_material = _event(data, "release", cid)["bin"]
    assert cube["material"] == bin_material != true_material
    cube["material"] = true_material
    s["total_value"] -= _value(data, bin_material)
    s["per_material"][bin_material] -= 1
    s.setdefault("missorted", []).append({"cube": cid, "bin": bin_material})


def test_a_missort_verifies_with_the_summary_counting_it_at_its_penalty(paper):
    data = copy.deepcopy(paper)
    missort(data, "c1", "wood")  # a wood cube (2 points) in the plastic bin
    assert verify_program(data) == []  # an older summary: no penalty nor net_value
    s = data["summary"]
    s["penalty"], s["net_value"] = 2.0, 8 - 1 - 2.0  # default penalty: the cube's own (true) value
    assert verify_program(data) == []
    assert s["picked"] == ["c1", "c2", "c3", "c4", "c7"]  # a missorted cube is picked


def test_a_missorts_penalty_is_the_scenes_for_the_cubes_true_material(paper):
    for given, penalty in ((0.5, 0.5), ({"wood": 3.0}, 3.0), ({"plastic": 9.0}, 2.0)):  # wood left out: its value
        data = copy.deepcopy(paper)
        with_camera_noise(data, sigma=0.0)
        data["scene"]["sorting"] = {"missort_penalty": given}
        missort(data, "c1", "wood")
        data["summary"] |= {"penalty": penalty, "net_value": 7 - penalty}
        assert verify_program(data) == [], given
    data["summary"] |= {"penalty": 9.0, "net_value": -2.0}  # the bin's material's penalty, not the cube's
    assert verify_program(data) == [
        "summary: penalty is 9, but the missorted cubes' penalties add up to 2",
        "summary: net_value is -2, but the replay's value less its penalties is 5",
    ]


def test_a_summary_that_counts_a_missort_as_sorted_is_refused(paper):
    data = copy.deepcopy(paper)
    missort(data, "c1", "wood")
    data["summary"] |= {"penalty": 2.0, "net_value": 5.0}
    honest = copy.deepcopy(data)
    data["summary"]["total_value"] = 8.0
    data["summary"]["per_material"]["plastic"] = 2
    data["summary"]["net_value"] = 6.0
    assert verify_program(data) == [
        "summary: total_value is 8, but the cubes really sorted are worth 7",
        "summary: per_material is {'plastic': 2, 'wood': 3, 'metal': 0}, but the replay sorted "
        "{'plastic': 1, 'wood': 3, 'metal': 0}",
        "summary: net_value is 6, but the replay's value less its penalties is 5",
    ]
    data = copy.deepcopy(honest)
    del data["summary"]["missorted"]
    assert verify_program(data) == [
        "summary: missorted is absent, but the replay missorts [{'cube': 'c1', 'bin': 'plastic'}]"
    ]
    data = copy.deepcopy(honest)
    data["summary"]["missorted"] = [{"cube": "c1", "bin": "wood"}]
    assert len(verify_program(data)) == 1
    data = copy.deepcopy(honest)
    data["summary"]["picked"].remove("c1")
    assert [x.split(" is ")[0] for x in verify_program(data)] == ["summary: picked"]


def test_a_release_must_be_over_the_bin_it_names_even_when_that_is_the_cubes_own(paper):
    data = copy.deepcopy(paper)
    missort(data, "c1", "wood")
    release = _event(data, "release", "c1")
    ins = next(x for x in data["instructions"] if x["type"] == "Release" and x["cube"] == "c1")
    release["bin"] = ins["bin"] = "wood"  # says c1 went into its own bin; the tool is over the plastic one
    lines = verify_program(data)
    assert f"release: c1 at t={release['t']:.3f} s: the tool is over the plastic bin, not the wood bin" in lines
    data = copy.deepcopy(paper)  # the other way round: says wood, drops into c1's own plastic bin
    release = _event(data, "release", "c1")
    ins = next(x for x in data["instructions"] if x["type"] == "Release" and x["cube"] == "c1")
    release["bin"] = ins["bin"] = "wood"
    lines = verify_program(data)
    assert (
        f"release: c1 at t={release['t']:.3f} s: names bin 'wood', but the tool is over the plastic bin, c1's own"
        in lines
    )


def test_a_scene_whose_camera_noise_or_penalties_differ_from_the_real_one_is_refused(paper):
    data = copy.deepcopy(paper)
    with_camera_noise(data)
    data["scene"]["sorting"] = {"missort_penalty": 2.0}
    real = copy.deepcopy(data["scene"])
    assert verify_program(data, reference=real, reference_source="real.json") == []
    real["camera"]["detection"] = {}  # a perfect camera: the program's noise would loosen its grip check
    lines = verify_program(data, reference=real, reference_source="real.json")
    assert lines == ["scene: camera.detection.position_sigma_m: 0.002 in the program, 0 in real.json"]
    real = copy.deepcopy(data["scene"])
    del real["sorting"]  # every missort costs its cube's value: plastic 1, wood 2, metal 3
    lines = verify_program(data, reference=real, reference_source="real.json")
    assert lines == ["scene: sorting.missort_penalty.plastic: 2 in the program, 1 in real.json"]
    real = copy.deepcopy(data["scene"])
    real["grip"] = {"success": 0.9}
    lines = verify_program(data, reference=real, reference_source="real.json")
    assert lines == ["scene: grip.success: none in the program, 0.9 in real.json"]


# ---------------------------------------------------------------------------------------------- the cell
def test_a_failed_grip_in_a_cell_is_not_taken_elsewhere_and_a_later_robot_may_take_the_cube(tmp_path):
    programs = cell_programs({"r1": ORDERS["r1"], "r2": ["c1", *ORDERS["r2"]]})  # r2 takes c1 downstream too
    assert verify_file(write_run(tmp_path, programs))[0] == EXIT_INVALID  # both grips sealed: gripped twice
    fail_grip(programs["r1"], "c1")
    r2_taken = programs["r2"]["summary"]["taken_elsewhere"]
    assert r2_taken[0]["cube"] == "c1"
    stale = r2_taken.pop(0)  # r1's failed grip takes nothing
    assert verify_file(write_run(tmp_path, programs)) == (EXIT_VALID, [])
    r2_taken.insert(0, stale)
    code, lines = verify_file(write_run(tmp_path, programs))
    assert (
        code == EXIT_INVALID and "cell: r2: summary.taken_elsewhere says r1 grips c1, but r1 never does" in lines
    )


def test_a_failed_grip_after_another_robot_took_the_cube_is_refused_in_its_cell():
    data = cell_programs()["r1"]
    fail_grip(data, "c1")
    approach = next(x for x in data["instructions"] if x["type"] == "MoveL" and x["cube"] == "c1")
    t_fail = _event(data, "grip_failed", "c1")["t"]
    t_took = approach["t"] + 0.05  # after r1's approach started, before its grip: only the grip is late
    data["summary"]["taken_elsewhere"].append({"cube": "c1", "robot": "r2", "t_grip": t_took})
    lines = verify_program(data, in_cell=True)
    assert lines == [
        f"taken: summary.taken_elsewhere[3] (c1 by r2 at t={t_took:.3f} s): this program tries to grip c1 at "
        f"t={t_fail:.3f} s, after r2 gripped it"
    ]


def test_a_manifest_counts_a_robots_value_in_right_bins_and_its_missorts_and_net_value(tmp_path):
    programs = cell_programs()
    scene = cell_scene()
    c1 = next(c for c in scene["cubes"] if c["id"] == "c1")
    assert c1["material"] == "plastic"
    c1["material"] = "metal"  # r1 drops the metal c1 (3 points) into its plastic bin
    for p in programs.values():
        _cube(p, "c1")["material"] = "metal"
    s = programs["r1"]["summary"]
    s["total_value"] -= 1
    s["per_material"]["plastic"] -= 1
    s |= {"missorted": [{"cube": "c1", "bin": "plastic"}], "penalty": 3.0, "net_value": 6 - 1 - 3.0}
    manifest = manifest_of(programs) | {"scene": scene}
    assert [r["value"] for r in manifest["robots"]] == [5, 6]
    for r, missorted, net in zip(manifest["robots"], (1, 0), (2.0, 6.0), strict=True):
        r |= {"missorted": missorted, "net_value": net}
    manifest["totals"] |= {"missorted": 1, "net_value": 8.0}
    assert list(validator_for("cell").iter_errors(manifest)) == []
    assert verify_file(write_run(tmp_path, programs, manifest)) == (EXIT_VALID, [])
    for tamper, expected in (
        (lambda m: m["robots"][0].update(value=6), "cell: robots[0] (r1).value is 6, but its program's is 5"),
        (
            lambda m: m["robots"][0].update(missorted=0),
            "cell: robots[0] (r1).missorted is 0, but its program missorts 1",
        ),
        (
            lambda m: m["robots"][0].update(net_value=5.0),
            "cell: robots[0] (r1).net_value is 5, but its program's is 2",
        ),
        (
            lambda m: m["totals"].update(missorted=0),
            "cell: totals.missorted is 0, but the robots' programs missort 1",
        ),
        (
            lambda m: m["totals"].update(net_value=11.0),
            "cell: totals.net_value is 11, but the robots' net values add up to 8",
        ),
    ):
        bad = copy.deepcopy(manifest)
        tamper(bad)
        code, lines = verify_file(write_run(tmp_path, programs, bad))
        assert code == EXIT_INVALID and expected in lines, lines


def _facing_cell(sigma, shift):
    """test_verify_cell's two facing arms (both at zero, 15 mm apart), r1 carrying a 120 mm cube gripped at t=0
    whose TRUE centre is `shift` m from the tool along +x (towards r2), under camera noise `sigma`."""
    gap = 2 * (0.225 + 0.175 + 0.030) + 0.015
    programs, scene = cell_programs(), cell_scene()
    for node in (scene["robots"][1], programs["r2"]["scene"]["robot"], programs["r2"]["robot"]):
        node["base_xyz"], node["base_yaw"] = [gap, 0.0, 0.0], math.pi
    # r1's tool at zero is 400 mm out along x, 175 mm up: the cube hangs below it (its top face at the tool)
    big = {"id": "big", "material": "metal", "xyz": [0.4 + shift, 0.0, 0.175 - 0.06], "size": 0.12}
    for node in (scene, programs["r1"]["scene"], programs["r2"]["scene"]):
        node["cubes"].append(dict(big))
        if sigma:
            node["camera"] = {"at_m": 0.0, "detection": {"position_sigma_m": sigma}}
    for p in programs.values():
        p["trajectory"]["q"] = [[0.0, 0.0, 0.0, 0.0]] * 3
        p["events"] = []
    programs["r1"]["events"] = [
        {"type": "grip", "t": 0.0, "cube": "big"},
        {"type": "release", "t": 0.02, "cube": "big", "bin": "metal"},
    ]
    programs["r1"]["summary"]["taken_elsewhere"] = []
    programs["r2"]["summary"]["taken_elsewhere"] = [{"cube": "big", "robot": "r1", "t_grip": 0.0}]
    return check_cell_programs(scene, programs)


def test_a_carried_cube_rides_where_the_true_cube_was_gripped_under_camera_noise():
    # centred on the tool, the cube's side at x 0.46 m comes 3 mm from r2's cup (test_verify_cell); under camera
    # noise it hangs where the true cube was: 2 mm nearer, or 5 mm further
    for shift, mm in ((0.002, 1.0), (-0.005, 8.0), (0.0, 3.0)):
        (near,) = _facing_cell(SIGMA, shift)
        assert near.startswith(f"collision: r1 and r2 come {mm:.1f} mm apart at t=0.00 s (carried cube big"), near
    (near,) = _facing_cell(0.0, 0.002)  # a perfect camera: the cube hangs centred on the tool, as before
    assert near.startswith("collision: r1 and r2 come 3.0 mm apart at t=0.00 s")


# ------------------------------------------------------------------------------------------ the schemas
def test_the_program_schema_takes_grip_failed_events_and_the_new_summary_fields(paper):
    validator = validator_for("program")
    data = copy.deepcopy(paper)
    fail_grip(data, "c1")
    missort(data, "c2", "metal")
    data["summary"] |= {"penalty": 3.0, "net_value": 3.0}
    assert list(validator.iter_errors(data)) == []
    del _event(data, "grip_failed", "c1")["bin"]  # bin null or left out
    assert list(validator.iter_errors(data)) == []
    for event in (
        {"type": "grip_failed", "t": 1.0, "cube": "c1", "bin": "plastic"},
        {"type": "release", "t": 1.0, "cube": "c1", "bin": None},
        {"type": "release", "t": 1.0, "cube": "c1"},
        {"type": "grip", "t": 1.0, "cube": "c1", "bin": None},
        {"type": "grip_missed", "t": 1.0, "cube": "c1"},
    ):
        bad = copy.deepcopy(data)
        bad["events"].append(event)
        assert list(validator.iter_errors(bad)), event
    for field, value in (("missorted", [{"cube": "c2"}]), ("failed_grips", [3]), ("penalty", -1.0)):
        bad = copy.deepcopy(data)
        bad["summary"][field] = value
        assert list(validator.iter_errors(bad)), field
