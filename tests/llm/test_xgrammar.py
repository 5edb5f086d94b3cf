"""The constraints we send, compiled by xgrammar (vLLM's default structured-output backend) and
llguidance: the program grammar in the form `--grammar-mode vllm` sends, the grounding JSON
schema, and a label with a comma generated token by token under the grammar's mask."""

from __future__ import annotations

import dataclasses
import json
import re

import pytest

import dsl
from crf_compiler.llm import generation_grammar, in_generation_language, make_request
from crf_compiler.llm.openai_client import OpenAIClient
from crf_compiler.planning.factory import intent_schema
from tests.support.paths import EXAMPLES as EXAMPLES_DIR

xgr = pytest.importorskip("xgrammar")

# A character-level vocabulary: every printable ASCII character, newline, and an end token.
VOCAB = [chr(i) for i in range(32, 127)] + ["\n", "</s>"]
EOS = len(VOCAB) - 1
LABEL = "apartment block, grey roof"
COMMA_PROGRAM = f'''mission "inspect, then return"

fleet {{
  UAV1 as inspector
  UAV3 as relay
}}

constraints {{
  link UAV1 -- UAV3 <= 400 m
  clearance >= 10 m
}}

task inspect by UAV1 {{
  takeoff 80 m
  orbit object "{LABEL}" radius 60 m altitude 80 m with scene
  return
}}

task relaying by UAV3 {{
  takeoff 100 m
  relay UAV1 altitude 100 m
  return
}}
'''


@pytest.fixture(scope="module")
def compiler():
    info = xgr.TokenizerInfo(VOCAB, stop_token_ids=[EOS])
    return xgr.GrammarCompiler(info, max_threads=1)


def sent_grammar() -> str:
    """The grammar text `--grammar-mode vllm` puts in structured_outputs.grammar."""
    client = OpenAIClient("http://127.0.0.1:9/v1", "m", grammar_mode="vllm")
    body = client.body(make_request([("user", "plan")], grammar=generation_grammar()))
    return body["structured_outputs"]["grammar"]


def canonical_examples() -> list[str]:
    out = []
    for path in sorted(EXAMPLES_DIR.glob("*.crf")):
        result = dsl.parse(path.read_text(encoding="utf-8"), str(path))
        out.append(dsl.format_program(dataclasses.replace(result.program, comments=())))
    return out


def accepts(compiled, text: str) -> bool:
    matcher = xgr.GrammarMatcher(compiled)
    return matcher.accept_string(text) and matcher.accept_token(EOS) and matcher.is_terminated()


def test_the_vllm_grammar_is_ebnf_not_lark():
    """vLLM converts grammars it takes for Lark with its own converter (which our Lark
    grammar fails); a rule line with `::=` makes it pass the text to xgrammar as EBNF."""
    text = sent_grammar()
    rules = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    assert rules and "::=" in rules[0]
    assert re.search(r"^root ::= ", text, re.M)
    assert "%ignore" not in text and "/[" not in text  # no Lark-only syntax


def test_xgrammar_compiles_the_grammar_we_send(compiler):
    xgr.Grammar.from_ebnf(sent_grammar())  # what vLLM's xgrammar backend validates
    compiled = compiler.compile_grammar(sent_grammar())
    for text in canonical_examples():
        assert accepts(compiled, text), text.splitlines()[0]


def test_xgrammar_rejects_what_the_generation_grammar_rejects(compiler):
    compiled = compiler.compile_grammar(sent_grammar())
    text = canonical_examples()[0]
    assert not accepts(compiled, text.replace("  ", "    ", 1))  # non-canonical indent
    assert not accepts(compiled, text.replace(" m\n", "m\n", 1))  # a unit glued on
    assert not accepts(compiled, text.replace('mission "', 'mission "\\"', 1))


def test_a_label_with_a_comma_is_generated_under_the_mask_and_parsed(compiler):
    """Decode token by token with xgrammar's bitmask: a scripted model wants the program with
    the comma label; every one of its characters must be allowed by the mask."""
    torch = pytest.importorskip("torch")
    compiled = compiler.compile_grammar(sent_grammar())
    matcher = xgr.GrammarMatcher(compiled)
    bitmask = xgr.allocate_token_bitmask(1, len(VOCAB))
    out = []
    for want in [*COMMA_PROGRAM, "</s>"]:
        matcher.fill_next_token_bitmask(bitmask)
        allowed = _allowed(bitmask, torch)
        token = VOCAB.index(want)
        assert token in allowed, f"the grammar forbids {want!r} after {''.join(out)[-40:]!r}"
        assert matcher.accept_token(token)
        out.append(want)
    assert matcher.is_terminated()
    generated = "".join(out[:-1])
    assert generated == COMMA_PROGRAM and in_generation_language(generated)
    result = dsl.parse(generated, "gen.crf")
    assert result.program is not None and not any(d.is_error for d in result.diagnostics)
    assert f'object "{LABEL}"' in dsl.format_program(result.program)


def _allowed(bitmask, torch) -> set[int]:
    words = bitmask[0].to(torch.int64) & 0xFFFFFFFF
    return {i for i in range(len(VOCAB)) if (int(words[i // 32]) >> (i % 32)) & 1}


def test_llguidance_takes_the_comma_label_in_both_dialects():
    llguidance = pytest.importorskip("llguidance")
    from llguidance.gbnf_to_lark import gbnf_to_lark as llg_gbnf_to_lark

    g = generation_grammar()
    for text in (g.lark, llg_gbnf_to_lark(g.gbnf)):
        grammar = llguidance.grammar_from("lark", text)
        is_error, messages = llguidance.LLMatcher.validate_grammar_with_warnings(grammar)
        assert not is_error, messages
    assert in_generation_language(COMMA_PROGRAM)


def test_the_grounding_schema_compiles_in_xgrammar_and_llguidance(compiler):
    schema = intent_schema()
    compiled = compiler.compile_json_schema(json.dumps(schema), any_whitespace=True)
    good = {
        "task_type": "inspect",
        "target": f'object "{LABEL}"',
        "priority": "high",
        "constraints": ["avoid sector A"],
        "spatial_context": "the apartment block",
    }
    assert accepts(compiled, json.dumps(good, separators=(",", ":")))
    bad = dict(good, task_type="dance")
    assert not accepts(compiled, json.dumps(bad, separators=(",", ":")))
    llguidance = pytest.importorskip("llguidance")
    grammar = llguidance.grammar_from("json_schema", json.dumps(schema))
    is_error, messages = llguidance.LLMatcher.validate_grammar_with_warnings(grammar)
    assert not is_error, messages
