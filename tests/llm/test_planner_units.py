"""Extracting programs from LLM answers, typing failures, and building backends from options."""

from __future__ import annotations

import pytest

from crf_compiler.grounding.llm_grounder import LlmGrounder
from crf_compiler.grounding.rules import RulesGrounder
from crf_compiler.llm.replay import RecordingClient, ReplayClient
from crf_compiler.planning.factory import BackendError, BackendOptions, build_backend, check_options
from crf_compiler.planning.llm_backend import (
    DOES_NOT_PARSE,
    DOES_NOT_VERIFY,
    NO_PROGRAM,
    LlmPlanner,
    NoProgramFound,
    attempt_failure,
    extract_program,
    failure_kind,
)
from crf_compiler.planning.tactics import TacticsPlanner

PROGRAM = 'mission "m"\n\nfleet {\n  UAV1 as inspector\n}\n'


@pytest.mark.parametrize(
    "answer",
    [
        PROGRAM,
        "Here it is:\n```crf\n" + PROGRAM + "```\nGood luck!",
        "```\nnot this one\n```\n```\n" + PROGRAM + "```",
        "Sure.\n\n" + PROGRAM,
        "```crf\n" + PROGRAM,  # an unclosed fence (cut at the token limit)
        PROGRAM.replace("\n", "   \n") + "\n\n\n",
    ],
)
def test_the_program_is_cut_out_of_the_answer(answer):
    assert extract_program(answer) == PROGRAM


@pytest.mark.parametrize("answer", ["", "   \n", "I cannot do that.", "```python\nprint(1)\n```"])
def test_no_program_is_a_typed_error(answer):
    with pytest.raises(NoProgramFound, match="no program found"):
        extract_program(answer)


def test_failures_are_typed_from_diagnostics():
    assert failure_kind(None) is None and failure_kind([]) is None
    assert failure_kind([{"code": "no-program", "message": "x"}]) == NO_PROGRAM
    assert failure_kind([{"code": "CRF-E001", "line": 3}]) == DOES_NOT_PARSE
    assert failure_kind([{"code": "CRF-E401", "severity": "error"}]) == DOES_NOT_VERIFY
    assert failure_kind([{"code": "CRF-W602", "severity": "warning"}]) is None
    assert attempt_failure({"error": "no program found", "verdict": "invalid"}) == NO_PROGRAM
    assert attempt_failure({"verdict": "valid", "diagnostics": []}) is None
    assert attempt_failure({"verdict": "invalid", "diagnostics": [{"code": "CRF-E001"}]}) == (
        DOES_NOT_PARSE
    )


def test_default_options_build_the_offline_backend(kb):
    backend = build_backend(BackendOptions(), kb)
    assert isinstance(backend.planner, TacticsPlanner)
    assert isinstance(backend.grounder, RulesGrounder) and backend.client is None


def test_replay_options_build_an_llm_backend_without_a_model(kb, tmp_path):
    rec = tmp_path / "r.jsonl"
    rec.write_text("")
    backend = build_backend(BackendOptions("openai", replay=rec, use_kb=False), kb)
    assert isinstance(backend.client, ReplayClient)
    assert isinstance(backend.planner, LlmPlanner) and backend.planner.name == "openai-direct"
    assert isinstance(backend.grounder, LlmGrounder)
    rules = build_backend(BackendOptions("hf", replay=rec, grounder="rules"), kb)
    assert isinstance(rules.grounder, RulesGrounder) and rules.planner.use_kb


def test_record_wraps_the_openai_client(kb, tmp_path):
    opts = BackendOptions(
        "openai", "m", "http://127.0.0.1:9/v1", "vllm", record=tmp_path / "r.jsonl"
    )
    backend = build_backend(opts, kb)
    assert isinstance(backend.client, RecordingClient)
    assert backend.client.inner.grammar_mode == "vllm"
    backend.close()


@pytest.mark.parametrize(
    "opts, message",
    [
        (BackendOptions("gpt"), "--backend"),
        (BackendOptions(use_kb=False), "--no-kb"),
        (BackendOptions(model="x"), "--model"),
        (BackendOptions(grounder="llm"), "--grounder llm"),
        (BackendOptions("openai", "m", "http://x", grammar_mode="gbnf"), "--grammar-mode"),
        (BackendOptions("hf", "/m", grammar_mode="vllm"), "hf always constrains"),
        (BackendOptions("hf", "/m", base_url="http://x"), "--base-url is for"),
        (BackendOptions("openai", replay="a", record="b"), "not both"),
    ],
)
def test_options_that_do_not_fit_are_named(opts, message):
    with pytest.raises(BackendError, match=message):
        check_options(opts)


@pytest.mark.parametrize("timeout_s", [float("nan"), float("inf"), 1e300, 0.0])
def test_a_timeout_that_no_socket_takes_is_named(timeout_s):
    # inf and 1e300 passed click's FloatRange and ended in an OverflowError from settimeout
    with pytest.raises(BackendError) as err:
        check_options(BackendOptions("openai", "m", "http://x", timeout_s=timeout_s))
    assert str(err.value) == (
        f"--timeout {timeout_s}: expected a number of seconds > 0 and at most 86400 (a day)"
    )
