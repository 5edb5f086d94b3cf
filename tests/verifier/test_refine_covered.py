"""In-flight refinement, a relay's `relay ... until X.covered(REGION, P%)` (the planner's
`Policy.relay_lands_early` offers it): the relay's later actions are lowered again in flight by
verifier.inflight.known.InFlightScheduler, which answered only `time` and `done` conditions and
declined every refinement of such a program (scene 0 with the coordinated-rows-lands form: at
188 s, "an action waits until task `searching_10` is covered; conditions on other tasks are not
lowered in flight", the team recalled at 423 s). It now answers `covered` with the lowering's
own FlightContext.covered_time on the known track of the task named."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from dsl import parse
from dsl.diagnostics import Span
from knowledge_base.generator import generate_scene
from knowledge_base.geometry import Circle, Polygon
from knowledge_base.kb import load_kb
from tests.support.refine_replay import replay, stored_program
from verifier.inflight.known import InFlightScheduler
from verifier.inflight.path import RefineError
from verifier.lowering.context import FlightContext
from verifier.plan import TaskWindow, Waypoint
from verifier.resolution.resolve import resolve
from verifier.resolution.resolved import RAction, RCondition, RTask

SPAN = Span(1, 1, 1, 40, "m.crf")
BOX = Polygon(((0.0, -10.0), (100.0, -10.0), (100.0, 10.0), (0.0, 10.0)))
ALT = 30.0  # the footprint's radius is the altitude


def _ctx(avoids=()) -> FlightContext:
    """A FlightContext with what covered_time and the scheduler read: the avoided regions and
    the tasks (UAV2 searches, UAV3 relays)."""
    tasks = (
        RTask("search", "UAV2", "searcher", None, (RAction("scan", SPAN),), SPAN),
        RTask("relaying", "UAV3", "relay", None, (RAction("relay", SPAN),), SPAN),
    )
    return FlightContext(
        resolved=SimpleNamespace(tasks=tasks), scene=None, kb=None, choices={}, known_t_s=0.0,
        solids=[], clearance_m=0.0, avoids=list(avoids), winds=[], wind_margin_m=0.0,
        bounds=(-1e4, -1e4, 1e4, 1e4), raster=None, relay_served=set(),
    )  # fmt: skip


def _searcher() -> list[Waypoint]:
    """Take-off and a wait (no task, as Flight.hover_until leaves a wait), the lane along the box's
    axis at 10 m/s from x = -50 m (t = 20 s) to 150 m (t = 40 s), then home with the sensor off."""
    return [
        Waypoint(0.0, (-50.0, 0.0, 0.0), action="takeoff"),
        Waypoint(10.0, (-50.0, 0.0, ALT), action="wait"),
        Waypoint(20.0, (-50.0, 0.0, ALT), "thermal", task="search", action="scan"),
        Waypoint(40.0, (150.0, 0.0, ALT), task="search", action="goto"),
        Waypoint(60.0, (-50.0, 0.0, ALT), task="back"),
        Waypoint(63.0, (-50.0, 0.0, 0.0)),
    ]


def _covered(frac: float, task: str = "search") -> RCondition:
    return RCondition((("covered", task, BOX, frac, "the box"),), SPAN)


@pytest.mark.parametrize("frac", [0.25, 0.5, 1.0])
def test_covered_is_answered_from_the_known_track_as_the_lowering_answers_it(frac):
    ctx, wps = _ctx(), _searcher()
    sched = InFlightScheduler({"UAV2": wps}, ["UAV1", "UAV2", "UAV3"], ctx)
    # the lowering's window of the task: from its start (after the wait) to its end
    window = TaskWindow("search", "UAV2", 20.0, 60.0)
    pre = ctx.covered_time({"UAV2": SimpleNamespace(waypoints=wps)}, window, "search", BOX, frac)
    assert sched.condition_time(_covered(frac)) == pre
    # with a time atom too, the later of the two
    both = RCondition((("time", 39.0), *_covered(frac).atoms), SPAN)
    assert sched.condition_time(both) == max(39.0, pre)


def test_the_whole_box_is_covered_when_its_last_corner_cell_is():
    sched = InFlightScheduler({"UAV2": _searcher()}, ["UAV2"], _ctx())
    # the last cell's centre (98, 8) comes within 30 m when the UAV is at x = 98 - sqrt(900 - 64)
    x = 98.0 - math.sqrt(ALT * ALT - 64.0)
    assert sched.condition_time(_covered(1.0)) == pytest.approx(20.0 + (x + 50.0) / 10.0)


def test_avoided_ground_is_left_out_of_the_box_as_in_the_lowering():
    # the right half avoided: the whole of what is left is covered when cell (46, 8) is
    avoid = Polygon(((48.0, -20.0), (120.0, -20.0), (120.0, 20.0), (48.0, 20.0)))
    sched = InFlightScheduler({"UAV2": _searcher()}, ["UAV2"], _ctx([(avoid, 0.0)]))
    x = 46.0 - math.sqrt(ALT * ALT - 64.0)
    assert sched.condition_time(_covered(1.0)) == pytest.approx(20.0 + (x + 50.0) / 10.0)


def test_a_covered_wait_on_a_track_not_made_yet_names_its_uav():
    sched = InFlightScheduler({"UAV1": _searcher()}, ["UAV1", "UAV2"], _ctx())
    with pytest.raises(RefineError, match=r"`search` covers 50%.*UAV2, whose track is not made"):
        sched.condition_time(_covered(0.5))


def test_a_coverage_the_known_track_never_reaches_is_declined():
    short = _searcher()[:3] + [Waypoint(25.0, (0.0, 0.0, ALT)), Waypoint(28.0, (0.0, 0.0, 0.0))]
    sched = InFlightScheduler({"UAV2": short}, ["UAV2"], _ctx())
    with pytest.raises(RefineError, match="UAV2's track as made never covers"):
        sched.condition_time(_covered(0.5))
    away = InFlightScheduler({"UAV2": _searcher()}, ["UAV2"], _ctx())
    far = RCondition((("covered", "search", Circle((0.0, 500.0), 20.0), 0.5, "far"),), SPAN)
    with pytest.raises(RefineError, match="never covers"):
        away.condition_time(far)


def test_a_covered_wait_on_a_task_the_track_does_not_fly_is_declined():
    sched = InFlightScheduler({"UAV3": _searcher()}, ["UAV2", "UAV3"], _ctx())
    with pytest.raises(RefineError, match="which UAV3's track as made does not fly"):
        sched.condition_time(_covered(0.5, task="relaying"))


def test_without_a_flight_context_covered_is_still_not_lowered():
    sched = InFlightScheduler({"UAV2": _searcher()}, ["UAV2"])
    with pytest.raises(RefineError, match="not lowered in flight"):
        sched.condition_time(_covered(0.5))


@pytest.mark.slow
def test_rows_lands_seed0_every_refinement_re_makes_the_relay_up_to_its_covered_wait():
    """Scene 0, the coordinated-rows-lands form (relay_lands_early): UAV3 relays until
    mapping_10 is done, then holds over the last row until searching_10 covers 5% of it. Every
    obstacle UAV2 revealed declined the refinement; each is proved now, and the hold ends when
    the lowering's covered_time says, on the refined searcher's track."""
    kb, scene = load_kb(), generate_scene(0)
    text = stored_program("rows_lands_seed0")  # as planned and flown at 25c483c
    found: dict = {}
    events = []
    for t_s, new in [(188.0, {"obstacle-3": 188.0}), (194.0, {"obstacle-2": 194.0}),
                     (264.0, {"obstacle-8": 264.0}), (634.0, {"obstacle-7": 634.0}),
                     (874.0, {"obstacle-4": 874.0}), (1120.0, {"obstacle-6": 1120.0}),
                     (1360.0, {"obstacle-5": 1124.0, "obstacle-9": 1360.0}),
                     (1856.0, {"obstacle-1": 1856.0})]:  # fmt: skip
        found = {**found, **new}
        name = next(o for o, t in new.items() if t == t_s)
        events.append((t_s, "obstacles_revealed", {"obstacles": [name],
                       "legs_from_s": {"UAV2": t_s}}, dict(found), ()))  # fmt: skip
    plans, records = replay(text, scene, kb, events)
    resolved = resolve(parse(text, "mission.crf").program, scene, kb)
    relaying = next(t for t in resolved.tasks if t.name == "relaying")
    hold = next(a for a in relaying.actions if a.kind == "hold")
    (_, task, region, frac, _label) = hold.until.atoms[0]
    ctx = FlightContext.build(resolved, scene, kb, {}, 0.0)
    ends = []
    for plan, record in zip(plans[1:], records, strict=True):
        assert any(c.startswith("UAV3: relay track re-synthesised") for c in record.changes)
        wps = plan.uavs["UAV3"].waypoints
        k = next(k for k, w in enumerate(wps) if w.span == hold.span)
        want = ctx.covered_time(plan.uavs, plan.tasks[task], task, region, frac)
        assert wps[k + 1].t_s == pytest.approx(max(wps[k].t_s, want), abs=1e-3)
        ends.append(wps[k + 1].t_s)
    # the searcher's detours add up: 38.9 s with the ways round new obstacles flown at speed
    # (fast_way; over 100 s with the ways as cut)
    assert ends == sorted(ends) and ends[-1] == pytest.approx(ends[0] + 38.904, abs=0.01)
