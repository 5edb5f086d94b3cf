"""In-flight refinement of the coordinated map-and-search form (issue 15), replaying the events of
the flights that failed on scenes 1 and 2 (times and discoveries as the simulator reported them):

- scene 1: obstacles revealed at 732 s under the searcher's cell scan. The relay's track was
  re-made from now, and its solver's windows dead-ended before the field UAVs' tracks even
  changed (declined, the searcher sent home alone, the link lost). The relay's old track is
  kept until shortly before what it serves changes and is re-made from there.
- scene 2: a wind zone announced at 332 s over the end of a cell scan. Re-routing the scan
  alone could not end it outside the zone (declined, the objectives given up); the scan and
  the transit after it are re-routed as one leg, cut again where it leaves the zone. At 438 s
  a second zone leaves unmapped ground farther out than three widening rounds reached.
"""

from __future__ import annotations

import math

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.tactics import Policy, TacticsPlanner
from knowledge_base.generator import generate_scene
from runtime.replan import RefineEvent, WorldKnowledge
from verifier import verify
from verifier.geometry.keepout import wind_disc
from verifier.inflight.refine import diverge_s, make_refiner
from verifier.plan import UavTrack, Waypoint

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


class _Ground:
    class raster:  # noqa: N801 - stands in for the runtime's GroundMap.raster
        cell = 2.0


def _coordinated(scene, kb) -> str:
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    team = TacticsPlanner(kb, Policy(coordinated_search=True))
    pkg = plan_mission(ctx, kb, backend=team, verify=None, use_embeddings=False)
    return next(a.program_text for a in pkg.attempts if a.name == "coordinated")


def _replay(seed: int, kb, events: list) -> list:
    """Refine the coordinated plan of scene `seed` at each (t_s, kind, details, discovered,
    alerted) in turn, each on the plan the one before made; the records."""
    scene = generate_scene(seed)
    text = _coordinated(scene, kb)
    res = verify(text, "mission.crf", scene, kb)
    assert res.verdict == "valid"
    refine = make_refiner(text, "mission.crf", scene, kb)
    plan, records = res.plan, []
    for t_s, kind, details, found, alerted in events:
        ev = RefineEvent(kind, t_s, (), details)
        out = refine(ev, WorldKnowledge(t_s, plan, {}, {}, found, alerted, _Ground()))
        assert out is not None, f"the refinement at t={t_s} s ({kind}) was declined"
        plan, record = out
        assert record.verdict == "valid" and record.plan_digest == plan.digest()
        records.append(record)
    return [scene, plan, records]


def test_diverge_reads_a_longer_hover_as_the_same_flight_until_it_ends():
    wps = (Waypoint(0.0, (0, 0, 30)), Waypoint(10.0, (0, 0, 30)), Waypoint(20.0, (100, 0, 30)))
    old = UavTrack("UAV1", "mapper", wps)
    later = [wps[0], Waypoint(15.0, (0, 0, 30)), Waypoint(25.0, (100, 0, 30))]
    assert diverge_s(old, later, 2.0) == 10.0
    assert diverge_s(old, list(wps), 2.0) == math.inf
    moved = [wps[0], wps[1], Waypoint(20.0, (100, 5, 30))]
    assert diverge_s(old, moved, 2.0) == 10.0


def test_scene1_relay_is_re_made_from_before_its_uavs_change(kb):
    o8, o2, o4 = {"obstacle-8": 202.0}, {"obstacle-2": 634.0}, {"obstacle-4": 728.0}
    _scene, _plan, records = _replay(1, kb, [
        (307.92, "wind_alert", {"zone": "wind-2"}, o8, ("wind-2",)),
        (590.2, "wind_alert", {"zone": "wind-1"}, o8, ("wind-2", "wind-1")),
        (732.0, "obstacles_revealed", {"obstacles": ["obstacle-2", "obstacle-4"]},
         {**o8, **o2, **o4}, ("wind-2", "wind-1")),
    ])  # fmt: skip
    last = records[-1]
    relay = [c for c in last.changes if c.startswith("UAV3: relay track re-synthesised")]
    assert relay and float(relay[0].split("t=")[1].split(" s")[0]) > 732.0


def test_scene2_scan_ending_in_a_wind_zone_is_rerouted_with_the_leg_after_it(kb):
    found = {"obstacle-1": 66.0, "obstacle-3": 240.0}
    scene, plan, records = _replay(2, kb, [
        (242.0, "obstacles_revealed", {"obstacles": ["obstacle-3"]}, found, ()),
        (332.32, "wind_alert", {"zone": "wind-2"}, found, ("wind-2",)),
        (437.72, "wind_alert", {"zone": "wind-1"}, found, ("wind-2", "wind-1")),
    ])  # fmt: skip
    assert any("starts where the leg before it left the keep-out" in c
               for c in records[1].changes)  # fmt: skip
    zones = {w.id: w for w in scene.wind_zones}
    for uav in ("UAV1", "UAV2"):  # no future waypoint of a field UAV inside a live zone's disc
        for w in plan.uavs[uav].waypoints:
            for z in zones.values():
                disc = wind_disc(z, w.p[2], 20.0)
                if w.t_s > max(332.32, z.active_s) and disc is not None and w.p[2] > 1.0:
                    assert math.dist(w.p[:2], disc.center) >= disc.radius - 1e-6
