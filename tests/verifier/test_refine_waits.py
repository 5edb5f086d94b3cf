"""In-flight refinement: waits the lowering made 0 s long get a hover back, so the scheduler can
end them when their condition holds on the refined tracks (verifier/inflight/waits.py).

Coordinated rows, seed 6 (`crf bench mission --coordinated`, 0f57d10): at 309.9 s wind-2 was
announced; the searcher's re-routed lanes came later (+34 s on its fourth row) while the
mapper's `hold until searching_4.covered(..)` after mapping_5's scan, lowered 0 s long (the box
was covered before the mapper got there), left no hover, so the mapper flew on as lowered and
the two were ~800 m apart at 1,008-1,036 s: no relay position, declined, the team recalled.
"""

from __future__ import annotations

import pytest

from crf_compiler.planning.tactics import Policy
from dsl.diagnostics import Span
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from tests.support.refine_replay import program_of, replay
from verifier.inflight.path import Piece
from verifier.inflight.schedule import Future, Scheduler
from verifier.inflight.waits import restore_zero_waits
from verifier.plan import Waypoint
from verifier.resolution.resolved import RAction, RCondition, RTask


def _span(line: int) -> Span:
    return Span(line, 3, line, 40, "m.crf")


SCAN, HOLD, GOTO, SEARCH = _span(2), _span(3), _span(4), _span(8)
DONE_SEARCH = RCondition((("done", "search"),), _span(3))


def _tasks(after=None):
    mapping = RTask("map", "UAV1", "mapper", None, (
        RAction("scan", SCAN), RAction("hold", HOLD, until=DONE_SEARCH), RAction("goto", GOTO),
    ), _span(1))  # fmt: skip
    back = RTask("back", "UAV1", "mapper", after, (RAction("goto", _span(6)),), _span(5))
    search = RTask("search", "UAV2", "searcher", None, (RAction("scan", SEARCH),), _span(7))
    return (mapping, back, search)


def _leg(uav_task, span, t0, t1, a, b, action) -> Piece:
    return Piece([Waypoint(t0, a, task=uav_task, action=action, span=span)], b, t1, False)


P0, P1, P2, P3 = (0.0, 0.0, 100.0), (500.0, 0.0, 100.0), (0.0, 50.0, 100.0), (0.0, 90.0, 100.0)


def _mapper_pieces():
    return [
        _leg("map", SCAN, 10.0, 100.0, P0, P1, "scan"),
        _leg("map", GOTO, 100.0, 140.0, P1, P2, "goto"),
        _leg("back", _span(6), 140.0, 150.0, P2, P3, "goto"),
    ]


def test_a_hold_and_an_after_lowered_0_s_long_get_a_hover_of_no_length():
    pieces = _mapper_pieces()
    after = RCondition((("done", "search"),), _span(5))
    assert restore_zero_waits(pieces, _tasks(after), "UAV1", t_now=10.0) == 2
    hold, wait = pieces[1], pieces[3]
    assert hold.hover and hold.duration_s == 0.0 and hold.end_p == P1
    assert (hold.head.task, hold.head.action, hold.head.span) == ("map", "hold", HOLD)
    assert wait.hover and (wait.head.task, wait.head.action, wait.old_t0) == (None, "wait", 140.0)
    assert restore_zero_waits(pieces, _tasks(after), "UAV1", t_now=10.0) == 0  # there already
    late = _mapper_pieces()
    assert restore_zero_waits(late, _tasks(), "UAV1", t_now=120.0) == 0  # flown past already


def test_the_scheduler_grows_a_restored_hold_by_what_it_waits_on():
    """The searcher's task now ends 60 s later than planned: the mapper, whose hold was 0 s,
    holds until it is done, and what it flies after moves with it."""

    class _Resolved:
        tasks = _tasks()

    class _Window:
        def __init__(self, uav, t0, t1):
            self.uav, self.start_s, self.end_s = uav, t0, t1

    class _Plan:
        tasks = {"search": _Window("UAV2", 10.0, 90.0), "map": _Window("UAV1", 10.0, 140.0)}

    def futures(restore: bool):
        mapper = _mapper_pieces()
        if restore:
            restore_zero_waits(mapper, _Resolved.tasks, "UAV1", t_now=10.0)
        start = [Waypoint(0.0, P0, task="map"), Waypoint(10.0, P0, task="map")]
        searcher = [
            _leg("search", SEARCH, 10.0, 150.0, (0.0, 0.0, 30.0), (9.0, 0.0, 30.0), "scan")
        ]  # fmt: skip  (re-routed: 140 s, 80 s before)
        return {
            "UAV1": Future("UAV1", start, mapper, Waypoint(150.0, P3)),
            "UAV2": Future(
                "UAV2",
                [Waypoint(10.0, (0.0, 0.0, 30.0))],
                searcher,
                Waypoint(150.0, (9.0, 0.0, 30.0)),
            ),  # fmt: skip
        }

    before = Scheduler(_Resolved(), _Plan(), 10.0, futures(False)).run()["UAV1"]
    assert before[-1].t_s == pytest.approx(150.0)  # no hover: the mapper flew on as lowered
    out = Scheduler(_Resolved(), _Plan(), 10.0, futures(True)).run()["UAV1"]
    hold = [w for w in out if w.action == "hold"]
    assert len(hold) == 1 and hold[0].t_s == pytest.approx(100.0) and hold[0].p == P1
    assert out[-1].t_s == pytest.approx(150.0 + 50.0)  # held until the search ended at 150 s


def _replay(seed: int, events: list, coordinated: bool = True):
    """Refine the unified intent's chosen plan of scene `seed` (coordinated-rows when the team
    forms are offered) at each event in turn: the last plan and the records."""
    kb = load_kb()
    scene = generate_scene(seed)
    text = program_of(scene, kb, policy=Policy(coordinated_search=coordinated))
    assert ("searching_2.covered" in text) == coordinated  # the coordinated-rows form
    plans, records = replay(text, scene, kb, events)
    return plans[-1], records


@pytest.mark.slow
def test_rows_seed6_the_mapper_holds_for_its_delayed_searcher_and_the_relay_keeps_both():
    plan, records = _replay(6, [
        (138.32, "wind_alert", {"zone": "wind-1"}, {}, ("wind-1",)),
        (309.92, "wind_alert", {"zone": "wind-2"}, {}, ("wind-1", "wind-2")),
    ])  # fmt: skip
    assert any(c.startswith("UAV3: relay track re-synthesised") for c in records[-1].changes)
    holds = [w for w in plan.uavs["UAV1"].waypoints if w.action == "hold" and w.t_s > 900.0]
    assert holds, "the mapper does not hold after its fifth row"


def test_overlapped_seed12_the_refinement_as_lowered_is_tried_before_waits_reopened():
    """Overlapped form, seed 12 (75.5 s, wind-1): with the waits re-opened the relay had no
    track and the refinement was declined (the team recalled); as lowered it is proved. The
    re-opened waits are the second try, so what refined before them still does."""
    plan, records = _replay(12, [(75.52, "wind_alert", {"zone": "wind-1"}, {}, ("wind-1",))],
                            coordinated=False)  # fmt: skip
    assert any(c.startswith("UAV3: relay track re-synthesised") for c in records[-1].changes)
    assert any("re-routed at 30 m around wind-1" in c for c in records[-1].changes)
