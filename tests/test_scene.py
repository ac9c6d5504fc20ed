"""Scene files: the paper scene loads, random scenes are reproducible, bad input is named precisely."""

import copy
import json
import math

import pytest

from app.errors import SceneError
from app.paths import DEFAULT_SCENE
from app.problem import Problem
from app.scene import load_scene, random_scene_dict, scene_from_dict

PAPER = json.loads(DEFAULT_SCENE.read_text())


def test_the_paper_scene_has_nine_cubes_three_bins_and_the_papers_belt_speed(paper_scene):
    assert len(paper_scene.cubes) == 9
    assert {b.material for b in paper_scene.bins} == {"plastic", "wood", "metal"}
    assert paper_scene.conveyor.speed == 0.03
    assert {m: (v.value, v.color) for m, v in paper_scene.materials.items()} == {
        "plastic": (1, "green"),
        "wood": (2, "blue"),
        "metal": (3, "red"),
    }


def test_a_cube_rides_the_belt_at_its_speed(paper_scene):
    p0, p10 = paper_scene.p_world_cube(0, 0.0), paper_scene.p_world_cube(0, 10.0)
    assert math.dist(p0, p10) == pytest.approx(0.3)


def test_random_scenes_are_reproducible_and_valid():
    a = random_scene_dict(seed=5, n_cubes=9)
    assert a == random_scene_dict(seed=5, n_cubes=9)
    assert a != random_scene_dict(seed=6, n_cubes=9)
    assert len(scene_from_dict(a).cubes) == 9
    assert random_scene_dict(seed=5, n_cubes=20, robot="scara4")["robot"]["model"] == "scara4"


def _mutated(edit):
    data = copy.deepcopy(PAPER)
    edit(data)
    return data


def _set(path, value):
    def edit(d):
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return edit


def _delete(path):
    def edit(d):
        node = d
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return edit


BAD = {
    "missing field": (_delete(["conveyor", "speed"]), "conveyor: 'speed' is a required property"),
    "wrong type": (_set(["conveyor", "length"], "long"), "conveyor.length"),
    "non-positive speed": (_set(["conveyor", "speed"], 0), "conveyor.speed"),
    "negative speed": (_set(["conveyor", "speed"], -0.03), "conveyor.speed"),
    "zero direction": (_set(["conveyor", "direction"], [0, 0, 0]), "conveyor.direction"),
    "unknown cube material": (_set(["cubes", 2, "material"], "glass"), "cubes[2].material"),
    "unknown bin material": (_set(["bins", 0, "material"], "glass"), "bins[0].material"),
    "unknown robot": (_set(["robot", "model"], "ur5"), "robot.model"),
    "duplicate cube id": (_set(["cubes", 3, "id"], "c1"), "cubes[3].id"),
    "cube beyond the belt's end": (_set(["cubes", 0, "xyz"], [0.9, 0.24, 0.0325]), "cubes[0].xyz"),
    "cube off the belt's edge": (_set(["cubes", 0, "xyz"], [0.0, 0.4, 0.0325]), "cubes[0].xyz"),
    "cube floating above the belt": (_set(["cubes", 0, "xyz"], [0.0, 0.24, 0.2]), "cubes[0].xyz"),
    "wrong format": (_set(["format"], "sortcell.scene/9"), "format"),
    "short vector": (_set(["robot", "base_xyz"], [0, 0]), "robot.base_xyz"),
    "unknown colour": (_set(["materials", "wood", "color"], "plaid"), "materials.wood.color"),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_a_bad_scene_is_refused_naming_the_field(case, tmp_path):
    edit, field = BAD[case]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(_mutated(edit)))
    with pytest.raises(SceneError) as err:
        load_scene(path)
    assert str(path) in str(err.value) and field in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_nan_and_infinity_are_refused(literal, tmp_path):
    path = tmp_path / "nan.json"
    path.write_text(DEFAULT_SCENE.read_text().replace('"speed": 0.03', f'"speed": {literal}'))
    with pytest.raises(SceneError, match=literal):
        load_scene(path)


def test_malformed_json_is_refused_with_its_position(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text(DEFAULT_SCENE.read_text()[:200])
    with pytest.raises(SceneError, match=r"not valid JSON: .* line \d+ column \d+"):
        load_scene(path)


def test_a_bin_out_of_reach_is_refused_when_the_problem_is_built():
    data = _mutated(_set(["bins", 1, "center_xyz"], [1.5, -1.0, 0.03]))
    with pytest.raises(SceneError, match=r"bins\[1\] \(wood\).*out of the arm4's reach"):
        Problem(scene_from_dict(data, source="far-bin.json"))


def test_a_bin_standing_on_the_belt_is_refused(tmp_path):
    path = tmp_path / "bin.json"
    path.write_text(json.dumps(_mutated(_set(["bins", 0, "center_xyz"], [0.1, 0.24, 0.05]))))
    with pytest.raises(SceneError, match=r"bins\[0\].center_xyz: the plastic bin overlaps the belt"):
        load_scene(path)


def test_overlapping_cubes_are_refused(tmp_path):
    def edit(d):
        d["cubes"][1]["xyz"] = [d["cubes"][0]["xyz"][0] + 0.01, d["cubes"][0]["xyz"][1], d["cubes"][0]["xyz"][2]]

    path = tmp_path / "overlap.json"
    path.write_text(json.dumps(_mutated(edit)))
    with pytest.raises(SceneError, match=r"cubes\[1\].xyz: cube 'c2' overlaps cube 'c1'"):
        load_scene(path)


def test_a_robot_model_must_be_a_plain_folder_name(tmp_path):
    path = tmp_path / "model.json"
    path.write_text(json.dumps(_mutated(_set(["robot", "model"], "../robots/arm4"))))
    with pytest.raises(SceneError, match="robot.model"):
        load_scene(path)


def test_a_negative_random_scene_seed_is_refused():
    with pytest.raises(SceneError, match="--seed"):
        random_scene_dict(seed=-1, n_cubes=9)


def test_a_belt_so_slow_that_the_tables_would_not_fit_is_refused_naming_the_speed():
    data = _mutated(_set(["conveyor", "speed"], 1e-6))
    with pytest.raises(SceneError, match="conveyor.speed"):
        Problem(scene_from_dict(data, source="slow.json"))
