"""The LLM planner and grounder with the real OpenAI client against a scripted loopback server,
through the real pipeline, scene (generate_scene(7)) and verifier."""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli as crf_main
from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.grounding.intent import Clarification, Intent
from crf_compiler.grounding.llm_grounder import LlmGrounder
from crf_compiler.grounding.rules import RulesGrounder
from crf_compiler.llm import generation_grammar
from crf_compiler.llm.openai_client import OpenAIClient
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.backend import Grounder, PlannerBackend
from crf_compiler.planning.llm_backend import (
    DOES_NOT_PARSE,
    DOES_NOT_VERIFY,
    NO_PROGRAM,
    LlmPlanner,
    attempt_failure,
)
from knowledge_base.generator import generate_scene
from knowledge_base.scene import scene_to_json

FIXED = """mission "map-sector-b"

fleet {
  UAV1 as inspector
  UAV3 as relay
}

constraints {
  link UAV1 -- UAV3 <= 400 m
  link UAV3 -- base <= 1000 m
  clearance >= 10 m
  avoid wind_zones margin 20 m
  cover sector B with scene >= 95%
  deadline 60 min
}

task mapping by UAV1 {
  takeoff 100 m
  scan sector B with scene pattern lawnmower altitude 100 m
  return
}

task relaying by UAV3 {
  takeoff 110 m
  relay UAV1 altitude 110 m
  return
}
"""
# The relay hovers at the base instead of following UAV1: the verifier finds the link broken.
BROKEN = FIXED.replace(
    "  relay UAV1 altitude 110 m\n", "  station (0, 0) altitude 110 m until mapping.done\n"
)
GROUND_OK = json.dumps(
    {
        "task_type": "map",
        "target": "sector B",
        "priority": "normal",
        "constraints": [],
        "spatial_context": "the north-west sector",
    }
)
REASONING = {
    "analyze": ["Map sector B with the inspector; the relay keeps it linked."],
    "tactics": ["wide-area-lawnmower-mapping: lawnmower at 100 m; moving-relay at 110 m"],
    "decompose": ["mapping by UAV1: scan sector B\nrelaying by UAV3: follow UAV1"],
    "sequence": ["mapping and relaying start together; both return"],
}
MARKERS = (
    ("ground", "Turn the operator's request"),
    ("analyze", "Step 1 of 5"),
    ("tactics", "Step 2 of 5"),
    ("decompose", "Step 3 of 5"),
    ("sequence", "Step 4 of 5"),
    ("generate", "Step 5 of 5"),
    ("repair", "The verifier rejected"),
)


def stage_of(body: dict) -> str:
    text = body["messages"][-1]["content"]
    return next((stage for stage, marker in MARKERS if text.startswith(marker)), "unknown")


class Script:
    """Scripted answers per stage, in order; the last answer of a stage repeats."""

    def __init__(self, **answers: list[str]) -> None:
        self.answers = {k: list(v) for k, v in answers.items()}
        self.requests: list[tuple[str, dict]] = []
        self.lock = threading.Lock()

    def answer(self, body: dict) -> dict:
        stage = stage_of(body)
        with self.lock:
            self.requests.append((stage, body))
            queue = self.answers.get(stage) or ["(no scripted answer for this stage)"]
            text = queue.pop(0) if len(queue) > 1 else queue[0]
        prompt_chars = sum(len(m["content"]) for m in body["messages"])
        return {
            "id": "x",
            "model": "scripted-7b",
            "choices": [
                {
                    "index": 0,
                    "message": {"role": "assistant", "content": text},
                    "finish_reason": "stop",
                }
            ],
            "usage": {"prompt_tokens": prompt_chars // 4, "completion_tokens": len(text) // 4 + 1},
        }

    def bodies(self, stage: str) -> list[dict]:
        return [b for s, b in self.requests if s == stage]

    def stages(self) -> list[str]:
        return [s for s, _ in self.requests]


@pytest.fixture
def server():
    holder: dict[str, Script] = {}

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:
            pass

        def do_POST(self) -> None:
            body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
            payload = json.dumps(holder["script"].answer(body)).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=httpd.serve_forever, args=(0.05,), daemon=True)
    thread.start()

    def use(script: Script) -> str:
        holder["script"] = script
        return f"http://127.0.0.1:{httpd.server_address[1]}/v1"

    yield use
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(scope="module")
def scene():
    return generate_scene(7)


def context(text, scene, kb):
    return ContextPackage(text, world_state_from_scene(scene, kb))


def client(url, mode="vllm"):
    return OpenAIClient(url, "scripted-7b", grammar_mode=mode, max_retries=0)


def test_planner_and_grounder_meet_the_protocols(kb):
    c = OpenAIClient("http://127.0.0.1:9/v1", "m")
    assert isinstance(LlmPlanner(c, kb), PlannerBackend)
    assert isinstance(LlmGrounder(c, kb), Grounder)


def test_broken_program_is_repaired_through_the_pipeline(server, scene, kb):
    script = Script(ground=[GROUND_OK], generate=[BROKEN], repair=[FIXED], **REASONING)
    c = client(server(script))
    pkg = plan_mission(
        context("Map sector B.", scene, kb),
        kb,
        backend=LlmPlanner(c, kb, name="openai"),
        grounder=LlmGrounder(c, kb),
        use_embeddings=False,
    )
    assert script.stages() == [
        "ground",
        "analyze",
        "tactics",
        "decompose",
        "sequence",
        "generate",
        "repair",
    ]
    assert pkg.status == "ok" and pkg.verdict == "valid"
    assert pkg.program == FIXED and pkg.intent.target.region == "sector B"
    first, second = pkg.attempts
    assert first.verdict == "invalid" and attempt_failure(first) == DOES_NOT_VERIFY
    assert {d["code"] for d in first.diagnostics} == {"CRF-E401"}
    assert first.program_text == BROKEN and second.program_text == FIXED
    assert second.fed_back and second.fed_back[0]["code"] == "CRF-E401"
    assert attempt_failure(second) is None
    # the repair prompt carries the broken program and its concise diagnostics
    repair_prompt = script.bodies("repair")[0]["messages"][-1]["content"]
    assert BROKEN.strip() in repair_prompt and "CRF-E401 line" in repair_prompt
    # each stage's reply is a reasoning step
    assert pkg.reasoning["analyze"] == REASONING["analyze"][0]
    assert pkg.reasoning["retrieve"] == REASONING["tactics"][0]
    assert pkg.reasoning["assign"].startswith("mapping by UAV1")
    assert "repair" in pkg.reasoning
    # tokens and latency per stage
    stages = pkg.usage["stages"]
    assert [s["stage"] for s in stages] == [
        "analyze",
        "tactics",
        "decompose",
        "sequence",
        "generate",
        "repair",
    ]
    assert all(s["prompt_tokens"] > 0 and s["latency_s"] >= 0 for s in stages)
    assert stages[-1]["answering"] == DOES_NOT_VERIFY and stages[-1]["outcome"] == "program"
    assert pkg.usage["tokens"] == sum(s["prompt_tokens"] + s["completion_tokens"] for s in stages)
    assert pkg.usage["model"] == "scripted-7b" and pkg.backend == "openai"


def test_prompts_carry_the_knowledge_and_program_requests_the_grammar(server, scene, kb):
    script = Script(generate=[FIXED], **REASONING)
    c = client(server(script))
    pkg = plan_mission(
        context("Map sector B.", scene, kb),
        kb,
        backend=LlmPlanner(c, kb),
        grounder=RulesGrounder(kb),
        use_embeddings=False,
    )
    assert pkg.status == "ok"
    grammar = generation_grammar().gbnf  # vLLM takes the EBNF form (see test_xgrammar)
    for stage in ("analyze", "tactics", "decompose", "sequence"):
        (body,) = script.bodies(stage)
        assert "structured_outputs" not in body
    (gen,) = script.bodies("generate")
    assert gen["structured_outputs"] == {"grammar": grammar}
    assert pkg.usage["stages"][-1]["constrained"] is True
    tactics_prompt = script.bodies("tactics")[0]["messages"][-1]["content"]
    assert any(f"tactic {t.name} " in tactics_prompt for t in kb.tactics)
    assert REASONING["analyze"][0] in tactics_prompt  # the analysis flows into the next stage
    exemplar = next(e for e in kb.exemplars if e.id == pkg.exemplar["id"])
    assert exemplar.program.strip().splitlines()[0] in gen["messages"][-1]["content"]


def test_grammar_mode_none_sends_no_grammar(server, scene, kb):
    script = Script(generate=[FIXED], **REASONING)
    c = client(server(script), mode="none")
    plan_mission(
        context("Map sector B.", scene, kb),
        kb,
        backend=LlmPlanner(c, kb),
        grounder=RulesGrounder(kb),
        use_embeddings=False,
    )
    assert all("structured_outputs" not in b and "grammar" not in b for _, b in script.requests)


def test_no_kb_is_one_generate_prompt_without_exemplar_or_tactics(server, scene, kb):
    script = Script(generate=[FIXED])
    c = client(server(script))
    pkg = plan_mission(
        context("Map sector B.", scene, kb),
        kb,
        backend=LlmPlanner(c, kb, use_kb=False),
        grounder=RulesGrounder(kb),
        use_embeddings=False,
    )
    assert script.stages() == ["generate"] and pkg.status == "ok"
    assert pkg.reasoning == {} and pkg.usage["use_kb"] is False
    sent = "\n".join(m["content"] for m in script.bodies("generate")[0]["messages"])
    for t in kb.tactics:
        assert t.name not in sent and t.template.strip().splitlines()[0] not in sent
    for e in kb.exemplars:
        assert e.program.strip().splitlines()[0] not in sent and e.intent not in sent
    for r in kb.rules:
        assert r.text not in sent
    assert "sector B" in sent and "structured_outputs" in script.bodies("generate")[0]


def test_garbage_answers_are_typed_no_program_and_bounded(server, scene, kb):
    script = Script(
        generate=["I am sorry, I cannot plan missions."],
        repair=["Sure! The UAVs should fly around the zone.", ""],
        **REASONING,
    )
    c = client(server(script))
    pkg = plan_mission(
        context("Map sector B.", scene, kb),
        kb,
        backend=LlmPlanner(c, kb),
        grounder=RulesGrounder(kb),
        max_rounds=2,
        use_embeddings=False,
    )
    assert pkg.status == "invalid" and pkg.program == ""
    assert len(pkg.attempts) == 3
    assert all(attempt_failure(a) == NO_PROGRAM for a in pkg.attempts)
    assert "no program found" in pkg.attempts[0].error
    assert "empty" in pkg.attempts[2].error
    first_repair = script.bodies("repair")[0]["messages"][-1]["content"]
    assert "I am sorry" in first_repair and 'mission "NAME"' in first_repair
    assert [s.get("outcome") for s in pkg.usage["stages"][-3:]] == [NO_PROGRAM] * 3


def test_an_answer_that_does_not_parse_is_typed_and_repaired(server, scene, kb):
    prose = "Here is the plan:\n```crf\n" + FIXED.replace("takeoff 100 m", "takeoff 100") + "```\n"
    script = Script(generate=[prose], repair=["```\n" + FIXED + "```"], **REASONING)
    c = client(server(script))
    pkg = plan_mission(
        context("Map sector B.", scene, kb),
        kb,
        backend=LlmPlanner(c, kb),
        grounder=RulesGrounder(kb),
        use_embeddings=False,
    )
    first, second = pkg.attempts
    assert attempt_failure(first) == DOES_NOT_PARSE
    assert first.program_text.startswith('mission "map-sector-b"')  # the fence and prose cut off
    assert pkg.usage["stages"][4]["outcome"] == DOES_NOT_PARSE
    assert pkg.usage["stages"][5]["answering"] == DOES_NOT_PARSE
    assert second.program_text == FIXED and pkg.status == "ok"


@pytest.mark.parametrize(
    "answer, expect",
    [
        ("I think they want a map.", "no JSON object"),
        ('{"task_type": "map", "target": ', "malformed"),
        ('{"task_type": "dance", "target": "zone"}', "task_type"),
        ('{"task_type": "map", "target": "zone", "priority": "extreme"}', "priority"),
        ('{"task_type": "map", "target": "zone", "constraints": "avoid B"}', "constraints"),
        ('{"task_type": "inspect", "target": "object \\"red barn\\""}', "blue radio mast"),
        ('{"task_type": "map", "target": "sector Q"}', "sector A"),
        ('{"task_type": "map", "target": "somewhere nice"}', "Which place"),
        ('{"task_type": "map", "target": "zone", "constraints": ["be quick-ish"]}', "be quick"),
    ],
)
def test_bad_grounding_answers_become_questions(server, scene, kb, answer, expect):
    script = Script(ground=[answer])
    c = client(server(script))
    result = LlmGrounder(c, kb).ground(context("Map it all.", scene, kb))
    assert isinstance(result, Clarification)
    assert expect in result.question


def test_grounding_answer_becomes_a_validated_intent(server, scene, kb):
    answer = (
        "Here you go:\n```json\n"
        + json.dumps(
            {
                "task_type": "inspect",
                "target": 'object "Blue radio mast"',
                "priority": "high",
                "constraints": ["use_thermal_imaging", "avoid sector A"],
                "spatial_context": "around the mast",
            }
        )
        + "\n```"
    )
    script = Script(ground=[answer])
    grounder = LlmGrounder(client(server(script)), kb)
    intent = grounder.ground(context("Inspect the radio mast urgently.", scene, kb))
    assert isinstance(intent, Intent)
    assert intent.target.object_id == "obstacle-4" and intent.target.label == "blue radio mast"
    assert intent.priority == "high" and intent.has("use_thermal_imaging")
    assert [c.value for c in intent.of_kind("avoid")] == ["sector A"]
    assert intent.spatial_context.region == 'object "blue radio mast"'
    assert grounder.last_usage["prompt_tokens"] > 0
    prompt = script.bodies("ground")[0]["messages"][-1]["content"]
    assert "blue radio mast" in prompt and '"map_and_search"' in prompt


def cli(args):
    return CliRunner().invoke(crf_main, args, catch_exceptions=False)


def test_cli_record_then_replay_gives_the_same_package(server, scene, kb, tmp_path):
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(scene_to_json(scene), encoding="utf-8")
    script = Script(ground=[GROUND_OK], generate=[BROKEN], repair=[FIXED], **REASONING)
    url = server(script)
    rec = tmp_path / "run.jsonl"
    common = ["plan", "Map sector B.", "--scene", str(scene_file), "--backend", "openai"]
    first = cli(
        common
        + ["--out", str(tmp_path / "a"), "--base-url", url, "--model", "scripted-7b"]
        + ["--grammar-mode", "vllm", "--record", str(rec)]
    )
    assert first.exit_code == 0, first.output
    assert len(rec.read_text().splitlines()) == 7
    asked = len(script.requests)
    second = cli(common + ["--out", str(tmp_path / "b"), "--replay", str(rec)])
    assert second.exit_code == 0, second.output
    assert len(script.requests) == asked  # the replay never reached the server
    a = json.loads((tmp_path / "a" / "package.json").read_text())
    b = json.loads((tmp_path / "b" / "package.json").read_text())
    assert a == b
    assert a["grounder"] == "llm(openai)" and a["usage"]["ground"]["model"] == "scripted-7b"
    assert len(a["attempts"]) == 2 and a["attempts"][0]["verdict"] == "invalid"
    assert (tmp_path / "b" / "mission.crf").read_text() == FIXED


def test_cli_replay_that_diverges_is_a_usage_error(server, scene, tmp_path):
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(scene_to_json(scene), encoding="utf-8")
    rec = tmp_path / "empty.jsonl"
    rec.write_text("")
    args = ["plan", "Map sector B.", "--scene", str(scene_file), "--out", str(tmp_path / "o")]
    result = cli(args + ["--backend", "openai", "--replay", str(rec)])
    assert result.exit_code == 2 and "no recorded exchange" in result.output


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--no-kb"], "--no-kb needs an LLM backend"),
        (["--backend", "openai", "--model", "m"], "needs --base-url"),
        (["--backend", "openai", "--base-url", "http://127.0.0.1:9"], "needs --model"),
        (["--backend", "hf", "--model", "/nonexistent"], "no config.json"),
        (["--backend", "openai", "--replay", "/nonexistent.jsonl"], "does not exist"),
        (["--backend", "hf", "--replay", "x", "--record", "y"], "not both"),
    ],
)
def test_cli_backend_options_are_checked(scene, tmp_path, extra, message):
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(scene_to_json(scene), encoding="utf-8")
    args = ["plan", "Map sector B.", "--scene", str(scene_file), "--out", str(tmp_path / "o")]
    result = cli(args + extra)
    assert result.exit_code == 2 and message in result.output


def test_cli_audio_is_transcribed_shown_and_grounded(server, scene, tmp_path):
    import shutil
    import subprocess

    pytest.importorskip("faster_whisper", reason="the voice extra is not installed")
    if shutil.which("espeak-ng") is None:
        pytest.skip("espeak-ng is missing")
    wav = tmp_path / "command.wav"
    subprocess.run(["espeak-ng", "-s", "120", "-w", str(wav), "Map sector B."], check=True)
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(scene_to_json(scene), encoding="utf-8")
    script = Script(ground=[GROUND_OK], generate=[FIXED], **REASONING)
    url = server(script)
    result = cli(
        ["plan", "--audio", str(wav), "--scene", str(scene_file), "--out", str(tmp_path / "o")]
        + ["--backend", "openai", "--base-url", url, "--model", "scripted-7b"]
    )
    assert result.exit_code == 0, result.output
    pkg = json.loads((tmp_path / "o" / "package.json").read_text())
    heard = pkg["context"]["audio"]["transcript"]
    assert heard and heard == pkg["context"]["latest_utterance"]
    assert f"heard: {heard}" in result.output
    assert "sector" in heard.lower()
    ground_prompt = script.bodies("ground")[0]["messages"][-1]["content"]
    assert f"Operator said: {heard}" in ground_prompt
