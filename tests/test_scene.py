"""Scene files: the paper scene loads, random scenes are reproducible, bad input is named precisely."""

import copy
import json
import math

import pytest

from app.errors import SceneError
from app.paths import DEFAULT_SCENE
from app.planning.problem import Problem
from app.world.random_scene import random_scene_dict
from app.world.scene_file import load_scene, scene_from_dict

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
    "missing field": (_delete(["conveyor", "speed"]), "conveyor: missing the required field speed"),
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
    with pytest.raises(SceneError, match=r'cubes\[1\].xyz: cube "c2" overlaps cube "c1"'):
        load_scene(path)


def test_a_robot_model_must_be_a_plain_folder_name(tmp_path):
    path = tmp_path / "model.json"
    path.write_text(json.dumps(_mutated(_set(["robot", "model"], "../robots/arm4"))))
    with pytest.raises(SceneError, match="robot.model"):
        load_scene(path)


def test_a_negative_random_scene_seed_is_refused():
    with pytest.raises(SceneError, match=r"^seed must be 0 or more, got -1$"):  # the CLI says --seed
        random_scene_dict(seed=-1, n_cubes=9)


def test_a_belt_so_slow_that_the_tables_would_not_fit_is_refused_naming_the_speed():
    data = random_scene_dict(seed=1, n_cubes=80)
    data["conveyor"]["speed"] = 0.001  # within the file's limits: a 3.5 m belt ridden in under an hour
    scene = scene_from_dict(data, source="slow.json")
    with pytest.raises(
        SceneError, match=r"slow.json: conveyor.speed: .* than the 1,000,000 the planner tables allow"
    ):
        Problem(scene)


# ------------------------------------------------------------------ limits (README: "Limits of the formats")
def _fields(*pairs):
    """An edit setting several fields: pairs of (path, value)."""

    def edit(d):
        for path, value in pairs:
            _set(path, value)(d)

    return edit


def _many_cubes(n):
    def edit(d):
        d["cubes"] = [dict(d["cubes"][0], id=f"k{k}") for k in range(n)]

    return edit


SPEED, LENGTH, WIDTH = ["conveyor", "speed"], ["conveyor", "length"], ["conveyor", "width"]
WOOD = ["materials", "wood", "value"]
# (edit, None when the scene must load, else the words of its refusal): each limit just inside and just past.
LIMITS = {
    "speed at 10 m/s": (_set(SPEED, 10), None),
    "speed over 10 m/s": (_set(SPEED, 10.001), "conveyor.speed: must be at most 10, got 10.001"),
    "speed at 1 mm/s": (_set(SPEED, 0.001), None),
    "speed under 1 mm/s": (_set(SPEED, 0.00099), "conveyor.speed: must be at least 0.001, got 0.00099"),
    "a 1000 m belt ridden in 3333 s": (_fields((LENGTH, 1000), (SPEED, 0.3)), None),
    "a belt over 1000 m": (
        _fields((LENGTH, 1000.5), (SPEED, 1)),
        "conveyor.length: must be at most 1000, got 1000.5",
    ),
    "a belt of 1e308 m": (_set(LENGTH, 1e308), "conveyor.length: must be at most 1000, got 1e+308"),
    "a belt ridden for 3600.4 s": (_fields((LENGTH, 1000), (SPEED, 0.27775)), "for 3600 s at 0.27775 m/s"),
    "a belt ridden for 3599.7 s": (_fields((LENGTH, 1000), (SPEED, 0.2778)), None),
    "a belt 10 m wide": (_fields((WIDTH, 10), (["bins"], [])), "bins: must hold at least 1 items"),
    "a belt over 10 m wide": (_set(WIDTH, 10.01), "conveyor.width: must be at most 10, got 10.01"),
    "a value of 1e6 points": (_set(WOOD, 1_000_000), None),
    "a value over 1e6 points": (
        _set(WOOD, 1_000_000.5),
        "materials.wood.value: must be at most 1000000, got 1000000.5",
    ),
    "a value of 0.000001 points": (_set(WOOD, 0.000001), None),
    "a value under 0.000001 points": (_set(WOOD, 9e-7), "materials.wood.value: must be at least 1e-06, got 9e-07"),
    "values whose sum is infinite": (
        _fields(*((["materials", m, "value"], 1e308) for m in ("plastic", "wood", "metal"))),
        "materials.metal.value: must be at most 1000000, got 1e+308",
    ),
    "a base 1000 m away": (_set(["robot", "base_xyz"], [1000, 0, 0]), None),
    "a base over 1000 m away": (
        _set(["robot", "base_xyz"], [0, -1000.5, 0]),
        "robot.base_xyz[1]: must be at least -1000, got -1000.5",
    ),
    "a direction of 1000s": (_set(["conveyor", "direction"], [1000, 0, 0]), None),
    "a direction whose norm overflows": (
        _set(["conveyor", "direction"], [1e200, 1e200, 0]),
        "conveyor.direction[0]: must be at most 1000, got 1e+200",
    ),
    "a base turned by 2 pi": (_set(["robot", "base_yaw"], -6.283185307179586), None),
    "a base turned by more than 2 pi": (
        _set(["robot", "base_yaw"], 6.3),
        "robot.base_yaw: must be at most 6.283185307, got 6.3",
    ),
    "a 5 mm cube": (
        _set(["cubes", 0], {"id": "c1", "material": "plastic", "xyz": [0, 0.24, 0.0225], "size": 0.005}),
        None,
    ),
    "a cube under 5 mm": (_set(["cubes", 0, "size"], 0.0049), "cubes[0].size: must be at least 0.005, got 0.0049"),
    "a cube over 0.5 m": (_set(["cubes", 0, "size"], 0.51), "cubes[0].size: must be at most 0.5, got 0.51"),
    "a cube wider than the belt": (
        _set(["cubes", 0, "size"], 0.17),
        'cubes[0].size: cube "c1" (0.17 m) is wider than the belt (0.16 m)',
    ),
    "200 cubes": (_many_cubes(200), 'cubes[1].xyz: cube "k1" overlaps cube "k0"'),
    "201 cubes": (_many_cubes(201), "cubes: must hold at most 200 items, got 201"),
    "a 10 m bin": (
        _set(["bins", 0, "size_xyz"], [10, 10, 0.06]),
        "bins[0].center_xyz: the plastic bin overlaps the belt",
    ),
    "a bin over 10 m": (
        _set(["bins", 0, "size_xyz"], [0.1, 10.5, 0.06]),
        "bins[0].size_xyz[1]: must be at most 10, got 10.5",
    ),
    "a bin whose opening is one cube wide": (_set(["bins", 0, "size_xyz"], [0.025, 0.025, 0.06]), None),
    "a bin too narrow for its cubes": (
        _set(["bins", 0, "size_xyz"], [0.1, 0.0249, 0.06]),
        "bins[0].size_xyz: the plastic bin's opening (0.1 x 0.0249 m) is narrower than its largest cube (0.025 m)",
    ),
    "two bins side by side": (_set(["bins", 1, "center_xyz"], [0.307, -0.075, 0.03]), None),
    "two bins overlapping": (
        _set(["bins", 1, "center_xyz"], [0.306, -0.075, 0.03]),
        "bins[1].center_xyz: the wood bin overlaps the plastic bin",
    ),
    "a name of 200 characters": (_set(["name"], "n" * 200), None),
    "a name of 201 characters": (
        _set(["name"], "n" * 201),
        'name: must be at most 200 characters long, got "nnnn',
    ),
    "33 materials": (
        _set(["materials"], {f"m{k}": {"value": 1, "color": "red"} for k in range(33)}),
        "materials: must have at most 32 entries, got 33",
    ),
}


@pytest.mark.parametrize("case", LIMITS, ids=list(LIMITS))
def test_every_limit_of_the_scene_format_holds_just_inside_and_refuses_just_past(case, tmp_path):
    edit, words = LIMITS[case]
    path = tmp_path / "limit.json"
    path.write_text(json.dumps(_mutated(edit)))
    if words is None:
        load_scene(path)
        return
    with pytest.raises(SceneError) as err:
        load_scene(path)
    assert str(err.value).startswith(f"{path}: ") and words in str(err.value), str(err.value)
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------- sortcell.scene/2
def _v2(**top):
    data = copy.deepcopy(PAPER)
    data["format"] = "sortcell.scene/2"
    data.update(top)
    return data


def _upstream(data, along=-0.3):
    """Move cube c1 to `along` m along the belt (negative: upstream of the start)."""
    start = data["conveyor"]["start_xyz"]
    data["cubes"][0]["xyz"] = [start[0] + along, data["cubes"][0]["xyz"][1], data["cubes"][0]["xyz"][2]]
    return data


def test_a_scene_1_file_reads_as_the_same_batch_under_scene_2():
    one, two = scene_from_dict(copy.deepcopy(PAPER)), scene_from_dict(_v2())
    assert one.format == "sortcell.scene/1" and two.format == "sortcell.scene/2"
    assert [c.id for c in one.cubes] == [c.id for c in two.cubes] and two.feed is None and two.camera is None
    assert Problem(one).decode(list(range(9))).value == Problem(two).decode(list(range(9))).value


def test_a_scene_2_cube_may_lie_upstream_of_the_belt_start_and_a_scene_1_cube_may_not():
    sc = scene_from_dict(_upstream(_v2()), source="v2.json")
    assert sc.conveyor.along(sc.cubes[0].xyz) == pytest.approx(-0.3)
    with pytest.raises(SceneError, match=r'v1.json: cubes\[0\].xyz: cube "c1" is not on the belt'):
        scene_from_dict(_upstream(copy.deepcopy(PAPER)), source="v1.json")


def test_a_cube_upstream_is_met_when_it_has_arrived_on_its_one_motion_law():
    data = _upstream(_v2(), along=-0.15)  # arrives 5 s after t = 0 at 0.03 m/s
    pr = Problem(scene_from_dict(data))
    t0, _ = pr.pickable_interval(0)
    # the paper's arm reaches the belt from about 0.2 m along it: the cube gets there 5 s later than at 0
    batch = Problem(scene_from_dict(_upstream(_v2(), along=0.0)))
    assert t0 == pytest.approx(batch.pickable_interval(0)[0] + 5.0, abs=1e-9)


def test_a_scene_2_may_hold_a_feed_and_a_camera_instead_of_cubes():
    sc = scene_from_dict(
        _v2(
            cubes=[],
            feed={
                "rate_per_s": 0.8,
                "mix": {"plastic": 1.0},
                "lateral_m": [0, 0],
                "size_m": [0.025, 0.025],
                "seed": 3,
            },
            camera={"at_m": 0.1},
        )
    )
    assert sc.cubes == () and sc.feed is not None and sc.feed.mix == {"plastic": 1.0}
    assert sc.camera_at_m == 0.1 and sc.max_cube_size == 0.025


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {**copy.deepcopy(PAPER), "camera": {"at_m": 0.1}},
            r"camera: a sortcell.scene/1 file has no camera \(use sortcell.scene/2\)",
        ),
        ({k: v for k, v in _v2().items() if k != "cubes"}, r"cubes: a scene needs cubes or a feed"),
        (_v2(camera={"at_m": 1.001}), r"camera.at_m: 1.001 m is past the belt's end \(1 m long\)"),
        (_v2(camera={"at_m": -0.1}), r"camera.at_m"),
    ],
)
def test_bad_scene_2_fields_are_refused_in_one_line_naming_the_field(data, message):
    with pytest.raises(SceneError, match=message) as err:
        scene_from_dict(data, source="v2.json")
    assert "\n" not in str(err.value) and str(err.value).startswith("v2.json: ")


def test_a_camera_at_the_belts_very_end_is_accepted():
    assert scene_from_dict(_v2(camera={"at_m": 1.0})).camera_at_m == 1.0
