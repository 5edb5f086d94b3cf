"""In-flight refinement, a wind zone announced over where a UAV will be once it is live, with
the router of verifier.inflight.reroute (no stand-ins):

- a wait a zone covers from 2 s after the UAV gets there cannot be left in time (the way out
  ends after the zone is live): the leg to it ends at the nearest clear point instead, and the
  wait is flown there (hover_move.arrive_outside; nine scene 15's UAV7);
- a climb the zone's sphere now covers is moved aside, at its start height, to the nearest
  column clear at every height it climbs through (hover_move.move_column; nine scene 15's
  UAV8 climbing home); a descent to the ground is not moved.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from knowledge_base.scene import WindZone
from verifier.inflight.hover_move import SLACK_M, arrive_outside, move_hover
from verifier.inflight.path import Hazards, Piece, RefineError, conflicts, piece_conflicts
from verifier.inflight.reroute import Router, repair_points
from verifier.inflight.retime import retime
from verifier.lowering.flyability import FlightLimits
from verifier.plan import Waypoint

MARGIN_M = 23.0  # the zone's keep-out: its radius, the rule's margin and the tracking margin


def _router(zone: WindZone) -> Router:
    ctx = SimpleNamespace(bounds=(-1000.0, -1000.0, 1000.0, 1000.0), avoids=[], solids=[],
                          clearance_m=5.0)  # fmt: skip
    return Router(ctx, Hazards([], [zone], 5.0, 5.0, MARGIN_M))


def _transit_to_wait() -> tuple[Piece, Piece]:
    """A transit at 63 m with a descent to 30 m at its end, then a 60 s wait there."""
    a, b, c = (-300.0, 0.0, 63.0), (-20.0, 0.0, 63.0), (-20.0, 0.0, 30.0)
    head = Waypoint(70.0, a, task="s", action="transit")
    leg = retime(Piece([head], c, 0.0, False), [a, b, c], [head, head], 70.0, 0.0,
                 FlightLimits(), None)  # fmt: skip
    wait = Piece([Waypoint(leg.old_t1, c, task="s", action="wait")], c, leg.old_t1 + 60.0, True)
    return leg, wait


def test_a_wait_covered_before_it_can_be_left_is_reached_outside_the_zone():
    leg, wait = _transit_to_wait()
    zone = WindZone("wind-2", (0.0, 0.0, 40.0), 40.0, (5.0, 0.0, 0.0), 0.0, wait.old_t0 + 2.0)
    router = _router(zone)
    with pytest.raises(RefineError, match="is not clear"):  # the way out ends after 2 s
        move_hover(router, wait, ["wind-2"], FlightLimits(), None)
    new, held = arrive_outside(router, leg, wait, ["wind-2"], FlightLimits(), None)
    # radially out of the keep-out at 30 m (the sphere grown by the margin and the split
    # keep-out's 1 m slack), the hover's slack past it
    out = math.sqrt((40.0 + MARGIN_M + 1.0) ** 2 - 10.0**2) + SLACK_M
    assert new.end_p == pytest.approx((-out, 0.0, 30.0), abs=1e-3)  # timed to the mm
    pts = [w.p for w in new.wps] + [new.end_p]
    # the descent came along: it is flown at the new point, and nothing is left at the old one
    assert all(math.dist(p[:2], (-out, 0.0)) < 1e-3 for p in pts if p[2] < 63.0 - 1e-6)
    assert min(math.dist(p[:2], (-20.0, 0.0)) for p in pts) > 45.0
    assert new.old_t1 < leg.old_t1 and held.head.t_s == new.old_t1
    assert held.hover and held.end_p == new.end_p and held.old_t1 == wait.old_t1
    assert "outside wind-2, where the hover after it moved" in new.notes[-1]
    assert piece_conflicts(router.hz, new) == []
    assert conflicts(router.hz, held.end_p, held.end_p, held.old_t1) == []


def test_a_climb_the_zone_now_covers_is_moved_aside_at_its_start_height():
    zone = WindZone("wind-2", (0.0, 0.0, 80.0), 40.0, (5.0, 0.0, 0.0), 0.0, 0.0)  # live
    router = _router(zone)
    up = Waypoint(100.0, (50.0, 0.0, 30.0), task="s", action="return")
    level = Waypoint(111.0, (50.0, 0.0, 63.0), task="s", action="return")
    home = Piece([up, level], (400.0, 0.0, 63.0), 150.0, False)
    assert conflicts(router.hz, up.p, level.p, level.t_s) == ["wind-2"]  # inside at 63 m only
    pts, attrs = repair_points(router, home)
    # out of the widest disc the climb passes through (at 63 m), at 30 m, then up there
    out = math.sqrt((40.0 + MARGIN_M + 1.0) ** 2 - 17.0**2) + SLACK_M
    want = [(50.0, 0.0, 30.0), (out, 0.0, 30.0), (out, 0.0, 63.0), (400.0, 0.0, 63.0)]
    assert [pytest.approx(p) for p in want] == pts
    assert attrs == [up, up, level]
    assert all(conflicts(router.hz, a, b, 150.0) == [] for a, b in zip(pts, pts[1:], strict=False))
    assert "climb or descent moved out of wind-2" in home.notes[0]


def test_a_descent_to_the_ground_the_zone_covers_is_not_moved():
    zone = WindZone("wind-1", (0.0, 0.0, 20.0), 40.0, (5.0, 0.0, 0.0), 0.0, 0.0)
    down = Waypoint(100.0, (0.0, 0.0, 30.0), task="s", action="land")
    landing = Piece([down], (0.0, 0.0, 0.0), 115.0, False)
    with pytest.raises(RefineError, match=r"a climb or descent at \(0, 0\) now conflicts with"):
        repair_points(_router(zone), landing)


def test_a_wait_reached_by_a_descent_in_place_is_declined_not_moved():
    """The leg into the wait is only a descent where the UAV already is (an alert during the
    descent): its start cannot move, so the leg cannot end outside the zone (found in review:
    the start jumped 45 m and the refinement failed later, blamed on the compiler)."""
    top, bottom = (-20.0, 0.0, 63.0), (-20.0, 0.0, 30.0)
    head = Waypoint(70.0, top, task="s", action="transit")
    leg = retime(Piece([head], bottom, 0.0, False), [top, bottom], [head], 70.0, 0.0,
                 FlightLimits(), None)  # fmt: skip
    wait = Piece([Waypoint(leg.old_t1, bottom, task="s", action="wait")], bottom,
                 leg.old_t1 + 60.0, True)  # fmt: skip
    zone = WindZone("wind-2", (0.0, 0.0, 40.0), 40.0, (5.0, 0.0, 0.0), 0.0, wait.old_t0 + 2.0)
    with pytest.raises(RefineError, match=r"reached by a climb or descent in place"):
        arrive_outside(_router(zone), leg, wait, ["wind-2"], FlightLimits(), None)
