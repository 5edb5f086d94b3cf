"""Failsafes (link, endurance, abort) and the replanning hooks (wind alert, revealed obstacles)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from runtime import RefineEvent, WorldKnowledge, simulate
from runtime.gate import Verification
from runtime.params import limits_from_kb
from tests.support.runtime_plans import plan_of, scene, track, verified
from verifier.plan import UavTrack

BOX = {
    "id": "o1",
    "kind": "box",
    "center": [650, 0],
    "size_m": [20, 10],
    "height_m": 30,
    "yaw_deg": 0,
    "label": "block",
}
WIND = {
    "id": "w1",
    "center": [750, 50, 40],
    "radius_m": 60,
    "wind_mps": [12, 0, 0],
    "alert_s": 15,
    "active_s": 60,
}


def _decisions(res, type_=None):
    return [
        e
        for e in res.trace_events
        if e["kind"] == "decision" and (type_ is None or e["type"] == type_)
    ]


def test_link_loss_holds_then_returns():
    # a searcher alone: no relay in the air once it leaves the base area
    plan = plan_of(track("UAV2", "searcher", (0, 0), 70.0, [(600, 0)]))
    res = simulate(plan, scene(), None, verification=verified(plan))
    hold, ret = _decisions(res, "failsafe_hold"), _decisions(res, "failsafe_return")
    assert hold and ret and hold[0]["uavs"] == ["UAV2"] and ret[0]["uavs"] == ["UAV2"]
    assert ret[0]["t_s"] - hold[0]["t_s"] == pytest.approx(15.0, abs=0.3)
    assert res.metrics["returned"]["UAV2"] and "CRF-E401" in {
        v["code"] for v in res.metrics["violations"]
    }


def test_endurance_reserve_sends_home():
    plan = plan_of(track("UAV3", "relay", (0, 25), 60.0, [(500, 25)]))
    base = limits_from_kb(None)
    lim = replace(base, kb=replace(base.kb, endurance_s=100.0, reserve_fraction=0.1))
    res = simulate(plan, scene(), lim, verification=verified(plan))
    ret = _decisions(res, "failsafe_return")
    assert ret and "endurance" in ret[0]["reason"] and ret[0]["t_s"] == pytest.approx(90.0, abs=1.5)
    assert res.metrics["returned"]["UAV3"]


def test_abort_sends_every_uav_home():
    plan = plan_of(
        track("UAV3", "relay", (0, 25), 60.0, [(500, 25)]),
        track("UAV1", "inspector", (0, -25), 80.0, [(400, -25)]),
    )
    res = simulate(plan, scene(), None, verification=verified(plan), abort_s=40.0)
    ret = _decisions(res, "failsafe_return")
    assert (
        ret
        and ret[0]["t_s"] == pytest.approx(40.0, abs=0.1)
        and set(ret[0]["uavs"]) == {"UAV1", "UAV3"}
    )
    assert all(res.metrics["returned"].values())


def _wind_plan():
    pts = [(750, 50), (760, 50)]
    return plan_of(
        track("UAV2", "searcher", (0, 0), 70.0, pts), track("UAV3", "relay", (0, 25), 110.0, pts)
    )


def test_wind_alert_refine_swaps_in_a_verified_plan():
    plan = _wind_plan()
    safe = plan_of(
        track("UAV2", "searcher", (0, 0), 70.0, [(300, 0)]),
        track("UAV3", "relay", (0, 25), 110.0, [(300, 0)]),
        mission="refined",
    )
    calls = []

    def refine(event, knowledge):
        calls.append((event, knowledge))
        return safe, verified(safe)

    res = simulate(plan, scene(wind_zones=[WIND]), None, verification=verified(plan), refine=refine)
    ev, wk = calls[0]
    assert isinstance(ev, RefineEvent) and ev.kind == "wind_alert" and ev.uavs == ("UAV2",)
    assert (
        isinstance(wk, WorldKnowledge)
        and wk.alerted_wind_zones == ("w1",)
        and wk.t_s == pytest.approx(15.0, abs=0.05)
    )
    assert res.metrics["replans"] == 1 and res.metrics["plan_digest"] == safe.digest()
    assert "CRF-E307" not in {v["code"] for v in res.metrics["violations"]}


def test_wind_alert_without_refined_plan_returns_affected():
    plan = _wind_plan()
    res = simulate(
        plan, scene(wind_zones=[WIND]), None, verification=verified(plan), refine=lambda e, k: None
    )
    assert _decisions(res, "refine_declined")
    ret = _decisions(res, "failsafe_return")
    assert ret and ret[0]["uavs"] == ["UAV2"] and res.metrics["replans"] == 0
    assert "CRF-E307" not in {v["code"] for v in res.metrics["violations"]}


def test_refined_plan_must_be_verified():
    plan = _wind_plan()
    other = plan_of(track("UAV2", "searcher", (0, 0), 70.0, [(300, 0)]))
    res = simulate(
        plan,
        scene(wind_zones=[WIND]),
        None,
        verification=verified(plan),
        refine=lambda e, k: (other, Verification("valid", plan.digest())),
    )
    assert _decisions(res, "refine_rejected") and res.metrics["replans"] == 0


def test_no_replan_ignores_alert_and_flies_into_the_zone():
    plan = _wind_plan()
    res = simulate(
        plan,
        scene(wind_zones=[WIND]),
        None,
        verification=verified(plan),
        replan=False,
        refine=lambda e, k: pytest.fail("refine must not be called for alerts with replan=False"),
    )
    assert _decisions(res, "alert_ignored")
    assert "CRF-E307" in {v["code"] for v in res.metrics["violations"]}


def _fly_over_block(alt_m: float, hover_s: float, one_segment: bool = False):
    """UAV1 maps over the block at 100 m; UAV3 hovers hover_s, then flies a provisional leg at
    alt_m across it (one_segment: that leg as one segment, as a lowered lane is). The result,
    the refinements asked for as (event, knowledge), and UAV3's track."""
    mapper = track("UAV1", "inspector", (0, -25), 100.0, [(700, 0)], sensor="scene")
    low = track(
        "UAV3", "relay", (0, 25), alt_m, [(400, 0), (800, 0)], hover_s=hover_s,
        provisional_legs=(1,),
    )  # fmt: skip
    if one_segment:  # the leg's first waypoint, then where it ends
        legs = [k for k, w in enumerate(low.waypoints) if w.provisional]
        wps = low.waypoints[: legs[0] + 1] + low.waypoints[legs[-1] + 1 :]
        low = UavTrack(low.uav, low.role, wps)
    plan = plan_of(mapper, low)
    seen = []
    res = simulate(
        plan,
        scene(obstacles=[BOX]),
        None,
        verification=verified(plan),
        refine=lambda e, k: seen.append((e, k)),
    )
    return res, seen, low


def test_mapping_reveals_obstacle_under_provisional_leg():
    # UAV3 waits, then its provisional leg at 20 m crosses the block UAV1 maps
    res, seen, _ = _fly_over_block(20.0, 60.0)
    assert "o1" in res.metrics["discovered_obstacles"]
    ev, wk = seen[0]
    assert (
        ev.kind == "obstacles_revealed" and ev.uavs == ("UAV3",) and "o1" in wk.discovered_obstacles
    )
    assert wk.ground.height_m.max() == pytest.approx(30.0, abs=0.5)
    ret = _decisions(res, "failsafe_return")
    assert ret and ret[0]["uavs"] == ["UAV3"] and "provisional" in ret[0]["reason"]
    assert "CRF-E301" not in {v["code"] for v in res.metrics["violations"]}


@pytest.mark.parametrize(("slack_m", "raised"), [(-0.25, True), (0.25, False)])
def test_a_provisional_leg_over_a_revealed_top_keeps_the_airframe_radius_too(slack_m, raised):
    """The check's E301 bound over an obstacle's top is clearance + airframe + tracking margin
    (8.5 m with the KB's 5 m clearance); the conflict test left the airframe out. The default
    mission's seed 5 flew its searcher's lane at 30 m over a 17 m wall found 196 s before,
    13.0 m above it (bound 13.5 m), and every refinement after called that a violation already
    flown."""
    lim = limits_from_kb(None)
    bound = lim.default_clearance_m + lim.airframe_radius_m + lim.tracking_margin_m
    _, seen, _ = _fly_over_block(BOX["height_m"] + bound + slack_m, 60.0)
    assert bool(seen) == raised
    if raised:
        assert seen[0][0].kind == "obstacles_revealed" and seen[0][0].uavs == ("UAV3",)


def test_an_obstacle_found_ahead_on_the_provisional_leg_being_flown_is_a_conflict():
    """A lowered lane is one segment; the conflict test skipped every segment begun before the
    obstacle was found, so an obstacle revealed ahead on the lane being flown was never raised.
    Here UAV3's low leg is one 400 m segment, begun 2 s before the mapper finds the block."""
    res, seen, low = _fly_over_block(20.0, 30.0, one_segment=True)
    k = next(k for k, w in enumerate(low.waypoints) if w.provisional)
    start, end = low.waypoints[k].t_s, low.waypoints[k + 1].t_s
    found = res.ground.discovered["o1"]
    assert start < found < end  # found while UAV3 flies the leg, before it gets there
    ev = seen[0][0]
    assert ev.kind == "obstacles_revealed" and ev.uavs == ("UAV3",)
    assert ev.t_s == pytest.approx(found)
    assert "CRF-E301" not in {v["code"] for v in res.metrics["violations"]}


def test_failsafe_return_goes_around_an_announced_wind_zone():
    """No refined plan for an alert: the way home bends around the zone, which lies between
    the UAVs and the base, instead of crossing it once it is live."""
    zone = {**WIND, "center": [500, 0, 70], "alert_s": 95.0, "active_s": 105.0}
    pts = [(850, 0), (860, 0)]
    plan = plan_of(track("UAV2", "searcher", (0, 0), 70.0, pts),
                   track("UAV3", "relay", (0, 25), 110.0, pts))  # fmt: skip
    res = simulate(
        plan, scene(wind_zones=[zone]), None, verification=verified(plan), refine=lambda e, k: None
    )
    ret = _decisions(res, "failsafe_return")
    assert ret and "UAV2" in ret[0]["uavs"] and ret[0]["t_s"] == pytest.approx(95.0, abs=0.1)
    assert "CRF-E307" not in {v["code"] for v in res.metrics["violations"]}
    assert res.metrics["returned"]["UAV2"]


def test_failsafe_return_cancels_launches_still_to_come():
    from tests.support.runtime_plans import _Builder

    late = _Builder((0, 0))
    late.wait(120.0)  # on the pad until the mapper is done, say
    late.move((0, 0, 60.0), 3.0, "off")
    late.move((0, 0, 0.0), 2.0, "off")
    plan = plan_of(
        track("UAV1", "inspector", (0, -25), 80.0, [(30, -25)]),
        UavTrack("UAV2", "searcher", tuple(late.wps)),
    )
    res = simulate(plan, scene(), None, verification=verified(plan), abort_s=20.0)
    cancelled = _decisions(res, "launch_cancelled")
    assert cancelled and cancelled[0]["uavs"] == ["UAV2"]
    assert res.metrics["flight_time_s"]["UAV2"] == 0.0 and all(res.metrics["returned"].values())
    assert res.metrics["mission_time_s"] < 120.0


def test_relay_escorts_the_uavs_sent_home():
    """UAV2 is sent home (a wind alert, no refined plan); the relay's plan had it linger far
    out where UAV2 was meant to be. It escorts UAV2 home instead, so the link holds."""
    zone = {**WIND, "center": [800, 0, 40], "alert_s": 90.0, "active_s": 120.0}
    linger = [(600, 25)] + [(600, 25 + (k % 2)) for k in range(120)]
    plan = plan_of(track("UAV2", "searcher", (0, 0), 70.0, [(850, 0), (860, 0)]),
                   track("UAV3", "relay", (0, 25), 110.0, linger))  # fmt: skip
    res = simulate(
        plan, scene(wind_zones=[zone]), None, verification=verified(plan), refine=lambda e, k: None
    )
    ret = _decisions(res, "failsafe_return")
    assert ret and ret[0]["uavs"] == ["UAV2"]
    escort = _decisions(res, "relay_escort")
    assert escort and escort[0]["uavs"] == ["UAV3"] and escort[0]["serving"] == ["UAV2"]
    assert res.metrics["violations"] == [], res.metrics["violations"][:2]
    assert all(res.metrics["returned"].values())
    home = [e for e in _decisions(res, "failsafe_return") if e["uavs"] == ["UAV3"]]
    assert home and "landed" in home[0]["reason"]
