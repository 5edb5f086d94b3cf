"""The intent corpus run through the LLM grounder (LlmGrounder) with recorded answers
(tests/data/intents/llm_replay.jsonl, replayed by ReplayClient behind the factory's
SchemaClient, so the recorded keys include the schema), scored by the same scorer as the
rules-grounder corpus test (tests/support/intent_corpus.py).

No grounding model runs here: the recorded answers are the rules grounder's output for each
intent serialised as the LLM's JSON answer (tests/support/make_grounding_recordings.py), a
stand-in. So this measures the LLM path's parsing, validation, scene checks and
clarification handling, not a model's language understanding. The recording also holds
faulty answers (malformed JSON, a sensor the fleet lacks, an unknown landmark, a missing
field, ...): each must be refused or become a question, never a plan.
"""

from __future__ import annotations

import json

import pytest

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.grounding.intent import Clarification, Intent
from crf_compiler.grounding.llm_grounder import LlmGrounder, intent_from_answer
from crf_compiler.grounding.places import scene_facts
from crf_compiler.grounding.rules import RulesGrounder
from crf_compiler.llm.replay import ReplayClient
from crf_compiler.llm.schema import SchemaClient
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.factory import intent_schema
from tests.support.intent_corpus import CORPUS, ENTRIES, judge, load_corpus_scene, score

REPLAY = CORPUS / "llm_replay.jsonl"
RECORDS = [json.loads(line) for line in REPLAY.read_text(encoding="utf-8").splitlines()]
FAULTY = [r for r in RECORDS if r.get("case")]


@pytest.fixture(scope="module")
def corpus_scene():
    return load_corpus_scene()


def _grounder(kb) -> LlmGrounder:
    return LlmGrounder(SchemaClient(ReplayClient(REPLAY), intent_schema()), kb, name="llm(replay)")


def test_the_recording_says_what_it_is():
    assert "NOT a model's answers" in RECORDS[0]["about"]
    assert len(FAULTY) >= 5


def test_corpus_accuracy_through_the_llm_grounder(corpus_scene, kb, capsys):
    """The whole corpus, strict scorer (a question must carry the corpus's wording), and the
    intents that must give a program. The answer schema has no way to ask, so where the rules
    grounder asks, the stand-in answer leaves the task or place unresolved and the LLM path
    asks its own (often generic) question: counted as a miss by the strict scorer, but it
    must be a question, never a plan."""
    grounder = _grounder(kb)
    results = [(e, *judge(e, corpus_scene, kb, grounder)) for e in ENTRIES]
    with capsys.disabled():
        score(results, "LLM grounder, replayed stand-in answers, strict")
        planned = [r for r in results if "ask" not in r[0]]
        accuracy = score(planned, "LLM grounder, replayed, the intents that must plan")
        asks = [r for r in results if "ask" in r[0]]
        asked = sum(1 for _, verdict, _ in asks if verdict != "guessed")
        print(f"  questions due: {asked}/{len(asks)} asked (no plan)")
    guessed = [e["t"] for e, verdict, _ in results if verdict == "guessed"]
    assert not guessed, f"planned where a question was due: {guessed}"
    assert accuracy >= 0.95
    # every corpus answer was replayed once; left: the header and the faulty answers
    assert grounder.client.inner.remaining() == 1 + len(FAULTY)


@pytest.mark.parametrize("record", FAULTY, ids=[r["case"] for r in FAULTY])
def test_a_faulty_answer_is_refused_or_asked_about(record, corpus_scene, kb):
    utterance = record["request"]["utterance"]
    ctx = ContextPackage(utterance, world_state_from_scene(corpus_scene, kb))
    pkg = plan_mission(ctx, kb, grounder=_grounder(kb), verify=None, use_embeddings=False)
    assert pkg.clarification is not None, f"{record['case']}: planned {pkg.program!r}"
    assert pkg.program in ("", None)


# Bugs the replay run found in the LLM path (crf_compiler/grounding/llm_grounder.py).


def _answer(utterance, scene, kb, **data):
    ctx = ContextPackage(utterance, world_state_from_scene(scene, kb))
    full = {"priority": "normal", "constraints": [], "spatial_context": ""} | data
    return intent_from_answer(full, ctx, scene_facts(ctx.scene, kb), kb)


@pytest.mark.parametrize(
    "utterance",
    [
        "immediately send two drones to the collapsed red-roofed building in area B to check "
        "for life signals, and have another drone provide a high-altitude communication relay",
        "check the water tower, keep UAV3 above 80 m",
        "map the zone, keep a 100 m buffer around the school building",
        "search the zone, keep clearance of 15 m",
        "map the zone, stay out of the wind",
        "search sector B within 30 minutes",
    ],
)
def test_the_intention_xml_s_own_constraint_phrases_are_read_back(utterance, corpus_scene, kb):
    """Found: `2 field UAVs`, `relay at 115 m`, `straight to the target, no mapping first`,
    `altitude UAV3 >= 80 m`, `clearance >= 15 m` were refused ("I did not understand the
    condition"), and `avoid object "school building, blue roof" margin 100 m` lost its margin
    (the label's comma split the clause), `avoid wind_zones margin 20 m` was asked about."""
    ctx = ContextPackage(utterance, world_state_from_scene(corpus_scene, kb))
    want = RulesGrounder(kb).ground(ctx)
    assert isinstance(want, Intent)
    got = _answer(
        utterance,
        corpus_scene,
        kb,
        task_type=want.task_type,
        target=want.target.region,
        constraints=[c.describe() for c in want.constraints],
    )
    assert isinstance(got, Intent), got
    key = lambda c: (c.kind, c.value, c.uav, c.op, c.amount, c.applies_to)  # noqa: E731
    assert sorted(map(key, got.constraints)) == sorted(map(key, want.constraints))


def test_a_team_larger_than_the_fleet_is_asked_about(corpus_scene, kb):
    """Found: the LLM path took any `N field UAVs` without the fleet check the rules make."""
    got = _answer(
        "three drones searching sector A",
        corpus_scene,
        kb,
        task_type="search",
        target="sector A",
        constraints=["3 field UAVs"],
    )
    assert isinstance(got, Clarification) and "the fleet has 2 field UAVs" in got.question


def test_a_landmark_said_with_the_wrong_sector_is_asked_about(corpus_scene, kb):
    """Found: the model's object target was taken although the operator put it in another
    sector (`the red-roofed building in area D`); the rules ask, and so does the LLM path."""
    got = _answer(
        "inspect the collapsed red-roofed building in area D",
        corpus_scene,
        kb,
        task_type="inspect",
        target='object "collapsed building, red roof"',
    )
    assert isinstance(got, Clarification) and "not in sector D" in got.question
