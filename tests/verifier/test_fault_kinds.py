"""Issue 14's fault kinds for `crf bench verifier`: each edits what it means to and is caught
(without flying) on a generated scene, with its expected code."""

from __future__ import annotations

import pytest

from crf_compiler.bench.faults import PLAN_FAULT_CODES, PLAN_FAULTS, PROGRAM_FAULTS
from knowledge_base.generator import generate_scene
from tests.support.paths import EXAMPLES
from verifier import verify
from verifier.checks.run import check

UNIFIED = (EXAMPLES / "unified-sar.crf").read_text()
NEW = {f.kind: f for f in PROGRAM_FAULTS if f.kind in ("looser-duplicate", "reversed-link")}


def test_the_new_program_faults_edit_what_they_mean():
    loose = NEW["looser-duplicate"].inject(UNIFIED)
    assert "link UAV1 -- UAV3 <= 100 m\n  link UAV1 -- UAV3 <= 390 m\n" in loose
    rev = NEW["reversed-link"].inject(UNIFIED)
    assert "link UAV3 -- UAV1 <= 400 m" in rev and "station base altitude 110 m" in rev
    assert "relay UAV1" not in rev


@pytest.fixture(scope="module")
def base(kb):
    scene = generate_scene(0)
    v = verify(UNIFIED, "m.crf", scene, kb)
    assert v.verdict == "valid"
    return scene, v


@pytest.mark.parametrize("kind", sorted(NEW))
def test_program_fault_is_caught_with_its_code(kind, base, kb):
    scene, _ = base
    v = verify(NEW[kind].inject(UNIFIED), "m.crf", scene, kb)
    assert v.verdict == "invalid"
    assert {d.code for d in v.errors} & set(NEW[kind].expected)


@pytest.mark.parametrize("kind", ["ceiling-edge", "join-velocity-step"])
def test_plan_fault_is_caught_with_its_code(kind, base, kb):
    scene, v = base
    plan, desc = PLAN_FAULTS[kind](v.plan, scene)
    rep = check(plan, v.rules, scene, kb, flyable=True)
    assert rep.verdict != "valid", desc
    assert set(rep.codes()) & set(PLAN_FAULT_CODES[kind]), (desc, rep.codes())
