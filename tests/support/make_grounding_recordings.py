"""Write tests/data/intents/llm_replay.jsonl: recorded grounding answers for the intent corpus.

No grounding model runs here, so the answers are a stand-in: for each corpus intent, the
rules grounder's Intent serialised as the LLM's JSON answer (the keys of the ground prompt:
the target in mission language, each constraint as the Intention XML describes it). Where
the rules grounder asks a question instead, the answer is what the schema leaves a model:
its task word (or an empty task_type when none) and the unresolved words as the target.
A handful of realistic faulty answers follow (malformed JSON, a sensor the fleet lacks, an
unknown landmark, a missing field, ...), which the LLM path must refuse or ask about.

The replay therefore measures the LLM path's parsing, validation, scene checks and
clarification handling, not a model's language understanding. The requests are the exact
ones LlmGrounder makes behind the factory's SchemaClient, so the recorded keys match a
replayed run. Rerun after a change to the prompts, the schema, the scene or the corpus:

    .venv/bin/python -m tests.support.make_grounding_recordings
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.grounding.intent import Clarification
from crf_compiler.grounding.llm_grounder import FLAG_CONSTRAINTS, LlmGrounder
from crf_compiler.grounding.rules import RulesGrounder, task_type_of
from crf_compiler.llm.base import LlmReply, LlmRequest, Usage, canonical_json
from crf_compiler.llm.replay import RECORD_FORMAT, RecordingClient
from crf_compiler.llm.schema import SchemaClient
from crf_compiler.planning.factory import intent_schema
from knowledge_base.scene_io import scene_from_dict
from tests.support.paths import DATA

CORPUS = DATA / "intents"
OUT = CORPUS / "llm_replay.jsonl"
MODEL = "stand-in:rules-grounder-as-json"
HEADER = (
    "Recorded grounding answers for tests/data/intents/corpus.yaml. NOT a model's answers: "
    "each is the rules grounder's Intent for that intent serialised as the LLM's JSON answer "
    "(a stand-in; where the rules grounder asks, the unresolved words as the target), plus "
    "faulty answers marked by 'case'. Measures the LLM path's parsing, "
    "validation, scene checks and clarification handling, not language understanding. "
    "Written by tests/support/make_grounding_recordings.py."
)

# (case, utterance, the faulty answer); each must be refused or become a question.
FAULTY = (
    ("malformed_json", "search sector C for survivors", '{"task_type": "search", "target": "sec'),
    ("prose_no_json", "map sector B", "Sure! I will send UAV1 to map sector B."),
    (
        "wrong_sensor",
        "search sector D for survivors with thermal",
        '{"task_type": "search", "target": "sector D", "priority": "normal", '
        '"constraints": ["use_lidar_scanner"], "spatial_context": "sector D"}',
    ),
    (
        "unknown_landmark",
        "inspect the fire station",
        '{"task_type": "inspect", "target": "object \\"fire station\\"", "priority": "normal", '
        '"constraints": [], "spatial_context": "the fire station"}',
    ),
    (
        "missing_field",
        "map the zone",
        '{"target": "zone", "priority": "normal", "constraints": [], "spatial_context": "zone"}',
    ),
    (
        "unknown_task",
        "rescue the people at the hospital",
        '{"task_type": "rescue", "target": "object \\"hospital\\"", "priority": "high", '
        '"constraints": [], "spatial_context": "hospital"}',
    ),
    (
        "unknown_sector",
        "search sector Q",
        '{"task_type": "search", "target": "sector Q", "priority": "normal", '
        '"constraints": [], "spatial_context": "sector Q"}',
    ),
    (
        "keep_out_unknown_landmark",
        "map the zone, stay away from the fire station",
        '{"task_type": "map", "target": "zone", "priority": "normal", '
        '"constraints": ["avoid object \\"fire station\\" margin 50 m"], "spatial_context": "zone"}',
    ),
    (
        "too_many_drones",
        "search the zone with five drones",
        '{"task_type": "search", "target": "zone", "priority": "normal", '
        '"constraints": ["5 field UAVs", "use_thermal_imaging"], "spatial_context": "zone"}',
    ),
)


def answer_for(grounded) -> dict:
    """The stand-in JSON answer for the rules grounder's result (an Intent or a question)."""
    if isinstance(grounded, Clarification):
        return {
            "task_type": task_type_of(grounded.reference) or "",
            "target": grounded.reference,
            "priority": "normal",
            "constraints": [],
            "spatial_context": "",
        }
    return {
        "task_type": grounded.task_type,
        "target": grounded.target.region,
        "priority": grounded.priority,
        "constraints": [
            c.kind if c.kind in FLAG_CONSTRAINTS else c.describe() for c in grounded.constraints
        ],
        "spatial_context": grounded.spatial_context.description,
    }


class _Scripted:
    """The 'model': answers the next request with the text it was given."""

    name = "stand-in"

    def __init__(self) -> None:
        self.text = ""

    def complete(self, request: LlmRequest) -> LlmReply:
        return LlmReply(self.text, MODEL, Usage(None, None), 0.0, "stop")


def main(out: Path = OUT) -> int:
    from knowledge_base.kb import load_kb

    kb = load_kb()
    scene = scene_from_dict(json.loads((CORPUS / "scene.json").read_text(encoding="utf-8")))
    entries = yaml.safe_load((CORPUS / "corpus.yaml").read_text(encoding="utf-8"))
    header = {
        "format": RECORD_FORMAT,
        "key": "about",
        "about": HEADER,
        "request": None,
        "reply": LlmReply(HEADER, MODEL).to_json(),
    }
    out.write_text(canonical_json(header) + "\n", encoding="utf-8")
    rules = RulesGrounder(kb)
    scripted = _Scripted()
    recorder = RecordingClient(scripted, out)
    grounder = LlmGrounder(SchemaClient(recorder, intent_schema()), kb, name="llm(replay)")
    cases = [(None, e["t"], None) for e in entries] + list(FAULTY)
    for case, utterance, faulty in cases:
        ctx = ContextPackage(utterance, world_state_from_scene(scene, kb))
        scripted.text = faulty if faulty is not None else json.dumps(answer_for(rules.ground(ctx)))
        before = out.read_text(encoding="utf-8").count("\n")
        grounder.ground(ctx)
        if out.read_text(encoding="utf-8").count("\n") == before + 1:  # the model was asked
            _abridge_last(out, utterance, case)
    print(f"wrote {out} ({len(cases)} intents, {len(FAULTY)} faulty answers)")
    return 0


def _abridge_last(path: Path, utterance: str, case: str | None) -> None:
    """The request of the last record cut to its utterance (the key still hashes the full
    request: prompt, world state, schema), plus the faulty case's name."""
    lines = path.read_text(encoding="utf-8").splitlines()
    record = json.loads(lines[-1])
    record["request"] = {"utterance": utterance, "abridged": True}
    if case is not None:
        record["case"] = case
    lines[-1] = canonical_json(record)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    raise SystemExit(main())
