"""Several robots in one scene: robots[] with their own bins, each robot's own scene, and bad lines refused."""

import copy
import json
import subprocess
import sys

import numpy as np
import pytest

from app.errors import SceneError
from app.paths import DATA_ROOT, SCENES_DIR
from app.world.scene_file import load_scene, scene_from_dict

LINE2 = json.loads((SCENES_DIR / "line-2.json").read_text())


def _line2(**changes):
    data = copy.deepcopy(LINE2)
    for key, value in changes.items():
        data[key] = value
    return data


def test_the_two_robot_line_loads_each_robot_with_its_own_bins_in_scene_order():
    sc = load_scene(SCENES_DIR / "line-2.json")
    assert sc.robot_ids == ("r1", "r2")
    assert [r.model for r in sc.robots] == ["scara4", "scara4"]
    assert sc.robots[1].base_xyz.tolist() == [0.7, 0.0, 0.0]
    assert [b.material for b in sc.robots[1].bins] == ["plastic", "wood", "metal"]
    assert sc.robots[1].bins[0].center_xyz.tolist() == pytest.approx([0.96, 0.08, 0.03])


def test_the_three_robot_line_mixes_models():
    sc = load_scene(SCENES_DIR / "line-3.json")
    assert [r.model for r in sc.robots] == ["scara4", "scara4", "gantry4"]


def test_each_robots_own_scene_is_a_valid_single_robot_file_with_every_cube_and_the_belt():
    sc = load_scene(SCENES_DIR / "line-2.json")
    own = sc.for_robot("r2")
    assert "robots" not in own.data and own.data["robot"]["id"] == "r2"
    assert own.data["bins"] == LINE2["robots"][1]["bins"]
    again = scene_from_dict(own.data, source="r2.json")  # valid on its own
    assert again.robot.id == "r2" and np.allclose(again.robot.base_xyz, [0.7, 0.0, 0.0])
    assert again.conveyor.length == sc.conveyor.length and again.feed == sc.feed
    with pytest.raises(SceneError, match="no robot with id 'r9'"):
        sc.for_robot("r9")


def test_a_single_robot_scene_is_robot_r1_and_its_own_scene():
    sc = load_scene(SCENES_DIR / "paper.json")
    assert sc.robot_ids == ("r1",) and sc.for_robot("r1") is sc


def test_a_subset_of_robots_is_the_same_line_with_fewer_robots():
    sc = load_scene(SCENES_DIR / "line-3.json").with_robots(["r1", "r3"])
    assert sc.robot_ids == ("r1", "r3")
    with pytest.raises(SceneError, match="^robots: no robot 'x'"):
        sc.with_robots(["x"])


def _bad(data, match):
    with pytest.raises(SceneError, match=match):
        scene_from_dict(data, source="bad.json")


def test_duplicate_robot_ids_are_refused():
    data = _line2()
    data["robots"][1]["id"] = "r1"
    _bad(data, r"robots\[1\]\.id: duplicate robot id \"r1\"")


def test_an_unknown_model_is_refused_naming_the_robot():
    data = _line2()
    data["robots"][1]["model"] = "ur5"
    _bad(data, r"robots\[1\]\.model")


def test_a_robot_with_no_bins_is_refused():
    data = _line2()
    data["robots"][0]["bins"] = []
    _bad(data, r"robots\[0\]\.bins")


def test_a_bin_for_an_unknown_material_is_refused():
    data = _line2()
    data["robots"][1]["bins"][2]["material"] = "glass"
    _bad(data, r"robots\[1\]\.bins\[2\]\.material: unknown material \"glass\"")


def test_a_robot_without_a_bin_for_a_material_the_line_carries_is_refused():
    data = _line2()
    data["robots"][1]["bins"] = data["robots"][1]["bins"][:2]
    _bad(data, r"robots\[1\]\.bins: robot r2 has no bin for \"metal\"")


def test_more_than_four_robots_are_refused():
    data = _line2()
    extra = []
    for n in range(3):
        r = copy.deepcopy(data["robots"][1])
        r["id"] = f"x{n}"
        shift = 0.7 * (n + 2)
        r["base_xyz"] = [shift, 0.0, 0.0]
        for b in r["bins"]:
            b["center_xyz"][0] += shift - 0.7
        extra.append(r)
    data["robots"] += extra
    _bad(data, r"robots")


def test_bins_of_two_robots_may_not_overlap():
    data = _line2()
    data["robots"][1]["bins"][0]["center_xyz"] = [0.1, -0.25, 0.03]  # onto r1's metal bin
    _bad(
        data,
        r"robots\[1\]\.bins\[0\]\.center_xyz: the plastic bin overlaps the metal bin \(robots\[0\]\.bins\[2\]\)",
    )


def test_robots_and_a_top_level_robot_together_are_refused():
    data = _line2(robot={"model": "scara4", "base_xyz": [0, 0, 0], "base_yaw": 0.0})
    _bad(data, "robot: a scene with robots")


def test_robots_need_format_2():
    data = _line2(format="sortcell.scene/1")
    del data["feed"], data["camera"]
    data["cubes"] = [{"id": "c1", "material": "wood", "xyz": [0.0, 0.28, 0.0325], "size": 0.025}]
    _bad(data, "robots: a sortcell.scene/1 file has one robot")


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (lambda d: d["robots"][1].update(id="r1"), "duplicate robot id"),
        (lambda d: d["robots"][0].update(model="nosuchrobot"), "robots[0].model"),
        (lambda d: d["robots"][0].update(bins=[]), "robots[0].bins"),
    ],
)
def test_the_cli_refuses_a_bad_line_in_one_line_with_exit_2(tmp_path, change, says):
    data = _line2()
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    out = subprocess.run(
        [sys.executable, "-m", "app", "line", "--scene", str(path), "--count", "3"],
        capture_output=True, text=True, cwd=DATA_ROOT, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert says in out.stderr and len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_plan_refuses_a_several_robot_scene_and_points_to_line(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "app", "plan", "--scene", str(SCENES_DIR / "line-2.json")],
        capture_output=True, text=True, cwd=DATA_ROOT, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2 and "sortcell line" in out.stderr and "Traceback" not in out.stderr
