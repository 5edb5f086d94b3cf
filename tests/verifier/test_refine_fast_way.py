"""In-flight refinement: a lane re-routed round a newly revealed building is flown near cruise.

Scene 0 of `crf bench mission` (e052b12): each of the searcher's eight re-routes round a
revealed obstacle cost 10-33 s for 7-60 m more path. The way as cut left the lane where it met
the keep-out and hugged the keep-out's hull, turning 45-90 degrees within a metre of it, so its
fillets were 3-7 m and flown at 2-4 m/s. verifier.inflight.fast_way also tries the way
leaving/rejoining the lane 10 m earlier/later, corners filleted wide, each edge
certified by the router's exact test, and keeps the one the lowering's timing flies fastest.
"""

from __future__ import annotations

from types import SimpleNamespace

from knowledge_base.scene import BoxObstacle
from verifier.inflight.path import Hazards, Piece, path_length
from verifier.inflight.reroute import Router, repair_points
from verifier.lowering.flight import flight_limits
from verifier.lowering.kinematics import time_polyline
from verifier.plan import Waypoint

BUILDING = BoxObstacle("obstacle-9", (0.0, 8.0), (60.0, 30.0), 25.0)
CLEAR_M = 13.5 + 1.6  # clearance (10 m rule, airframe, tracking) and the map cells' extra


def _router(fast: bool = True) -> Router:
    limits = SimpleNamespace(cruise_speed_mps=9.5, max_speed_mps=10.0, climb_rate_mps=3.0,
                             descent_rate_mps=2.0, accel_mps2=2.0)  # fmt: skip
    ctx = SimpleNamespace(bounds=(-1000.0, -1000.0, 1000.0, 1000.0), avoids=[],
                          solids=[BUILDING.solid()], clearance_m=13.5, limits=limits)  # fmt: skip
    hz = Hazards([(BUILDING.id, BUILDING.solid(), BUILDING.footprint())], [], 13.5, CLEAR_M, 23.0)
    return Router(ctx, hz, fast)


def _lane() -> Piece:
    wps = [
        Waypoint(0.0, (400.0, 0.0, 30.0), "infrared", "searching_8", action="scan"),
        Waypoint(84.2, (-400.0, 0.0, 30.0), "infrared", "searching_8", action="scan"),
    ]
    return Piece(wps[:1], wps[1].p, 84.2, False)


def _flown_s(pts) -> float:
    timed = time_polyline(pts, limits=flight_limits(_router().ctx))
    return timed[-1][0] - timed[0][0]


def test_the_way_round_is_flown_near_cruise_and_keeps_clear():
    pts, _attrs = repair_points(_router(), _lane())
    fp = BUILDING.footprint()
    assert (
        min(fp.segment_distance(a[:2], b[:2]) for a, b in zip(pts, pts[1:], strict=False))
        >= CLEAR_M
    )
    straight = _flown_s([(400.0, 0.0, 30.0), (-400.0, 0.0, 30.0)])
    # as cut (the refiner's second try): the hull-hugging way, fillets of a few metres
    cut, _ = repair_points(_router(fast=False), _lane())
    assert round(_flown_s(cut) - straight, 1) == 23.3
    assert round(_flown_s(pts) - straight, 1) == 9.8
    assert round(path_length(pts) - 800.0, 1) == 17.7
