"""In-flight refinement of the six- and nine-UAV teams-rows form (issue 18), replaying the events
of two flights that failed on every run (times and discoveries as the simulator reported them;
the programs as planned for them are kept in tests/support/programs):

- six, scene 2: wind-1, announced at 437.7 s, covers the point where mapper UAV4 hovers; the
  refiner declined ("hovers in conflict with wind-1") and a failsafe return followed. The hover
  is now taken to the nearest point outside the keep-out (verifier.inflight.hover_move).
- nine, scene 6: at 264 s relay UAV3's re-made track crossed relay UAV9's pad at 80 m while
  UAV9 came down through 80 m (0.4 m apart, CRF-E302); every later refinement failed the same
  way. Columns where others cross the relay's altitude are now kept out of
  (verifier.inflight.relay_columns).
- six, scene 14: wind-1, announced at 96 s, covers searcher UAV2's row 3 beside a known
  obstacle; the short way round the zone passed too near the obstacle, so the connector took
  the long way (700 m) round the zone's far side, over row 4, mapped only later (CRF-E304);
  the gap discs and ring that kept it off that ground then cost the search its coverage
  (93.6 %) and the refinement was declined. The connector now also tries the hull with the
  known obstacles in it and keeps the shortest way (verifier.inflight.reroute).
- nine, scene 11: wind-1, announced at 227.9 s, covers searcher UAV8's whole search_4_4 scan
  (and the transit to it); the legs joined round the zone left the scan out, so the refiner
  declined ("leaves out a part of the legs it joins") and the search ended at 16 %. A piece
  lying wholly inside the keep-out may now be left out: its ground counts as not flyable.
- nine, scene 15: wind-2, announced at 553.8 s and live from 602.3 s, covers the point where
  searcher UAV7 waits from 599.5 s: the way out of it would end after the zone is live, so
  the refiner declined ("is not clear"), failsafe returns followed and the search ended at
  90.3 %. The scan before the wait now ends outside the zone (hover_move.arrive_outside); then
  searcher UAV8's climb home at (710, -791) lay inside the zone's sphere ("a climb or descent
  ... now conflicts"): it is now moved aside to a clear column (hover_move.move_column).
"""

from __future__ import annotations

import math

import pytest

from crf_compiler.planning.recall import recall_program
from knowledge_base.generator import generate_scene
from knowledge_base.geometry import Circle
from knowledge_base.kb import load_kb
from runtime.replan import WorldKnowledge
from tests.support.refine_replay import _Ground, replay, stored_program
from verifier.checks.separation import separation_limit_m
from verifier.geometry.keepout import wind_disc
from verifier.inflight.continuation import lower_continuation
from verifier.inflight.hover_move import SLACK_M, move_hover
from verifier.inflight.path import Piece, RefineError, split_at
from verifier.inflight.relay_columns import crossing_columns
from verifier.lowering.flyability import FlightLimits
from verifier.plan import AIRBORNE_M, Waypoint
from verifier.resolution.rules import Rules


def _wp(t, p, action="hold"):
    return Waypoint(t, p, "off", "t1", action=action)


class _DiscRouter:
    """A router over one keep-out disc: what move_hover asks of verifier.inflight.reroute."""

    def __init__(self, disc: Circle) -> None:
        self.disc = disc

    def split_keepouts(self, ids, z_m):
        return [self.disc]

    def straight_ok(self, p, q, z_m, t_end_s):
        return self.disc.segment_distance(q, q) > 0.0


def test_a_covered_hover_flies_straight_out_and_keeps_its_end():
    hover = Piece([_wp(100.0, (5.0, 0.0, 50.0))], (5.0, 0.0, 50.0), 160.0, True)
    leg, held = move_hover(_DiscRouter(Circle((0.0, 0.0), 20.0)), hover, ["wind-1"],
                           FlightLimits(), None)  # fmt: skip
    assert not leg.hover and leg.head.action == "transit" and leg.old_t0 == 100.0
    assert leg.end_p == pytest.approx((20.0 + SLACK_M, 0.0, 50.0))
    assert held.hover and held.end_p == leg.end_p and held.head.t_s == leg.old_t1
    assert held.old_t1 == 160.0  # the hold still ends when it did
    assert held.head.action == "hold" and "wind-1" in leg.notes[-1]


def test_no_clear_point_near_a_hover_declines():
    hover = Piece([_wp(100.0, (5.0, 0.0, 50.0))], (5.0, 0.0, 50.0), 160.0, True)
    with pytest.raises(RefineError, match="no clear point"):
        move_hover(_DiscRouter(Circle((0.0, 0.0), 1000.0)), hover, ["wind-1"], FlightLimits(),
                   None)  # fmt: skip


def test_columns_are_the_climbs_and_descents_through_the_relay_altitude_in_its_window():
    down = [_wp(0.0, (20.0, 25.0, 117.0)), _wp(20.0, (20.0, 25.0, 80.0)),
            _wp(40.0, (20.0, 25.0, 0.0), "land")]  # fmt: skip
    high = [_wp(0.0, (50.0, 0.0, 117.0)), _wp(20.0, (50.0, 0.0, 100.0))]  # stays above 80 m
    level = [_wp(0.0, (0.0, 0.0, 80.0), "transit"), _wp(20.0, (60.0, 0.0, 80.0), "transit")]
    rules = Rules()
    others = {"UAV9": down, "UAV2": high, "UAV4": level, "UAV3": down}
    cols = crossing_columns(others, "UAV3", 80.0, 10.0, 100.0, rules)
    assert {c.center for c, _m in cols} == {(20.0, 25.0)}  # UAV9's, twice, kept once
    assert len(cols) == 1 and cols[0][1] > separation_limit_m(rules)
    assert crossing_columns(others, "UAV3", 80.0, 50.0, 100.0, rules) == []  # landed by then


@pytest.mark.slow
def test_six_scene2_hover_under_an_announced_zone_is_moved_out_of_it():
    kb = load_kb(fleet="six")
    scene = generate_scene(2, kb.fleet_ids())
    o1, o3, o2 = {"obstacle-1": 64.0}, {"obstacle-3": 298.0}, {"obstacle-2": 318.0}
    seen = {**o1, **o3, **o2}
    plans, records = replay(stored_program("teams_rows_six2"), scene, kb, [
        (298.0, "obstacles_revealed", {"obstacles": ["obstacle-3"]}, {**o1, **o3}, ()),
        (318.0, "obstacles_revealed", {"obstacles": ["obstacle-2"]}, seen, ()),
        (332.32, "wind_alert", {"zone": "wind-2"}, seen, ("wind-2",)),
        (437.72, "wind_alert", {"zone": "wind-1"}, seen, ("wind-2", "wind-1")),
    ])  # fmt: skip
    assert any(c.startswith("UAV4") and "hover moved out of wind-1" in c
               for c in records[-1].changes)  # fmt: skip
    zone = next(w for w in scene.wind_zones if w.id == "wind-1")
    wps = plans[-1].uavs["UAV4"].waypoints
    for a, b in zip(wps, wps[1:], strict=False):  # no hover inside the zone once it is live
        if b.t_s > max(437.72, zone.active_s) and math.dist(a.p, b.p) < 1e-9 and a.p[2] > 0:
            disc = wind_disc(zone, a.p[2], 0.0)
            assert disc is None or not disc.contains(*a.p[:2])


@pytest.mark.slow
def test_nine_scene6_relay_remade_in_flight_keeps_apart_from_the_other_relay():
    kb = load_kb(fleet="nine")
    scene = generate_scene(6, kb.fleet_ids())
    seen = {"obstacle-4": 146.0, "obstacle-1": 264.0}
    plans, records = replay(stored_program("teams_rows_nine6"), scene, kb, [
        (138.32, "wind_alert", {"zone": "wind-1"}, {}, ("wind-1",)),
        (264.0, "obstacles_revealed", {"obstacles": ["obstacle-1"]}, seen, ("wind-1",)),
    ])  # fmt: skip
    # from 352.8 s since the ways round new obstacles are flown at speed (355.1 s before)
    assert "UAV3: relay track re-synthesised from t=352.8 s" in records[-1].changes
    assert not [d for d in records[-1].report.diagnostics if d.code == "CRF-E302"]


@pytest.mark.slow
def test_six_scene2_relay_handing_over_to_a_lower_relay_action_is_re_made():
    """The teams-rows relay tail (ff84886 dropped it from the planner): `relay ... 110 m until
    search_1_3.done` then `relay ... 74 m`. Re-made from inside the first action, the refiner
    asked for the second one from 110 m ('the relay must be at its altitude 74 m')."""
    kb = load_kb(fleet="six")
    scene = generate_scene(2, kb.fleet_ids())
    o1, o3, o2 = {"obstacle-1": 64.0}, {"obstacle-3": 298.0}, {"obstacle-2": 318.0}
    plans, records = replay(stored_program("teams_rows_six2_tail"), scene, kb, [
        (298.0, "obstacles_revealed", {"obstacles": ["obstacle-3"]}, {**o1, **o3}, ()),
        (318.0, "obstacles_revealed", {"obstacles": ["obstacle-2"]}, {**o1, **o3, **o2}, ()),
    ])  # fmt: skip
    assert any(c.startswith("UAV6: relay track re-synthesised") for c in records[-1].changes)
    wps = plans[-1].uavs["UAV6"].waypoints
    relayed = [w for w in wps if w.action == "relay" and w.t_s > 318.0]
    heights = sorted({round(w.p[2]) for w in relayed})
    assert heights == [74, 110]  # both actions still flown, each at its own altitude
    done = plans[-1].tasks["search_1_3"].end_s  # the first hands over once its condition holds
    assert all(w.p[2] > 100 for w in relayed if w.t_s < done - 1e-6)


@pytest.mark.slow
def test_six_scene14_searcher_goes_the_short_way_round_a_zone_beside_an_obstacle():
    kb = load_kb(fleet="six")
    scene = generate_scene(14, kb.fleet_ids())
    plans, records = replay(stored_program("teams_rows_six14"), scene, kb, [
        (96.0, "wind_alert", {"zone": "wind-1"}, {}, ("wind-1",)),
    ])  # fmt: skip
    cover = [c for c in records[-1].report.coverage if c.sensor == "infrared"]
    assert cover and cover[0].achieved >= 0.95
    # the searcher's row 3 stays on the row's side of the zone, over ground mapped by then
    row3 = [w for w in plans[-1].uavs["UAV2"].waypoints if w.task == "search_2_3"]
    assert row3 and min(w.p[1] for w in row3) > -760.0


@pytest.mark.slow
def test_nine_scene11_scan_wholly_inside_a_new_wind_zone_is_left_out():
    kb = load_kb(fleet="nine")
    scene = generate_scene(11, kb.fleet_ids())
    plans, records = replay(stored_program("teams_rows_nine11"), scene, kb, [
        (227.9, "wind_alert", {"zone": "wind-1"}, {}, ("wind-1",)),
    ])  # fmt: skip
    assert "UAV8 scan from t=691.0 s: left out, inside the keep-out (re-routed at 30 m around wind-1)" \
        in records[-1].changes  # fmt: skip
    cover = [c for c in records[-1].report.coverage if c.sensor == "infrared"]
    assert cover and cover[0].achieved >= 0.95
    # no UAV8 waypoint after the alert searches inside the zone
    zone = scene.wind_zones[0]
    scans = [w for w in plans[-1].uavs["UAV8"].waypoints if w.t_s > 227.9 and w.action == "scan"]
    assert scans and all(math.dist(w.p[:2], zone.center[:2]) > zone.radius_m for w in scans)


_SEEN15 = {"obstacle-8": 64.0, "obstacle-9": 76.0}
_AT122 = {**_SEEN15, "obstacle-3": 90.1, "obstacle-2": 122.0}
_AT177 = {**_AT122, "obstacle-4": 177.4}
_AT212 = {**_AT177, "obstacle-6": 212.0}
_AT276 = {**_AT212, "obstacle-10": 260.0, "obstacle-7": 276.0}
_AT553 = {**_AT276, "obstacle-5": 418.0}
# nine scene 15's refinements as the flight asked for them (all proved valid)
_NINE15_BEFORE_WIND2 = [
    (64.0, "obstacles_revealed", {"obstacles": ["obstacle-8"]}, {"obstacle-8": 64.0}, ()),
    (76.0, "obstacles_revealed", {"obstacles": ["obstacle-9"]}, _SEEN15, ()),
    (122.0, "obstacles_revealed", {"obstacles": ["obstacle-2"]}, _AT122, ()),
    (177.36, "obstacles_revealed", {"obstacles": ["obstacle-4"]}, _AT177, ()),
    (212.0, "obstacles_revealed", {"obstacles": ["obstacle-6"]}, _AT212, ()),
    (223.32, "wind_alert", {"zone": "wind-1"}, _AT212, ("wind-1",)),
    (276.0, "obstacles_revealed", {"obstacles": ["obstacle-7"]}, _AT276, ("wind-1",)),
]
_NINE15_WIND2 = (553.8, "wind_alert", {"zone": "wind-2"}, _AT553, ("wind-1", "wind-2"))


@pytest.mark.slow
def test_nine_scene15_wait_reached_too_late_to_leave_is_reached_outside_the_zone():
    kb = load_kb(fleet="nine")
    scene = generate_scene(15, kb.fleet_ids())
    plans, records = replay(stored_program("teams_rows_nine15"), scene, kb,
                            [*_NINE15_BEFORE_WIND2, _NINE15_WIND2])  # fmt: skip
    changes = records[-1].changes
    # UAV7's scan ends 19 m from where it waited, outside the zone, and waits there
    assert "UAV7 scan from t=553.8 s: ends at (641, -767) outside wind-2, where the hover " \
        "after it moved" in changes  # fmt: skip
    assert not [c for c in changes if c.startswith("UAV7 scan") and "re-routed" in c]
    assert "UAV7: ends +6.3 s later" in changes
    assert "UAV8 return from t=773.2 s: climb or descent moved out of wind-2 to (713, -797); " \
        "re-routed at 63 m around wind-2 (+20.8 s)" in changes  # fmt: skip
    zone = next(w for w in scene.wind_zones if w.id == "wind-2")
    for uav in ("UAV7", "UAV8"):  # neither is inside the zone's sphere once it is live
        wps = [w for w in plans[-1].uavs[uav].waypoints if w.t_s >= zone.active_s]
        assert all(math.dist(w.p, zone.center) > zone.radius_m for w in wps)
    cover = [c for c in records[-1].report.coverage if c.sensor == "infrared"]
    assert cover and cover[0].achieved >= 0.95


@pytest.mark.slow
def test_nine_scene15_recall_at_the_wind2_alert_leaves_the_zone_and_verifies():
    """The planner's answer had the refinement at 553.8 s been declined: the recall program
    from the plan's state then. UAV1 starts inside wind-2's disc at 92 m (live from 602.3 s):
    the router refused that start; the lowering now leaves the zone the shortest way first."""
    kb = load_kb(fleet="nine")
    scene = generate_scene(15, kb.fleet_ids())
    text = stored_program("teams_rows_nine15")
    plans, _records = replay(text, scene, kb, _NINE15_BEFORE_WIND2)
    t_s, _kind, _details, found, alerted = _NINE15_WIND2
    pos = {u: split_at(tr, t_s)[0][-1].p for u, tr in plans[-1].uavs.items()}
    zone = next(w for w in scene.wind_zones if w.id == "wind-2")
    limit = zone.radius_m + 20.0 + kb.limits.tracking_margin_m  # the program's 20 m margin
    assert math.dist(pos["UAV1"], zone.center) < limit  # inside when it is announced
    know = WorldKnowledge(t_s, plans[-1], pos, {}, found, alerted, _Ground())
    up = {u for u, p in pos.items() if p[2] > AIRBORNE_M}
    cont = lower_continuation(recall_program(text, up), "recall.crf", scene, kb, know)
    assert cont.report.verdict == "valid"
    late = [w for w in cont.plan.uavs["UAV1"].waypoints if w.t_s >= zone.active_s]
    assert late and all(math.dist(w.p, zone.center) > limit for w in late)
