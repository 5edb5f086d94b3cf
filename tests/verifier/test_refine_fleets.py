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

from dsl.diagnostics import Counterexample, Diagnostic
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from tests.support.refine_replay import program_of, replay
from verifier.inflight.past import future_report
from verifier.inflight.path import move_start
from verifier.report import Report


def _replay(fleet: str, seed: int, events: list):
    """Refine the teams plan of `fleet` on scene `seed` at each event in turn: scene, plans,
    records."""
    kb = load_kb(fleet=fleet)
    scene = generate_scene(seed, kb.fleet_ids())
    plans, records = replay(program_of(scene, kb, form="teams"), scene, kb, events)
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
