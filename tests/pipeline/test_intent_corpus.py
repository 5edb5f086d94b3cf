"""The intent corpus (tests/data/intents/): every intent grounded by the rules grounder and
planned by the tactics planner, its program checked for the properties the words ask for, or
the one question it must raise. Prints the accuracy; >= 95 %, and no guess where a question
was due."""

from __future__ import annotations

import pytest

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from tests.support.intent_corpus import ENTRIES, judge, load_corpus_scene, score


@pytest.fixture(scope="module")
def corpus_scene():
    return load_corpus_scene()


def test_the_corpus_is_large_enough():
    assert len(ENTRIES) >= 100


def test_corpus_accuracy(corpus_scene, kb, capsys):
    results = [(e, *judge(e, corpus_scene, kb)) for e in ENTRIES]
    with capsys.disabled():
        accuracy = score(results, "rules grounder")
    guessed = [e["t"] for e, verdict, _ in results if verdict == "guessed"]
    assert not guessed, f"planned where a question was due: {guessed}"
    assert accuracy >= 0.95


def test_a_wind_alert_feedback_still_avoids_the_quadrant(corpus_scene, kb):
    ctx = ContextPackage(
        "map the zone, then search it for survivors with thermal",
        world_state_from_scene(corpus_scene, kb),
    )
    pkg = plan_mission(
        ctx,
        kb,
        verify=None,
        use_embeddings=False,
        feedback=("avoid the north-east quadrant, a wind alert just came in",),
    )
    assert [c.value for c in pkg.intent.of_kind("avoid")] == ["sector A"]
    assert "avoid sector A" in pkg.program
