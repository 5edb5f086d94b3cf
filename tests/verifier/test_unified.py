"""The spec's example mission is the first golden test: it verifies as written on generated
scenes, deterministically, byte for byte."""

from __future__ import annotations

import pytest

from knowledge_base.generator import generate_scene
from tests.support.paths import EXAMPLES
from verifier import verify

UNIFIED = (EXAMPLES / "unified-sar.crf").read_text()


@pytest.mark.parametrize("seed", [0, 7])
def test_unified_mission_verifies(seed: int, kb) -> None:
    v = verify(UNIFIED, "unified-sar.crf", generate_scene(seed), kb)
    assert v.verdict == "valid", [d.message for d in v.diagnostics if d.is_error]
    # About 45-50 minutes with the knowledge base's numbers, inside UAV3's 54 min endurance.
    assert 40 * 60 < v.plan.duration_s < 54 * 60
    assert [d.code for d in v.diagnostics] == ["CRF-W602"]  # the search's provisional low legs


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(1, 20))
def test_unified_mission_verifies_on_many_scenes(seed: int, kb) -> None:
    v = verify(UNIFIED, "unified-sar.crf", generate_scene(seed), kb)
    assert v.verdict == "valid", [d.message for d in v.diagnostics if d.is_error]


def test_plans_are_byte_identical_whatever_ran_before(kb) -> None:
    scene = generate_scene(7)
    first = verify(UNIFIED, "unified-sar.crf", scene, kb).plan.dumps()
    verify((EXAMPLES / "sector-search.crf").read_text(), "sector-search.crf", scene, kb)
    again = verify(UNIFIED, "unified-sar.crf", scene, kb).plan.dumps()
    assert first == again


def test_an_action_that_cannot_be_timed_is_unknown_not_a_crash(kb, monkeypatch) -> None:
    """A timing failure inside the lowering (seen on a generated pipelined candidate) becomes
    CRF-U901 at the action, and the UAV's later tasks are not lowered; never a traceback."""
    import verifier.lowering.flight as lf
    from verifier.lowering.kinematics import KinematicsError

    real = lf.time_polyline

    def failing(points, *args, **kw):
        if len(points) > 50:  # the search lanes, not the climbs and transits
            raise KinematicsError("time_polyline: internal limit breach: dv 3.466 > 2.000")
        return real(points, *args, **kw)

    monkeypatch.setattr(lf, "time_polyline", failing)
    res = verify(UNIFIED, "unified-sar.crf", generate_scene(7), kb)
    u901 = [d for d in res.diagnostics if d.code == "CRF-U901"]
    assert u901 and "could not be timed" in u901[0].message and res.verdict != "valid"
    assert UNIFIED.splitlines()[u901[0].span.line - 1].strip().startswith("scan zone")
