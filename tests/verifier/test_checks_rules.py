"""Every code the checks emit: a plan that triggers it (code, time, value) and a valid near miss."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from knowledge_base.geometry import rect
from tests.support.checks import (
    TrackBuilder,
    make_kb,
    make_plan,
    make_rules,
    make_scene,
    move_waypoint,
    shift_time,
    span,
    with_track,
)
from verifier import checks
from verifier.checks.common import CheckIncomplete
from verifier.checks.run import check
from verifier.plan import Plan
from verifier.resolution.rules import (
    AltitudeBand,
    AltitudeRule,
    AvoidRule,
    LinkRule,
    Rules,
    WindRule,
)

SCENE = make_scene()
MAPPED_SCENE = make_scene(known_obstacles=True)
KB = make_kb()


def run(plan, rules=None, scene=SCENE, kb=KB):
    return check(plan, rules if rules is not None else make_rules(), scene, kb)


def only(report, code):
    found = [d for d in report.diagnostics if d.code == code]
    assert found, f"expected {code}, got {report.codes()}"
    return found[0]


def out_and_back(
    uav, start, far, z, *, t0=0.0, hold_s=0.0, action="goto", task="t", line=60, sensor="off"
):
    """Take off to z, fly to `far` (x, y), hold there, come back and land."""
    b = TrackBuilder(uav, "", start, t0=t0)
    b.to((start[0], start[1], z), action="takeoff", line=line, task=task)
    b.to((far[0], far[1], z), action=action, line=line + 1, task=task, sensor=sensor)
    if hold_s:
        b.hold_until(b.wps[-1].t_s + hold_s, action="station", line=line + 2, task=task)
    b.to((start[0], start[1], z), action="return", line=line + 3, task=task)
    b.to(start, action="return", line=line + 3, task=task)
    return b.build()


def mini(*tracks) -> Plan:
    return Plan("mini", "scene-test", {t.uav: t for t in tracks})


def test_reference_plan_is_valid():
    rep = run(make_plan())
    assert rep.verdict == "valid", [d.message for d in rep.diagnostics]
    assert [c.achieved for c in rep.coverage] == [1.0, 1.0]
    doc = rep.to_json()
    assert set(doc) >= {"verdict", "mission", "diagnostics", "stats"}
    assert doc["stats"]["uavs"] == 3 and doc["stats"]["segments"] == make_plan().segment_count
    json.dumps(doc)


def test_reference_plan_is_valid_when_all_obstacles_are_known():
    assert run(make_plan(), scene=MAPPED_SCENE).verdict == "valid"


# --- E203 ----------------------------------------------------------------------------------


def test_e203_deadline_and_near_miss():
    plan = make_plan()
    end = plan.uavs["UAV3"].waypoints[-1].t_s
    rep = run(plan, make_rules(deadline_s=end - 10))
    d = only(rep, "CRF-E203")
    assert rep.verdict == "invalid"
    assert d.counterexample.value == pytest.approx(end) and d.span == span(9)
    assert run(plan, make_rules(deadline_s=end + 0.01)).verdict == "valid"


def _with_provisional_scan():
    """The reference plan with UAV2's first scan segment provisional."""
    plan = make_plan()
    wps = list(plan.uavs["UAV2"].waypoints)
    k = next(i for i, w in enumerate(wps) if w.action == "scan")
    wps[k] = replace(wps[k], provisional=True)
    return with_track(plan, replace(plan.uavs["UAV2"], waypoints=tuple(wps)))


def test_e203_provisional_legs_keep_the_detour_allowance():
    plan = _with_provisional_scan()
    # UAV2 and UAV3, the relay linked to it, keep the allowance
    land = max(plan.uavs[u].waypoints[-1].t_s for u in ("UAV2", "UAV3"))
    rep = run(plan, make_rules(deadline_s=land + 179.0))
    assert "CRF-E203" in rep.codes()
    assert "detour allowance" in only(rep, "CRF-E203").message
    rep = run(plan, make_rules(deadline_s=land + 181.0))
    assert rep.verdict == "valid" and len(rep.provisional) == 1


def test_e203_the_relay_of_a_uav_with_provisional_legs_keeps_the_allowance_too():
    """Its track follows the detours; in flight (now_s > 0) the allowance is being spent."""
    plan = _with_provisional_scan()
    t = plan.uavs["UAV3"].waypoints
    airborne = t[-1].t_s - t[0].t_s
    rules = make_rules(usable_endurance_s=airborne + 100.0)  # UAV2 is airborne for less
    assert plan.uavs["UAV3"].role == "relay" and any(ln.a == "UAV2" for ln in rules.links)
    rep = run(plan, rules)
    d = only(rep, "CRF-E203")
    assert "UAV3" in d.message and "kept free for detours" in d.message
    inflight = check(plan, rules, SCENE, KB, now_s=1.0)
    assert "CRF-E203" not in inflight.codes()


def test_e203_endurance():
    plan = make_plan()
    t = plan.uavs["UAV3"].waypoints
    airborne = t[-1].t_s - t[0].t_s
    rep = run(plan, make_rules(usable_endurance_s=airborne - 5))
    d = only(rep, "CRF-E203")
    assert d.counterexample.value == pytest.approx(airborne)
    assert d.counterexample.t_s == pytest.approx(airborne - 5)
    assert run(plan, make_rules(usable_endurance_s=airborne + 0.01)).verdict == "valid"


# --- E205 ----------------------------------------------------------------------------------


def test_e205_not_landed_and_landed_beside_pad():
    plan = make_plan()
    wps = plan.uavs["UAV2"].waypoints
    rep = run(with_track(plan, replace(plan.uavs["UAV2"], waypoints=wps[:-1])))
    d = only(rep, "CRF-E205")
    assert "in the air" in d.message and d.counterexample.value == pytest.approx(60.0)
    off = move_waypoint(plan, "UAV2", len(wps) - 1, (0.0, 0.6, 0.0))
    assert only(run(off), "CRF-E205").counterexample.value == pytest.approx(0.6)
    near = move_waypoint(plan, "UAV2", len(wps) - 1, (0.0, 0.4, 0.0))
    assert run(near).verdict == "valid"


# --- E301 ----------------------------------------------------------------------------------


def test_e301_clearance_cylinder_and_near_miss():
    # UAV1 hovers beside the water tower (cylinder r 12 at (420, 520), 45 m high) at 30 m.
    rules = Rules(clearance_m=10.0, clearance_span=span(7))  # limit 13.5 m
    for gap, bad in ((13.0, True), (13.6, False)):
        t = out_and_back("UAV1", (0.0, -25.0, 0.0), (420.0, 520.0 - 12.0 - gap), 30.0, hold_s=20.0)
        rep = run(mini(t), rules, MAPPED_SCENE)
        if bad:
            d = only(rep, "CRF-E301")
            assert d.counterexample.value == pytest.approx(13.0, abs=1e-6)
            assert d.counterexample.limit == pytest.approx(13.5)
            assert "obstacle-2" in d.message and d.span == span(7)
            lo, hi = d.counterexample.window_s
            assert lo < d.counterexample.t_s <= hi
            assert d.related and d.related[0].span.line in (61, 62)
        else:
            assert rep.verdict == "valid", rep.codes()


def _over_the_building(z):
    b = TrackBuilder("UAV1", "", (0.0, -25.0, 0.0))
    b.to((0, -25, z), action="takeoff", line=60)
    b.to((500, 380, z), action="goto", line=61)
    b.to((700, 380, z), action="goto", line=62)  # straight over the box centre (610, 380)
    b.to((0, -25, z), action="return", line=63)
    b.to((0, -25, 0), action="return", line=63)
    return mini(b.build())


def test_e301_box_over_the_top():
    # The 32 m collapsed building: flying straight over it at 40 m leaves 8 m < 8.5 m.
    rules = Rules(clearance_m=5.0)
    d = only(run(_over_the_building(40.0), rules, MAPPED_SCENE), "CRF-E301")
    assert d.counterexample.value == pytest.approx(8.0, abs=1e-6)
    assert d.related[0].span.line == 62
    assert d.counterexample.positions["UAV1"][2] == pytest.approx(40.0)
    assert run(_over_the_building(40.6), rules, MAPPED_SCENE).verdict == "valid"


# --- E302 ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("dz", "bad"), [(5.0, True), (7.05, False)])
def test_e302_separation(dz, bad):
    # UAV2 hovers at (150, -25, 50 + dz) while UAV1 passes beneath at 50 m.
    u1 = out_and_back("UAV1", (0.0, -25.0, 0.0), (300.0, -25.0), 50.0, t0=20.0)
    u2 = out_and_back("UAV2", (0.0, 0.0, 0.0), (150.0, -25.0), 50.0 + dz, hold_s=60.0)
    rep = run(mini(u1, u2), Rules())
    if not bad:
        assert rep.verdict == "valid", rep.codes()
        return
    found = [d for d in rep.diagnostics if d.code == "CRF-E302"]
    assert len(found) == 2  # out and back: two windows, one diagnostic each
    d = min(found, key=lambda d: d.counterexample.t_s)
    assert d.counterexample.value == pytest.approx(5.0, abs=1e-6)
    assert d.counterexample.limit == pytest.approx(7.0)
    t_pass = u1.waypoints[2].t_s + 150.0 / 9.5
    assert d.counterexample.t_s == pytest.approx(t_pass, abs=1e-6)
    lo, hi = d.counterexample.window_s
    half = np.sqrt(7.0**2 - 5.0**2) / 9.5
    assert (lo, hi) == pytest.approx((t_pass - half, t_pass + half), abs=1e-6)
    assert "UAV1 and UAV2 are 5.0 m apart" in d.message


def test_e302_grounded_uavs_are_not_checked():
    # Two UAVs sitting 5 m apart on the ground are not airborne: no separation issue.
    u1 = out_and_back("UAV1", (0.0, -25.0, 0.0), (300.0, -25.0), 50.0)
    u2 = (
        TrackBuilder("UAV2", "", (0.0, -20.0, 0.0))
        .hold_until(400, action="station", line=70)
        .build()
    )
    rep = run(mini(u1, u2), Rules(), kb=None)
    assert "CRF-E302" not in rep.codes()


# --- E303 ----------------------------------------------------------------------------------


def test_e303_bound_band_and_ceiling():
    t = out_and_back("UAV1", (0.0, -25.0, 0.0), (300.0, -25.0), 50.0, action="scan", task="t")
    bound = Rules(altitudes=(AltitudeRule("UAV1", "<=", 45.0, span=span(5)),))
    d = only(run(mini(t), bound), "CRF-E303")
    assert d.counterexample.value == pytest.approx(50.0) and d.span == span(5)
    # the climb inside the base area is allowed: the window starts when UAV1 leaves it
    t_exit = t.waypoints[1].t_s + np.sqrt(50.0**2 - 25.0**2) / 9.5
    assert d.counterexample.window_s[0] == pytest.approx(t_exit, abs=1e-6)
    # bounds, bands and the ceiling are tightened by the 3 m tracking margin (issue 14)
    assert run(mini(t), Rules(altitudes=(AltitudeRule("UAV1", "<=", 50.0),))).verdict == "invalid"
    assert run(mini(t), Rules(altitudes=(AltitudeRule("UAV1", "<=", 53.0),))).verdict == "valid"
    band = Rules(bands=(AltitudeBand("UAV1", 55.0, 80.0, "t", span(6)),))
    d = only(run(mini(t), band), "CRF-E303")
    assert d.counterexample.value == pytest.approx(50.0) and "band" in d.message
    assert run(mini(t), Rules(bands=(AltitudeBand("UAV1", 50.0, 80.0, "t"),))).verdict == "invalid"
    assert run(mini(t), Rules(bands=(AltitudeBand("UAV1", 47.0, 80.0, "t"),))).verdict == "valid"
    d = only(run(mini(t), Rules(ceiling_m=49.0)), "CRF-E303")
    assert "ceiling" in d.message
    assert run(mini(t), Rules(ceiling_m=52.9)).verdict == "invalid"
    assert run(mini(t), Rules(ceiling_m=53.0)).verdict == "valid"


# --- E304 ----------------------------------------------------------------------------------


def test_e304_low_over_unmapped_ground():
    t = out_and_back("UAV1", (0.0, -25.0, 0.0), (300.0, -25.0), 50.0)
    rules = Rules(altitudes=(AltitudeRule("UAV1", ">=", 60.0, True, span(5)),))
    d = only(run(mini(t), rules), "CRF-E304")
    # violated from the moment the margin disc reaches ground outside the base area
    t_exit = t.waypoints[1].t_s + np.sqrt(50.0**2 - 25.0**2) / 9.5
    lo, hi = d.counterexample.window_s
    assert t_exit - 1.0 < lo <= t_exit + 1e-6 and lo <= d.counterexample.t_s <= hi
    assert d.counterexample.value == pytest.approx(50.0)
    assert run(mini(t), rules, MAPPED_SCENE).verdict == "valid"  # every obstacle known
    high = out_and_back("UAV1", (0.0, -25.0, 0.0), (300.0, -25.0), 60.0)
    assert run(mini(high), rules).verdict == "valid"


def test_e304_searcher_starting_before_mapping_is_done():
    plan = shift_time(make_plan(), "UAV2", -200.0)
    d = only(run(plan), "CRF-E304")
    assert "UAV2" in d.message and d.counterexample.value < 60.0
    assert d.span == span(5)
    # the reference plan (searcher after the mapping) is fine
    assert "CRF-E304" not in run(make_plan()).codes()


# --- E305 ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("x", "bad"), [(998.0, True), (996.9, False)])
def test_e305_geofence(x, bad):
    t = out_and_back("UAV1", (0.0, -25.0, 0.0), (x, -25.0), 50.0)
    rep = run(mini(t), Rules())
    if bad:
        d = only(rep, "CRF-E305")
        assert d.counterexample.value == pytest.approx(2.0)
        assert d.counterexample.positions["UAV1"][0] == pytest.approx(998.0)
    else:
        assert rep.verdict == "valid", rep.codes()


def test_e305_stated_disc_geofence_allows_the_base_area():
    from knowledge_base.geometry import Circle

    fence = Circle((300.0, 0.0), 310.0)  # does not hold the pads' surroundings fully
    t = out_and_back("UAV1", (0.0, -25.0, 0.0), (400.0, -25.0), 50.0)
    rep = run(mini(t), Rules(geofence=fence, geofence_span=span(12)))
    assert rep.verdict == "valid", [d.message for d in rep.diagnostics]
    far = out_and_back("UAV1", (0.0, -25.0, 0.0), (608.0, -25.0), 50.0)
    d = only(run(mini(far), Rules(geofence=fence, geofence_span=span(12))), "CRF-E305")
    assert d.span == span(12)


# --- E306 ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("gap", "bad"), [(2.9, True), (3.1, False)])
def test_e306_avoided_region(gap, bad):
    region = rect((100.0, 0.0), (200.0, 100.0))
    rules = Rules(avoids=(AvoidRule(region, 0.0, "sector X", span(13)),))
    b = TrackBuilder("UAV1", "", (0.0, -25.0, 0.0))
    b.to((0, -25, 50), action="takeoff", line=60)
    b.to((50, -gap, 50), action="goto", line=61)
    b.to((300, -gap, 50), action="goto", line=62)
    b.to((0, -25, 50), action="return", line=63)
    b.to((0, -25, 0), action="return", line=63)
    rep = run(mini(b.build()), rules)
    if bad:
        d = only(rep, "CRF-E306")
        assert d.counterexample.value == pytest.approx(2.9, abs=1e-6) and d.span == span(13)
        assert "sector X" in d.message
    else:
        assert rep.verdict == "valid", rep.codes()


# --- E307 ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("gap", "bad"), [(100.0, True), (103.1, False)])
def test_e307_wind_zone(gap, bad):
    # wind-1: centre (700, 600, 40), radius 80, active from 130 s; margin 20 + 3 -> 103 m
    rules = Rules(wind=WindRule(20.0, span(8)))
    t = out_and_back("UAV1", (0.0, -25.0, 0.0), (700.0, 600.0 - gap), 40.0, hold_s=30.0)
    rep = run(mini(t), rules)
    if bad:
        d = only(rep, "CRF-E307")
        assert d.counterexample.value == pytest.approx(100.0, abs=1e-6)
        assert d.counterexample.limit == pytest.approx(103.0)
        assert d.counterexample.t_s >= 130.0
    else:
        assert rep.verdict == "valid", rep.codes()


def test_e307_zone_not_active_yet_or_not_known():
    rules = Rules(wind=WindRule(20.0))
    t = out_and_back("UAV1", (0.0, -25.0, 0.0), (700.0, 500.0), 40.0, hold_s=60.0)
    late = with_track(mini(t), t)
    assert "CRF-E307" in run(late, rules).codes()
    # the same pass, but the zone is announced only at 95 s and we check before flight
    hidden = replace(SCENE, known=replace(SCENE.known, wind_zones=False))
    assert "CRF-E307" not in check(late, rules, hidden, KB).codes()
    assert "CRF-E307" in check(late, rules, hidden, KB, now_s=100.0).codes()


# --- E401 ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("x", "bad"), [(395.0, True), (390.0, False)])
def test_e401_link_distance(x, bad):
    # UAV3 hovers at (0, 25, 50) in the base area; UAV1 flies out along y = -25 at 50 m.
    relay = out_and_back("UAV3", (0.0, 25.0, 0.0), (0.0, 25.0), 50.0, hold_s=200.0)
    u1 = out_and_back("UAV1", (0.0, -25.0, 0.0), (x, -25.0), 50.0, t0=20.0)
    rules = Rules(links=(LinkRule("UAV1", "UAV3", 400.0, span(2)),))
    rep = run(mini(relay, u1), rules)
    if not bad:
        assert rep.verdict == "valid", [d.message for d in rep.diagnostics]
        return
    d = only(rep, "CRF-E401")
    assert d.counterexample.value == pytest.approx(np.hypot(395.0, 50.0), abs=1e-6)
    assert d.counterexample.limit == pytest.approx(394.0)
    assert "link UAV1 -- UAV3 is 398.2 m" in d.message and "394 m planned" in d.message
    assert d.span == span(2)


def test_e401_dependency_on_the_ground():
    relay = out_and_back("UAV3", (0.0, 25.0, 0.0), (0.0, 25.0), 50.0, hold_s=10.0)
    u1 = out_and_back("UAV1", (0.0, -25.0, 0.0), (200.0, -25.0), 50.0, t0=20.0)
    rules = Rules(links=(LinkRule("UAV1", "UAV3", 400.0, span(2)),))
    rep = run(mini(relay, u1), rules)
    d = next(d for d in rep.diagnostics if "on the ground" in d.message)
    assert d.code == "CRF-E401"
    landed = relay.waypoints[-1].t_s
    assert d.counterexample.t_s == pytest.approx(landed, abs=1e-6)
    long_relay = out_and_back("UAV3", (0.0, 25.0, 0.0), (0.0, 25.0), 50.0, hold_s=200.0)
    assert run(mini(long_relay, u1), rules).verdict == "valid"


def test_e401_relay_moved_away_in_reference_plan():
    plan = make_plan()
    wps = plan.uavs["UAV3"].waypoints
    for k, w in enumerate(wps):
        if w.p[:2] == (200.0, 300.0):
            plan = move_waypoint(plan, "UAV3", k, (-150.0, 300.0, 110.0))
    rep = run(plan)
    d = only(rep, "CRF-E401")
    assert d.counterexample.value > 394.0
    assert len([x for x in rep.diagnostics if x.code == "CRF-E401"]) <= 6  # no flood


def test_e401_base_link():
    relay = out_and_back("UAV3", (0.0, 25.0, 0.0), (0.0, 1000.0), 110.0)
    rules = Rules(links=(LinkRule("UAV3", "base", 1000.0, span(4)),))
    d = only(run(mini(relay), rules), "CRF-E401")
    assert d.counterexample.value == pytest.approx(np.hypot(1000.0, 110.0), abs=1e-6)
    assert d.counterexample.limit == pytest.approx(997.0)
    ok = out_and_back("UAV3", (0.0, 25.0, 0.0), (0.0, 990.0), 110.0)
    assert run(mini(ok), rules).verdict == "valid"


# --- E501 / E502 ---------------------------------------------------------------------------


def test_e502_search_coverage_and_near_miss():
    plan = make_plan()
    wps = list(plan.uavs["UAV2"].waypoints)
    for k, w in enumerate(wps):  # the last lane's infrared off
        if w.action == "scan" and w.p[:2] == (500.0, 370.0):
            wps[k] = replace(w, sensor="off")
    plan = with_track(plan, replace(plan.uavs["UAV2"], waypoints=tuple(wps)))
    rep = run(plan)
    d = only(rep, "CRF-E502")
    got = d.counterexample.value
    assert 0.7 < got < 0.95 and d.span == span(11)
    assert rep.coverage[1].achieved == pytest.approx(got)
    rules = make_rules()
    looser = replace(rules.covers[1], fraction=got - 1e-6)
    assert run(plan, replace(rules, covers=(rules.covers[0], looser))).verdict == "valid"


def test_e501_mapping_coverage_with_exclusions():
    plan = make_plan()
    wps = list(plan.uavs["UAV1"].waypoints)
    for k, w in enumerate(wps):  # the mapper's second lane off
        if w.action == "scan" and w.p[:2] == (530.0, 370.0):
            wps[k] = replace(w, sensor="off")
    plan = with_track(plan, replace(plan.uavs["UAV1"], waypoints=tuple(wps)))
    rules = make_rules(altitudes=())
    d = only(run(plan, rules), "CRF-E501")
    assert d.counterexample.value < 0.95
    # exclude the unmapped north part as avoided: the flyable part is then covered
    north = rect((250.0, 331.0), (550.0, 450.0))
    rules = replace(rules, avoids=(AvoidRule(north, 0.0, "north strip"),))
    rep = run(plan, rules)
    cov = rep.coverage[0]
    assert cov.excluded["avoid north strip"] > 0 and cov.achieved >= 0.95
    assert "CRF-E501" not in rep.codes()


# --- W601, U901 ----------------------------------------------------------------------------


def test_w601_is_a_warning_and_keeps_the_verdict():
    plan = make_plan()
    wps = list(plan.uavs["UAV2"].waypoints)
    new = tuple(replace(w, p=(w.p[0], w.p[1], 35.0)) if w.p[2] == 30.0 else w for w in wps)
    plan = with_track(plan, replace(plan.uavs["UAV2"], waypoints=new))
    rep = run(plan)
    d = only(rep, "CRF-W601")
    assert rep.verdict == "valid" and d.counterexample.value == pytest.approx(35.0)
    assert "CRF-W601" not in run(make_plan()).codes()


def test_u901_when_a_check_cannot_finish(monkeypatch):
    def stuck(ctx):
        raise CheckIncomplete("solver hit its resource limit")

    monkeypatch.setattr(checks.separation, "check", stuck, raising=True)
    rep = run(make_plan())
    assert rep.verdict == "unknown" and rep.codes() == ["CRF-U901"]
    assert "separation" in rep.diagnostics[0].message


def test_u901_internal_error_is_never_valid(monkeypatch):
    def broken(ctx):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(checks.links, "check", broken, raising=True)
    assert run(make_plan()).verdict == "unknown"


def test_malformed_plan_is_a_clear_error():
    plan = make_plan()
    bad = move_waypoint(plan, "UAV1", 3, (float("nan"), 0.0, 10.0))
    with pytest.raises(ValueError, match="UAV1 waypoint 3"):
        run(bad)


def test_report_is_deterministic():
    a = run(shift_time(make_plan(), "UAV2", -200.0)).to_json()
    b = run(shift_time(make_plan(), "UAV2", -200.0)).to_json()
    a["stats"].pop("check_ms")
    b["stats"].pop("check_ms")
    assert a == b
