"""The feed's stream at its edges, against numbers worked by hand: every refusal word for word, the cap on a
stream's length, an arrival exactly at the stream's end, several bursts in turn, and the camera's first sight
of a cube half a second away (written to kill mutants of app/world/feed.py; docs/benchmarks.md, "Mutation
testing")."""

from __future__ import annotations

import copy
import json
import math

import pytest

from app.errors import SceneError
from app.paths import SCENES_DIR
from app.world import feed
from app.world.feed import arrival_time, detect_time, stream
from app.world.scene import Cube
from app.world.scene_file import load_scene, scene_from_dict

LINE = json.loads((SCENES_DIR / "line.json").read_text())  # belt 0.03 m/s, 0.8 cubes/s, camera 0.1 m in
DT = 0.05  # s: the grid the tests ask for


def _line(**edits):
    return scene_from_dict(copy.deepcopy(LINE) | edits, source="line-test.json")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({}, "a stream needs a duration or a count"),
        ({"duration_s": 0.0}, "duration must be a positive number of seconds, got 0.0"),
        ({"duration_s": math.nan}, "duration must be a positive number of seconds, got nan"),
        ({"count": 0}, "count must be a whole number from 1 to 100,000, got 0"),
        ({"count": 100_001}, "count must be a whole number from 1 to 100,000, got 100001"),
        ({"count": 3, "seed": "1"}, "seed must be a whole number from 0 to 2^63 - 1, got '1'"),
        ({"count": 3, "seed": -1}, "seed must be a whole number from 0 to 2^63 - 1, got -1"),
        ({"count": 3, "seed": 2**63}, "seed must be a whole number from 0 to 2^63 - 1, got 9223372036854775808"),
    ],
)
def test_a_stream_refuses_what_it_cannot_draw_in_words_that_name_it(kwargs, message):
    with pytest.raises(SceneError) as caught:
        stream(_line(), grid_dt=DT, **kwargs)
    assert str(caught.value) == message


def test_a_scene_without_a_feed_has_no_stream_and_says_which_scene():
    path = SCENES_DIR / "paper.json"
    with pytest.raises(SceneError) as caught:
        stream(load_scene(path), count=1)
    assert str(caught.value) == f"{path}: feed: the scene has no feed"


def test_the_edges_of_what_a_stream_accepts_are_drawn():
    assert len(stream(_line(), count=4, seed=2**63 - 1, grid_dt=DT)) == 4  # the largest seed
    short = stream(_line(), duration_s=0.5, seed=3, grid_dt=DT)  # under a second
    assert all(arrival_time(_line(), c) < 0.5 for c in short)


def test_a_stream_stops_at_its_cap_and_a_count_of_exactly_the_cap_is_drawn(monkeypatch):
    """The cap made small (it is read when the stream is drawn): an endless stream holds exactly that many
    cubes, and asking for that many is allowed and gives the same ones."""
    monkeypatch.setattr(feed, "MAX_FED", 30)
    endless = stream(_line(), duration_s=1e9, seed=5, grid_dt=DT)
    capped = stream(_line(), count=30, seed=5, grid_dt=DT)
    assert len(endless) == 30 and [c.xyz.tolist() for c in capped] == [c.xyz.tolist() for c in endless]


def test_a_cube_arriving_exactly_at_the_streams_end_is_not_in_it():
    scene = _line()
    cubes = stream(scene, count=12, seed=7, grid_dt=DT)
    t = [arrival_time(scene, c) for c in cubes]
    assert t[8] < t[9] - DT / 2
    end = round(t[9] / DT) * DT  # the tenth cube's arrival as stream computes it: its grid step times DT
    cut = stream(scene, duration_s=end, seed=7, grid_dt=DT)
    assert [c.id for c in cut] == [f"f{n}" for n in range(1, 10)]


def test_three_bursts_enter_each_in_turn_with_all_their_cubes():
    """A feed of no rate and bursts at 2 s (2 cubes), 20 s (3) and 60 s (1), listed out of order: six cubes,
    each burst's block starting on its own time (nothing before it is still entering)."""
    faults = [
        {"type": "burst", "at_s": 20.0, "count": 3},
        {"type": "burst", "at_s": 2.0, "count": 2},
        {"type": "burst", "at_s": 60.0, "count": 1},
    ]
    scene = _line(feed=LINE["feed"] | {"rate_per_s": 0}, faults=faults)
    cubes = stream(scene, duration_s=100.0, seed=4, grid_dt=DT)
    assert len(cubes) == 6
    t = [arrival_time(scene, c) for c in cubes]
    assert (t[0], t[2], t[5]) == pytest.approx((2.0, 20.0, 60.0), abs=1e-9)
    for i in (1, 3, 4):  # back to back inside a block: their mean size plus 1 mm at 0.03 m/s, on the grid
        gap_m = (cubes[i - 1].size + cubes[i].size) / 2 + 0.001
        assert t[i] - t[i - 1] == pytest.approx(math.ceil(gap_m / (0.03 * DT) - 1e-9) * DT, abs=1e-9)


def test_the_camera_first_sees_a_cube_when_its_centre_passes_the_camera():
    """A cube 15 mm before the camera at 0.03 m/s is seen at 0.5 s; one at it or past it, at once."""
    scene = _line()
    conv = scene.conveyor
    for ahead_m, seen_s in ((0.015, 0.5), (0.0, 0.0), (-0.02, 0.0), (0.06, 2.0)):
        xyz = conv.start_xyz + (scene.camera_at_m - ahead_m) * conv.direction
        cube = Cube(id="c", material="wood", xyz=xyz, size=0.02)
        assert detect_time(scene, cube) == pytest.approx(seen_s, abs=1e-12), ahead_m


def test_a_burst_at_the_start_enters_first_though_listed_after_a_later_one():
    faults = [{"type": "burst", "at_s": 0.5, "count": 1}, {"type": "burst", "at_s": 0, "count": 1}]
    scene = _line(feed=LINE["feed"] | {"rate_per_s": 0}, faults=faults)
    t = [arrival_time(scene, c) for c in stream(scene, duration_s=100.0, seed=4, grid_dt=DT)]
    assert len(t) == 2 and t[0] == pytest.approx(0.0, abs=1e-9) and t[1] >= 0.5


def test_a_belt_stop_from_the_start_holds_the_running_clock_at_zero():
    scene = _line(faults=[{"type": "belt-stop", "from_s": 0, "to_s": 5}])
    assert [feed.running_time(scene, t) for t in (0.0, 3.0, 5.0, 7.5)] == [0.0, 0.0, 0.0, 2.5]
