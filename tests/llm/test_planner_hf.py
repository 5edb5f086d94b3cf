"""The LLM planner on the hf client with a tiny random GPT-2: constrained, so its program always
parses; random, so it never verifies, and the failure comes back typed."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")
pytest.importorskip("llguidance")

import dsl  # noqa: E402
from crf_compiler.grounding.context import ContextPackage, world_state_from_scene  # noqa: E402
from crf_compiler.grounding.rules import RulesGrounder  # noqa: E402
from crf_compiler.llm.hf_client import HfClient  # noqa: E402
from crf_compiler.pipeline import plan_mission  # noqa: E402
from crf_compiler.planning.llm_backend import DOES_NOT_VERIFY, LlmPlanner, attempt_failure  # noqa: E402
from knowledge_base.generator import generate_scene  # noqa: E402
from knowledge_base.kb import load_kb  # noqa: E402
from tests.support.llm_tiny_model import build_tiny_model  # noqa: E402


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    return HfClient(build_tiny_model(tmp_path_factory.mktemp("tiny")), threads=1)


def test_tiny_model_program_parses_and_fails_verification_typed(client):
    kb, scene = load_kb(), generate_scene(7)
    planner = LlmPlanner(
        client, kb, name="hf", stage_max_tokens=8, program_max_tokens=1500, temperature=1.0, seed=3
    )
    pkg = plan_mission(
        ContextPackage("Map sector B.", world_state_from_scene(scene, kb)),
        kb,
        backend=planner,
        grounder=RulesGrounder(kb),
        max_rounds=1,
        use_embeddings=False,
    )
    assert pkg.status == "invalid" and pkg.attempts
    for attempt in pkg.attempts:
        parsed = dsl.parse(attempt.program_text, "gen.crf")
        assert parsed.program is not None and not any(d.is_error for d in parsed.diagnostics)
        assert attempt.verdict == "invalid" and attempt_failure(attempt) == DOES_NOT_VERIFY
    stages = pkg.usage["stages"]
    assert [s["stage"] for s in stages[:5]] == [
        "analyze",
        "tactics",
        "decompose",
        "sequence",
        "generate",
    ]
    programs = [s for s in stages if s["stage"] in ("generate", "repair")]
    assert all(s["constrained"] and s["outcome"] == "program" for s in programs)
    assert all(s["model"] == client.model_dir.name for s in stages)
    assert pkg.usage["completion_tokens"] == sum(s["completion_tokens"] for s in stages)
    if len(programs) == 2:  # a repair round was asked for the verification failure
        assert programs[1]["answering"] == DOES_NOT_VERIFY
        assert len(pkg.attempts) == 2 or "repeated" in pkg.stopped
