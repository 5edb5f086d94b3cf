"""Operator feedback: each kind changes the program as asked; conflicts are answered."""

from __future__ import annotations

import re
from types import SimpleNamespace

import pytest

import dsl
from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from dsl.diagnostics import Diagnostic
from knowledge_base.generator import generate_scene

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


@pytest.fixture(scope="module")
def scene():
    return generate_scene(7)


def run(scene, kb, *feedback, verify=None, text=UNIFIED):
    ctx = ContextPackage(text, world_state_from_scene(scene, kb))
    return plan_mission(ctx, kb, verify=verify, feedback=feedback, use_embeddings=False)


def altitudes(program: str, uav: str) -> list[float]:
    out = []
    for block in re.findall(rf"task \w+ by {uav}.*?\n\}}", program, re.S):
        out += [float(h) for h in re.findall(r"(?:takeoff|altitude) (\d+(?:\.\d+)?) m", block)]
    return out


def test_avoid_the_north_west_quadrant(scene, kb):
    base = run(scene, kb)
    pkg = run(scene, kb, "avoid the north-west quadrant")
    rev = pkg.revisions[0]
    assert rev["honoured"] and rev["constraints"] == ["avoid sector B margin 20 m"]
    assert "  avoid sector B margin 20 m" in pkg.program.splitlines()
    assert "sector B with" not in pkg.program  # no scan of the avoided sector
    assert "scan zone" not in pkg.program and "scan zone" in base.program
    assert any(c.startswith("+") and "avoid sector B" in c for c in rev["changes"])
    whole = [a for a in pkg.attempts if a.name == "whole-zone" and a.stage == "feedback 1"]
    assert whole and "scan zone with infrared" in whole[0].program_text
    assert dsl.parse(pkg.program, "m.crf").ok


def test_keep_uav3_above_80_m(scene, kb):
    pkg = run(scene, kb, "keep UAV3 above 80 m")
    assert "  altitude UAV3 >= 80 m" in pkg.program.splitlines()
    assert min(altitudes(pkg.program, "UAV3")) >= 80


def test_raising_the_searcher_moves_its_scans(scene, kb):
    pkg = run(scene, kb, "keep the searcher above 80 m")
    assert pkg.revisions[0]["honoured"]
    assert min(altitudes(pkg.program, "UAV2")) >= 80
    assert "over unmapped" not in pkg.program  # no longer flies below the transit altitude


def test_use_a_spiral_instead(scene, kb):
    pkg = run(scene, kb, "use a spiral instead")
    scans = [ln for ln in pkg.program.splitlines() if ln.strip().startswith("scan")]
    assert scans and all("pattern spiral" in ln for ln in scans)
    only_search = run(scene, kb, "search with a spiral pattern")
    assert "scene pattern lawnmower" in only_search.program
    assert "infrared pattern spiral" in only_search.program


def test_deadline_and_object_avoidance(scene, kb):
    label = next(o.label for o in scene.known_obstacles() if o.label)
    pkg = run(scene, kb, "finish within 50 minutes", f"stay away from the {label}")
    assert [r["honoured"] for r in pkg.revisions] == [True, True]
    assert "  deadline 50 min" in pkg.program.splitlines()
    assert f'  avoid object "{label}" margin 20 m' in pkg.program.splitlines()


def test_feedback_accumulates_in_order(scene, kb):
    pkg = run(scene, kb, "avoid sector B", "keep UAV3 above 80 m", "use a spiral instead")
    assert all(r["honoured"] for r in pkg.revisions)
    lines = pkg.program.splitlines()
    assert "  avoid sector B margin 20 m" in lines and "  altitude UAV3 >= 80 m" in lines
    assert "pattern spiral" in pkg.program and "pattern lawnmower" not in pkg.program


@pytest.mark.parametrize(
    "feedback,expect",
    [
        ("keep UAV1 below 40 m", "rule 2"),
        ("keep UAV3 above 150 m", "ceiling"),
        ("avoid the zone", "the task is in the zone"),
    ],
)
def test_feedback_against_the_rules_is_answered_with_the_conflict(scene, kb, feedback, expect):
    base = run(scene, kb)
    pkg = run(scene, kb, feedback)
    rev = pkg.revisions[0]
    assert not rev["honoured"] and expect in rev["conflict"]["message"]
    assert pkg.program == base.program  # the rejected constraint did not sneak in
    assert not pkg.feedback_honoured


@pytest.mark.parametrize(
    "feedback,expect",
    [
        ("make it better", "could not turn this feedback"),
        ("keep UAV9 above 80 m", "no UAV9"),
        ("keep UAV3 above 300 ft", "metres"),
    ],
)
def test_unclear_feedback_asks(scene, kb, feedback, expect):
    rev = run(scene, kb, feedback).revisions[0]
    assert not rev["honoured"] and expect in rev["clarification"]["question"]


def _strict_deadline_verify(text, filename, scene, kb):
    """A checker that knows one real fact: no mission of this zone fits in 5 minutes. It
    reports `invalid` for such deadlines and `unverified` otherwise (never `valid`)."""
    parsed = dsl.parse(text, filename)
    diags = list(parsed.diagnostics)
    m = re.search(r"deadline (\d+) min", text)
    if m and int(m.group(1)) < 5:
        diags.append(Diagnostic("CRF-E203", f"the plan exceeds the deadline of {m.group(1)} min"))
    verdict = "invalid" if any(d.is_error for d in diags) else "unverified"
    return SimpleNamespace(
        verdict=verdict,
        diagnostics=tuple(diags),
        plan=None,
        report=None,
        to_json=lambda: {"verdict": verdict, "diagnostics": [d.to_json() for d in diags]},
    )


def test_feedback_the_verifier_rejects_is_a_conflict(scene, kb):
    pkg = run(scene, kb, "finish within 2 minutes", verify=_strict_deadline_verify)
    rev = pkg.revisions[0]
    assert not rev["honoured"]
    assert "CRF-E203" in rev["conflict"]["message"]
    assert "deadline 60 min" in pkg.program  # the last program that honours everything
    assert any(a.stage == "feedback 1" and a.verdict == "invalid" for a in pkg.attempts)


def _crashing_on_avoid_verify(text, filename, scene, kb):
    """Valid is never claimed here either: `unknown` for programs with an avoid, else the
    strict-deadline checker's verdicts."""
    if "avoid sector" in text:
        raise RuntimeError("verifier bug on keep-outs")
    return _strict_deadline_verify(text, filename, scene, kb)


def test_feedback_whose_program_cannot_be_verified_is_not_honoured(scene, kb):
    pkg = run(scene, kb, "avoid the north-west quadrant", verify=_crashing_on_avoid_verify)
    rev = pkg.revisions[0]
    assert pkg.verdict == "unknown" and "  avoid sector B margin 20 m" in pkg.program.splitlines()
    assert rev["honoured"] is False and rev["verdict"] == "unknown"  # unknown is never honoured
    assert any(a.verdict == "unknown" and a.stage == "feedback 1" for a in pkg.attempts)
