"""Lowering from inside an announced wind zone that is not active yet (a continuation lowered at
the alert: nine scene 15's UAV1 at 92 m inside wind-2's disc at its alert, 553.8 s, the zone
live from 602.3 s). The rule holds from active_s on (spec: `avoid wind_zones`), so the leg may
leave the zone before then: FlightContext.route leaves the shortest way out first (radially,
certified by the router with that zone not avoided), then routes as usual. The router itself
still refuses a start inside what it avoids, and inside a live zone there is no way out."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from knowledge_base.geometry import Circle
from knowledge_base.scene import WindZone
from verifier.lowering.context import FlightContext

MARGIN_M = 23.0
ZONE = WindZone("wind-2", (0.0, 0.0, 80.0), 40.0, (5.0, 0.0, 0.0), 40.0, 100.0)


def _ctx(avoids=()) -> SimpleNamespace:
    """The part of a FlightContext its route reads: the world, the rules as geometry."""
    return SimpleNamespace(winds=[ZONE], wind_margin_m=MARGIN_M, avoids=list(avoids), solids=[],
                           clearance_m=5.0, bounds=(-1000.0, -1000.0, 1000.0, 1000.0))  # fmt: skip


def _route(ctx, t_s):
    return FlightContext.route(ctx, (10.0, 0.0), (-500.0, 0.0), 80.0, t_s)


def test_a_leg_from_inside_a_zone_not_yet_active_leaves_it_first():
    res = _route(_ctx(), 50.0)
    assert res.points is not None and res.reason.startswith("out of a wind zone not yet active")
    disc = Circle((0.0, 0.0), ZONE.radius_m + MARGIN_M)  # the zone's keep-out at its centre height
    # straight out, away from the centre, 1 m past the keep-out (the shortest way out) ...
    assert res.points[:2] == ((10.0, 0.0), (64.0, 0.0))
    # ... then round the zone to the goal, never inside it again
    assert res.points[-1] == (-500.0, 0.0)
    assert all(disc.segment_distance(a, b) > 0.0
               for a, b in zip(res.points[1:], res.points[2:], strict=False))  # fmt: skip
    assert math.dist(*res.points[:2]) == pytest.approx(54.0)


def test_no_way_out_of_a_live_zone_or_without_the_time():
    for t_s in (None, 100.0, 150.0):  # not told when, or the zone is live by then
        res = _route(_ctx(), t_s)
        assert res.points is None
        assert res.reason == "start (10.0, 0.0) at 80 m violates avoided region #0"


def test_the_way_out_keeps_the_other_avoided_regions():
    # an avoided region just east of the zone: the straight way out would end inside it
    east = (Circle((70.0, 0.0), 10.0), 5.0)
    res = _route(_ctx([east]), 50.0)
    assert res.points is None and "violates avoided region #0" in res.reason
