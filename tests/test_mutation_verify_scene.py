"""The verifier's reading of a scene held to answers known without it: its projection of a line onto one robot
against the planner's own (a separate implementation of the same file format), deep copies shown by changing
them, and the outcome fields' difference lines written out by hand (written to kill mutants of
app/verify/scene.py; docs/benchmarks.md, "Mutation testing")."""

from __future__ import annotations

import copy
import json

import pytest

from app.errors import SceneError
from app.paths import SCENES_DIR
from app.verify.scene import projection_of, read_scene, scene_difference
from app.world.scene_file import scene_from_dict

LINE2 = json.loads((SCENES_DIR / "line-2.json").read_text())
VISION = json.loads((SCENES_DIR / "line-vision-scara.json").read_text())  # one robot, camera noise, grip, sorting


def _dressed_line2() -> dict:
    """line-2 with every field a projection changes: a tracking window on r2, shares, grip odds per robot, and
    each robot's stop beside a belt stop."""
    data = copy.deepcopy(LINE2)
    data["robots"][1]["track"] = {"enter_m": 1.3, "exit_m": 1.5}
    data["shares"] = {"r1": 70, "r2": 30}
    data["grip"] = {"success": {"r1": 0.9, "r2": {"plastic": 0.8}}}
    data["faults"] = [
        {"type": "robot-stop", "robot": "r1", "from_s": 1, "to_s": 2},
        {"type": "belt-stop", "from_s": 3, "to_s": 4},
        {"type": "robot-stop", "robot": "r2", "from_s": 5, "to_s": 6},
    ]
    return data


@pytest.mark.parametrize("rid", ["r1", "r2"])
def test_the_verifiers_projection_of_a_line_is_the_planners_robot_scene(rid):
    data = _dressed_line2()
    mine = projection_of(data, rid, "line.json", SceneError)
    assert mine == scene_from_dict(copy.deepcopy(data)).for_robot(rid).data
    assert "shares" not in mine and "robots" not in mine
    assert mine["grip"] == {"success": {"r1": 0.9} if rid == "r1" else {"r2": {"plastic": 0.8}}}
    assert ("track" in mine["robot"]) == (rid == "r2")
    assert [f.get("robot") for f in mine["faults"]] == ([rid, None] if rid == "r1" else [None, rid])


def test_a_projection_is_a_deep_copy_the_line_scene_does_not_see_changed():
    data = _dressed_line2()
    before = copy.deepcopy(data)
    mine = projection_of(data, "r2", "line.json", SceneError)
    mine["conveyor"]["start_xyz"][0] += 1.0
    mine["robot"]["base_xyz"][0] += 1.0
    mine["robot"]["track"]["enter_m"] = 0.0
    mine["bins"][0]["center_xyz"][0] += 1.0
    mine["materials"][next(iter(mine["materials"]))]["value"] = 99
    mine["faults"][0]["to_s"] = 99
    mine["grip"]["success"]["r2"]["plastic"] = 0.1
    assert data == before


ID_RULE = "must be 1 to 32 letters, digits, _ or -"


def _robot(rid: str) -> dict:
    return copy.deepcopy(LINE2["robots"][0]) | {"id": rid}


@pytest.mark.parametrize(
    ("robots", "message"),
    [
        ("r1", "line.json: robots: must be a list of 1 to 4 robots"),
        ([], "line.json: robots: must be a list of 1 to 4 robots"),
        ([_robot(f"r{k}") for k in range(1, 6)], "line.json: robots: must be a list of 1 to 4 robots"),
        (["r1"], "line.json: robots[0]: must be an object"),
        ([_robot("r1"), _robot("r 2")], f"line.json: robots[1].id: {ID_RULE}, got 'r 2'"),
        ([_robot("r1") | {"id": 5}], f"line.json: robots[0].id: {ID_RULE}, got 5"),
        ([_robot("r1"), _robot("r1")], "line.json: robots[1].id: duplicate robot id 'r1'"),
        ([{"id": "r1"}], "line.json: robots[0].model: missing"),
        ([_robot("r2")], "line.json: robots: no robot 'r1'"),
    ],
)
def test_a_projection_of_a_line_with_broken_robots_names_the_file_and_field(robots, message):
    with pytest.raises(SceneError) as caught:
        projection_of(copy.deepcopy(LINE2) | {"robots": robots}, "r1", "line.json", SceneError)
    assert str(caught.value) == message


def test_a_line_of_one_robot_or_of_four_projects_and_a_scene_that_is_no_object_is_refused():
    for n in (1, 4):
        data = copy.deepcopy(LINE2) | {"robots": [_robot(f"r{k}") for k in range(1, n + 1)]}
        assert projection_of(data, f"r{n}", "line.json", SceneError)["robot"]["id"] == f"r{n}"
    with pytest.raises(SceneError) as caught:
        projection_of([LINE2], "r1", "line.json", SceneError)
    assert str(caught.value) == "line.json: robots: must be a list of 1 to 4 robots"


def _refusal(data: dict) -> str:
    """The one line the verifier refuses the scene `data` with, read as p.json."""
    with pytest.raises(SceneError) as caught:
        read_scene(data, "p.json", SceneError)
    return str(caught.value)


def _difference(mine: dict, real: dict) -> str | None:
    return scene_difference(
        read_scene(mine, "p.json", SceneError), read_scene(real, "real.json", SceneError), "real.json"
    )


def test_outcome_fields_within_the_tolerance_agree_and_beyond_it_differ_in_one_line():
    real = copy.deepcopy(VISION)
    near = copy.deepcopy(VISION)
    near["grip"]["success"] = 0.97 + 5e-10
    near["camera"]["detection"]["confusion"]["plastic"]["wood"] = 0.08 - 5e-10
    assert _difference(near, real) is None
    far = copy.deepcopy(VISION)
    far["grip"]["success"] = 0.97 + 5e-9
    assert _difference(far, real) == "scene: grip.success: 0.970000005 in the program, 0.97 in real.json"


def test_an_outcome_field_of_another_shape_or_left_out_is_shown_as_json_or_none():
    real = copy.deepcopy(VISION)
    per_material = copy.deepcopy(VISION)
    per_material["grip"]["success"] = {"wood": 0.97, "metal": 0.5}
    assert _difference(per_material, real) == (
        'scene: grip.success: {"metal":0.5,"wood":0.97} in the program, 0.97 in real.json'
    )
    assert _difference(real, per_material) == (
        'scene: grip.success: 0.97 in the program, {"metal":0.5,"wood":0.97} in real.json'
    )
    no_grip = copy.deepcopy(VISION)
    del no_grip["grip"]
    assert _difference(no_grip, real) == "scene: grip.success: none in the program, 0.97 in real.json"
    picking = copy.deepcopy(VISION)
    picking["sorting"]["picking"] = "naive"
    assert _difference(picking, real) == 'scene: sorting.picking: "naive" in the program, "expected" in real.json'


def test_a_difference_of_exactly_the_tolerance_is_no_difference_in_placement_or_outcome():
    real = copy.deepcopy(VISION)
    real["camera"]["detection"]["miss_rate"] = 0.0
    edge = copy.deepcopy(real)
    edge["robot"]["base_yaw"] = 1e-9  # rad, against 0: exactly SCENE_TOL apart
    edge["camera"]["detection"]["miss_rate"] = 1e-9
    assert _difference(edge, real) is None
    edge["robot"]["base_yaw"] = 2e-9
    assert _difference(edge, real) == "scene: robot.base_yaw: 2e-09 in the program, 0 in real.json"


def test_a_confusion_rate_that_differs_is_shown_with_its_whole_matrix():
    real = copy.deepcopy(VISION)
    mine = copy.deepcopy(VISION)
    mine["camera"]["detection"]["confusion"]["metal"]["wood"] = 0.05
    assert _difference(mine, real) == (
        'scene: camera.detection.confusion: {"metal":{"wood":0.05},"plastic":{"wood":0.08},'
        '"wood":{"plastic":0.08}} in the program, {"metal":{"wood":0.04},"plastic":{"wood":0.08},'
        '"wood":{"plastic":0.08}} in real.json'
    )


PAPER = json.loads((SCENES_DIR / "paper.json").read_text())


def _edit(path: str, value):
    """An edit setting the field at a dotted path (list items by index) to `value`; None deletes it."""

    def apply(data: dict) -> None:
        *parents, last = path.split(".")
        node = data
        for key in parents:
            node = node[int(key)] if isinstance(node, list) else node[key]
        if value is None:
            del node[int(last) if isinstance(node, list) else last]
        else:
            node[int(last) if isinstance(node, list) else last] = value

    return apply


WINDOW = {"enter_m": 0.1, "exit_m": 0.3}
REAL = "in real.json"


@pytest.mark.parametrize(
    ("mine", "real", "line"),
    [
        (
            _edit("robot.base_xyz", [0, 0, 0.01]),
            None,
            f"robot.base_xyz: [0, 0, 0.01] in the program, [0, 0, 0] {REAL}",
        ),
        (_edit("robot.base_yaw", 0.5), None, f"robot.base_yaw: 0.5 in the program, 0 {REAL}"),
        (
            _edit("conveyor.start_xyz", [-0.45, 0.25, 0.02]),
            None,
            f"conveyor.start_xyz: [-0.45, 0.25, 0.02] in the program, [-0.45, 0.24, 0.02] {REAL}",
        ),
        (
            _edit("conveyor.direction", [0, 2, 0]),
            None,
            f"conveyor.direction: [0, 1, 0] in the program, [1, 0, 0] {REAL}",
        ),
        (_edit("conveyor.length", 1.2), None, f"conveyor.length: 1.2 in the program, 1 {REAL}"),
        (_edit("conveyor.width", 0.2), None, f"conveyor.width: 0.2 in the program, 0.16 {REAL}"),
        (_edit("conveyor.speed", 0.05), None, f"conveyor.speed: 0.05 in the program, 0.03 {REAL}"),
        (
            _edit("robot.track", WINDOW),
            None,
            "robot.track: a tracking window is in the program but not in real.json",
        ),
        (
            None,
            _edit("robot.track", WINDOW),
            "robot.track: a tracking window is in real.json but not in the program",
        ),
        (
            _edit("robot.track", WINDOW),
            _edit("robot.track", WINDOW | {"exit_m": 0.35}),
            f"robot.track: [0.1, 0.3] in the program, [0.1, 0.35] {REAL}",
        ),
        (_edit("materials.metal.value", 4), None, f"materials.metal.value: 4 in the program, 3 {REAL}"),
        (
            _edit("bins.0.center_xyz", [0.207, -0.075, 0.04]),
            None,
            f"bins[plastic].center_xyz: [0.207, -0.075, 0.04] in the program, [0.207, -0.075, 0.03] {REAL}",
        ),
        (
            _edit("bins.1.size_xyz", [0.1, 0.12, 0.06]),
            None,
            f"bins[wood].size_xyz: [0.1, 0.12, 0.06] in the program, [0.1, 0.1, 0.06] {REAL}",
        ),
        (_edit("cubes.8", None), None, "cubes: c9 is in real.json but not in the program"),
        (None, _edit("cubes.8", None), "cubes: c9 is in the program but not in real.json"),
        (_edit("cubes.0.material", "wood"), None, f"cubes[c1].material: wood in the program, plastic {REAL}"),
        (
            _edit("cubes.1.xyz", [-0.17177, 0.22811, 0.0335]),
            None,
            f"cubes[c2].xyz: [-0.17177, 0.22811, 0.0335] in the program, [-0.17177, 0.22811, 0.0325] {REAL}",
        ),
        (_edit("cubes.2.size", 0.03), None, f"cubes[c3].size: 0.03 in the program, 0.025 {REAL}"),
    ],
)
def test_each_way_a_programs_scene_differs_from_the_real_one_is_its_own_line(mine, real, line):
    data, truth = copy.deepcopy(PAPER), copy.deepcopy(PAPER)
    for edit, scene in ((mine, data), (real, truth)):
        if edit is not None:
            edit(scene)
    assert _difference(data, truth) == f"scene: {line}"
    assert _difference(truth, truth) is None


def test_the_outcome_model_is_read_from_the_camera_grip_and_sorting_fields_with_their_defaults():
    """line-vision-scara's camera (latency 0.1 s, 2 mm noise, 1 % misses, its confusion), grip (0.97) and
    sorting (no penalty given: each material costs its value); the paper's scene has none of them: a perfect
    camera, no grip odds, the same penalties."""
    vision = read_scene(copy.deepcopy(VISION), "p.json", SceneError)
    assert vision.position_sigma_m == 0.002 and vision.penalties == {"plastic": 1.0, "wood": 2.0, "metal": 3.0}
    assert vision.outcome_fields == {
        "camera.detection.latency_s": 0.1,
        "camera.detection.position_sigma_m": 0.002,
        "camera.detection.miss_rate": 0.01,
        "camera.detection.score_concentration": 4.0,
        "camera.detection.confusion": VISION["camera"]["detection"]["confusion"],
        "grip.success": 0.97,
        "sorting.missort_penalty.plastic": 1.0,
        "sorting.missort_penalty.wood": 2.0,
        "sorting.missort_penalty.metal": 3.0,
        "sorting.purity_target": {},
        "sorting.picking": "expected",
    }
    paper = read_scene(copy.deepcopy(PAPER), "p.json", SceneError)
    assert paper.position_sigma_m == 0.0 and paper.outcome_fields["grip.success"] is None
    assert [paper.outcome_fields[f"camera.detection.{k}"] for k in ("latency_s", "miss_rate")] == [0.0, 0.0]
    assert paper.outcome_fields["camera.detection.confusion"] is None


@pytest.mark.parametrize(
    ("penalty", "penalties"),
    [
        ({"metal": 10}, {"plastic": 1.0, "wood": 2.0, "metal": 10.0}),  # a material left out costs its value
        (0.5, {"plastic": 0.5, "wood": 0.5, "metal": 0.5}),
    ],
)
def test_a_missort_costs_the_penalty_given_for_its_material_or_for_all(penalty, penalties):
    data = copy.deepcopy(VISION)
    data["sorting"]["missort_penalty"] = penalty
    scene = read_scene(data, "p.json", SceneError)
    assert scene.penalties == penalties
    assert {m: scene.outcome_fields[f"sorting.missort_penalty.{m}"] for m in penalties} == penalties


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            _edit("sorting.missort_penalty", {"glass": 1}),
            "sorting.missort_penalty.glass: not a material of the scene",
        ),
        (
            _edit("camera.detection.position_sigma_m", float("nan")),
            "camera.detection.position_sigma_m: must be a number >= 0, got nan",
        ),
    ],
)
def test_an_outcome_field_no_schema_can_refuse_is_refused_naming_the_field(edit, message):
    data = copy.deepcopy(VISION)
    edit(data)
    assert _refusal(data) == f"p.json: {message}"


NAN = float("nan")


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (_edit("robot.base_xyz", [0.0, NAN, 0.0]), "robot.base_xyz"),
        (_edit("robot.base_yaw", NAN), "robot.base_yaw"),
        (_edit("conveyor.start_xyz", [NAN, 0.24, 0.02]), "conveyor.start_xyz"),
        (_edit("conveyor.direction", [1.0, NAN, 0.0]), "conveyor.direction"),
        (_edit("conveyor.length", NAN), "conveyor.length"),
        (_edit("conveyor.width", NAN), "conveyor.width"),
        (_edit("conveyor.speed", NAN), "conveyor.speed"),
        (_edit("materials.metal.value", NAN), "materials.metal.value"),
        (_edit("bins.0.center_xyz", [0.2, NAN, 0.03]), "bins[0].center_xyz"),
        (_edit("bins.1.size_xyz", [0.1, 0.1, NAN]), "bins[1].size_xyz"),
        (_edit("cubes.2.xyz", [NAN, 0.2, 0.0325]), "cubes[2].xyz"),
        (_edit("cubes.3.size", NAN), "cubes[3].size"),
        (_edit("robot.track", {"enter_m": NAN, "exit_m": 0.3}), "robot.track.enter_m"),
        (_edit("robot.track", {"enter_m": 0.1, "exit_m": NAN}), "robot.track.exit_m"),
    ],
)
def test_a_number_that_is_not_finite_is_refused_naming_its_field(edit, field):
    """A dict handed to the verifier (not a JSON file, which cannot hold a NaN) passes the schema with a NaN."""
    data = copy.deepcopy(PAPER)
    edit(data)
    assert _refusal(data) == f"p.json: {field}: must be finite numbers"


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (_edit("conveyor.direction", [0.0, 0.0, 0.0]), "conveyor.direction: must be a non-zero finite vector"),
        (_edit("conveyor.direction", [1e-9, 0.0, 0.0]), "conveyor.direction: must be a non-zero finite vector"),
        (
            _edit("conveyor.direction", [1.0, 0.0, 0.5]),
            "conveyor.direction: the belt must be horizontal (z component 0)",
        ),
        (_edit("bins.0.material", "glass"), "bins[0].material: unknown material 'glass'"),
        (_edit("bins.1.material", "plastic"), "bins[1].material: a second bin for 'plastic'"),
        (_edit("cubes.4.id", "c2"), "cubes[4].id: duplicate cube id 'c2'"),
    ],
)
def test_a_scene_the_schema_lets_through_but_no_cell_can_be_is_refused_naming_the_field(edit, message):
    data = copy.deepcopy(PAPER)
    edit(data)
    assert _refusal(data) == f"p.json: {message}"


def test_a_cube_of_a_material_without_a_bin_is_refused():
    data = copy.deepcopy(PAPER)
    del data["bins"][2]  # metal's
    metal = next(k for k, c in enumerate(data["cubes"]) if c["material"] == "metal")
    assert _refusal(data) == f"p.json: cubes[{metal}].material: 'metal' has no bin in the scene"


def test_the_belts_lateral_axis_is_to_the_left_of_its_direction():
    data = copy.deepcopy(PAPER)
    data["conveyor"]["direction"] = [3.0, 4.0, 0.0]
    scene = read_scene(data, "p.json", SceneError)
    assert scene.direction.tolist() == pytest.approx([0.6, 0.8, 0.0]) and scene.lateral.tolist() == pytest.approx(
        [-0.8, 0.6, 0.0]
    )


def test_a_scene_without_sorting_fields_picks_by_expected_value_and_keeps_no_purity_target():
    paper = read_scene(copy.deepcopy(PAPER), "p.json", SceneError)
    assert paper.outcome_fields["sorting.picking"] == "expected"
    assert paper.outcome_fields["sorting.purity_target"] == {}
    data = copy.deepcopy(VISION)
    data["sorting"] = {"purity_target": {"metal": 0.9}}
    assert read_scene(data, "p.json", SceneError).outcome_fields["sorting.purity_target"] == {"metal": 0.9}
    assert read_scene(data, "p.json", SceneError).outcome_fields["sorting.picking"] == "expected"


def test_a_missort_costs_the_given_penalty_else_the_materials_value_else_nothing():
    data = copy.deepcopy(VISION)
    data["sorting"]["missort_penalty"] = {"metal": 10}
    scene = read_scene(data, "p.json", SceneError)
    assert [scene.penalty(m) for m in ("metal", "wood", "glass")] == [10.0, 2.0, 0.0]
    scene.penalties.pop("wood")  # a penalty table without the material falls back to its value
    assert scene.penalty("wood") == 2.0


@pytest.mark.parametrize("where", ["program", "real"])
def test_a_material_or_bin_in_one_scene_only_is_named_with_the_side_that_has_it(where):
    glass, no_plastic_bin = copy.deepcopy(PAPER), copy.deepcopy(PAPER)
    glass["materials"]["glass"] = {"value": 4, "color": "white"}
    no_plastic_bin["bins"] = no_plastic_bin["bins"][1:]
    no_plastic_bin["cubes"] = [c for c in no_plastic_bin["cubes"] if c["material"] != "plastic"]
    side = "in the program but not in real.json" if where == "program" else "in real.json but not in the program"
    for edited, group, name, ahead in (
        (glass, "materials", "glass", True),
        (no_plastic_bin, "bins", "plastic", False),
    ):
        mine, real = (edited, PAPER) if (where == "program") == ahead else (PAPER, edited)
        assert _difference(copy.deepcopy(mine), copy.deepcopy(real)) == f"scene: {group}: {name} is {side}"
