"""In-flight refinement of the six- and nine-UAV teams form (issue 18), replaying the events of
flights that failed (times and discoveries as the simulator reported them):

- nine, scene 0: obstacle-4 revealed at 360 s near the end of a searcher's cell scan, which a
  wait and a transit follow. Its last stretch lies inside the keep-out, so the re-routed scan
  could not end outside it (declined, the searcher sent home, the relay link lost). The scan now
  ends where it last enters the keep-out and the wait and transit start from there.
- six, scene 1: at 590 s the refined plan was declined for a clearance violation at 584 s,
  before the refinement was asked for: the flown past cannot be undone, the future is proved.
"""

from __future__ import annotations

import math

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.tactics import TacticsPlanner
from dsl.diagnostics import Counterexample, Diagnostic
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from runtime.replan import RefineEvent, WorldKnowledge
from verifier import verify
from verifier.inflight.past import future_report
from verifier.inflight.refine import make_refiner
from verifier.inflight.reroute import move_start
from verifier.report import Report

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


class _Ground:
    class raster:  # noqa: N801 - stands in for the runtime's GroundMap.raster
        cell = 2.0


def _replay(fleet: str, seed: int, events: list):
    """Refine the teams plan of `fleet` on scene `seed` at each (t_s, kind, details,
    discovered, alerted) in turn, each on the plan the one before made: scene, plans, records."""
    kb = load_kb(fleet=fleet)
    scene = generate_scene(seed, kb.fleet_ids())
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    pkg = plan_mission(ctx, kb, backend=TacticsPlanner(kb), verify=None, use_embeddings=False)
    text = next(a.program_text for a in pkg.attempts if a.name == "teams")
    res = verify(text, "mission.crf", scene, kb)
    assert res.verdict == "valid"
    refine = make_refiner(text, "mission.crf", scene, kb)
    plans, records = [res.plan], []
    for t_s, kind, details, found, alerted in events:
        ev = RefineEvent(kind, t_s, (), details)
        out = refine(ev, WorldKnowledge(t_s, plans[-1], {}, {}, found, alerted, _Ground()))
        assert out is not None, f"the refinement at t={t_s} s ({kind}) was declined"
        plan, record = out
        assert record.verdict == "valid" and record.plan_digest == plan.digest()
        plans.append(plan)
        records.append(record)
    return scene, plans, records


def _diag(window, more=0) -> Diagnostic:
    extra = {"more_windows": more} if more else {}
    return Diagnostic("CRF-E301", "near", counterexample=Counterexample(5.0, window, extra=extra))


def test_only_errors_wholly_before_now_leave_the_report():
    past, later, spans = _diag((1.0, 9.0)), _diag((8.0, 12.0)), _diag((1.0, 9.0), more=1)
    report = Report.make([past], {})
    out, notes = future_report(report, 10.0)
    assert out.verdict == "valid" and len(notes) == 1 and "CRF-E301" in notes[0]
    for d in (later, spans):  # still going on at 10 s, or more windows not shown: it counts
        out, notes = future_report(Report.make([past, d], {}), 10.0)
        assert out.verdict == "invalid" and len(out.errors) == 1 and len(notes) == 1
    assert future_report(Report.make([_diag(None)], {}), 10.0)[0].verdict == "invalid"


def test_move_start_moves_the_climb_above_the_old_start_only():
    pts = [(0.0, 0.0, 30.0), (0.0, 0.0, 60.0), (5.0, 0.0, 60.0)]
    assert move_start(pts, (0.0, 0.0, 30.0), (2.0, 3.0)) == [
        (2.0, 3.0, 30.0),
        (2.0, 3.0, 60.0),
        (5.0, 0.0, 60.0),
    ]


def test_nine_scene0_scan_ending_near_a_revealed_obstacle_ends_where_it_enters_its_keep_out():
    o1, o9, o6 = {"obstacle-1": 60.0}, {"obstacle-9": 122.0}, {"obstacle-6": 136.0}
    late = {"obstacle-5": 280.0, "obstacle-4": 356.0}
    scene, plans, records = _replay("nine", 0, [
        (62.0, "obstacles_revealed", {"obstacles": ["obstacle-1"]}, o1, ()),
        (124.0, "obstacles_revealed", {"obstacles": ["obstacle-9"]}, {**o1, **o9}, ()),
        (290.0, "obstacles_revealed", {"obstacles": ["obstacle-6"]}, {**o1, **o9, **o6}, ()),
        (360.0, "obstacles_revealed", {"obstacles": ["obstacle-4"]},
         {**o1, **o9, **o6, **late}, ()),
    ])  # fmt: skip
    assert any("ends where it enters the keep-out" in c for c in records[-1].changes)
    ob = next(o for o in scene.obstacles if o.id == "obstacle-4")
    fp = ob.footprint()
    wps = plans[-1].uavs["UAV2"].waypoints
    for w in wps:  # every refined waypoint below its top + clearance keeps out of its footprint
        if w.t_s > 360.0 and 1.0 < w.p[2] < ob.height_m + 13.5:
            assert fp.segment_distance(w.p[:2], w.p[:2]) >= 13.5
    waits = [(a, b) for a, b in zip(wps, wps[1:], strict=False)
             if a.t_s > 360.0 and a.action == "wait"]  # fmt: skip
    assert waits and all(math.dist(a.p, b.p) < 1e-9 for a, b in waits)  # the waits still hover


def test_six_scene1_refinement_is_not_declined_for_what_was_flown_before_it():
    o3, o8 = {"obstacle-3": 150.0}, {"obstacle-8": 342.0}
    _scene, plans, records = _replay("six", 1, [
        (154.0, "obstacles_revealed", {"obstacles": ["obstacle-3"]}, o3, ()),
        (307.92, "wind_alert", {"zone": "wind-2"}, o3, ("wind-2",)),
        (590.2, "wind_alert", {"zone": "wind-1"}, {**o3, **o8}, ("wind-2", "wind-1")),
    ])  # fmt: skip
    past = [c for c in records[-1].changes if c.startswith("before t=590.2 s")]
    assert past and all("CRF-E301" in c and "obstacle-8" in c for c in past)
    report = records[-1].report
    assert report.verdict == "valid" and not report.errors
