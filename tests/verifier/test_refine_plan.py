"""In-flight refinement without the simulator: the past is kept exactly, re-routed legs clear
every revealed obstacle, delays propagate to waiting tasks, the result is re-checked and hashed."""

from __future__ import annotations

import math

import pytest

from knowledge_base.generator import generate_scene
from knowledge_base.scene_io import scene_from_dict
from runtime.replan import RefineEvent, WorldKnowledge
from tests.support.paths import EXAMPLES
from verifier import verify
from verifier.checks.run import check
from verifier.geometry.exact import segment_solid_distance
from verifier.geometry.keepout import wind_disc
from verifier.inflight.path import pieces_of, split_at
from verifier.inflight.refine import make_refiner, scene_as_known
from verifier.plan import UavTrack, Waypoint

PROGRAM = (EXAMPLES / "unified-sar.crf").read_text()
WIND = {"id": "wind-x", "center": [476.3, -453.4, 40.0], "radius_m": 60.0,
        "wind_mps": [12.0, 0.0, 0.0], "alert_s": 300.0, "active_s": 340.0}  # fmt: skip


class _Ground:
    class raster:  # noqa: N801 - stands in for the runtime's GroundMap.raster
        cell = 2.0


@pytest.fixture(scope="module")
def seed0(kb):
    scene = generate_scene(0)
    res = verify(PROGRAM, "unified-sar.crf", scene, kb)
    assert res.verdict == "valid"
    return scene, res.plan


def _knowledge(plan, t_s, discovered):
    return WorldKnowledge(t_s, plan, {}, {}, discovered, (), _Ground())


def _hidden(scene):
    return {o.id: 100.0 for o in scene.obstacles if not scene.is_known(o)}


def test_split_keeps_the_past_and_interpolates():
    wps = (Waypoint(0.0, (0, 0, 0)), Waypoint(10.0, (0, 0, 30)), Waypoint(20.0, (100, 0, 30)))
    past, future, v = split_at(UavTrack("UAV2", "searcher", wps), 15.0)
    assert past[:2] == list(wps[:2]) and past[-1] == future[0]
    assert future[0].p == (50.0, 0.0, 30.0) and future[0].t_s == 15.0
    assert future[-1] == wps[-1] and v == pytest.approx(10.0)
    pieces = pieces_of(future)
    assert len(pieces) == 1 and not pieces[0].hover


def test_obstacles_revealed_rerouted_past_kept_and_valid(kb, seed0):
    scene, plan = seed0
    t_now = 700.0
    found = _hidden(scene)
    refine = make_refiner(PROGRAM, "unified-sar.crf", scene, kb)
    out = refine(
        RefineEvent("obstacles_revealed", t_now, ("UAV2",), {}), _knowledge(plan, t_now, found)
    )
    assert out is not None
    new, record = out
    assert record.verdict == "valid" and record.plan_digest == new.digest()
    assert record.parent_digest == plan.digest() and new.hashes["refined_from"] == plan.digest()
    assert any("re-routed" in c for c in record.changes)
    for uav, track in plan.uavs.items():  # the flown past, exactly
        old = [w for w in track.waypoints if w.t_s <= t_now]
        assert list(new.uavs[uav].waypoints[: len(old)]) == old
    need = kb.limits.airframe_radius_m + kb.limits.tracking_margin_m + 10.0  # clearance 10 m
    for w, nxt in zip(new.uavs["UAV2"].waypoints, new.uavs["UAV2"].waypoints[1:], strict=False):
        for o in scene.obstacles:
            assert segment_solid_distance(w.p, nxt.p, o.solid())[0] >= need - 1e-3
    # the original plan breaks clearance once they are known; the refined one does not
    known = scene_as_known(scene, found)
    before = check(plan, record.rules, known, kb, now_s=t_now)
    assert "CRF-E301" in {d.code for d in before.diagnostics}
    assert refine.records == [record]


def wind_scene(kb):
    """Scene 7 with a wind zone announced at 300 s on the middle of the longest mapping lane
    flown after the zone is active (the plan compiled before flight cannot see it)."""
    scene = generate_scene(7)
    plan = verify(PROGRAM, "unified-sar.crf", scene, kb).plan
    wps = plan.uavs["UAV1"].waypoints
    a, b = max(((a, b) for a, b in zip(wps, wps[1:], strict=False)
                if a.action == "scan" and a.t_s > 360), key=lambda ab: math.dist(ab[0].p, ab[1].p))  # fmt: skip
    d = scene.to_dict()
    d["wind_zones"] = [{**WIND, "center": [(a.p[0] + b.p[0]) / 2, (a.p[1] + b.p[1]) / 2, 80.0]}]
    return scene_from_dict(d, "wind-7"), plan


def test_wind_alert_delays_the_tasks_that_wait(kb):
    scene, plan = wind_scene(kb)
    WIND["center"] = scene.wind_zones[0].center
    refine = make_refiner(PROGRAM, "unified-sar.crf", scene, kb)
    out = refine(RefineEvent("wind_alert", 300.0, ("UAV1",), {"zone": "wind-x"}),
                 _knowledge(plan, 300.0, {}))  # fmt: skip
    assert out is not None
    new, record = out
    assert record.event == "wind_alert"
    end = new.tasks["mapping"].end_s
    assert end != pytest.approx(plan.tasks["mapping"].end_s, abs=1e-3)
    assert new.tasks["searching"].start_s == pytest.approx(end, abs=2e-3)
    assert new.tasks["homing"].start_s == pytest.approx(end, abs=2e-3)
    c = WIND["center"]
    lim = WIND["radius_m"] + 20.0 + kb.limits.tracking_margin_m
    for uav, track in new.uavs.items():
        for w in track.waypoints:
            if w.t_s >= WIND["active_s"]:
                assert math.dist(w.p, c) >= lim - 1e-3, (uav, w)


def test_refine_is_deterministic(kb, seed0):
    scene, plan = seed0
    found = {"obstacle-4": 500.0}
    ev = RefineEvent("obstacles_revealed", 600.0, ("UAV2",), {})
    a = make_refiner(PROGRAM, "u.crf", scene, kb)(ev, _knowledge(plan, 600.0, found))
    b = make_refiner(PROGRAM, "u.crf", scene, kb)(ev, _knowledge(plan, 600.0, found))
    assert a is not None and b is not None and a[0].dumps() == b[0].dumps()


def test_bad_program_is_a_clear_error(kb):
    with pytest.raises(ValueError, match="bad.crf"):
        make_refiner('mission "x"\nfleet {', "bad.crf", generate_scene(7), kb)


def test_wind_zone_announced_around_the_mapper_is_left_before_it_is_live(kb):
    """The zone is announced centred on UAV1 in the middle of a mapping lane: the refined plan
    first takes UAV1 out the shortest way, then finishes the scan around the zone."""
    scene = generate_scene(7)
    plan = verify(PROGRAM, "unified-sar.crf", scene, kb).plan
    t_alert = 400.0
    _, future, _ = split_at(plan.uavs["UAV1"], t_alert)
    here = future[0].p
    d = scene.to_dict()
    zone = {**WIND, "center": [here[0], here[1], 80.0], "alert_s": t_alert, "active_s": 440.0}
    d["wind_zones"] = [zone]
    scene = scene_from_dict(d, "wind-on-uav1")
    refine = make_refiner(PROGRAM, "unified-sar.crf", scene, kb)
    out = refine(RefineEvent("wind_alert", t_alert, ("UAV1",), {"zone": "wind-x"}),
                 _knowledge(plan, t_alert, {}))  # fmt: skip
    assert out is not None, "the refinement was declined"
    new, record = out
    assert record.verdict == "valid"
    reach = zone["radius_m"] + 20.0 + kb.limits.tracking_margin_m
    for uav, track in new.uavs.items():
        for w in track.waypoints:
            if w.t_s >= zone["active_s"]:
                assert math.dist(w.p, zone["center"]) >= reach - 1e-3, (uav, w)


def test_low_legs_hug_the_zones_own_disc_where_the_mapping_left_the_ground_mapped(kb):
    """Scene 21: the mapper's lanes bend round wind-1 (announced at 65.6 s) at 100 m, 80.7 m
    from its centre with the margin, but its 100 m footprint maps the ground far inside that
    disc. The searcher's lanes at 30 m keep out of the ground the refined mapping leaves
    unmapped (verifier.inflight.unmapped_ground; the valid verdict includes the check of low
    legs over unmapped ground) and else come as near as the zone's own keep-out at 30 m
    (57.5 m). Before, a ring round the mapping disc kept them 81.2 m off all round."""
    scene = generate_scene(21)
    plan = verify(PROGRAM, "unified-sar.crf", scene, kb).plan
    t = 65.6
    knowledge = WorldKnowledge(t, plan, {}, {}, {}, ("wind-1",), _Ground())
    out = make_refiner(PROGRAM, "unified-sar.crf", scene, kb)(
        RefineEvent("wind_alert", t, ("UAV1", "UAV2"), {"zone": "wind-1"}), knowledge
    )
    assert out is not None, "declined"
    new, record = out
    assert record.verdict == "valid"
    zone = scene.wind_zones[0]
    low = [w for w in new.uavs["UAV2"].waypoints if 0 < w.p[2] < 60 and w.action == "scan"]
    assert {w.p[2] for w in low} == {30.0}
    closest = min(math.dist(w.p[:2], zone.center[:2]) for w in low)
    own = wind_disc(zone, 30.0, 20.0 + kb.limits.tracking_margin_m).radius
    assert own == pytest.approx(57.46, abs=0.01)
    assert own <= closest < own + 1.0
    assert not any(d.code == "CRF-E304" for d in record.report.diagnostics)


@pytest.mark.parametrize("fast", [True, False])
def test_the_retry_with_ways_as_cut_reaches_the_searchers_router_too(kb, seed0, monkeypatch, fast):
    """`fast=False` (the refiner's retry) must reach every UAV's router, the searcher's too, whose
    router is made again once the ground the mapping leaves unmapped is known."""
    from dsl import parse
    from verifier.inflight import reroute
    from verifier.inflight.gaps import Gaps
    from verifier.inflight.refine import _Refiner
    from verifier.resolution.resolve import resolve

    scene, plan = seed0
    calls = []
    monkeypatch.setattr(reroute, "fastest_way", lambda *a: calls.append(a[0].fast) or a[-1])
    refiner = _Refiner(resolve(parse(PROGRAM, "unified-sar.crf").program, scene, kb), scene, kb)
    event = RefineEvent("obstacles_revealed", 700.0, ("UAV2",), {})
    _plan, changes, _scene = refiner._refined_plan(
        event, _knowledge(plan, 700.0, _hidden(scene)), 700.0, Gaps(), {}, False, fast
    )
    assert any("UAV2" in c and "re-routed" in c for c in changes)
    assert (len(calls) > 0) == fast and all(calls)
