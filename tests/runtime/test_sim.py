"""Flying hand-built plans in MuJoCo: hover, tracking, collisions, wind, detection, determinism."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from runtime import simulate
from runtime.gate import PlanRejected, Verification
from runtime.params import limits_from_kb
from tests.support.runtime_plans import plan_of, scene, track, verified

BOX = {
    "id": "o1",
    "kind": "box",
    "center": [650, 0],
    "size_m": [20, 10],
    "height_m": 30,
    "yaw_deg": 20,
    "label": "block",
}
SURVIVORS = [
    {"id": "s1", "position": [750, 0, 0], "thermal": 0.9},
    {"id": "s2", "position": [750, 200, 0], "thermal": 0.9},
]


def _codes(res, uav=None):
    return {v["code"] for v in res.metrics["violations"] if uav is None or v["uav"] == uav}


def _states(res, uav):
    return [(e["t_s"], e["uavs"][uav]) for e in res.trace_events if e["kind"] == "state"]


@pytest.fixture(scope="module")
def empty_scene():
    return scene()


def test_hover_holds_altitude_and_lands(empty_scene):
    plan = plan_of(track("UAV2", "searcher", (0, 0), 20.0, [], hover_s=15.0))
    res = simulate(plan, empty_scene, None, verification=verified(plan))
    m = res.metrics
    assert m["success"] and m["verified"] and m["violations"] == []
    hover = [s["p"][2] for t, s in _states(res, "UAV2") if 10.0 <= t <= 20.0]
    assert hover and max(abs(z - 20.0) for z in hover) < 0.3
    assert m["returned"]["UAV2"] and m["max_tracking_error_m"]["UAV2"] < 1.0


def test_tracking_at_cruise_within_margin(empty_scene):
    square = [(400, -25), (400, 300), (0, 300)]
    plan = plan_of(track("UAV3", "relay", (0, 25), 80.0, square))
    res = simulate(plan, empty_scene, None, verification=verified(plan))
    speeds = [math.hypot(*s["v"][:2]) for _, s in _states(res, "UAV3")]
    assert max(speeds) > 9.0  # really at cruise
    assert max(speeds) < 10.0  # and under the 10 m/s limit
    err = res.metrics["max_tracking_error_m"]["UAV3"]
    assert err < limits_from_kb(None).tracking_margin_m, f"tracking error {err} m"
    assert res.metrics["returned"]["UAV3"]


def test_collision_with_obstacle_is_caught():
    sc = scene(obstacles=[BOX])
    plan = plan_of(track("UAV3", "relay", (0, 25), 20.0, [(800, 0)]))
    res = simulate(plan, sc, None, allow_invalid=True)
    hits = [v for v in res.metrics["violations"] if v["code"] == "CRF-E301"]
    assert hits and hits[0]["uav"] == "UAV3" and "o1" in hits[0]["message"]
    assert 60.0 < hits[0]["t_s"] < 120.0
    assert "CRF-E304" in _codes(res, "UAV3")  # low over ground nobody mapped
    assert not res.metrics["success"] and res.metrics["marks"]


def _wind_scene(active_s=20.0):
    wz = {
        "id": "w1",
        "center": [750, 50, 40],
        "radius_m": 60,
        "wind_mps": [12, 0, 0],
        "alert_s": active_s - 10,
        "active_s": active_s,
    }
    return scene(wind_zones=[wz])


def escort(points):
    """UAV3 relaying from above along the same points."""
    return track("UAV3", "relay", (0, 25), 110.0, points)


def _hover_in_zone():
    pts = [(750, 50), (751, 50)]
    return plan_of(track("UAV2", "searcher", (0, 0), 70.0, pts, v_mps=9.5), escort(pts))


def test_wind_pushes_a_uav_and_is_flagged():
    plan = _hover_in_zone()
    calm = simulate(plan, scene(), None, verification=verified(plan))
    windy = simulate(plan, _wind_scene(), None, verification=verified(plan), replan=False)
    assert "CRF-E307" in _codes(windy, "UAV2") and "CRF-E307" not in _codes(calm)
    assert (
        windy.metrics["max_tracking_error_m"]["UAV2"]
        > calm.metrics["max_tracking_error_m"]["UAV2"] + 1.0
    )
    kinds = [(e["kind"], e.get("type")) for e in windy.trace_events]
    assert ("event", "wind_alert") in kinds and ("decision", "alert_ignored") in kinds
    assert not windy.metrics["success"]


def test_infrared_detects_survivor_in_footprint():
    sc = scene(survivors=SURVIVORS)
    pts = [(600, 0), (900, 0)]
    plan = plan_of(track("UAV2", "searcher", (0, 0), 70.0, pts, sensor="infrared"), escort(pts))
    res = simulate(plan, sc, None, allow_invalid=True)
    m = res.metrics
    assert m["survivors_total"] == 2 and m["survivors_found"] == 1
    s = m["survivors"][0]
    assert s["id"] == "s1" and s["by"] == "UAV2" and s["position"] == [750.0, 0.0, 0.0]
    ev = [e for e in res.trace_events if e.get("type") == "survivor_detected"]
    assert len(ev) == 1 and ev[0]["t_s"] == s["found_s"]
    x_at_detection = ev[0]["uav_position"][0]
    assert 750 - 70 - 10 < x_at_detection <= 750 - 70 + 1  # at the footprint's leading edge
    strict_lim = replace(limits_from_kb(None), detection_threshold=0.95)
    strict = simulate(plan, sc, strict_lim, allow_invalid=True)
    assert strict.metrics["survivors_found"] == 0


def test_same_seed_same_trace():
    sc = scene(obstacles=[BOX], survivors=SURVIVORS)
    plan = plan_of(track("UAV1", "inspector", (0, -25), 100.0, [(800, 0)], sensor="scene"))
    a = simulate(plan, sc, None, seed=3, allow_invalid=True)
    b = simulate(plan, sc, None, seed=3, allow_invalid=True)
    assert a.trace_events == b.trace_events and a.metrics == b.metrics


def test_gate_refuses_unverified_or_other_plans(empty_scene):
    plan = plan_of(track("UAV2", "searcher", (0, 0), 10.0, []))
    other = plan_of(track("UAV2", "searcher", (0, 0), 12.0, []))
    with pytest.raises(PlanRejected, match="no verification record"):
        simulate(plan, empty_scene)
    with pytest.raises(PlanRejected, match="verified plan was"):
        simulate(plan, empty_scene, verification=verified(other))
    with pytest.raises(PlanRejected, match="invalid"):
        simulate(plan, empty_scene, verification=Verification("invalid", plan.digest()))
    res = simulate(
        plan,
        empty_scene,
        verification={"verdict": "invalid", "plan_digest": plan.digest()},
        allow_invalid=True,
    )
    assert res.metrics["verified"] is False and "UNVERIFIED" in res.metrics["marks"][0]
    assert res.trace_events[0]["verified"] is False and res.trace_events[0]["marks"]


def test_invalid_plan_flown_shows_the_violation_when_the_verifier_predicted():
    """The relay stops at (300, 25) while the searcher flies on to (900, 0): the verifier says
    CRF-E401 from the instant the link passes 400 m less its tracking margins; flown with the
    test-only override, the monitor sees the same code for the same pair within a second of it."""
    from knowledge_base.kb import load_kb
    from verifier.checks.run import check
    from verifier.resolution.rules import LinkRule, Rules

    kb = load_kb()
    sc = scene()
    linger = [(300, 25)] + [(300, 25 + (k % 2)) for k in range(60)]
    plan = plan_of(track("UAV2", "searcher", (0, 0), 70.0, [(900, 0)]),
                   track("UAV3", "relay", (0, 25), 110.0, linger))  # fmt: skip
    rules = Rules(links=(LinkRule("UAV2", "UAV3", 400.0),))
    report = check(plan, rules, sc, kb)
    e401 = [d for d in report.diagnostics if d.code == "CRF-E401"]
    assert report.verdict == "invalid" and e401
    predicted = min(d.counterexample.window_s[0] for d in e401)
    record = Verification(report.verdict, plan.digest(), rules)  # the monitor watches its rules
    res = simulate(plan, sc, kb, allow_invalid=True, verification=record)
    seen = [v for v in res.metrics["violations"] if v["code"] == "CRF-E401"]
    assert seen and "UAV2 -- UAV3" in seen[0]["message"]
    # the verifier plans with 2 x 3 m of tracking margin: it may only be earlier, and barely
    assert predicted - 0.1 <= seen[0]["t_s"] <= predicted + 1.0, (predicted, seen[0]["t_s"])
