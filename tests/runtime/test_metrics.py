"""Objectives are measured as the verifier checks them: over the flyable part of their region,
with the ground under announced wind zones and avoided regions left out, and the area reported."""

from __future__ import annotations

import math

import numpy as np
import pytest

from knowledge_base.geometry import Circle
from runtime.metrics import CoverageTracker, build_metrics
from runtime.scene_view import scene_view
from tests.support.runtime_plans import scene
from verifier.resolution.rules import AvoidRule, CoverRule, Rules, WindRule

ZONE = {"id": "w1", "center": [700, 0, 40], "radius_m": 60, "wind_mps": [12, 0, 0],
        "alert_s": 10, "active_s": 40}  # fmt: skip


def _swept_but_a_hole(hole_xy, hole_r):
    """The infrared footprint over the whole zone (r = 250 m round (700, 0)) but a disc."""
    view = scene_view(scene(wind_zones=[ZONE]))
    cov = CoverageTracker(view, 2.0, 1.0)
    r = cov.rasters["infrared"]
    xs, ys = np.meshgrid(r.xc, r.yc)
    r.first_s[np.hypot(xs - hole_xy[0], ys - hole_xy[1]) > hole_r] = 0.0
    return view, cov


def _metrics(cov, rules, excluded):
    goals = [(c.sensor, c.fraction, c.region, c.label) for c in rules.covers]
    return build_metrics(cov=cov, goals=goals, survivors_total=0, found={}, violations=[],
                         replans=0, seed=0, mission_time_s=1.0, returned={}, extra={},
                         excluded=excluded)  # fmt: skip


def test_ground_under_an_announced_wind_zone_is_left_out_of_the_objective():
    view, cov = _swept_but_a_hole((700, 0), 70.0)  # 7.8 % of the zone unswept, under the zone
    zone_region = Circle((700.0, 0.0), 250.0)
    rules = Rules(covers=(CoverRule(zone_region, "infrared", 0.95, "zone"),),
                  wind=WindRule(margin_m=20.0))  # fmt: skip
    plain = _metrics(cov, rules, None)
    assert not plain["success"] and plain["objectives"][0]["achieved"] == pytest.approx(
        1 - 70**2 / 250**2, abs=0.003
    )
    masks = cov.excluded_masks(rules, view.wind_zones, [30.0])
    got = _metrics(cov, rules, {"infrared": masks})
    row = got["objectives"][0]
    assert got["success"] and row["met"] and row["achieved"] == pytest.approx(1.0)
    # the sphere (r 60 m, centre at 40 m) grown by 20 m is 79.4 m wide at 30 m
    want = math.pi * (80**2 - 10**2)
    assert row["excluded_m2"]["wind zones"] == pytest.approx(want, rel=0.01)
    assert got["search_coverage"] == plain["search_coverage"]  # the paper's figure: whole zone


def test_an_avoided_region_is_left_out_with_its_margin():
    view, cov = _swept_but_a_hole((800, 0), 40.0)
    zone_region = Circle((700.0, 0.0), 250.0)
    avoid = AvoidRule(Circle((800.0, 0.0), 25.0), 20.0, "sector X")
    rules = Rules(covers=(CoverRule(zone_region, "infrared", 0.99, "zone"),), avoids=(avoid,))
    assert not _metrics(cov, rules, None)["success"]
    got = _metrics(cov, rules, {"infrared": cov.excluded_masks(rules, (), [])})
    assert got["success"] and "avoid sector X" in got["objectives"][0]["excluded_m2"]
