"""Run-time re-planning with a new program: the recall program, lowered from the state of the
flight (verifier.inflight.continuation), verified, confirmed by the operator or the logged auto-approve
policy, and flown in MuJoCo."""

from __future__ import annotations

import math

import pytest

from crf_compiler.planning.recall import (
    AUTO_APPROVE,
    auto_approve,
    make_program_replanner,
    recall_program,
)
from dsl import parse
from knowledge_base.generator import generate_scene
from runtime import ProgramChange, Verification, WorldKnowledge, simulate
from tests.support.refine_replay import stored_program
from tests.support.runtime_plans import plan_of, scene, track, verified
from tests.verifier.test_refine_plan import PROGRAM, _Ground, wind_scene
from verifier import verify
from verifier.inflight.continuation import ContinuationError, lower_continuation


@pytest.fixture(scope="module")
def seed7(kb):
    sc = generate_scene(7)
    return sc, verify(PROGRAM, "unified-sar.crf", sc, kb).plan


def test_recall_program_keeps_the_rules_and_gives_up_the_objectives():
    text = recall_program(PROGRAM, {"UAV1", "UAV3"})
    prog = parse(text, "r.crf").program
    assert prog is not None and prog.name == "unified-sar-recall"
    assert "link UAV1 -- UAV3 <= 400 m" in text and "avoid wind_zones margin 20 m" in text
    assert "cover zone" not in text
    tasks = {t.name.text: t for t in prog.tasks}
    assert set(tasks) == {"recall_uav1", "recall_uav3"}
    assert "relay UAV1 altitude 110 m" in text  # UAV2 is on its pad: nothing to relay for it


def test_each_relay_of_a_recall_serves_the_uavs_linked_to_it():
    """Nine UAVs in three teams: a relay serving all six field UAVs would have to reach UAV5
    (565 m from UAV3 at nine scene 15's wind-2 alert); each keeps its own team."""
    text = recall_program(stored_program("teams_rows_nine15"), {f"UAV{k}" for k in range(1, 10)})
    relays = [ln.strip() for ln in text.splitlines() if ln.strip().startswith("relay ")]
    assert relays == ["relay UAV1, UAV8 altitude 80 m", "relay UAV4, UAV5 altitude 110 m",
                      "relay UAV2, UAV7 altitude 117 m"]  # fmt: skip


def test_continuation_brings_everyone_home_from_where_they_are(kb, seed7):
    sc, plan = seed7
    t = 400.0
    knowledge = WorldKnowledge(t, plan, {}, {}, {}, (), _Ground())
    cont = lower_continuation(recall_program(PROGRAM, {"UAV1", "UAV3"}), "r.crf", sc, kb,
                              knowledge)  # fmt: skip
    assert cont.report.verdict == "valid", [d.message for d in cont.report.errors][:3]
    for uav, track_ in cont.plan.uavs.items():
        old = [w for w in plan.uavs[uav].waypoints if w.t_s <= t]
        assert list(track_.waypoints[: len(old)]) == old  # the flown past, exactly
        end = track_.waypoints[-1]
        pad = sc.uav_start(uav).position
        assert end.p[2] == 0.0 and math.dist(end.p[:2], pad[:2]) < 0.5
    assert cont.plan.uavs["UAV2"].waypoints[-1].t_s == pytest.approx(t)  # never took off
    ends = {u: tr.waypoints[-1].t_s for u, tr in cont.plan.uavs.items()}
    assert ends["UAV3"] > ends["UAV1"]  # the relay lands after the UAV it covers


def test_continuation_refuses_what_cannot_start_now(kb, seed7):
    sc, plan = seed7
    knowledge = WorldKnowledge(400.0, plan, {}, {}, {}, (), _Ground())
    waits = recall_program(PROGRAM, {"UAV1", "UAV3"}).replace(
        "task recall_uav1 by UAV1 {", "task recall_uav1 by UAV1 after recall_uav3.done {"
    )
    with pytest.raises(ContinuationError, match="waits on a condition"):
        lower_continuation(waits, "r.crf", sc, kb, knowledge)
    nothing_for_uav1 = recall_program(PROGRAM, {"UAV3"})
    with pytest.raises(ContinuationError, match="UAV1 is airborne"):
        lower_continuation(nothing_for_uav1, "r.crf", sc, kb, knowledge)


def _two_plans():
    out = plan_of(track("UAV2", "searcher", (0, 0), 70.0, [(800, 0)]),
                  track("UAV3", "relay", (0, 25), 110.0, [(600, 25)]))  # fmt: skip
    home = plan_of(track("UAV2", "searcher", (0, 0), 70.0, [(100, 0)]),
                   track("UAV3", "relay", (0, 25), 110.0, [(100, 25)]), mission="home")  # fmt: skip
    return out, home


@pytest.mark.parametrize("approved", [True, False])
def test_a_new_program_flies_only_once_confirmed(approved):
    out, home = _two_plans()
    zone = {"id": "w1", "center": [750, 0, 60], "radius_m": 60, "wind_mps": [12, 0, 0],
            "alert_s": 30.0, "active_s": 90.0}  # fmt: skip
    change = ProgramChange('mission "home"\n', home, verified(home), "go home")
    asked = []

    def approve(c):
        asked.append(c)
        return approved, "operator"

    res = simulate(out, scene(wind_zones=[zone]), None, verification=verified(out),
                   refine=lambda e, k: None, new_program=lambda e, k: change,
                   approve=approve)  # fmt: skip
    kinds = [e["type"] for e in res.trace_events if e["kind"] == "decision"]
    assert asked == [change] and "program_proposed" in kinds
    assert ("program_approved" in kinds) == approved and ("program_declined" in kinds) != approved
    assert (res.metrics["plan_digest"] == home.digest()) == approved
    assert ("failsafe_return" in kinds) != approved


def test_an_unverified_new_program_is_refused():
    out, home = _two_plans()
    zone = {"id": "w1", "center": [750, 0, 60], "radius_m": 60, "wind_mps": [12, 0, 0],
            "alert_s": 30.0, "active_s": 90.0}  # fmt: skip
    bad = ProgramChange("x", home, Verification("valid", out.digest()), "go home")
    res = simulate(out, scene(wind_zones=[zone]), None, verification=verified(out),
                   refine=lambda e, k: None, new_program=lambda e, k: bad,
                   approve=auto_approve)  # fmt: skip
    kinds = [e["type"] for e in res.trace_events if e["kind"] == "decision"]
    assert "program_rejected" in kinds and res.metrics["plan_digest"] == out.digest()


def test_recall_flown_when_the_confirmed_program_cannot_be_refined(kb):
    """Scene 7 with a wind zone announced at 300 s and a refiner that declines: the planner's
    recall program is verified, auto-approved (logged), and flown; nobody breaks a rule."""
    sc, _ = wind_scene(kb)
    res = verify(PROGRAM, "unified-sar.crf", sc, kb)
    sim = simulate(res.plan, sc, kb, verification=res, refine=lambda e, k: None,
                   new_program=make_program_replanner(PROGRAM, sc, kb, "unified-sar.crf"),
                   approve=auto_approve)  # fmt: skip
    m = sim.metrics
    decisions = {e["type"]: e for e in sim.trace_events if e["kind"] == "decision"}
    assert decisions["program_approved"]["by"] == AUTO_APPROVE
    assert m["replans"] == 1 and m["violations"] == [] and all(m["returned"].values())
    assert not m["success"]  # the objectives were given up, and the metrics say so
    assert "failsafe_return" not in decisions


def test_continuation_answers_a_wait_on_coverage_by_a_task_continued_before(kb, seed7):
    """A continuation's action may wait until a task continued before it (UAVs in name order)
    covers a region: the scheduler answers from that task's new track, as the lowering does."""
    sc, plan = seed7
    knowledge = WorldKnowledge(400.0, plan, {}, {}, {}, (), _Ground())
    text = (
        recall_program(PROGRAM, {"UAV1", "UAV3"})
        .replace(
            "task recall_uav1 by UAV1 {\n  return",
            "task map_d by UAV1 {\n  scan sector D with scene pattern lawnmower altitude 100 m\n"
            "  return\n}\n\ntask wait_d by UAV2 {\n  takeoff 60 m\n"
            "  hold until map_d.covered(sector D, 50%)\n  return",
        )
        .replace("relay UAV1 altitude", "relay UAV1, UAV2 altitude")
    )
    cont = lower_continuation(text, "r.crf", sc, kb, knowledge)
    assert cont.report.verdict == "valid", [d.message for d in cont.report.errors][:3]
    uav1, uav2 = (cont.plan.uavs[u].waypoints for u in ("UAV1", "UAV2"))
    scan = [w for w in uav1 if w.task == "map_d" and w.sensor == "scene"]
    assert scan and scan[0].t_s >= 400.0
    k = max(i for i, w in enumerate(uav2) if w.task == "wait_d" and w.action == "hold")
    # the hold lasts till the scan's track first covers half of sector D: inside its window
    assert uav2[k].p == (0.0, 0.0, 60.0) and scan[0].t_s < uav2[k + 1].t_s < scan[-1].t_s
    assert uav2[-1].t_s > uav2[k + 1].t_s and uav2[-1].p[2] == 0.0
