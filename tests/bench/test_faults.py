"""Fault injection: each edit applies to the unified mission and the verifier catches it."""

from __future__ import annotations

import math

import pytest

from crf_compiler.bench.faults import PLAN_FAULT_KINDS, PROGRAM_FAULTS, obstacle_fault
from crf_compiler.bench.verifier_bench import (
    _case,
    fault_moments,
    fault_table,
    outcome,
    reached,
    real_problem,
    summarise_faults,
)
from dsl import parse
from dsl.diagnostics import Counterexample, Diagnostic
from tests.support.runtime_plans import plan_of, scene, track

UNIFIED = """mission "unified-sar"

fleet {
  UAV1 as inspector
  UAV2 as searcher
  UAV3 as relay
}

constraints {
  link UAV1 -- UAV3 <= 400 m
  altitude UAV2 >= 60 m over unmapped
  deadline 60 min
}

task mapping by UAV1 {
  takeoff 100 m
  scan zone with scene pattern lawnmower altitude 100 m
}

task searching by UAV2 after mapping.done {
  takeoff 60 m
  scan zone with infrared pattern lawnmower altitude 30 m
  return
}

task relaying by UAV3 {
  takeoff 110 m
  relay UAV1, UAV2 altitude 110 m
  return
}
"""


@pytest.mark.parametrize("fault", PROGRAM_FAULTS, ids=lambda f: f.kind)
def test_every_fault_edits_the_unified_mission(fault):
    text = fault.inject(UNIFIED)
    assert text is not None and text != UNIFIED
    assert fault.inject('mission "x"\n') is None


def test_fault_edits_are_the_intended_ones():
    by = {f.kind: f.inject(UNIFIED) for f in PROGRAM_FAULTS}
    assert "after mapping.done" not in by["missing-mapping-dependency"]
    assert "altitude 30 s" in by["wrong-unit"] or "altitude 100 s" in by["wrong-unit"]
    assert "station base altitude 110 m" in by["relay-out-of-range"]
    assert "UAV2 as relay" in by["wrong-role"]
    assert "with infrared" not in by["wrong-payload"]
    assert "deadline 5 min" in by["deadline-too-short"]
    assert "altitude 400 m" in by["wrong-altitude"]
    avoided = by["avoided-region-entered"]
    assert "avoid sector A" in avoided and "goto center of sector A" in avoided


def test_faulty_programs_still_parse_except_where_meant():
    """Faults are semantic: the parser accepts each one, so the verifier has to catch it."""
    for fault in PROGRAM_FAULTS:
        result = parse(fault.inject(UNIFIED), "m.crf")
        assert result.program is not None, (fault.kind, result.diagnostics)


def _flight(codes=(), success=True, unmet=(), returned=True, failsafes=(), off=None, refined=()):
    return {
        "codes": list(codes),
        "success": success,
        "unmet": list(unmet),
        "returned": returned,
        "failsafes": list(failsafes),
        "off_plan_s": dict(off or {}),
        "refined_s": list(refined),
    }


def test_real_problem_compares_with_the_clean_flight():
    clean = _flight(codes=["CRF-E304"], success=False)
    assert not real_problem(_flight(codes=["CRF-E304"], success=False), clean)
    assert real_problem(_flight(codes=["CRF-E304", "CRF-E301"], success=False), clean)
    assert real_problem(_flight(success=False), _flight())
    assert real_problem(_flight(unmet=["cover zone"]), _flight())
    assert real_problem(_flight(returned=False), _flight())


def test_a_failsafe_for_a_new_reason_is_real():
    """The runtime taking UAVs off a plan it could not fly shows the fault, even when the clean
    flight broke the same rule once (a link lapse) and also ended with a failsafe."""
    lost = "link lost for more than 3 s"
    blocked = "provisional leg blocked by revealed obstacles, no refined plan"
    clean = _flight(codes=["CRF-E401"], success=False, failsafes=[blocked])
    assert real_problem(_flight(codes=["CRF-E401"], success=False, failsafes=[lost]), clean)
    assert not real_problem(_flight(codes=["CRF-E401"], success=False, failsafes=[blocked]), clean)


def _error(code, t, window, uavs):
    cex = Counterexample(t, window, {u: (0.0, 0.0, 30.0) for u in uavs})
    return Diagnostic(code, "x", counterexample=cex)


def test_a_fault_never_flown_on_plan_is_not_reached():
    """The route-through-obstacle case of seed 1: the waypoint in the obstacle is at 1703.8 s
    of UAV2's search, but UAV2 was sent home at 933.8 s (in the clean flight too)."""
    diags = [_error("CRF-E301", 1703.8, (1701.4, 1706.9), ["UAV2"]), Diagnostic("CRF-E104", "y")]
    moments = fault_moments(diags)
    assert moments == [(1701.4, ("UAV2",))]
    home = _flight(success=False, off={"UAV2": 933.76, "UAV3": 933.76})
    ok = _flight()
    assert reached(moments, home) is False
    assert outcome(True, False, False, home, ok, moments) == "not reached"
    assert reached(moments, ok) is True
    assert outcome(True, False, True, ok, ok, moments) == "false alarm"
    refined = _flight(refined=[260.0])
    assert outcome(True, False, True, refined, ok, moments) == "handled in flight"
    assert reached([], ok) is None and outcome(True, None, None, None, ok, []) == "not flown"
    home["off_plan_why"] = {"UAV2": "provisional leg blocked"}
    case = _case("route-through-obstacle", "", ("CRF-E301",), "invalid", diags, home, home)
    assert case["outcome"] == "not reached" and case["codes"] == ["CRF-E104", "CRF-E301"]
    assert "UAV2 at 933.8 s: provisional leg blocked" in case["note"]


def test_a_fault_is_masked_when_the_clean_flight_fails_too():
    """Seed 1: the clean flight's searcher is sent home before it scans, so a fault that stops
    the search (or a deadline the monitor does not watch) cannot show against it."""
    clean = _flight(codes=["CRF-E307"], success=False, unmet=["cover zone (infrared)"])
    faulty = _flight(codes=["CRF-E307"], success=False, unmet=["cover zone (infrared)"])
    assert not real_problem(faulty, clean)
    assert outcome(True, False, None, faulty, clean, []) == "masked"
    case = _case("deadline-too-short", "", ("CRF-E203",), "invalid", [], faulty, clean)
    assert case["outcome"] == "masked" and "cover zone (infrared)" in case["note"]


def test_a_link_fault_is_reached_when_both_ends_fly_their_plans():
    moments = fault_moments([_error("CRF-E401", 167.8, (66.4, 1653.7), ["UAV2", "UAV3"])])
    assert reached(moments, _flight(off={"UAV2": 70.2})) is True
    assert reached(moments, _flight(off={"UAV2": 60.0})) is False


def test_summary_counts_recall_escapes_and_false_alarms():
    case = {
        "kind": "wrong-unit",
        "caught": True,
        "expected_code": True,
        "flown": False,
        "real": None,
        "outcome": "not flown",
    }
    scenes = [
        {
            "cases": [
                case,
                {**case, "caught": False, "flown": True, "real": True, "outcome": "escape"},
                {**case, "flown": True, "real": False, "outcome": "false alarm"},
                {**case, "flown": True, "real": False, "outcome": "not reached"},
                {**case, "flown": True, "real": False, "outcome": "handled in flight"},
                {**case, "flown": True, "real": False, "outcome": "masked"},
            ]
        }
    ]
    row = next(r for r in summarise_faults(scenes) if r["kind"] == "wrong-unit")
    assert row["injected"] == 6 and row["caught"] == 5 and row["recall"] == pytest.approx(0.833)
    assert row["escapes"] == 1 and row["false_alarms"] == 1 and row["real"] == 1
    assert row["not_reached"] == 1 and row["handled"] == 1 and row["masked"] == 1
    assert "| wrong-unit | 6 | 5 (83%) | 6 | 5 | 1 | 1 | 1 | 1 | 1 | 1 |" in fault_table([row])


def test_obstacle_fault_moves_a_waypoint_into_the_obstacle_and_stays_flyable():
    """The moved waypoint is inside the known obstacle at half its height, and the two segments
    touching it are no faster than before: the rest of the track is delayed instead."""
    tank = {"id": "tank", "kind": "cylinder", "center": [720, 100], "radius_m": 5,
            "height_m": 40, "known": True}  # fmt: skip
    plan = plan_of(track("UAV2", "searcher", (0, 0), 30.0, [(700, 0), (700, 200)]))
    faulty, desc = obstacle_fault(plan, scene(obstacles=[tank]))
    old, new = plan.uavs["UAV2"].waypoints, faulty.uavs["UAV2"].waypoints
    (k,) = [i for i in range(len(old)) if old[i].p != new[i].p]
    assert new[k].p == (720.0, 100.0, 20.0) and f"waypoint {k}" in desc and "tank" in desc

    def speed(w, j):
        return math.dist(w[j].p, w[j + 1].p) / (w[j + 1].t_s - w[j].t_s)

    for j in (k - 1, k):  # (times are rounded to the millisecond)
        assert speed(new, j) == pytest.approx(speed(old, j), rel=1e-3)
    delay = new[-1].t_s - old[-1].t_s
    assert delay > 1.0 and "s later" in desc
    assert all(a.t_s == b.t_s for a, b in zip(old[:k], new[:k], strict=True))


@pytest.mark.slow
def test_verifier_catches_every_fault_on_a_generated_scene():
    from crf_compiler.bench.verifier_bench import FaultJob, run_fault_scene
    from crf_compiler.planning.factory import BackendOptions

    res = run_fault_scene(FaultJob(1, BackendOptions(), fly=False, use_embeddings=False))
    kinds = {c["kind"] for c in res["cases"]}
    assert len(kinds) == len(PROGRAM_FAULTS) + len(PLAN_FAULT_KINDS)
    assert all(c["caught"] for c in res["cases"]), [(c["kind"], c["verdict"]) for c in res["cases"]]
