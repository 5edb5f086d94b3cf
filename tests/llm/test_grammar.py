"""The generation grammar: a subset of the full language, valid for llguidance, with a GBNF twin."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import lark
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis.extra.lark import from_lark

import dsl
from crf_compiler.llm import generation_grammar, in_generation_language
from crf_compiler.llm.gbnf import GbnfError, gbnf_to_lark
from crf_compiler.llm.grammar import generation_parser
from tests.support.paths import EXAMPLES as EXAMPLES_DIR

# The translated GBNF scans character by character under Earley: long sentences take seconds.
GBNF_CHECK_MAX_CHARS = 700
EXAMPLES = sorted(EXAMPLES_DIR.glob("*.crf"))
GBNF_PARSER = lark.Lark(gbnf_to_lark(generation_grammar().gbnf), parser="earley")
SETTINGS = settings(
    max_examples=10,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    phases=[Phase.explicit, Phase.generate],  # no shrinking: each example costs ~0.5 s
)


def canonical(path: Path) -> str:
    result = dsl.parse(path.read_text(encoding="utf-8"), str(path))
    assert result.program is not None, result.diagnostics
    return dsl.format_program(dataclasses.replace(result.program, comments=()))


def gbnf_accepts(text: str) -> bool:
    try:
        GBNF_PARSER.parse(text)
    except lark.exceptions.LarkError:
        return False
    return True


def parses_cleanly(text: str) -> bool:
    result = dsl.parse(text, "gen.crf")
    return result.program is not None and not any(d.is_error for d in result.diagnostics)


def test_there_are_examples():
    assert len(EXAMPLES) >= 5


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_canonical_examples_are_in_the_generation_grammar(path):
    text = canonical(path)
    assert in_generation_language(text), f"{path.name} (canonical) not in mission_gen.lark"


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_canonical_examples_are_in_the_gbnf_twin(path):
    assert gbnf_accepts(canonical(path)), f"{path.name} (canonical) not in mission.gbnf"


def test_non_canonical_layout_is_outside_the_generation_language():
    text = canonical(EXAMPLES[0])
    assert not in_generation_language(text.replace("  ", "    ", 1))
    assert not in_generation_language(text.replace(" m\n", "m\n", 1))


@pytest.mark.slow
@SETTINGS
@given(from_lark(generation_parser()))
def test_generated_sentences_parse_with_the_full_grammar_and_the_twin(text):
    assert parses_cleanly(text), text
    if len(text) <= GBNF_CHECK_MAX_CHARS:
        assert gbnf_accepts(text), text


@pytest.mark.slow
@SETTINGS
@given(from_lark(GBNF_PARSER))
def test_gbnf_sentences_are_in_the_lark_generation_grammar(text):
    assert in_generation_language(text), text
    assert parses_cleanly(text), text


def test_llguidance_accepts_both_dialects():
    llguidance = pytest.importorskip("llguidance")
    from llguidance.gbnf_to_lark import gbnf_to_lark as llg_gbnf_to_lark

    g = generation_grammar()
    for text in (g.lark, llg_gbnf_to_lark(g.gbnf)):
        is_error, messages = llguidance.LLMatcher.validate_grammar_with_warnings(
            llguidance.grammar_from("lark", text)
        )
        assert not is_error, messages


def test_gbnf_translation_errors_name_the_line():
    with pytest.raises(GbnfError, match="line 2"):
        gbnf_to_lark('root ::= "a"\nx ::= "b"{1,}\n')
    with pytest.raises(GbnfError, match="line 1"):
        gbnf_to_lark("root ::= @\n")
