"""Issue 15, coordinated rows, seed 2 (`crf bench mission --seed 2`, 3f9c915): at 437.7 s wind-1
was announced over the searcher's row. The detours round it met ground the mapper's cut rows
left unmapped, so gap discs were added beside the zone; the searcher's next detour went round
the hull of the keep-outs its straight line hit, whose edge ran through a gap disc it did not
hit, so no way along the hull was certified, and the router's own way (out to y = 199 m)
crossed ground mapped only at 1,479 s (CRF-E304) while the mapper ran ahead of the relay's
reach: declined, the team recalled. Now, before the router's own way, the connector tries the
hull that takes in every keep-out it overlaps (reroute.hull_ring): the replay below. Found on
the way, each with its own test: a strip of gap cells leading away from a zone stays its gap
(gaps._beside), and a UAV flying on time is not counted late for a hover the scheduler
lengthened after it (in_step._delay: seed 2's first try held no one for the relay)."""

from __future__ import annotations

import pytest

from knowledge_base.generator import generate_scene
from knowledge_base.geometry import Circle
from knowledge_base.kb import load_kb
from tests.support.refine_replay import replay, stored_program
from tests.verifier.test_refine_gaps import ZONE, _report
from verifier.inflight.gaps import GAP_DISCS, UNMAPPED_REACH_M, Gaps, widen
from verifier.inflight.in_step import Placed, hold_in_step
from verifier.inflight.path import Piece
from verifier.inflight.reroute import hull_ring
from verifier.inflight.schedule import Future, Scheduler
from verifier.plan import Waypoint


def test_the_hull_round_a_detour_takes_in_the_keep_outs_it_overlaps():
    zone, beside, far = (
        Circle((0.0, 0.0), 50.0),
        Circle((55.0, 20.0), 15.0),
        Circle((300.0, 0.0), 10.0),
    )
    ring = hull_ring([zone, beside, far], [zone])
    assert all(not k.contains(*v) for k in (zone, beside) for v in ring)
    assert max(v[0] for v in ring) > 70.0  # round the disc beside the zone, not through it
    assert max(v[0] for v in ring) < 100.0  # a keep-out the hull does not reach stays out
    alone = hull_ring([zone, far], [zone])
    assert max(v[0] for v in alone) == pytest.approx(51.0, abs=0.5)


def test_a_gap_cell_beside_a_gap_disc_is_the_zones_however_far_out():
    discs = [((-100.0 - 20.0 * k, 0.0), 20.0) for k in range(GAP_DISCS)]
    cell = (-165.0, 0.0)  # ~95 m past the mapping disc (r ~70 m), 5 m past the last gap disc
    assert 165.0 - 70.0 > UNMAPPED_REACH_M
    gaps = Gaps(discs={"wind-1": list(discs)})
    assert widen(_report(cell), [ZONE], (100.0,), 13.0, 3.0, gaps)
    assert gaps.ring_m["wind-1"] > 165.0 - 72.0  # the ring reaches the cell
    alone = Gaps(discs={"wind-1": list(discs)})
    assert not widen(_report((0.0, 165.0)), [ZONE], (100.0,), 13.0, 3.0, alone)
    assert alone.ring_m == {} and alone.discs == {"wind-1": discs}


def test_a_uav_flying_on_time_is_not_late_for_the_hover_it_waits_longer_at_after():
    """Seed 2's first try: the mapper flew its row on time (+8.1 s) and then waited 74.7 s
    longer for its detoured searcher; counted as late as the searcher, it was never held."""
    placed = {
        "UAV1": [Placed(1180.5, 1285.0, 1172.4, 1276.9), Placed(1376.3, 1390.0, 1293.5, 1307.2)],
        "UAV2": [Placed(1079.4, 1376.3, 1071.3, 1368.2, 74.7), Placed(1376.3, 1400.0, 1293.5, 1317.2)],
    }  # fmt: skip
    holds: dict = {}
    assert hold_in_step(("UAV1", "UAV2"), 1254.5, placed, holds, t_now=437.7) == ["UAV1"]
    assert holds == {"UAV1": {1172.4: pytest.approx(74.7)}}
    # hovering after its row, it is as late as the piece it waits to fly
    assert hold_in_step(("UAV1", "UAV2"), 1330.0, placed, {}, t_now=437.7) == []


def test_the_scheduler_hands_on_how_much_longer_a_piece_flies():
    a, b = (0.0, 0.0, 30.0), (100.0, 0.0, 30.0)
    piece = Piece([Waypoint(10.0, a, task="t", action="scan")], b, 30.0, False, True, [], 7.5)

    class _Resolved:
        tasks = ()

    class _Plan:
        tasks = {}

    past = [Waypoint(0.0, a, task="t"), Waypoint(10.0, a, task="t")]
    sched = Scheduler(_Resolved(), _Plan(), 10.0, {"UAV1": Future("UAV1", past, [piece], past[-1])})
    sched.run()
    assert [(p.delay_s, p.end_delay_s) for p in sched.placed["UAV1"]] == [(0.0, 7.5)]


@pytest.mark.slow
def test_rows_seed2_the_detour_round_wind1_keeps_off_late_mapped_ground():
    kb, scene = load_kb(), generate_scene(2)
    text = stored_program("rows_seed2")  # the coordinated-rows program flown at 3f9c915
    o5 = {"obstacle-5": 142.0}
    _plans, records = replay(text, scene, kb, [
        (142.0, "obstacles_revealed", {"obstacles": ["obstacle-5"],
                                       "legs_from_s": {"UAV2": 215.074}}, o5, ()),
        (332.32, "wind_alert", {"zone": "wind-2"}, o5, ("wind-2",)),
        (437.72, "wind_alert", {"zone": "wind-1"}, {**o5, "obstacle-4": 422.0},
         ("wind-2", "wind-1")),
    ])  # fmt: skip
    last = records[-1].changes
    assert any(c.startswith("UAV2 scan") and "around wind-1" in c for c in last), last
    assert any(c.startswith("UAV3: relay track re-synthesised") for c in last), last
