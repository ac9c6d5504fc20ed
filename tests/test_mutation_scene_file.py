"""The planner's scene-file loader held to its exact refusals, its limits on both sides and the values it reads:
each case starts from a real scene of scenes/, makes one edit (a few where one limit needs two fields to reach),
and checks the refusal's whole text or the loaded Scene's fields against the numbers of the file (written to
kill mutants of app/world/scene_file.py; docs/benchmarks.md, "Mutation testing")."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from app.errors import SceneError
from app.paths import ROBOTS_DIR, SCENES_DIR
from app.world.scene import Feed, Material, Track
from app.world.scene_file import color_rgb, scene_from_dict

SCENES = {
    name: json.loads((SCENES_DIR / f"{name}.json").read_text())
    for name in ("line-2", "paper", "line", "line-vision")
}
DELETE = object()  # an edit's value that removes the field

# paper.json's first two cubes (plastic, 25 mm) and belt: start (-0.45, 0.24, 0.02), along +x, 1 m x 0.16 m.
C1 = {"id": "c1", "material": "plastic", "xyz": [-0.12958, 0.26945, 0.0325], "size": 0.025}
C2 = {"id": "c2", "material": "plastic", "xyz": [-0.17177, 0.22811, 0.0325], "size": 0.025}
GLASS = {"value": 1, "color": "grey"}  # a material of no bin
WIDE_BIN = {"material": "plastic", "center_xyz": [0.207, -0.5, 0.08], "size_xyz": [0.16, 0.16, 0.16]}  # for 16 cm


def _belt_wide(size: float) -> list[tuple[str, object]]:
    """paper.json with one plastic cube of `size` on the belt's centre line and a plastic bin 16 cm wide."""
    cube = {"id": "c1", "material": "plastic", "xyz": [0.3, 0.24, 0.02 + size / 2], "size": size}
    return [("cubes", [cube]), ("bins.0", WIDE_BIN)]


def _set(data: dict, path: str, value) -> None:
    """Set (or, with DELETE, remove) the field at a dotted path; a number names a list item."""
    *parents, last = path.split(".")
    node = data
    for key in parents:
        node = node[int(key)] if isinstance(node, list) else node[key]
    key = int(last) if isinstance(node, list) else last
    if value is DELETE:
        del node[key]
    else:
        node[key] = copy.deepcopy(value)


def _load(scene: str, *edits: tuple[str, object], **kwargs):
    data = copy.deepcopy(SCENES[scene])
    for path, value in edits:
        _set(data, path, value)
    return scene_from_dict(data, source="s.json", **kwargs)


def _refusal(scene: str, *edits: tuple[str, object]) -> str:
    with pytest.raises(SceneError) as caught:
        _load(scene, *edits)
    return str(caught.value)


def _moved(cube: dict, **changes) -> dict:
    out = copy.deepcopy(cube)
    out.update(changes)
    return out


# ------------------------------------------------------------------------------------------ refusals
REFUSALS = [
    # _check_format: a /1 file has none of the /2 fields
    (
        "paper",
        [("feed", SCENES["line-2"]["feed"])],
        "feed: a sortcell.scene/1 file has no feed (use sortcell.scene/2)",
    ),
    ("paper", [("camera", {"at_m": 0.1})], "camera: a sortcell.scene/1 file has no camera (use sortcell.scene/2)"),
    ("paper", [("faults", [])], "faults: a sortcell.scene/1 file has no faults (use sortcell.scene/2)"),
    ("paper", [("grip", {"success": 0.9})], "grip: a sortcell.scene/1 file has no grip (use sortcell.scene/2)"),
    (
        "paper",
        [("sorting", {"picking": "expected"})],
        "sorting: a sortcell.scene/1 file has no sorting (use sortcell.scene/2)",
    ),
    # _robot_entries
    (
        "paper",
        [("robots", SCENES["line-2"]["robots"])],
        "robots: a sortcell.scene/1 file has one robot (use sortcell.scene/2)",
    ),
    (
        "line-2",
        [("robot", SCENES["paper"]["robot"])],
        "robot: a scene with robots gives each its placement and bins, not robot",
    ),
    (
        "line-2",
        [("bins", SCENES["paper"]["bins"])],
        "bins: a scene with robots gives each its placement and bins, not bins",
    ),
    ("line-2", [("robots.1.id", "r1")], 'robots[1].id: duplicate robot id "r1"'),
    # _conveyor
    (
        "line-2",
        [("conveyor.direction", [1.0, 0.0, 0.5])],
        "conveyor.direction: the belt must be horizontal (z component 0)",
    ),
    (
        "paper",
        [("conveyor.length", 4.0), ("conveyor.speed", 0.001)],
        "conveyor.speed: a cube rides the 4 m belt for 4000 s at 0.001 m/s, more than the 3600 s a cycle may last "
        "(length / speed)",
    ),
    (
        "paper",
        [("conveyor.length", 3.601), ("conveyor.speed", 0.001)],
        "conveyor.speed: a cube rides the 3.601 m belt for 3601 s at 0.001 m/s, more than the 3600 s a cycle may "
        "last (length / speed)",
    ),
    # _materials
    (
        "paper",
        [("materials.wood.color", "#zzzzzz")],
        'materials.wood.color: unknown colour "#zzzzzz" (use a name or #rrggbb)',
    ),
    # _robots: bins
    ("line-2", [("robots.1.bins.0.material", "glass")], 'robots[1].bins[0].material: unknown material "glass"'),
    (
        "line-2",
        [("robots.0.bins.1.material", "plastic")],
        'robots[0].bins[1].material: a second bin for "plastic"',
    ),
    (
        "paper",
        [("bins.1.center_xyz", [0.197, -0.075, 0.03])],
        "bins[1].center_xyz: the wood bin overlaps the plastic bin (bins[0])",
    ),
    (
        "line-2",
        [("robots.1.bins.2.center_xyz", [0.05, -0.25, 0.03])],
        "robots[1].bins[2].center_xyz: the metal bin overlaps the metal bin (robots[0].bins[2])",
    ),
    # _track
    (
        "line-2",
        [("robots.1.track", {"enter_m": 1.5, "exit_m": 1.5})],
        "robots[1].track.exit_m: 1.5 m is not downstream of enter_m (1.5 m): a window closes after it opens",
    ),
    (
        "line-2",
        [("robots.1.track", {"enter_m": 1.9, "exit_m": 2.0})],
        "robots[1].track.enter_m: 1.9 m is past the belt's end (1.9 m)",
    ),
    # _shares
    ("line-2", [("shares", {"r1": 70, "r3": 30})], 'shares.r3: no robot "r3" in the scene (robots: r1, r2)'),
    ("line-2", [("shares", {"r2": 100})], 'shares: no share for robot "r1" (give every robot its percent)'),
    ("line-2", [("shares", {"r1": 70, "r2": 40})], "shares: the percentages sum to 110, not 100"),
    # _binned_materials: each robot of a line bins every material carried, by the feed or as a cube
    (
        "line-2",
        [("robots.1.bins.2", DELETE)],
        'robots[1].bins: robot r2 has no bin for "metal" (each robot of a line has a bin for every material it '
        "carries)",
    ),
    (  # of two missing, the first by name
        "line-2",
        [("robots.1.bins", SCENES["line-2"]["robots"][1]["bins"][:1])],
        'robots[1].bins: robot r2 has no bin for "metal" (each robot of a line has a bin for every material it '
        "carries)",
    ),
    (
        "line-2",
        [
            ("feed.mix", {"plastic": 0.7, "wood": 0.3, "metal": 0}),
            ("cubes", [{"id": "m1", "material": "metal", "xyz": [0.0, 0.28, 0.0325], "size": 0.025}]),
            ("robots.1.bins.2", DELETE),
        ],
        'robots[1].bins: robot r2 has no bin for "metal" (each robot of a line has a bin for every material it '
        "carries)",
    ),
    # _cubes
    ("paper", [("cubes.1.id", "c1")], 'cubes[1].id: duplicate cube id "c1"'),
    ("paper", [("cubes.0.material", "glass")], 'cubes[0].material: unknown material "glass"'),
    (
        "paper",
        [("materials.glass", GLASS), ("cubes.0.material", "glass")],
        'cubes[0].material: no bin for material "glass"',
    ),
    ("paper", _belt_wide(0.161), 'cubes[0].size: cube "c1" (0.161 m) is wider than the belt (0.16 m)'),
    # _check_on_belt (a /1 file: no cube upstream of the belt's start)
    (
        "paper",
        [("cubes.0.xyz", [-0.46, 0.26945, 0.0325])],
        'cubes[0].xyz: cube "c1" is not on the belt (-0.010 m along a 1 m belt)',
    ),
    (
        "paper",
        [("cubes.0.xyz", [0.56, 0.26945, 0.0325])],
        'cubes[0].xyz: cube "c1" is not on the belt (1.010 m along a 1 m belt)',
    ),
    (
        "paper",
        [("cubes.0.xyz", [-0.12958, 0.31, 0.0325])],
        'cubes[0].xyz: cube "c1" hangs over the belt\'s edge (+0.070 m from its centre line)',
    ),
    (
        "paper",
        [("cubes.0.xyz", [-0.12958, 0.17, 0.0325])],
        'cubes[0].xyz: cube "c1" hangs over the belt\'s edge (-0.070 m from its centre line)',
    ),
    (
        "paper",
        [("cubes.0.xyz", [-0.12958, 0.26945, 0.04])],
        'cubes[0].xyz: cube "c1" does not rest on the belt (z must be 0.0325)',
    ),
    # _check_no_overlap
    (
        "paper",
        [("cubes", [C1, _moved(C1, id="c2", xyz=[-0.10958, 0.26945, 0.0325])])],
        'cubes[1].xyz: cube "c2" overlaps cube "c1"',
    ),
    (
        "paper",
        [("cubes", [C1, C2, _moved(C2, id="c10", xyz=[-0.17177, 0.23811, 0.0325])])],
        'cubes[2].xyz: cube "c10" overlaps cube "c2"',
    ),
    # _check_bin_openings: the feed's largest cube (30 mm) must fit every bin of a material it brings
    (
        "line-2",
        [("robots.0.bins.0.size_xyz", [0.025, 0.1, 0.06])],
        "robots[0].bins[0].size_xyz: the plastic bin's opening (0.025 x 0.1 m) is narrower than its largest cube "
        "(0.03 m)",
    ),
    (
        "paper",
        [("bins.1.size_xyz", [0.1, 0.02, 0.06])],
        "bins[1].size_xyz: the wood bin's opening (0.1 x 0.02 m) is narrower than its largest cube (0.025 m)",
    ),
    # _check_clear_of_belt: paper's plastic bin (0.1 m square) moved 1 cm onto each side of the belt, or under it
    (
        "paper",
        [("bins.0.center_xyz", [0.207, 0.12, 0.03])],
        "bins[0].center_xyz: the plastic bin overlaps the belt",
    ),
    (
        "paper",
        [("bins.0.center_xyz", [0.207, 0.36, 0.03])],
        "bins[0].center_xyz: the plastic bin overlaps the belt",
    ),
    (
        "paper",
        [("bins.0.center_xyz", [-0.49, 0.24, 0.03])],
        "bins[0].center_xyz: the plastic bin overlaps the belt",
    ),
    (
        "paper",
        [("bins.0.center_xyz", [0.59, 0.24, 0.03])],
        "bins[0].center_xyz: the plastic bin overlaps the belt",
    ),
    (
        "paper",
        [("bins.0.center_xyz", [0.207, 0.24, -0.5])],
        "bins[0].center_xyz: the plastic bin overlaps the belt",
    ),
    (
        "line-2",
        [("robots.1.bins.0.center_xyz", [0.96, 0.2, 0.03])],
        "robots[1].bins[0].center_xyz: the plastic bin overlaps the belt",
    ),
    # _feed and _range (line-2's belt: 0.16 m wide, 0.25 m/s; its feed 20-30 mm, within 5 cm of the centre line)
    (
        "line-2",
        [("feed.mix", {"plastic": 0.5, "wood": 0.3, "metal": 0.2, "glass": 0})],
        'feed.mix.glass: unknown material "glass"',
    ),
    ("line-2", [("feed.mix.metal", 0.3)], "feed.mix: the shares sum to 1.1, not 1"),
    ("line-2", [("feed.size_m", [0.0201, 0.0209])], "feed.size_m: [0.0201, 0.0209] holds no whole millimetre"),
    (
        "line-2",
        [("feed.lateral_m", [0.0001, 0.0009])],
        "feed.lateral_m: [0.0001, 0.0009] holds no whole millimetre",
    ),
    # both ends round to 20 mm, so only the order of the ends refuses it
    (
        "line-2",
        [("feed.size_m", [0.02, 0.02 - 5e-13])],
        "feed.size_m: [0.02, 0.02]: the low end is above the high end",
    ),
    (
        "line-2",
        [("feed.size_m", [0.03, 0.02])],
        "feed.size_m: [0.03, 0.02]: the low end is above the high end",
    ),
    (
        "line-2",
        [("feed.lateral_m", [0.05, -0.05])],
        "feed.lateral_m: [0.05, -0.05]: the low end is above the high end",
    ),
    (
        "line-2",
        [("feed.size_m", [0.02, 0.17])],
        "feed.size_m: [0.02, 0.17]: sizes must lie in [0.005, 0.16] m (the belt's width)",
    ),
    (
        "line-2",
        [("feed.lateral_m", [-0.05, 0.067])],
        "feed.lateral_m: [-0.05, 0.067]: a cube of 0.03 m must keep within 0.0660 m of the belt's centre line",
    ),
    (
        "line-2",
        [("feed.lateral_m", [-0.067, 0.05])],
        "feed.lateral_m: [-0.067, 0.05]: a cube of 0.03 m must keep within 0.0660 m of the belt's centre line",
    ),
    (
        "line-2",
        [("feed.rate_per_s", 12.0)],
        "feed.rate_per_s: 12 cubes/s cannot enter a 0.25 m/s belt one after another (at most 11.9 cubes/s of "
        "0.02 m with 1 mm between them)",
    ),
    # _confusion: a row without its own entry may sum to 1 + CONFUSION_TOL, no more
    (
        "line-vision",
        [("camera.detection.confusion.plastic", {"wood": 0.5, "metal": 0.500000002})],
        "camera.detection.confusion.plastic: sums to 1.000000002, not 1",
    ),
    # _check_fault_fields: a fault of an unknown type (the schema's) does not stop the next one being read
    (
        "line-2",
        [("faults", [{"type": "nosuch"}, {"type": "belt-stop", "from_s": 1, "to_s": 2, "robot": "r1"}])],
        "faults[1].robot: not a field of a belt-stop fault (its fields: type, from_s, to_s)",
    ),
    # _check_finite: the field is named by its path
    ("line-2", [("conveyor.start_xyz.0", math.nan)], "conveyor.start_xyz[0]: must be a finite number"),
    ("line-2", [("robots.1.base_yaw", math.nan)], "robots[1].base_yaw: must be a finite number"),
]


@pytest.mark.parametrize(("scene", "edits", "message"), REFUSALS)
def test_a_scene_broken_by_one_edit_is_refused_with_its_exact_words(scene, edits, message):
    assert _refusal(scene, *edits) == f"s.json: {message}"


def test_a_refusal_without_a_source_names_the_scene():
    data = copy.deepcopy(SCENES["line-2"])
    data["robots"][1]["id"] = "r1"
    with pytest.raises(SceneError) as caught:
        scene_from_dict(data)
    assert str(caught.value) == '<scene>: robots[1].id: duplicate robot id "r1"'


def test_a_scene_that_is_not_an_object_is_the_schemas_to_refuse():
    with pytest.raises(SceneError) as caught:
        scene_from_dict([], source="s.json")
    assert str(caught.value) == "s.json: (top level): must be an object, got an empty array"


# ------------------------------------------------------------------------------------------ accepted at the limits
ACCEPTED = [
    # _conveyor: a direction of norm exactly 1e-9 is not the zero vector; a belt ridden exactly 3600 s
    ("paper", [("conveyor.direction", [1e-9, 0.0, 0.0])]),
    ("paper", [("conveyor.length", 3.6), ("conveyor.speed", 0.001)]),
    # _robots: two bins side by side, touching
    ("paper", [("bins.1.center_xyz", [0.107, -0.075, 0.03])]),
    # ... and their centres 0.1 m less the check's 1e-9 m slack apart, exactly so in floating point
    ("paper", [("bins.1.center_xyz", [0.10700000099999998, -0.075, 0.03])]),
    # _track: a window 1 mm long, and one opening 1 mm before the belt's end
    ("line-2", [("robots.1.track", {"enter_m": 1.5, "exit_m": 1.501})]),
    ("line-2", [("robots.1.track", {"enter_m": 1.899, "exit_m": 2.0})]),
    # _check_clear_of_belt: 1 cm clear of each side, past the belt's end on its centre line, or below it
    ("paper", [("bins.0.center_xyz", [0.207, 0.10, 0.03])]),
    ("paper", [("bins.0.center_xyz", [0.207, 0.38, 0.03])]),
    ("paper", [("bins.0.center_xyz", [-0.51, 0.24, 0.03])]),
    ("paper", [("bins.0.center_xyz", [0.61, 0.24, 0.03])]),
    ("paper", [("bins.0.center_xyz", [0.8, 0.24, 0.03])]),
    ("paper", [("bins.0.center_xyz", [0.207, 0.24, -0.55])]),
    ("paper", [("bins.0.center_xyz", [0.207, 0.24, -1.0])]),
    # ... and touching it exactly: at its start, at its end, the top level with the limit 0.5 m below the belt
    ("paper", [("bins.0.center_xyz", [-0.5, 0.24, 0.03])]),
    ("paper", [("bins.0.center_xyz", [0.6, 0.24, 0.03])]),
    ("paper", [("bins.0.center_xyz", [0.207, 0.24, -0.51])]),
    # _check_bin_openings: only the opening counts (a bin lower than its cubes), and only cubes of its material
    ("paper", [("bins.0.size_xyz", [0.1, 0.1, 0.02])]),
    (
        "paper",
        [
            ("cubes", [C1, {"id": "m1", "material": "metal", "xyz": [0.3, 0.24, 0.045], "size": 0.05}]),
            ("bins.1.size_xyz", [0.03, 0.03, 0.06]),
        ],
    ),
    # ... and a feed's cubes only in the bins of the materials it brings
    ("line-2", [("feed.mix", {"plastic": 0.5, "wood": 0.5}), ("robots.0.bins.2.size_xyz", [0.02, 0.02, 0.06])]),
    (
        "line-2",
        [
            ("feed.mix", {"plastic": 0.5, "wood": 0.5, "metal": 0}),
            ("robots.0.bins.2.size_xyz", [0.02, 0.02, 0.06]),
        ],
    ),
    # _binned_materials: a material the feed never brings needs no bin on every robot
    ("line-2", [("feed.mix", {"plastic": 0.7, "wood": 0.3, "metal": 0}), ("robots.1.bins.2", DELETE)]),
    # _cubes: a cube as wide as the belt
    ("paper", _belt_wide(0.16)),
    # _check_on_belt: a cube of a /1 file at the belt's very start, 0.5 mm past its end, 1.5 mm inside the edge
    ("paper", [("cubes.0.xyz", [-0.45, 0.26945, 0.0325])]),
    ("paper", [("cubes.0.xyz", [0.5505, 0.26945, 0.0325])]),
    ("paper", [("cubes.0.xyz", [-0.12958, 0.308, 0.0325])]),
    ("paper", [("cubes.0.xyz", [-0.12958, 0.172, 0.0325])]),
    # ... and exactly at the limits (length + ON_BELT_TOL; half the width - half the cube + ON_BELT_TOL), so in
    # floating point
    ("paper", [("cubes.0.xyz", [0.5509999999999999, 0.26945, 0.0325])]),
    ("paper", [("cubes.0.xyz", [-0.12958, 0.3085, 0.0325])]),
    ("paper", [("cubes.0.xyz", [-0.12958, 0.17149999999999999, 0.0325])]),
    # _check_no_overlap: two cubes touching along the belt, and across it
    ("paper", [("cubes", [C1, _moved(C1, id="c2", xyz=[-0.10458, 0.26945, 0.0325])])]),
    ("paper", [("cubes", [C1, _moved(C1, id="c2", xyz=[-0.12958, 0.24445, 0.0325])])]),
    # _feed and _range: the smallest size, a lateral range out to its limit (0.16 / 2 - 0.03 / 2 + ON_BELT_TOL),
    # ranges with an end off the millimetre grid that still hold a whole millimetre
    ("line-2", [("feed.size_m", [0.005, 0.03])]),
    ("line-2", [("feed.lateral_m", [-0.066, 0.066])]),
    ("line-2", [("feed.size_m", [0.02, 0.0305])]),
    ("line-2", [("feed.size_m", [0.0295, 0.03])]),
    ("line-2", [("feed.size_m", [0.0195, 0.03])]),
    # the rate exactly what the belt carries: speed over (the smallest cube + 1 mm); and 10 cubes/s, more than a
    # belt of only the largest cubes could take (0.25 / 0.031) but not the smallest
    ("line-2", [("feed.rate_per_s", 0.25 / (0.02 + 0.001))]),
    ("line-2", [("feed.rate_per_s", 10.0)]),
    # _feed: a material of no bin that the feed never brings
    ("line", [("materials.glass", GLASS), ("feed.mix", {"plastic": 0.5, "wood": 0.3, "metal": 0.2, "glass": 0})]),
    # _confusion: a row without its own entry summing to exactly 1 + CONFUSION_TOL (its own entry then 0)
    ("line-vision", [("camera.detection.confusion.plastic", {"wood": 0.5, "metal": 0.500000001})]),
    # _confusion: a label of no bin that the camera never gives
    (
        "line-vision",
        [("materials.glass", GLASS), ("camera.detection.confusion.plastic", {"wood": 0.08, "glass": 0})],
    ),
]


@pytest.mark.parametrize(("scene", "edits"), ACCEPTED)
def test_a_scene_at_a_limit_is_accepted(scene, edits):
    assert _load(scene, *edits).name == scene


def test_the_confusion_rows_are_filled_in_the_scenes_order_of_materials():
    scene = _load("line-vision", ("camera.detection.confusion.metal", {"wood": 0.04, "metal": 0.96}))
    confusion = scene.camera.detection.confusion
    assert list(confusion) == ["plastic", "wood", "metal"]
    assert confusion["plastic"] == pytest.approx({"plastic": 0.92, "wood": 0.08, "metal": 0.0})
    assert confusion["metal"] == {"plastic": 0.0, "wood": 0.04, "metal": 0.96}
    edge = _load("line-vision", ("camera.detection.confusion.plastic", {"wood": 0.5, "metal": 0.500000001}))
    assert edge.camera.detection.confusion["plastic"] == {"plastic": 0.0, "wood": 0.5, "metal": 0.500000001}


def test_a_feed_of_a_single_robot_line_needs_a_bin_for_what_it_brings():
    mix = {"plastic": 0.4, "wood": 0.3, "metal": 0.2, "glass": 0.1}
    message = _refusal("line", ("materials.glass", GLASS), ("feed.mix", mix))
    assert message == 's.json: feed.mix.glass: no bin for material "glass"'


def test_a_confusion_sending_a_carried_cube_to_a_label_of_no_bin_is_refused():
    row = {"wood": 0.08, "glass": 0.01}
    message = _refusal("line-vision", ("materials.glass", GLASS), ("camera.detection.confusion.plastic", row))
    assert message == 's.json: camera.detection.confusion.plastic.glass: no bin for material "glass"'


# ------------------------------------------------------------------------------------------ values read
def test_the_feed_holds_the_files_numbers():
    feed = _load("line-2", ("feed.seed", 42)).feed
    assert feed == Feed(
        rate_per_s=3.0,
        mix={"plastic": 0.5, "wood": 0.3, "metal": 0.2},
        lateral_m=(-0.05, 0.05),
        size_m=(0.02, 0.03),
        seed=42,
    )
    assert _load("line-2", ("feed.size_m", [0.02, 0.0305])).feed.size_m == (0.02, 0.0305)
    assert _load("line-2", ("feed.lateral_m", [-0.066, 0.066])).feed.lateral_m == (-0.066, 0.066)


def test_the_shares_are_held_by_robot_in_the_scenes_order():
    scene = _load("line-2", ("shares", {"r2": 30, "r1": 70}))
    assert list(scene.shares.items()) == [("r1", 70.0), ("r2", 30.0)]
    assert _load("line-2").shares is None


def test_a_track_is_held_for_its_robot_only():
    scene = _load("line-2", ("robots.1.track", {"enter_m": 1.3, "exit_m": 1.5}))
    assert scene.robots[1].track == Track(enter_m=1.3, exit_m=1.5)
    assert scene.robots[0].track is None


def test_a_single_robots_id_defaults_to_r1():
    assert [r.id for r in _load("paper").robots] == ["r1"]
    assert [r.id for r in _load("paper", ("robot.id", "arm")).robots] == ["arm"]


def test_the_scene_keeps_its_name_value_unit_and_materials():
    scene = _load("line-2", ("value_unit", "EUR"), ("materials.wood.color", "#123456"))
    assert (scene.name, scene.value_unit) == ("line-2", "EUR")
    assert _load("line-2").value_unit == "points"
    assert scene.materials["wood"] == Material(
        name="wood", value=2.0, color="#123456", rgb=(0x12 / 255, 0x34 / 255, 0x56 / 255)
    )
    assert scene.materials["plastic"].rgb == (0.18, 0.70, 0.25)  # "green"


def test_integer_coordinates_are_held_as_floats():
    scene = _load(
        "paper", ("robot.base_xyz", [0, 0, 0]), ("bins.1.center_xyz", [0, -1, 0]), ("bins.1.size_xyz", [1, 1, 1])
    )
    assert scene.robots[0].base_xyz.dtype == np.float64
    assert scene.robots[0].bins[1].center_xyz.dtype == np.float64
    assert scene.robots[0].bins[1].size_xyz.dtype == np.float64
    line = _load("line-2", ("conveyor.start_xyz", [-1, 1, 0]))  # the belt moved clear of every bin
    assert line.conveyor.start_xyz.dtype == np.float64


def test_a_user_robot_folder_is_held_by_absolute_path_and_the_callers_data_is_left_alone():
    data = copy.deepcopy(SCENES["line-2"])
    data["robots"][1]["model"] = "../robots/scara4"
    before = copy.deepcopy(data)
    scene = scene_from_dict(data, source="s.json", relative_to=SCENES_DIR)
    folder = str((ROBOTS_DIR / "scara4").resolve())
    assert [r.model for r in scene.robots] == ["scara4", folder]
    assert [r["model"] for r in scene.data["robots"]] == ["scara4", folder]
    assert data == before
    data["conveyor"]["start_xyz"][0] = 5.0
    assert scene.data["conveyor"]["start_xyz"][0] == -0.7


def test_a_single_robots_user_folder_is_held_by_absolute_path():
    data = copy.deepcopy(SCENES["paper"])
    data["robot"]["model"] = "../robots/arm4"
    scene = scene_from_dict(data, source="s.json", relative_to=SCENES_DIR)
    assert scene.robots[0].model == scene.data["robot"]["model"] == str((ROBOTS_DIR / "arm4").resolve())
    assert data["robot"]["model"] == "../robots/arm4"


# ------------------------------------------------------------------------------------------ color_rgb
@pytest.mark.parametrize(
    ("color", "rgb"),
    [
        ("#123456", (0x12 / 255, 0x34 / 255, 0x56 / 255)),
        ("#FF0080", (1.0, 0.0, 128 / 255)),
        ("Green", (0.18, 0.70, 0.25)),
        ("#12345", None),
        ("#1234567", None),
        ("x123456", None),
        ("1#23456", None),
        ("#12345g", None),
        ("navy", None),
    ],
)
def test_color_rgb_reads_a_name_or_rrggbb(color, rgb):
    assert color_rgb(color) == rgb
