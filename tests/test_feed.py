"""The feed: same seed, same stream; arrivals on the grid, never overlapping; offsets and sizes in mm."""

import copy
import json

import numpy as np
import pytest

from app.errors import SceneError
from app.paths import SCENES_DIR
from app.world.feed import arrival_time, cube_dict, detect_time, stream
from app.world.scene_file import load_scene, scene_from_dict

LINE = json.loads((SCENES_DIR / "line.json").read_text())


def _scene(**feed):
    data = copy.deepcopy(LINE)
    data["feed"].update(feed)
    return scene_from_dict(data, source="line-test.json")


def test_the_same_seed_gives_the_same_stream_and_another_seed_another():
    sc = load_scene(SCENES_DIR / "line.json")
    a, b = stream(sc, seed=4, count=50), stream(sc, seed=4, count=50)
    assert [(c.id, c.material, c.size, tuple(c.xyz)) for c in a] == [
        (c.id, c.material, c.size, tuple(c.xyz)) for c in b
    ]
    other = stream(sc, seed=5, count=50)
    assert [tuple(c.xyz) for c in other] != [tuple(c.xyz) for c in a]
    assert [c.id for c in a] == [f"f{n}" for n in range(1, 51)]


def test_the_seed_defaults_to_the_feeds_own():
    sc = load_scene(SCENES_DIR / "line.json")
    assert [tuple(c.xyz) for c in stream(sc, count=10)] == [tuple(c.xyz) for c in stream(sc, seed=1, count=10)]


def test_consecutive_arrivals_never_overlap_restated_from_the_cubes_positions():
    sc = _scene(rate_per_s=1.0)  # near the belt's capacity: many arrivals are delayed
    cubes = stream(sc, seed=2, count=400)
    d = sc.conveyor.direction
    along = np.array([(c.xyz - sc.conveyor.start_xyz) @ d for c in cubes])
    size = np.array([c.size for c in cubes])
    gaps = along[:-1] - along[1:]  # the earlier cube is further downstream at t = 0
    assert np.all(gaps >= (size[:-1] + size[1:]) / 2 + 0.001 - 1e-9)
    assert np.any(gaps < (size[:-1] + size[1:]) / 2 + 0.002), "some arrival was delayed to the minimum gap"
    as_batch = sc.with_cubes([cube_dict(c) for c in cubes])
    assert len(as_batch.cubes) == 400  # the scene's own overlap rule agrees


def test_arrivals_fall_on_the_planning_grid_and_positions_follow_one_motion_law():
    sc = load_scene(SCENES_DIR / "line.json")
    for c in stream(sc, seed=3, count=60, grid_dt=0.1):
        t = arrival_time(sc, c)
        assert abs(t / 0.1 - round(t / 0.1)) < 1e-9
        # at its arrival time the cube's centre is at the belt start, across the belt by its offset
        p = c.xyz + 0.03 * t * np.array([1.0, 0.0, 0.0])
        assert abs(p[0] - (-0.45)) < 1e-12
        assert abs(p[2] - (0.02 + c.size / 2)) < 1e-12
        assert detect_time(sc, c) == pytest.approx(t + 0.1 / 0.03, abs=1e-9)


def test_offsets_and_sizes_are_whole_millimetres_within_their_ranges_and_the_mix_holds():
    sc = load_scene(SCENES_DIR / "line.json")
    cubes = stream(sc, seed=7, count=3000)
    lateral = np.array([c.xyz[1] - 0.24 for c in cubes])
    size = np.array([c.size for c in cubes])
    assert np.allclose(np.round(lateral * 1000), lateral * 1000, atol=1e-6)
    assert np.allclose(np.round(size * 1000), size * 1000, atol=1e-9)
    assert lateral.min() >= -0.05 - 1e-12 and lateral.max() <= 0.05 + 1e-12
    assert size.min() >= 0.02 and size.max() <= 0.03
    assert len(set(np.round(size * 1000))) == 11  # 20..30 mm all drawn
    share = {m: sum(c.material == m for c in cubes) / len(cubes) for m in ("plastic", "wood", "metal")}
    assert share["plastic"] == pytest.approx(0.5, abs=0.03)
    assert share["wood"] == pytest.approx(0.3, abs=0.03)
    assert share["metal"] == pytest.approx(0.2, abs=0.03)


def test_arrivals_are_a_poisson_stream_of_the_feeds_rate():
    sc = _scene(rate_per_s=0.2)  # far below the belt's capacity: delays are rare
    cubes = stream(sc, seed=11, duration_s=5000)
    t = np.array([arrival_time(sc, c) for c in cubes])
    assert len(cubes) == pytest.approx(0.2 * 5000, rel=0.08)
    assert t.max() < 5000
    gaps = np.diff(t)
    assert np.std(gaps) == pytest.approx(np.mean(gaps), rel=0.12)  # exponential: std = mean


def test_a_feed_of_rate_zero_brings_nothing():
    assert stream(_scene(rate_per_s=0), duration_s=600) == ()


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (dict(rate_per_s=-0.1), "feed.rate_per_s"),
        (dict(rate_per_s=5.0), "feed.rate_per_s"),  # more than a 0.03 m/s belt can carry
        (dict(rate_per_s=1e9), "feed.rate_per_s"),
        (dict(mix={"plastic": 0.5, "wood": 0.3, "metal": 0.1}), "feed.mix"),
        (dict(mix={"plastic": 0.5, "wood": 0.3, "metal": 0.2000011}), "feed.mix"),
        (dict(mix={"plastic": 0.5, "wood": 0.3, "glass": 0.2}), "feed.mix.glass"),
        (dict(lateral_m=[0.05, -0.05]), "feed.lateral_m"),
        (dict(lateral_m=[-0.09, 0.0]), "feed.lateral_m"),  # hangs over the 0.16 m belt's edge
        (dict(size_m=[0.0, 0.03]), "feed.size_m"),
        (dict(size_m=[0.0201, 0.0205]), "feed.size_m"),  # no whole millimetre inside
        (dict(seed=-1), "feed.seed"),
    ],
)
def test_bad_feed_fields_are_refused_in_one_line_naming_the_field(edit, field):
    with pytest.raises(SceneError) as err:
        _scene(**edit)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("line-test.json: ") and field in msg


def test_a_mix_just_inside_the_tolerance_is_accepted():
    sc = _scene(mix={"plastic": 0.5, "wood": 0.3, "metal": 0.2000009})
    assert sc.feed is not None and sc.feed.mix["metal"] == 0.2000009


@pytest.mark.parametrize(
    ("kwargs", "what"),
    [(dict(duration_s=0), "duration"), (dict(count=0), "count"), (dict(count=10**9), "count"), ({}, "duration")],
)
def test_a_stream_of_no_length_or_absurd_length_is_refused(kwargs, what):
    with pytest.raises(SceneError, match=what):
        stream(load_scene(SCENES_DIR / "line.json"), **kwargs)
