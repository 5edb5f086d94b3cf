"""The lowering's relay track at finer knots: when no track is found at the default 5 s knots and
no position proof says none exists, a follower at FINE_KNOT_S is tried (a track may change its
velocity by the flyability bound at every knot, so finer knots turn sharper). A proof from
positions alone is final."""

from __future__ import annotations

from pathlib import Path

import pytest

from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from verifier import verify
from verifier.lowering import flight
from verifier.relay.request import FINE_KNOT_S
from verifier.relay.synthesis import RelayResult

ROOT = Path(__file__).resolve().parents[2]
UNIFIED = (ROOT / "examples" / "unified-sar.crf").read_text()
SEED16 = ROOT / "tests" / "data" / "relay" / "avoid-northwest-whole-zone-seed16.crf"


def _spy(monkeypatch, first: RelayResult | None):
    """Every synthesis request the lowering makes; the 5 s ones answered `first` (None: real)."""
    real, asked = flight.synthesise_track, []

    def fake(req):
        asked.append(req)
        if first is not None and req.knot_period_s != FINE_KNOT_S:
            return first
        return real(req)

    monkeypatch.setattr(flight, "synthesise_track", fake)
    return asked


def test_a_track_not_found_at_5_s_knots_is_followed_at_finer_knots(monkeypatch):
    asked = _spy(monkeypatch, RelayResult(None, "unknown", None, "z3: canceled"))
    res = verify(UNIFIED, "unified-sar.crf", generate_scene(7), load_kb())
    assert res.verdict == "valid", [d.message for d in res.diagnostics]
    assert [(r.knot_period_s, r.method) for r in asked] == [(5.0, "auto"), (FINE_KNOT_S, "follow")]


def test_a_proof_from_positions_is_final(monkeypatch):
    proof = RelayResult(None, "infeasible", (100.0, 120.0), "no relay position at 110 m keeps "
                        "every link from t=100 to 120 s", stats={"proof": "positions"})  # fmt: skip
    asked = _spy(monkeypatch, proof)
    res = verify(UNIFIED, "unified-sar.crf", generate_scene(7), load_kb())
    assert res.verdict == "invalid"
    assert [d.code for d in res.diagnostics if d.severity == "error"] == ["CRF-E402"]
    assert len(asked) == 1


def test_when_the_finer_follower_fails_too_the_first_answer_is_reported(monkeypatch):
    asked = []

    def both_fail(req):
        asked.append(req)
        why = "z3: canceled" if req.method == "auto" else "no follower track verified"
        return RelayResult(None, "unknown", None, why)

    monkeypatch.setattr(flight, "synthesise_track", both_fail)
    res = verify(UNIFIED, "unified-sar.crf", generate_scene(7), load_kb())
    assert res.verdict == "unknown"
    assert len(asked) == 2
    u901 = [d for d in res.diagnostics if d.code == "CRF-U901"]
    assert len(u901) == 1 and u901[0].message.endswith("z3: canceled")


@pytest.mark.slow
def test_avoid_northwest_whole_zone_seed_16_verifies():
    """The mapper flies home round the avoided quarter's arc; at 5 s knots the relay's follower
    cut into the sector's margin and z3 ran out of resources (CRF-U901): the form was lost."""
    res = verify(SEED16.read_text(), SEED16.name, generate_scene(16), load_kb())
    assert res.verdict == "valid", [d.message for d in res.diagnostics]


def test_the_avoid_northwest_example_verifies_on_scene_19():
    """Its relay track at 5 s knots ran out of z3's resources (CRF-U901); at 2.5 s knots the
    follower serves."""
    text = (ROOT / "examples" / "avoid-northwest.crf").read_text()
    res = verify(text, "avoid-northwest.crf", generate_scene(19), load_kb())
    assert res.verdict == "valid", [d.message for d in res.diagnostics]
    assert "at 110 m, smallest link slack" in " ".join(res.plan.notes)
