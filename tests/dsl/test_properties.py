"""Property tests of the parser and formatter: grammar-drawn programs always parse and round-trip,
arbitrary or mutated text never crashes the parser, and every error has a code and a place."""

from __future__ import annotations

import re

import lark
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark

from dsl import format_program, grammar_text, parse
from dsl.ast import strip_spans
from dsl.codes import CODES
from tests.support.paths import EXAMPLES as EXAMPLES_DIR

EXAMPLES = sorted(EXAMPLES_DIR.glob("*.crf"))
_GRAMMAR = lark.Lark(grammar_text(), parser="lalr", lexer="basic")
_KEYWORDS = {
    t.pattern.value
    for t in _GRAMMAR.terminals
    if t.pattern.type == "str" and re.fullmatch(r"[A-Za-z_]\w*", t.pattern.value)
}


def _spaced(strategy):
    """Force whitespace after every token, as hypothesmith does, so keywords never glue onto
    names and numbers."""
    return strategy.map(lambda s: s + " ")


def _explicit() -> dict:
    out = {}
    for t in _GRAMMAR.terminals:
        if t.name == "WS":
            out[t.name] = st.sampled_from([" ", "\n", "\t"])
        elif t.name == "COMMENT":
            out[t.name] = st.sampled_from(["# note\n", "#\n"])  # a comment ends its line
        elif t.pattern.type == "str":
            out[t.name] = _spaced(st.just(t.pattern.value))
        elif t.name == "NAME":
            out[t.name] = _spaced(
                st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,8}", fullmatch=True).filter(
                    lambda s: s not in _KEYWORDS
                )
            )
        elif t.name == "STRING":
            out[t.name] = _spaced(st.from_regex(r'"[a-z ]{0,10}"', fullmatch=True))
        elif t.name == "NUMBER":
            out[t.name] = _spaced(st.from_regex(r"-?[0-9]{1,4}(\.[0-9]{1,2})?", fullmatch=True))
    return out


programs = from_lark(_GRAMMAR, explicit=_explicit())
_CENTRE_OF_POLYGON = re.compile(r"\bcenter\s+of\s+polygon\b")
_settings = settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))


def _assert_clean_errors(result) -> None:
    for d in result.diagnostics:
        assert d.code in CODES
        assert d.span is not None and d.span.line >= 1 and d.span.column >= 1


@_settings
@given(programs)
def test_grammar_programs_parse_and_round_trip(text: str) -> None:
    result = parse(text, "gen.crf")
    if result.program is None and _CENTRE_OF_POLYGON.search(text):
        # the grammar's one ambiguity: `center of polygon P P P` inside a list of points (a
        # rect's two, another polygon's) takes every point after it, as LALR's shift does, so
        # `rect center of polygon (0, 0) (0, 0) (0, 0) (0, 0)` lacks the rect's second point. A
        # syntax error with a place, as for any other mistake.
        _assert_clean_errors(result)
        assert any(d.code.startswith("CRF-E0") for d in result.diagnostics)
        return
    assert result.program is not None, [d.message for d in result.diagnostics]
    formatted = format_program(result.program)
    again = parse(formatted, "gen.crf")
    assert again.program is not None, (formatted, [d.message for d in again.diagnostics])
    assert strip_spans(again.program) == strip_spans(result.program)
    assert format_program(again.program) == formatted


@_settings
@given(st.text(max_size=300))
def test_random_text_never_crashes(text: str) -> None:
    result = parse(text, "junk.crf")
    if result.program is None:
        assert result.diagnostics
    _assert_clean_errors(result)


@st.composite
def mutated_examples(draw):
    text = EXAMPLES[draw(st.integers(0, len(EXAMPLES) - 1))].read_text()
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 12)))
        kind = draw(st.sampled_from(["delete", "insert", "duplicate"]))
        if kind == "delete":
            text = text[:i] + text[j:]
        elif kind == "insert":
            text = text[:i] + draw(st.text(max_size=6)) + text[i:]
        else:
            text = text[:j] + text[i:j] + text[j:]
    return text


@_settings
@given(mutated_examples())
def test_mutated_examples_never_crash(text: str) -> None:
    result = parse(text, "mutant.crf")
    if result.program is None:
        assert len(result.diagnostics) == 1
    else:
        assert strip_spans(parse(format_program(result.program)).program) == strip_spans(
            result.program
        )
    _assert_clean_errors(result)


def test_examples_are_canonical_and_round_trip() -> None:
    assert EXAMPLES
    for path in EXAMPLES:
        text = path.read_text()
        result = parse(text, path.name)
        assert result.program is not None, path
        assert format_program(result.program) == text, f"{path} is not in canonical form"


def test_comments_are_kept_in_order() -> None:
    text = (
        'mission "m" # top\n# lead\nfleet{UAV1 as inspector # t1\n}\n'
        "task a by UAV1{takeoff 10m # after takeoff\n  # before close\n}\n# end\n"
    )
    program = parse(text).program
    out = format_program(program)
    assert [c for c in re.findall(r"#[^\n]*", out)] == [
        "# top",
        "# lead",
        "# t1",
        "# after takeoff",
        "# before close",
        "# end",
    ]
    assert "  UAV1 as inspector  # t1" in out
    assert "  takeoff 10 m  # after takeoff" in out
    assert format_program(parse(out).program) == out
