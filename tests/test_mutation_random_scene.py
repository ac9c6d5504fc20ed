"""Random paper-like scenes held to their docstring, numbers worked by hand: the belt lengthened upstream by
what n cubes need beyond the nine-cube stretch, every cube on its stretch and across the whole usable width,
apart by 1.5 cube sizes, numbered downstream first, on whole hundredths of a millimetre; the template left as
it was; the cell that suits each robot; and every refusal word for word (written to kill mutants of
app/world/random_scene.py; docs/benchmarks.md, "Mutation testing")."""

from __future__ import annotations

import copy
import itertools
import math

import numpy as np
import pytest

from app.errors import SceneError
from app.paths import ROBOTS_DIR, SCENES_DIR
from app.world.random_scene import cell_for, random_scene_dict
from app.world.scene_file import load_scene

PAPER = load_scene(SCENES_DIR / "paper.json")  # belt from x = -0.45 m, 1 m long, 0.16 m wide, along +x


def _along_across(data: dict) -> np.ndarray:
    """(N, 2) m: each cube's centre along the template's belt from its start, and across it (+ to the left)."""
    start = np.asarray(PAPER.conveyor.start_xyz)
    return np.array([[c["xyz"][0] - start[0], c["xyz"][1] - start[1]] for c in data["cubes"]])


@pytest.mark.parametrize(("n", "extra"), [(1, 0.0), (9, 0.0), (20, 11 * 0.035), (200, 191 * 0.035)])
def test_the_belt_grows_upstream_by_what_the_cubes_need_beyond_nine(n, extra):
    """The paper's cell gives 35 mm of belt a cube; the stretch of nine ends 17.5 mm + 9 x 35 mm from the belt's
    start, so n cubes lengthen it upstream by (n - 9) x 35 mm when that is positive."""
    data = random_scene_dict(seed=3, n_cubes=n, template=PAPER)
    assert data["conveyor"]["start_xyz"] == pytest.approx([-0.45 - extra, 0.24, 0.02], abs=1e-9)
    assert data["conveyor"]["length"] == pytest.approx(1.0 + extra, abs=1e-9)
    along = _along_across(data)[:, 0]  # from the template's belt start: upstream of it is negative
    end = 0.0175 + 9 * 0.035
    assert len(along) == n and along.max() <= end + 1e-5 and along.min() >= end - n * 0.035 - 1e-5


def test_two_hundred_cubes_fill_the_usable_width_keep_apart_and_are_numbered_downstream_first():
    data = random_scene_dict(seed=5, n_cubes=200, template=PAPER)
    ac = _along_across(data)
    half = 0.16 / 2 - 0.025 / 2 - 0.002  # the belt's half width less half a cube and 2 mm
    assert np.abs(ac[:, 1] - 0.0).max() <= half + 1e-5
    assert ac[:, 1].max() > 0.9 * half and ac[:, 1].min() < -0.9 * half  # the whole width is used
    gaps = [math.dist(p, q) for p, q in itertools.combinations(ac.tolist(), 2)]
    assert min(gaps) >= 1.5 * 0.025 - 2e-5
    assert [c["id"] for c in data["cubes"]] == [f"c{k}" for k in range(1, 201)]
    assert np.all(np.diff(ac[:, 0]) <= 0)  # c1 furthest downstream: it arrives first
    for cube in data["cubes"]:
        assert cube["size"] == 0.025 and cube["xyz"][2] == pytest.approx(0.02 + 0.0125, abs=1e-12)
        assert all(round(x, 5) == x for x in cube["xyz"])  # whole hundredths of a millimetre
    assert {c["material"] for c in data["cubes"]} == {"plastic", "wood", "metal"}


def test_a_scene_is_named_for_its_seed_and_count_and_leaves_its_template_as_it_was():
    before = copy.deepcopy(PAPER.data)
    data = random_scene_dict(seed=7, n_cubes=4, robot="scara4", template=PAPER)
    assert PAPER.data == before
    assert data["name"] == "random-s7-n4"
    assert data["description"] == "Random paper-like scene: seed 7, 4 cubes, cell of paper."
    assert data["robot"]["model"] == "scara4" and data["conveyor"]["length"] == 1.0
    mine = random_scene_dict(seed=7, n_cubes=4, robot=str(ROBOTS_DIR / "arm4"), template=PAPER)
    assert mine["robot"]["model"] == str(ROBOTS_DIR / "arm4")
    assert random_scene_dict(seed=7, n_cubes=4, template=PAPER)["robot"]["model"] == "arm4"


def test_each_robot_gets_its_own_cell_and_its_belt_per_cube():
    assert cell_for("arm4") == SCENES_DIR / "paper.json"
    assert cell_for("scara4") == SCENES_DIR / "scara.json"
    assert cell_for("gantry4") == SCENES_DIR / "gantry.json"
    assert cell_for(None) == SCENES_DIR / "paper.json"
    assert cell_for(str(ROBOTS_DIR / "scara4")) == SCENES_DIR / "paper.json"  # a folder keeps the paper's cell
    scara = load_scene(SCENES_DIR / "scara.json")
    data = random_scene_dict(seed=1, n_cubes=12, robot="scara4")
    assert data["conveyor"]["length"] == pytest.approx(scara.conveyor.length + 3 * 0.04, abs=1e-9)
    wider = random_scene_dict(seed=1, n_cubes=12, robot="scara4", spacing=0.05)
    assert wider["conveyor"]["length"] == pytest.approx(scara.conveyor.length + 3 * 0.05, abs=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"seed": -1, "n_cubes": 3}, "seed must be 0 or more, got -1"),
        ({"seed": 1, "n_cubes": 0}, "n_cubes must be at least 1, got 0"),
        ({"seed": 1, "n_cubes": 201}, "n_cubes must be at most 200, got 201"),
        ({"seed": 1, "n_cubes": 3, "spacing": 0.0}, "spacing must be positive, got 0.0"),
        ({"seed": 1, "n_cubes": 5, "spacing": 1e-5}, "n_cubes=5: cannot place that many cubes without overlap"),
    ],
)
def test_what_no_scene_can_be_made_of_is_refused_in_words_that_name_it(kwargs, message):
    with pytest.raises(SceneError) as caught:
        random_scene_dict(template=PAPER, **kwargs)
    assert str(caught.value) == message


def test_the_same_seed_gives_the_scene_it_always_gave():
    """Seed 3's twenty cubes in the paper's cell as the generator makes them on 2026-12-25 (the first, furthest
    downstream, and the last): a change here changes every random scene the docs' figures stand on."""
    cubes = random_scene_dict(seed=3, n_cubes=20)["cubes"]
    assert cubes[0] == {"id": "c1", "material": "wood", "xyz": [-0.14245, 0.2562, 0.0325], "size": 0.025}
    assert cubes[-1] == {"id": "c20", "material": "wood", "xyz": [-0.81646, 0.30202, 0.0325], "size": 0.025}
