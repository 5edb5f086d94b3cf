"""In-flight relay re-synthesis on scene 6 (the unified mission), rebuilt without the simulator:
after wind-1 (t=138.3 s) and wind-2 (t=309.9 s) are announced, UAV3's relay track is re-made.
It used to be declined ("z3: canceled"): the follower aimed round wind-1 on the side beyond the
base link's reach, and z3's sliding windows then ran into a dead end."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from runtime.replan import RefineEvent, WorldKnowledge
from tests.support.paths import EXAMPLES
from verifier import verify
from verifier.inflight.refine import make_refiner
from verifier.relay.follow import follow_track
from verifier.relay.synthesis import relay_problem, synthesise_track
from verifier.relay.track_check import verify_track

PROGRAM = (EXAMPLES / "unified-sar.crf").read_text()


class _Ground:
    class raster:  # noqa: N801 - stands in for the runtime's GroundMap.raster (2 m cells)
        cell = 2.0


def _knowledge(plan, t_s, discovered):
    return WorldKnowledge(t_s, plan, {}, {}, discovered, (), _Ground())


@pytest.fixture(scope="module")
def relay_calls():
    """Every relay synthesis of the two refinements flown on scene 6: (request, result)."""
    import verifier.inflight.relay_track as relay_track_module

    kb, scene = load_kb(), generate_scene(6)
    plan = verify(PROGRAM, "unified-sar.crf", scene, kb).plan
    calls = []

    def spy(request):
        res = synthesise_track(request)
        calls.append((request, res))
        return res

    refine = make_refiner(PROGRAM, "unified-sar.crf", scene, kb)
    mp = pytest.MonkeyPatch()
    mp.setattr(relay_track_module, "synthesise_track", spy)
    try:
        first = refine(RefineEvent("wind_alert", 138.32, ("UAV1", "UAV2", "UAV3"),
                                   {"zone": "wind-1"}), _knowledge(plan, 138.32, {}))  # fmt: skip
        assert first is not None
        second = refine(RefineEvent("wind_alert", 309.92, ("UAV2", "UAV3"), {"zone": "wind-2"}),
                        _knowledge(first[0], 309.92, {"obstacle-5": 266.0}))  # fmt: skip
    finally:
        mp.undo()
    return calls, second


def test_relay_is_re_synthesised_after_the_second_wind_alert(relay_calls):
    calls, second = relay_calls
    assert second is not None, "the refinement at t=309.9 s was declined"
    assert "UAV3: relay track re-synthesised from t=309.9 s" in second[1].changes
    req, res = calls[-1]
    assert req.start[0] == pytest.approx(309.92) and res.status == "ok", res.message
    assert res.margin_m > 0


def test_follower_keeps_within_the_base_link_beside_wind_1(relay_calls):
    """Wind-1's centre is 911 m from the base (990 m being the base link's reach at 110 m):
    passing it on the side the way passes loses the base link; the follower that passes it on
    the side within reach serves the whole window alone with 2.5 s knots."""
    from verifier.relay.encode import knot_times

    calls, _ = relay_calls
    req, _res = calls[-1]
    prob = relay_problem(req)
    knots = knot_times(prob, 2.5)
    outer = verify_track(prob, follow_track(prob, knots))[1]
    assert outer and all(p.startswith("base link") for p in outer)
    track = follow_track(prob, knots, reach_side=True)
    margin, problems = verify_track(prob, track)
    assert problems == [] and margin > 0
    assert max(math.hypot(p[0], p[1]) for _, p in track) < prob.base_m


def test_z3_mends_the_follower_where_it_fails(relay_calls):
    """With 10 s knots the follower clips wind-1 (the relay turns too slowly); z3 re-makes only
    that stretch, joining the follower's track at both ends. A test of the mending on a real
    request: flight asks for 2.5 and 5 s knots (relay_track.RELAY_KNOTS_S), where the follower now
    needs none (with 5 s it did while the searcher's low legs kept a ring round the zone's
    mapping disc)."""
    calls, _ = relay_calls
    req, _res = calls[-1]
    res = synthesise_track(replace(req, knot_period_s=10.0))
    assert res.status == "ok", res.message
    assert res.stats["method"] == "follow+z3" and res.stats["repairs"] >= 1
    assert verify_track(relay_problem(req), res.waypoints)[1] == []
