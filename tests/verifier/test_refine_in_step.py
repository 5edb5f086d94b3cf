"""Issue 18, nine UAVs: refinements that declined on the bench (`crf bench fleets`, d854738) and
sent the team home, replayed with the events the simulator reported:

- seed 12, 75.5 s, wind-1: a searcher's cell scan was cut where it enters the new keep-out; the
  transit after it began there and ended inside the keep-out, so its way round collapsed onto
  its start ("the refined leg has no length"). No transit is left and the next scan starts
  where the cut scan ends.
- seed 1, 574.6 s, obstacle-5: UAV2's last scan re-routed (+53 s) while UAV7, served by the same
  relay, went home on time: no position of relay UAV9 kept both (996-1010 s). UAV7 now holds
  before its return until it is in step.
- seed 10, 309.2 s, wind-1: mapper UAV4 re-routed (+25 s) while searcher UAV5 kept its time;
  relay UAV6's follower lost UAV5 at 609 s and z3's windows ran out of resources. The solver
  now says where its follower failed, and UAV5 holds before the leg it flies then.
- seed 20, 446 s, obstacle-4: UAV7 and UAV8, the two searchers at the teams' shared edge,
  re-routed by different amounts, met on their way home (CRF-E302 at 1041 s). The one less
  delayed holds.

The holds are replayed with the ways round new obstacles as cut (`ways_as_cut`): flown at speed
(verifier.inflight.fast_way) these detours are short enough that seeds 1, 10 and 20 need no
hold any more, and the test is of the holds.
"""

from __future__ import annotations

import pytest

from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from tests.support.refine_replay import program_of, replay
from verifier.inflight.in_step import HOLD_NOTE, Placed, hold_in_step, insert_holds
from verifier.inflight.path import Piece
from verifier.inflight.reroute import unless_collapsed
from verifier.inflight.schedule import Future, Scheduler
from verifier.plan import Waypoint


@pytest.fixture
def ways_as_cut(monkeypatch):
    """The refiner's ways round new obstacles as cut (fast_way keeps the way it is given)."""
    from verifier.inflight import reroute

    monkeypatch.setattr(reroute, "fastest_way", lambda *args: args[-1])


def _piece(t0: float, t1: float, a, b, action="scan", hover=False) -> Piece:
    return Piece([Waypoint(t0, a, task="t", action=action)], b, t1, hover)


def test_a_hold_is_a_hover_before_the_leg_and_the_scheduler_keeps_its_length():
    p0, p1, p2 = (0.0, 0.0, 30.0), (100.0, 0.0, 30.0), (100.0, 50.0, 30.0)
    pieces = [_piece(10.0, 20.0, p0, p1), _piece(20.0, 30.0, p1, p2)]
    notes = insert_holds(pieces, {20.0: 4.5}, t_now=10.0)
    assert len(pieces) == 3 and pieces[1].hover and HOLD_NOTE in pieces[1].notes
    assert pieces[1].end_p == p1 and notes == ["holds 4.5 s before its leg from t=20.0 s"]
    assert insert_holds(pieces[:1], {10.0: 3.0}, t_now=10.0) == []  # never the leg in progress

    class _Resolved:
        tasks = ()

    class _Plan:
        tasks = {}

    past = [Waypoint(0.0, p0, task="t", action="scan"), Waypoint(10.0, p0, task="t")]
    fut = Future("UAV1", past, pieces, Waypoint(30.0, p2, task="t"))
    sched = Scheduler(_Resolved(), _Plan(), 10.0, {"UAV1": fut})
    out = sched.run()["UAV1"]
    assert out[-1].t_s == pytest.approx(34.5)  # the second leg starts 4.5 s later
    assert [(p.new_t0, p.old_t0) for p in sched.placed["UAV1"]] == [(10.0, 10.0), (24.5, 20.0)]


def test_the_less_delayed_uav_holds_by_the_difference_around_that_time():
    placed = {
        # a re-routed leg (its own times are re-timed ones, 40 s longer): late at its end
        "UAV2": [Placed(100.0, 300.0, 100.0, 300.0, 40.0), Placed(340.0, 400.0, 300.0, 360.0)],
        "UAV7": [Placed(100.0, 250.0, 100.0, 250.0), Placed(250.0, 380.0, 250.0, 380.0)],
    }
    holds: dict = {}
    assert hold_in_step(("UAV2", "UAV7"), 280.0, placed, holds, t_now=90.0) == ["UAV7"]
    assert holds == {"UAV7": {250.0: 40.0}}
    in_step = {"UAV2": placed["UAV2"], "UAV7": [Placed(140.0, 400.0, 100.0, 360.0)]}
    assert hold_in_step(("UAV2", "UAV7"), 280.0, in_step, {}, t_now=90.0) == []


def test_a_transit_whose_way_round_collapsed_is_dropped_other_legs_are_not():
    a = (10.0, 0.0, 30.0)
    collapsed = ([a], [])
    assert unless_collapsed(_piece(5.0, 9.0, a, (50.0, 0.0, 30.0), "transit"), collapsed) is None
    scan = _piece(5.0, 9.0, a, (50.0, 0.0, 30.0), "scan")
    assert unless_collapsed(scan, collapsed) is collapsed  # still declined by its timing
    kept = ([a, (20.0, 0.0, 30.0)], [scan.head])
    assert unless_collapsed(_piece(5.0, 9.0, a, (20.0, 0.0, 30.0), "transit"), kept) is kept


def _replay(seed: int, events: list):
    """Refine the nine-UAV teams plan of scene `seed` at each event in turn: the records."""
    kb = load_kb(fleet="nine")
    scene = generate_scene(seed, kb.fleet_ids())
    return replay(program_of(scene, kb, form="teams"), scene, kb, events)[1]


@pytest.mark.slow
def test_nine_seed12_transit_into_the_new_keep_out_is_dropped():
    (rec,) = _replay(12, [(75.52, "wind_alert", {"zone": "wind-1"}, {}, ("wind-1",))])
    assert any("transit" in c and "replaced by the way round" in c for c in rec.changes)


@pytest.mark.slow
def test_nine_seed1_the_relay_partner_holds_so_the_relay_can_keep_both(ways_as_cut):
    o3, o8 = {"obstacle-3": 150.0}, {"obstacle-8": 278.0}
    o2, o4 = {"obstacle-2": 396.0}, {"obstacle-4": 490.0}
    o1, o5 = {"obstacle-1": 568.0}, {"obstacle-5": 574.64}
    records = _replay(1, [
        (150.0, "obstacles_revealed", {"obstacles": ["obstacle-3"]}, o3, ()),
        (278.0, "obstacles_revealed", {"obstacles": ["obstacle-8"]}, {**o3, **o8}, ()),
        (307.92, "wind_alert", {"zone": "wind-2"}, {**o3, **o8}, ("wind-2",)),
        (490.0, "obstacles_revealed", {"obstacles": ["obstacle-4"]},
         {**o3, **o8, **o2, **o4}, ("wind-2",)),
        (574.64, "obstacles_revealed", {"obstacles": ["obstacle-5"]},
         {**o3, **o8, **o2, **o4, **o1, **o5}, ("wind-2",)),
    ])  # fmt: skip
    last = records[-1].changes
    assert any(c.startswith("UAV7 holds") for c in last), last
    assert any(c.startswith("UAV9: relay track re-synthesised") for c in last)


@pytest.mark.slow
def test_nine_seed20_searchers_at_the_shared_edge_stay_in_step(ways_as_cut):
    o5, o1 = {"obstacle-5": 276.08}, {"obstacle-1": 308.0}
    o2, o4 = {"obstacle-2": 440.0}, {"obstacle-4": 446.0}
    records = _replay(20, [
        (276.08, "obstacles_revealed", {"obstacles": ["obstacle-5"]}, o5, ()),
        (308.0, "obstacles_revealed", {"obstacles": ["obstacle-1"]}, {**o5, **o1}, ()),
        (446.0, "obstacles_revealed", {"obstacles": ["obstacle-4"]},
         {**o5, **o1, **o2, **o4}, ()),
    ])  # fmt: skip
    assert any(" holds " in c for c in records[-1].changes), records[-1].changes


@pytest.mark.slow
def test_nine_seed10_the_relay_follows_once_its_searcher_holds(ways_as_cut):
    known = {"obstacle-5": 128.0, "obstacle-4": 136.0, "obstacle-1": 174.0}
    o2 = {"obstacle-2": 282.0}
    records = _replay(10, [
        (174.0, "obstacles_revealed", {"obstacles": ["obstacle-1"]}, known, ()),
        (282.0, "obstacles_revealed", {"obstacles": ["obstacle-2"]}, {**known, **o2}, ()),
        (309.2, "wind_alert", {"zone": "wind-1"}, {**known, **o2}, ("wind-1",)),
    ])  # fmt: skip
    last = records[-1].changes
    assert any(c.startswith("UAV5 holds") for c in last), last
    assert any(c.startswith("UAV6: relay track re-synthesised") for c in last)
