"""The Table 2 generator: every scene meets Table 2 and the feasibility rules; seeds are deterministic."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from knowledge_base.feasibility import feasibility_problems
from knowledge_base.generator import generate_scene
from knowledge_base.scene import (
    BoxObstacle,
    CylinderObstacle,
    WallObstacle,
    scene_to_json,
)
from knowledge_base.scene_io import scene_from_dict

seeds = st.integers(min_value=0, max_value=2**31)


def _dense_points(fp, n=8):
    """Points on the footprint's boundary as (xs, ys) arrays (an independent containment check)."""
    pts = np.array(fp.boundary())
    k = np.arange(n)[:, None] / n
    seg = [a + k * (b - a) for a, b in itertools.pairwise(pts)]
    out = np.vstack(seg)
    return out[:, 0], out[:, 1]


def _check_table2(s):
    assert s.base == (0, 0, 0)
    assert [(u.id, u.position) for u in s.uavs] == [
        ("UAV1", (0, -25, 0)),
        ("UAV2", (0, 0, 0)),
        ("UAV3", (0, 25, 0)),
    ]
    (cx, cy), r = s.zone.center, s.zone.radius_m
    assert r == 500
    assert math.hypot(cx, cy) > 600
    assert -1000 <= cx - r and cx + r <= 1000 and -1000 <= cy - r and cy + r <= 1000
    assert 5 <= len(s.obstacles) <= 10
    assert 1 <= sum(o.known for o in s.obstacles) <= 3
    labels = [o.label for o in s.obstacles]
    assert None not in labels and len(set(labels)) == len(labels)
    for o in s.obstacles:
        assert 10 <= o.height_m <= 45
        if isinstance(o, BoxObstacle):
            assert all(10 <= side <= 40 for side in o.size_m)
        elif isinstance(o, CylinderObstacle):
            assert 4 <= o.radius_m <= 15
        else:
            assert isinstance(o, WallObstacle)
            assert 20 <= o.length_m <= 80 and 1 <= o.thickness_m <= 4
        xs, ys = _dense_points(o.footprint())
        assert np.all(np.hypot(xs - cx, ys - cy) <= r)
    for a, b in itertools.combinations(s.obstacles, 2):
        fa, fb = a.footprint(), b.footprint()
        assert not fb.contains_array(*_dense_points(fa)).any()
        assert not fa.contains_array(*_dense_points(fb)).any()
    assert 1 <= len(s.survivors) <= 5
    for v in s.survivors:
        assert 0.8 <= v.thermal <= 1.0 and v.position[2] == 0
        assert math.hypot(v.position[0] - cx, v.position[1] - cy) <= r
        assert not any(o.footprint().contains(*v.position[:2]) for o in s.obstacles)
    assert 0 <= len(s.wind_zones) <= 2
    for w in s.wind_zones:
        assert 50 <= w.radius_m <= 100 and 20 <= w.center[2] <= 80
        assert 10 <= float(np.linalg.norm(w.wind_mps)) <= 15
        assert math.hypot(w.center[0] - cx, w.center[1] - cy) <= r
        assert 60 <= w.alert_s <= 600 and 30 <= w.active_s - w.alert_s <= 60
    assert not s.known.obstacles and not s.known.wind_zones


@settings(max_examples=50, deadline=None)
@given(seed=seeds)
def test_every_generated_scene_meets_table2_and_feasibility(seed):
    s = generate_scene(seed)
    _check_table2(s)
    assert feasibility_problems(s, ["UAV1", "UAV2", "UAV3"]) == []
    # The written file is valid and reads back to the same scene.
    assert scene_from_dict(json.loads(scene_to_json(s)), fleet_ids=["UAV1", "UAV2", "UAV3"]) == s


@settings(max_examples=25, deadline=None)
@given(seed=seeds)
def test_generation_is_deterministic(seed):
    assert scene_to_json(generate_scene(seed)) == scene_to_json(generate_scene(seed))


def test_first_seeds_are_distinct():
    texts = {scene_to_json(generate_scene(seed)) for seed in range(20)}
    assert len(texts) == 20


def test_seed_7_is_pinned():
    """A change of these bytes breaks every stored plan hash: change it on purpose only."""
    s = generate_scene(7)
    assert s.name == "scene-0007" and s.zone.center == (476.3, -453.4)
    assert len(s.obstacles) == 6 and len(s.survivors) == 3 and s.wind_zones == ()


def test_all_kinds_and_wind_zone_counts_occur():
    scenes = [generate_scene(seed) for seed in range(40)]
    kinds = {o.kind for s in scenes for o in s.obstacles}
    assert kinds == {"box", "cylinder", "wall"}
    assert {len(s.wind_zones) for s in scenes} == {0, 1, 2}


def test_bad_seed():
    import pytest

    with pytest.raises(ValueError, match="seed must be an integer"):
        generate_scene(-1)


@pytest.mark.slow
def test_a_thousand_seeds_are_feasible():
    for seed in range(1000):
        s = generate_scene(seed)
        _check_table2(s)
        assert feasibility_problems(s, ["UAV1", "UAV2", "UAV3"]) == []
