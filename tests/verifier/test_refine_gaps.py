"""Issue 18, six UAVs: ground a cut mapping row left unmapped beside a wind zone. The refinement
kept low legs off a ring round the whole zone, widened until it covered the unmapped cell the
check named, so the searchers skipped the zone's whole edge (six, seed 2: survivor-1, 66 m from
wind-1's centre, on the side away from the gap, was never found; three UAVs find it). Now a disc
round the gap comes first; the ring is widened only for a zone that keeps showing gaps."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from dsl.diagnostics import Counterexample, Diagnostic
from verifier.inflight.gaps import GAP_DISCS, Gaps, widen
from verifier.inflight.path import UNMAPPED_M, Hazards, conflicts
from verifier.plan import Plan

ZONE = SimpleNamespace(id="wind-1", center=(0.0, 0.0, 80.0), radius_m=60.0, active_s=0.0)


def _e304(cell) -> Diagnostic:
    cex = Counterexample(100.0, (90.0, 110.0), extra={"cell": cell})
    return Diagnostic("CRF-E304", "low over unmapped ground", counterexample=cex)


def _report(*cells):
    return SimpleNamespace(diagnostics=[_e304(c) for c in cells])


def _hazards(gaps: Gaps) -> Hazards:
    return Hazards([], [ZONE], 5.0, 5.0, 13.0, 63.0, (100.0,), dict(gaps.ring_m),
                   gaps.frozen_discs())  # fmt: skip


def test_a_gap_gets_a_disc_first_and_the_ring_grows_only_after_several():
    gaps = Gaps()
    cell = (-70.0, 20.0)  # just past the mapping disc (r ~ 70 m at 100 m with the margin)
    assert widen(_report(cell), [ZONE], (100.0,), 13.0, 3.0, gaps)
    assert gaps.discs["wind-1"] == [(cell, pytest.approx(3.0 + 5.0 + 12.0))]
    assert gaps.ring_m == {}
    for k in range(1, GAP_DISCS):
        assert widen(_report((-70.0, 20.0 + 10 * k)), [ZONE], (100.0,), 13.0, 3.0, gaps)
    assert len(gaps.discs["wind-1"]) == GAP_DISCS and gaps.ring_m == {}
    far = (-80.0, 40.0)
    assert widen(_report(far), [ZONE], (100.0,), 13.0, 3.0, gaps)
    assert gaps.ring_m["wind-1"] > UNMAPPED_M
    assert not widen(_report((500.0, 500.0)), [ZONE], (100.0,), 13.0, 3.0, Gaps())  # not its gap


def test_low_legs_keep_off_the_gap_disc_only_high_legs_ignore_it():
    gaps = Gaps(discs={"wind-1": [((-90.0, 0.0), 20.0)]})
    hz = _hazards(gaps)
    r_low = hz.disc(ZONE, 30.0).radius
    through_gap = ((-100.0, -50.0, 30.0), (-100.0, 50.0, 30.0))  # outside the ring, in the gap
    assert math.hypot(-100.0, 0.0) > r_low
    assert conflicts(hz, *through_gap, 200.0) == ["wind-1"]
    east = ((r_low + 2.0, -50.0, 30.0), (r_low + 2.0, 50.0, 30.0))  # the other side: free
    assert conflicts(hz, *east, 200.0) == []
    high = ((-100.0, -50.0, 70.0), (-100.0, 50.0, 70.0))  # over the transit altitude
    assert conflicts(hz, *high, 200.0) == []
    assert conflicts(_hazards(Gaps()), *through_gap, 200.0) == []  # no gap: nothing there


def _low_approach_m(plan: Plan, point, after_s: float) -> float:
    """How near a searcher's low (30 m) level legs after `after_s` come to `point`."""
    from knowledge_base.distance import point_segment_distance

    best = math.inf
    for track in plan.uavs.values():
        wps = track.waypoints
        for a, b in zip(wps, wps[1:], strict=False):
            if b.t_s > after_s and a.p[2] < 40.0 and abs(a.p[2] - b.p[2]) < 1e-6:
                best = min(best, point_segment_distance(point, a.p[:2], b.p[:2]))
    return best


@pytest.mark.slow
def test_six_seed2_searchers_still_fly_the_zone_edge_away_from_the_gap():
    from tests.verifier.test_refine_fleets import _replay

    o1, o3 = {"obstacle-1": 66.0}, {"obstacle-3": 372.0}
    _scene, plans, records = _replay("six", 2, [
        (332.32, "wind_alert", {"zone": "wind-2"}, o1, ("wind-2",)),
        (372.0, "obstacles_revealed", {"obstacles": ["obstacle-3"]}, {**o1, **o3}, ("wind-2",)),
        (437.72, "wind_alert", {"zone": "wind-1"}, {**o1, **o3}, ("wind-2", "wind-1")),
    ])  # fmt: skip
    survivor_1 = (49.6, 548.3)  # 66 m from wind-1's centre, east of the gap at (-21, 555)
    # the widened ring kept every low leg 40.8 m from it (never found); the gap disc 29.8 m
    assert _low_approach_m(plans[-1], survivor_1, 437.72) < 35.0
