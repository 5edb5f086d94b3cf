"""Issue 14: the seven soundness cases, each with its exact codes and counterexample, and every
valid plan compiled here re-checked by the independent referee (tests/verifier/referee.py)."""

from __future__ import annotations

import numpy as np
import pytest

from knowledge_base.generator import generate_scene
from runtime.metrics import objectives
from tests.support.paths import EXAMPLES
from tests.verifier.referee import referee
from verifier import verify
from verifier.checks.run import check
from verifier.lowering import flight
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.relay.synthesis import RelayResult
from verifier.resolution.rules import Rules


def _with(text: str, *lines: str) -> str:
    """The program with `lines` added at the end of its constraints block."""
    head, sep, tail = text.partition("\n}\n\ntask")
    return head + "".join(f"\n  {line}" for line in lines) + sep + tail


def _line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def _verify(text: str, seed: int, kb):
    scene = generate_scene(seed)
    v = verify(text, "m.crf", scene, kb)
    if v.verdict == "valid":
        assert referee(v.program, v.plan, scene, kb) == []
    return v


def _errors(v) -> list:
    return [d for d in v.diagnostics if d.is_error or d.code == "CRF-U901"]


BUILDING = (EXAMPLES / "building-inspection.crf").read_text()


def test_case1_later_looser_separation_does_not_replace_the_stricter(kb):
    text = _with(BUILDING, "separation >= 25 m", "separation >= 5 m")
    v = _verify(text, 0, kb)
    alone = _verify(_with(BUILDING, "separation >= 25 m"), 0, kb)
    assert v.verdict == alone.verdict == "invalid"
    assert v.rules.separation_m == 25.0
    strict, loose = _line_of(text, ">= 25 m"), _line_of(text, ">= 5 m")
    warn = [d for d in v.diagnostics if d.code == "CRF-W603"]
    assert [d.span.line for d in warn] == [loose]
    assert warn[0].related[0].span.line == strict
    e302 = [d for d in v.diagnostics if d.code == "CRF-E302"]
    assert e302 and all(d.span.line == strict for d in e302)
    assert e302[0].counterexample.limit == 31.0  # 25 m with the 6 m tracking margin
    assert e302[0].counterexample.value < 31.0
    # the stricter duplicate changes the verdict exactly as the stricter rule alone
    assert [(d.code, d.message) for d in _errors(v)] == [
        (d.code, d.message) for d in _errors(alone)
    ]


def test_case2_later_looser_link_does_not_replace_the_stricter(kb):
    text = _with(BUILDING, "link UAV1 -- UAV3 <= 100 m", "link UAV1 -- UAV3 <= 390 m")
    v = _verify(text, 0, kb)
    assert v.verdict != "valid"
    link = [r for r in v.rules.links if (r.a, r.b) == ("UAV1", "UAV3")]
    assert [r.max_m for r in link] == [100.0]
    warned = sorted(d.span.line for d in v.diagnostics if d.code == "CRF-W603")
    assert warned == [_line_of(text, "<= 400 m"), _line_of(text, "<= 390 m")]
    # the relay cannot keep 100 m (94 m planned): said once at the relay action, no E401
    relay_line = _line_of(text, "relay UAV1")
    errs = _errors(v)
    assert [d.code for d in errs] == ["CRF-E402"] and errs[0].span.line == relay_line


REVERSED = BUILDING.replace("link UAV1 -- UAV3 <= 400 m", "link UAV3 -- UAV1 <= 400 m").replace(
    "  relay UAV1 altitude 100 m\n", "  station base altitude 100 m\n"
)


def test_case3_reversed_link_keeps_the_knowledge_bases_rule(kb):
    v = _verify(REVERSED, 0, kb)
    assert v.verdict == "invalid"
    pairs = {(r.a, r.b): r for r in v.rules.links}
    assert pairs[("UAV1", "UAV3")].source == "kb" and pairs[("UAV1", "UAV3")].max_m == 400.0
    assert pairs[("UAV3", "UAV1")].source == "program"
    e401 = [d for d in v.diagnostics if d.code == "CRF-E401"]
    assert e401 and all(d.message.startswith("link UAV1 -- UAV3") for d in e401)
    worst = max(e401, key=lambda d: d.counterexample.value)
    assert worst.counterexample.value > 600.0 and worst.counterexample.limit == 394.0
    assert not any(d.code == "CRF-W603" for d in v.diagnostics)  # a different rule, not looser


def _relay_plan(points) -> Plan:
    """A plan of one relay, UAV3, through (t, position, action) points."""
    wps = tuple(Waypoint(t, p, "off", "job", action=a) for t, p, a in points)
    return Plan("m", "s", {"UAV3": UavTrack("UAV3", "relay", wps)}, {}, {})


def test_case4_a_join_velocity_step_is_a_compiler_defect_never_valid():
    # 1.5 m/s climbing into 1.8 m/s level flight: each path within 2 m/s of rest, the join not
    plan = _relay_plan(
        [
            (0.0, (0.0, 0.0, 0.0), "takeoff"),
            (40.0, (0.0, 0.0, 60.0), "takeoff"),
            (41.0, (0.0, 0.0, 61.5), "relay"),
            (51.0, (18.0, 0.0, 61.5), "return"),
            (52.0, (18.0, 0.0, 61.5), "return"),
            (62.0, (0.0, 0.0, 61.5), "land"),
            (63.0, (0.0, 0.0, 61.5), "land"),
            (103.0, (0.0, 0.0, 0.0), "land"),
        ]
    )
    rep = check(plan, Rules(), None, flyable=True)
    u901 = [d for d in rep.diagnostics if d.code == "CRF-U901"]
    assert rep.verdict == "unknown" and len(u901) == 1
    cex = u901[0].counterexample
    assert cex.t_s == 41.0 and cex.value == pytest.approx(np.hypot(1.5, 1.8), abs=1e-6)
    assert cex.limit == 2.0 and "UAV3" in u901[0].message and "t = 41.0 s" in u901[0].message


def test_case4_the_unified_mission_joins_are_flyable_on_scene_11(kb):
    v = _verify((EXAMPLES / "unified-sar.crf").read_text(), 11, kb)
    assert not any(d.code == "CRF-U901" for d in v.diagnostics)
    assert v.verdict == "valid"


def test_case5_ceiling_has_the_tracking_margin(kb):
    plan = _relay_plan(
        [
            (0.0, (0.0, 0.0, 0.0), "takeoff"),
            (60.0, (0.0, 0.0, 118.5), "takeoff"),
            (70.0, (0.0, 0.0, 118.5), "station"),
            (130.0, (0.0, 0.0, 0.0), "land"),
        ]
    )
    rep = check(plan, Rules(ceiling_m=120.0), None, flyable=True)
    e303 = [d for d in rep.diagnostics if d.code == "CRF-E303"]
    assert len(e303) == 1 and e303[0].counterexample.limit == 117.0
    assert e303[0].counterexample.value == 118.5
    # the sector-search example states the relay at the ceiling: it is planned 3 m below
    v = _verify((EXAMPLES / "sector-search.crf").read_text(), 0, kb)
    top = max(w.p[2] for t in v.plan.uavs.values() for w in t.waypoints)
    assert top == 117.0
    assert not any(d.code == "CRF-E303" for d in v.diagnostics)


def test_case6_a_missing_relay_track_is_said_once_at_the_relay_action(kb, monkeypatch):
    text = (EXAMPLES / "avoid-northwest.crf").read_text()
    # scene 19: z3's windows ran out of their resource count until the lowering tried a
    # follower at finer knots (ninth session); every synthesis now answers so, both the
    # default attempt and the finer one
    out_of_resources = RelayResult(None, "unknown", None, "relay synthesis: z3: canceled")
    monkeypatch.setattr(flight, "synthesise_track", lambda req: out_of_resources)
    v = _verify(text, 19, kb)
    errs = _errors(v)
    relay_line = _line_of(text, "relay UAV1")
    assert [d.code for d in errs] == ["CRF-U901"] and errs[0].span.line == relay_line
    assert v.verdict == "unknown"
    assert "relay" in errs[0].message


def test_case7_success_is_judged_on_the_objectives_the_program_states():
    assert objectives(Rules(), {"scene", "infrared"}, 0.95) == []
    assert objectives(None, {"scene"}, 0.95) == []
