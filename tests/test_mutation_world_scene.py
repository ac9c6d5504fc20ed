"""The planner's scene model (app/world/scene.py) asked directly, against numbers read off the scene files: a
cube's place on the moving belt, when it leaves, the variants a scene makes of itself (another speed, robot,
set of robots or cubes, one robot's own scene) with the file they stand for and the scene they came from left
as it was, the odds of a grip and of a label, and every refusal word for word (written to kill mutants of
app/world/scene.py; docs/benchmarks.md, "Mutation testing")."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from app.errors import SceneError
from app.paths import SCENES_DIR
from app.world.scene_file import load_scene, scene_from_dict

PAPER = load_scene(SCENES_DIR / "paper.json")  # belt from (-0.45, 0.24, 0.02) along +x, 1 m at 0.03 m/s
LINE2 = json.loads((SCENES_DIR / "line-2.json").read_text())


def test_a_cube_rides_the_belt_at_its_speed_and_leaves_at_its_end():
    """c1 of the paper's scene is at x = -0.12958 m: 0.32042 m along the belt, so 0.67958 m from its end, which
    it reaches after 0.67958 / 0.03 s; after 10 s every cube is 0.3 m further along x."""
    c1 = PAPER.cubes[0]
    assert c1.xyz.tolist() == [-0.12958, 0.26945, 0.0325]
    assert PAPER.leave_time(0) == pytest.approx((1.0 - (-0.12958 + 0.45)) / 0.03, abs=1e-9)
    assert PAPER.p_world_cube(0, 10.0).tolist() == pytest.approx([-0.12958 + 0.3, 0.26945, 0.0325])
    assert PAPER.p_world_top(0, 10.0).tolist() == pytest.approx([-0.12958 + 0.3, 0.26945, 0.0325 + 0.0125])
    assert PAPER.p_world_cube_of(c1, [0, 1, 2]) == pytest.approx(
        np.array([[-0.12958 + 0.03 * t, 0.26945, 0.0325] for t in (0, 1, 2)])
    )
    every = PAPER.p_world_cubes(10.0)
    assert every.shape == (9, 3)
    assert every == pytest.approx(np.array([c.xyz for c in PAPER.cubes]) + [0.3, 0.0, 0.0])
    assert PAPER.with_cubes([]).p_world_cubes(3.0).shape == (0, 3)


def test_a_scene_at_another_speed_or_with_another_robot_is_a_new_valid_scene_and_the_old_one_is_unchanged():
    before = copy.deepcopy(PAPER.data)
    fast = PAPER.with_speed(0.05)
    assert fast.conveyor.speed == 0.05 and fast.data["conveyor"]["speed"] == 0.05 and fast.source == PAPER.source
    scara = PAPER.with_robot("scara4")
    assert scara.robot.model == "scara4" and scara.data["robot"]["model"] == "scara4"
    assert PAPER.data == before and PAPER.conveyor.speed == 0.03 and PAPER.robot.model == "arm4"
    line = scene_from_dict(copy.deepcopy(LINE2), source="line-2.json")
    with pytest.raises(SceneError) as caught:
        line.with_robot("arm4")
    assert str(caught.value) == "line-2.json: robots: a several-robot line names each robot's model in the file"


def test_a_batch_of_the_cell_has_the_cubes_given_no_feed_and_its_name():
    line = scene_from_dict(copy.deepcopy(LINE2) | {"faults": [{"type": "burst", "at_s": 2, "count": 3}]})
    cube = {"id": "k1", "material": "wood", "xyz": [0.5, 0.28, 0.035], "size": 0.03}  # on line-2's belt
    before = copy.deepcopy(line.data)
    batch = line.with_cubes([cube], name="batch")
    assert batch.data["format"] == "sortcell.scene/2" and batch.data["name"] == "batch" and batch.feed is None
    assert "feed" not in batch.data and batch.data["faults"] == [] and [c.id for c in batch.cubes] == ["k1"]
    assert line.data == before and line.with_cubes([cube]).data["name"] == LINE2["name"]


def test_one_robots_scene_carries_its_placement_track_and_the_line_file_order():
    data = copy.deepcopy(LINE2)
    data["robots"][1]["track"] = {"enter_m": 1.3, "exit_m": 1.5}
    data["shares"] = {"r1": 70, "r2": 30}
    line = scene_from_dict(data, source="line-2.json")
    own = line.for_robot("r2")
    assert own.source == "line-2.json (robot r2)" and own.robot_ids == ("r2",) and own.shares is None
    assert (
        own.data["robot"]["track"] == {"enter_m": 1.3, "exit_m": 1.5}
        and "track" not in line.for_robot("r1").data["robot"]
    )
    assert list(own.data)[:7] == ["format", "name", "description", "robot", "conveyor", "materials", "bins"]
    assert "shares" not in own.data and own.data["bins"] == data["robots"][1]["bins"]
    with pytest.raises(SceneError) as caught:
        line.for_robot("r9")
    assert str(caught.value) == "line-2.json: no robot with id 'r9' (robots: r1, r2)"


def test_a_line_of_fewer_robots_shares_the_stream_in_the_same_proportions():
    data = copy.deepcopy(json.loads((SCENES_DIR / "line-3.json").read_text()))
    data["shares"] = {"r1": 20, "r2": 30, "r3": 50}
    line = scene_from_dict(data, source="line-3.json")
    two = line.with_robots(["r3", "r2"])
    assert two.robot_ids == ("r2", "r3") and two.shares == pytest.approx({"r2": 37.5, "r3": 62.5})
    assert two.data["shares"] == pytest.approx({"r2": 37.5, "r3": 62.5}) and line.shares["r1"] == 20
    none_left = copy.deepcopy(data) | {"shares": {"r1": 100, "r2": 0, "r3": 0}}
    assert "shares" not in scene_from_dict(none_left).with_robots(["r2", "r3"]).data
    little_left = copy.deepcopy(data) | {"shares": {"r1": 99.5, "r2": 0.5, "r3": 0}}
    assert scene_from_dict(little_left).with_robots(["r2", "r3"]).shares == pytest.approx({"r2": 100.0, "r3": 0.0})
    assert PAPER.with_robots(["r1"]) is PAPER


@pytest.mark.parametrize(
    ("robots", "message"),
    [
        (["r1", "r7"], "robots: no robot 'r7' in line-2.json (robots: r1, r2)"),
        ([], "robots: name at least one robot"),
    ],
)
def test_a_line_of_robots_it_does_not_have_is_refused_by_name(robots, message):
    line = scene_from_dict(copy.deepcopy(LINE2), source="line-2.json")
    with pytest.raises(SceneError) as caught:
        line.with_robots(robots)
    assert str(caught.value).endswith(message)


def test_a_cube_or_bin_a_scene_does_not_have_is_refused_by_name():
    assert PAPER.cube_index("c3") == 2 and PAPER.bin_index("metal") == 2 and PAPER.robot.bin_index("wood") == 1
    for ask, message in (
        (lambda: PAPER.cube_index("c99"), f"{PAPER.source}: no cube with id 'c99'"),
        (lambda: PAPER.bin_index("glass"), f"{PAPER.source}: no bin for material 'glass'"),
        (lambda: PAPER.robot.bin_index("glass"), "robot r1: no bin for material 'glass'"),
    ):
        with pytest.raises(SceneError) as caught:
            ask()
        assert str(caught.value) == message


def test_a_grip_succeeds_with_the_odds_given_for_its_robot_and_material_and_surely_otherwise():
    data = copy.deepcopy(LINE2) | {"grip": {"success": {"r1": 0.9, "r2": {"plastic": 0.8}}}}
    grip = scene_from_dict(data).grip
    assert [grip.p_success("r1", m) for m in ("plastic", "metal")] == [0.9, 0.9]
    assert [grip.p_success("r2", m) for m in ("plastic", "metal")] == [0.8, 1.0]


def test_a_label_is_seen_as_its_confusion_row_says_and_otherwise_never():
    detection = load_scene(SCENES_DIR / "line-vision-scara.json").detection
    assert detection.p_seen_as("plastic", "wood") == 0.08 and detection.p_seen_as("plastic", "metal") == 0.0
    assert detection.p_seen_as("metal", "wood") == 0.04 and detection.p_seen_as("wood", "metal") == 0.0
