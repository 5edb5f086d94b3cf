"""The physical floor (issue 15) with larger fleets (issue 18): the lanes shared among the
fleet's searchers at best, the transit and the climb flown by each."""

from __future__ import annotations

import pytest

from crf_compiler.bench.floor import floor_s
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb


@pytest.mark.parametrize("fleet, searchers", [("six", 2), ("nine", 4)])
def test_the_lanes_are_shared_among_the_fleets_searchers(kb, fleet, searchers) -> None:
    scene = generate_scene(3)
    lim = kb.limits
    h = lim.safe_transit_altitude_m
    fixed = h / lim.climb_rate_mps + h / lim.descent_rate_mps
    (cx, cy), r = scene.zone.center, scene.zone.radius_m
    transit = 2.0 * (((cx - scene.base[0]) ** 2 + (cy - scene.base[1]) ** 2) ** 0.5 - r)
    fixed += transit / lim.cruise_speed_mps
    one = floor_s(scene, kb) - fixed  # one searcher's lane time
    many = floor_s(scene, load_kb(fleet=fleet)) - fixed
    assert many == pytest.approx(one / searchers, rel=1e-12)
