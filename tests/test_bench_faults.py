"""Fault injection: each edit applies to the unified mission and the verifier catches it."""

from __future__ import annotations

import pytest

from crf_compiler.bench.faults import PROGRAM_FAULTS
from crf_compiler.bench.verifier_bench import fault_table, real_problem, summarise_faults
from dsl import parse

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


def _flight(codes=(), success=True, unmet=(), returned=True):
    return {"codes": list(codes), "success": success, "unmet": list(unmet), "returned": returned}


def test_real_problem_compares_with_the_clean_flight():
    clean = _flight(codes=["CRF-E304"], success=False)
    assert not real_problem(_flight(codes=["CRF-E304"], success=False), clean)
    assert real_problem(_flight(codes=["CRF-E304", "CRF-E301"], success=False), clean)
    assert real_problem(_flight(success=False), _flight())
    assert real_problem(_flight(unmet=["cover zone"]), _flight())
    assert real_problem(_flight(returned=False), _flight())


def test_summary_counts_recall_escapes_and_false_alarms():
    case = {
        "kind": "wrong-unit",
        "caught": True,
        "expected_code": True,
        "flown": False,
        "real": None,
    }
    scenes = [
        {
            "cases": [
                case,
                {**case, "caught": False, "flown": True, "real": True},
                {**case, "flown": True, "real": False},
            ]
        }
    ]
    row = next(r for r in summarise_faults(scenes) if r["kind"] == "wrong-unit")
    assert row["injected"] == 3 and row["caught"] == 2 and row["recall"] == pytest.approx(0.667)
    assert row["escapes"] == 1 and row["false_alarms"] == 1 and row["real"] == 1
    assert "| wrong-unit | 3 | 2 (67%) |" in fault_table(summarise_faults(scenes))


@pytest.mark.slow
def test_verifier_catches_every_fault_on_a_generated_scene():
    from crf_compiler.backends import BackendOptions
    from crf_compiler.bench.verifier_bench import FaultJob, run_fault_scene

    res = run_fault_scene(FaultJob(1, BackendOptions(), fly=False, use_embeddings=False))
    kinds = {c["kind"] for c in res["cases"]}
    assert len(kinds) == len(PROGRAM_FAULTS) + 1
    assert all(c["caught"] for c in res["cases"]), [(c["kind"], c["verdict"]) for c in res["cases"]]
