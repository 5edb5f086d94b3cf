"""The hf client on a tiny random GPT-2 built here: constrained generations all parse."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")
pytest.importorskip("llguidance")

import dsl  # noqa: E402
from crf_compiler.llm import LlmConfigError, generation_grammar, make_request  # noqa: E402
from crf_compiler.llm.hf_client import HfClient  # noqa: E402
from tests.support.llm_tiny_model import build_tiny_model  # noqa: E402


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    return HfClient(build_tiny_model(tmp_path_factory.mktemp("tiny")), threads=1)


def test_twenty_constrained_generations_all_parse(client):
    failures = []
    for seed in range(20):
        req = make_request(
            [("user", "Write the mission.")],
            grammar=generation_grammar(),
            max_tokens=1500,
            temperature=1.0,
            seed=seed,
        )
        reply = client.complete(req)
        assert reply.constrained and reply.usage.completion_tokens > 0
        result = dsl.parse(reply.text, f"gen{seed}.crf")
        if result.program is None or any(d.is_error for d in result.diagnostics):
            failures.append((seed, reply.finish_reason, result.diagnostics[:1]))
    assert not failures


def test_seeded_sampling_is_deterministic(client):
    req = make_request(
        [("user", "x")], grammar=generation_grammar(), max_tokens=300, temperature=1.0, seed=7
    )
    assert client.complete(req).text == client.complete(req).text


def test_unconstrained_generation_reports_tokens(client):
    reply = client.complete(make_request([("user", "x")], max_tokens=5))
    assert not reply.constrained and reply.usage.completion_tokens <= 5
    assert reply.usage.prompt_tokens > 0 and reply.latency_s >= 0


def test_missing_model_directory_is_a_config_error(tmp_path):
    with pytest.raises(LlmConfigError, match="no config.json"):
        HfClient(tmp_path)


def test_json_schema_constrains_the_grounding_answer(client):
    import json

    from crf_compiler.planning.factory import intent_schema

    schema = intent_schema()
    req = make_request(
        [("user", "Ground it.")], json_schema=schema, max_tokens=400, temperature=1.0, seed=3
    )
    reply = client.complete(req)
    assert reply.constrained
    if reply.finish_reason == "stop":  # a random model may run out of tokens mid-string
        data = json.loads(reply.text)
        assert set(data) == set(schema["required"])
        assert data["task_type"] in schema["properties"]["task_type"]["enum"]
