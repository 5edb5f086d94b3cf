"""A lone failsafe return escorted by the relay that also serves a UAV still on its plan
(issues 15 and 18: the relay stayed on its plan and the UAV sent home lost the link)."""

from __future__ import annotations

from runtime import simulate
from tests.support.runtime_plans import _Builder, plan_of, scene, verified
from verifier.plan import UavTrack

# UAV2's way out crosses this zone once it is live: announced at 90 s with no refined plan,
# UAV2 alone is sent home from about 600 m out
ZONE = {"id": "w1", "center": [800, 0, 40], "radius_m": 60, "wind_mps": [12, 0, 0],
        "alert_s": 90.0, "active_s": 120.0}  # fmt: skip


def _out_and_stay(uid, role, pad, alt_m, far, stay_s):
    """Take off, fly to `far`, hover there stay_s, come home and land."""
    b = _Builder(pad)
    b.move((pad[0], pad[1], alt_m), 3.0, "off")
    b.move((far[0], far[1], alt_m), 9.5, "off")
    b.wait(stay_s)
    b.move((pad[0], pad[1], alt_m), 9.5, "off")
    b.move((pad[0], pad[1], 0.0), 2.0, "off")
    return UavTrack(uid, role, tuple(b.wps))


def _searcher():
    b = _Builder((0, 0))
    b.move((0, 0, 70.0), 3.0, "off")
    for x in (850, 860):
        b.move((x, 0, 70.0), 9.5, "off")
    b.move((0, 0, 70.0), 9.5, "off")
    b.move((0, 0, 0.0), 2.0, "off")
    return UavTrack("UAV2", "searcher", tuple(b.wps))


def _fly(inspector_x: float, relay_x: float):
    """The relay (UAV3) serves the inspector (UAV1, hovering at inspector_x) and UAV2."""
    plan = plan_of(
        _out_and_stay("UAV1", "inspector", (0, -25), 80.0, (inspector_x, -25), 300.0),
        _searcher(),
        _out_and_stay("UAV3", "relay", (0, 25), 110.0, (relay_x, 25), 330.0),
    )
    sc = scene(wind_zones=[ZONE])
    return simulate(plan, sc, None, verification=verified(plan), refine=lambda e, k: None)


def _decisions(res, type_):
    return [e for e in res.trace_events if e["kind"] == "decision" and e["type"] == type_]


def _codes(res):
    return [v["code"] for v in res.metrics["violations"]]


def test_relay_escorts_a_lone_return_and_keeps_the_uav_on_its_plan():
    """UAV2 is sent home; the relay's plan stays 650 m out, where it would lose UAV2 half way.
    It escorts both (their mean): UAV1 keeps its plan, and no link is lost."""
    res = _fly(inspector_x=450.0, relay_x=650.0)
    ret = _decisions(res, "failsafe_return")
    assert ret[0]["uavs"] == ["UAV2"] and ret[0]["t_s"] == 90.0
    esc = _decisions(res, "relay_escort")
    assert esc and esc[0]["uavs"] == ["UAV3"] and esc[0]["t_s"] == 90.0
    assert esc[0]["serving"] == ["UAV1", "UAV2"] and "lose UAV2" in esc[0]["reason"]
    assert not any("UAV1" in e["uavs"] for e in ret)  # UAV1 flew its plan to the end
    assert _codes(res) == [], res.metrics["violations"][:2]
    assert all(res.metrics["returned"].values())
    home = [e for e in ret if e["uavs"] == ["UAV3"]]
    assert home and "landed" in home[0]["reason"]


def test_too_far_apart_for_one_relay_they_return_together():
    """UAV1 hovers 700 m out: once UAV2 nears the base no point is within reach of both, so
    UAV1 is sent home too, escorted, before any link is lost."""
    res = _fly(inspector_x=700.0, relay_x=650.0)
    ret = _decisions(res, "failsafe_return")
    assert ret[0]["uavs"] == ["UAV2"]
    together = [e for e in ret if e["uavs"] == ["UAV1"]]
    assert together and "together" in together[0]["reason"]
    assert 90.0 < together[0]["t_s"] < 170.0
    assert _codes(res) == [], res.metrics["violations"][:2]
    assert all(res.metrics["returned"].values())


def test_a_relay_whose_plan_keeps_the_return_in_range_stays_on_it():
    """The relay's plan hovers 300 m out: within reach of UAV2 all the way home (checked on the
    return's reference), so it stays on its plan and nothing is escorted."""
    res = _fly(inspector_x=450.0, relay_x=300.0)
    assert _decisions(res, "failsafe_return")[0]["uavs"] == ["UAV2"]
    assert _decisions(res, "relay_escort") == []
    assert _codes(res) == [], res.metrics["violations"][:2]
    assert all(res.metrics["returned"].values())


def test_a_relay_sent_home_with_the_uav_it_serves_escorts_it_when_its_way_would_lose_it():
    """Abort: every UAV home. UAV2 searches low (30 m) 850 m out, the relay hovers 375 m
    nearer the base; while UAV2 climbs to the transit altitude the relay, flying home alone,
    would draw away out of range, so it escorts UAV2 instead."""
    plan = plan_of(
        _out_and_stay("UAV2", "searcher", (0, 0), 30.0, (850, 0), 200.0),
        _out_and_stay("UAV3", "relay", (0, 25), 110.0, (475, 25), 260.0),
    )
    res = simulate(plan, scene(), None, verification=verified(plan), abort_s=130.0)
    ret = _decisions(res, "failsafe_return")
    assert ret[0]["uavs"] == ["UAV2"] and ret[0]["t_s"] == 130.0
    esc = _decisions(res, "relay_escort")
    assert esc and esc[0]["uavs"] == ["UAV3"] and "abort command" in esc[0]["reason"]
    assert "CRF-E401" not in _codes(res)  # (30 m over unmapped ground is CRF-E304 here)
    assert all(res.metrics["returned"].values())
