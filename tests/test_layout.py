"""A line's layout from controls (app.line.layout): what it keeps, where it places robots, what it refuses."""

from __future__ import annotations

import copy
import json
import math
from functools import cache
from typing import Any

import numpy as np
import pytest

from app.errors import SceneError
from app.line.engine import probe_cubes, run_line
from app.line.interlock import reach_poses, reach_stretch
from app.line.layout import LAYOUT_RANGES, camera_range, line_layout
from app.paths import SCENES_DIR
from app.planning.problem import Problem, ProblemSettings
from app.world.scene_file import scene_from_dict
from tests.support.tiers import slow_except


@cache
def _text(name: str) -> str:
    return (SCENES_DIR / name).read_text()


def scene_data(name: str) -> dict[str, Any]:
    """A fresh copy of a scene file's data (so no test can change another's)."""
    return json.loads(_text(name))


@cache
def _layout(models: tuple[str, ...]) -> str:
    speed = 0.1 if "arm4" in models else 0.25  # arm4 reaches no cube at 0.25 m/s; a faster belt runs faster
    return json.dumps(line_layout(scene_data("line.json"), models=list(models), speed=speed))


def layout(models: tuple[str, ...]) -> dict[str, Any]:
    """line.json's belt and feed laid out for `models` (cached)."""
    return json.loads(_layout(models))


@cache
def spans(models: tuple[str, ...]) -> tuple[tuple[float, float], ...]:
    """Each robot's [lo, hi] m along the belt of layout(models), stated without app.line.layout: what the
    engine's probe picks sweep (as app.line.engine._check_reach finds it), widened by its base and its bins'
    corners."""
    scene = scene_from_dict(layout(models))
    out = []
    for r in scene.robots:
        pr = Problem(scene.for_robot(r.id), settings=ProblemSettings(), cubes=probe_cubes(scene), drop_size=0.03)
        stretch = reach_stretch(pr, reach_poses(pr))
        assert stretch is not None, f"{r.id} reaches no part of the belt"
        points = [r.base_xyz] + [bn.center_xyz + bn.size_xyz * [sx, sy, 0] / 2 for bn in r.bins
                                 for sx in (-1, 1) for sy in (-1, 1)]  # fmt: skip
        along = scene.conveyor.along(np.array(points))
        out.append((min(stretch[0], float(along.min())), max(stretch[1], float(along.max()))))
    return tuple(out)


# ------------------------------------------------------------------------------------ what it keeps
@pytest.mark.parametrize("name", ["line.json", "line-2.json", "line-3.json"])
def test_no_arguments_give_the_base_scene_back(name: str) -> None:
    base = scene_data(name)
    out = line_layout(base)
    assert out == base
    assert scene_from_dict(out).data == scene_from_dict(base).data


def test_the_base_is_never_changed() -> None:
    base = scene_data("line.json")
    before = copy.deepcopy(base)
    out = line_layout(base, models=["arm4", "arm4"], speed=0.05, rate_per_s=0.5, mix={"metal": 1}, camera_at_m=0.2)
    assert base == before
    out["conveyor"]["speed"] = 0.9  # nor shares any part with the result
    assert base == before


def test_models_equal_to_the_bases_keep_its_placements_exactly() -> None:
    base = scene_data("line-3.json")
    out = line_layout(base, models=["scara4", "scara4", "gantry4"], speed=0.2)
    assert out["robots"] == base["robots"]
    assert out["conveyor"] | {"speed": 0.25} == base["conveyor"]


def test_a_robot_of_the_bases_model_at_its_place_keeps_it_and_a_new_one_follows() -> None:
    base = scene_data("line-2.json")
    out = line_layout(base, models=["scara4", "scara4", "gantry4"])
    assert out["robots"][:2] == base["robots"]
    assert [r["id"] for r in out["robots"]] == ["r1", "r2", "r3"]
    assert out["robots"][2]["model"] == "gantry4"
    # the gantry keeps its cell's offsets from the belt's centre line (scenes/gantry.json: base 0.4 m
    # to the right of it, bins 0.31 m either side), on line-2's centre line (y = 0.28)
    assert out["robots"][2]["base_xyz"][1] == pytest.approx(0.28 - 0.4)
    assert sorted({round(b["center_xyz"][1], 6) for b in out["robots"][2]["bins"]}) == [-0.03, 0.59]
    assert out["conveyor"]["start_xyz"] == base["conveyor"]["start_xyz"]


def test_a_changed_first_robot_stands_where_its_cell_puts_it() -> None:
    out = line_layout(scene_data("line.json"), models=["scara4"], speed=0.1)
    cell = scene_data("scara.json")
    (robot,) = out["robots"]
    # scara.json: base 0.7 m along its belt and 0.28 m right of its centre line; line.json's belt starts at
    # (-0.45, 0.24) along +x
    assert robot["base_xyz"] == pytest.approx([-0.45 + 0.7, 0.24 - 0.28, 0.0])
    assert np.array([b["center_xyz"] for b in robot["bins"]]) == pytest.approx(
        np.array(
            [[b["center_xyz"][0] + 0.25, b["center_xyz"][1] - 0.04, b["center_xyz"][2]] for b in cell["bins"]]
        )
    )
    scene_from_dict(out)


def test_speed_rate_mix_and_camera_land_in_their_fields_and_the_name_says_so() -> None:
    out = line_layout(
        scene_data("line-2.json"), speed=0.2, rate_per_s=2.0, mix={"plastic": 2, "wood": 1, "metal": 1},
        camera_at_m=0.3,
    )  # fmt: skip
    assert out["conveyor"]["speed"] == 0.2
    assert out["feed"]["rate_per_s"] == 2.0
    assert out["feed"]["mix"] == {"plastic": 0.5, "wood": 0.25, "metal": 0.25}
    assert out["camera"] == {"at_m": 0.3}
    for said in ("0.2 m/s", "2 cubes/s", "plastic 50%", "camera at 0.3 m"):
        assert said in out["name"] and said in out["description"]
    named = line_layout(scene_data("line.json"), models=["scara4", "gantry4"], speed=0.1)["name"]
    assert "2 robots: scara4, gantry4" in named


def test_a_mix_may_leave_a_material_out_and_still_sums_to_one() -> None:
    out = line_layout(scene_data("line.json"), mix={"plastic": 1, "wood": 1, "metal": 1}, rate_per_s=0.05)
    assert sum(out["feed"]["mix"].values()) == pytest.approx(1.0, abs=1e-12)
    out = line_layout(scene_data("line.json"), mix={"plastic": 0, "metal": 3})
    assert out["feed"]["mix"] == {"plastic": 0.0, "metal": 1.0}


# --------------------------------------------------------------------------------- where it places robots
LINES = [(m,) * n for m in ("arm4", "scara4", "gantry4") for n in (1, 2, 4)] + [
    ("scara4", "gantry4"),
    ("gantry4", "arm4", "scara4"),
    ("arm4", "scara4", "gantry4", "arm4"),
]


@pytest.mark.parametrize(
    "models", slow_except(LINES, [("arm4",), ("scara4",), ("arm4", "arm4")]), ids=["-".join(m) for m in LINES]
)
def test_every_layout_loads_runs_and_every_robot_reaches_the_belt(models: tuple[str, ...]) -> None:
    data = layout(models)
    scene = scene_from_dict(data)
    assert [r.model for r in scene.robots] == list(models)
    assert [r.id for r in scene.robots] == [f"r{k + 1}" for k in range(len(models))]
    run = run_line(scene, planner="greedy", count=5, seed=1)  # refuses on reach, bodies and bins
    assert len(run.robots) == len(models)
    assert len(spans(models)) == len(models)  # asserts each robot reaches the belt


@pytest.mark.parametrize(
    "models", slow_except([m for m in LINES if len(m) > 1], [("arm4", "arm4")]), ids=lambda m: "-".join(m)
)
def test_footprints_run_upstream_to_downstream_without_overlapping(models: tuple[str, ...]) -> None:
    found = spans(models)
    for (lo_a, hi_a), (lo_b, hi_b) in zip(found, found[1:], strict=False):
        assert lo_a < hi_a < lo_b < hi_b


LAID_OUT = [m for m in LINES if m != ("arm4",)]  # line.json's own robot is kept, belt and all


@pytest.mark.parametrize(
    "models", slow_except(LAID_OUT, [("scara4",), ("arm4", "arm4")]), ids=["-".join(m) for m in LAID_OUT]
)
def test_the_belt_runs_on_at_least_0_3_m_past_the_last_robots_reach(models: tuple[str, ...]) -> None:
    data = layout(models)
    assert data["conveyor"]["length"] - spans(models)[-1][1] >= 0.3 - 1e-6
    assert data["conveyor"]["length"] >= 1.0  # never shorter than line.json's own belt
    assert data["conveyor"]["start_xyz"] == [-0.45, 0.24, 0.02]  # nor moved


def test_models_the_same_as_the_bases_leave_its_belt_as_it_is() -> None:
    assert layout(("arm4",))["robot"] == scene_data("line.json")["robot"]
    assert layout(("arm4",))["conveyor"] == scene_data("line.json")["conveyor"] | {"speed": 0.1}


def test_a_robot_too_slow_for_the_belt_is_refused_by_name() -> None:
    with pytest.raises(SceneError, match=r"^models: the arm4 reaches no part of the belt at 0\.25 m/s"):
        line_layout(scene_data("line-2.json"), models=["scara4", "arm4"])


# -------------------------------------------------------------------------------------- what it refuses
BAD = [
    ({"models": ["scara4"] * 5}, "models"),
    ({"models": []}, "models"),
    ({"models": "scara4"}, "models"),
    ({"models": ["scara4", "delta9"]}, "models[1]"),
    ({"speed": math.nan}, "speed"),
    ({"speed": math.inf}, "speed"),
    ({"speed": True}, "speed"),
    ({"speed": "0.1"}, "speed"),
    ({"speed": 0.0049}, "speed"),
    ({"speed": 1.0001}, "speed"),
    ({"rate_per_s": 0.0499}, "rate_per_s"),
    ({"rate_per_s": 10.001}, "rate_per_s"),
    ({"rate_per_s": math.nan}, "rate_per_s"),
    ({"mix": {"plastic": -0.1, "wood": 1.1}}, "mix.plastic"),
    ({"mix": {"plastic": 1, "glass": 1}}, "mix"),
    ({"mix": {"plastic": 0, "wood": 0}}, "mix"),
    ({"mix": {"plastic": math.nan}}, "mix.plastic"),
    ({"mix": {}}, "mix"),
    ({"camera_at_m": 1.9 + 1e-6}, "camera_at_m"),
    ({"camera_at_m": -1e-6}, "camera_at_m"),
    ({"camera_at_m": math.nan}, "camera_at_m"),
]


@pytest.mark.parametrize(("kwargs", "field"), BAD, ids=[f"{f}={v!r}" for kw, f in BAD for v in kw.values()])
def test_bad_arguments_are_refused_naming_the_argument_in_one_line(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(SceneError) as info:
        line_layout(scene_data("line-2.json"), **kwargs)
    message = str(info.value)
    assert message.startswith(f"{field}:")
    assert "\n" not in message


@pytest.mark.parametrize(
    "kwargs",
    [
        {"speed": 0.005, "rate_per_s": 0.2},
        {"speed": 1.0},
        {"rate_per_s": 0.05},
        {"rate_per_s": 10.0},
        {"camera_at_m": 0.0},
    ],
    ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items()),
)
def test_the_ends_of_every_range_are_accepted(kwargs: dict[str, Any]) -> None:
    out = line_layout(scene_data("line-2.json"), **kwargs)
    scene_from_dict(out)


def test_the_camera_may_stand_anywhere_on_the_lengthened_belt() -> None:
    out = line_layout(scene_data("line-2.json"), models=["scara4", "scara4", "scara4"], camera_at_m=2.0)
    assert out["camera"]["at_m"] == 2.0 <= camera_range(out)[1] == out["conveyor"]["length"]


def test_a_rate_the_belt_cannot_carry_is_refused_as_rate_per_s() -> None:
    # line.json's belt at 0.03 m/s carries at most 0.03 / 0.021 = 1.43 cubes/s of 20 mm cubes
    line_layout(scene_data("line.json"), rate_per_s=1.4)
    with pytest.raises(SceneError, match="rate_per_s"):
        line_layout(scene_data("line.json"), rate_per_s=1.5)


def test_the_ranges_a_ui_shows_are_the_briefs() -> None:
    assert LAYOUT_RANGES["speed"] == (0.005, 1.0)
    assert LAYOUT_RANGES["rate_per_s"] == (0.05, 10.0)
    assert LAYOUT_RANGES["robots"] == (1, 4)
    assert camera_range(scene_data("line-2.json")) == (0.0, 1.9)


@pytest.mark.parametrize("name", ["scara.json", "paper.json", "gantry.json"])
def test_robots_are_laid_out_on_a_line_only_a_scene_without_a_feed_is_refused_in_one_line(name: str) -> None:
    """A batch cell has no feed to probe the robots' reach with: changing its robots is refused as such (it
    once failed with numpy's own "max() arg is an empty sequence")."""
    base = json.loads((SCENES_DIR / name).read_text())
    with pytest.raises(SceneError, match=r"^models: the base scene has no feed: robots are laid out along a line"):
        line_layout(base, models=["scara4", "scara4"])
