"""Fuzzing the mission parser, formatter and `crf fmt` (issue 20): grammar-drawn programs with
wild terminals, and real programs mutated at the character and at the byte level.

Every input must give a program or diagnostics, never an exception; every diagnostic has a
known code and a valid span; what `fmt` writes parses back to the same program; JSON output
is strict JSON. The default run is bounded (a few seconds); `-m slow` runs the long sweep."""

from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path

import lark
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark

from crf_compiler.cli import cli
from dsl import format_program, grammar_text, parse
from dsl.ast import strip_spans
from dsl.codes import CODES
from dsl.diagnostics import render_human, render_json, strict_json
from dsl.source import SourceError, decode_source
from tests.support.paths import DATA, EXAMPLES

SEEDS = [
    p.read_text()
    for p in sorted(EXAMPLES.glob("*.crf")) + sorted((DATA / "missions").glob("*.crf"))
]
_GRAMMAR = lark.Lark(grammar_text(), parser="lalr", lexer="basic")
_KEYWORDS = {
    t.pattern.value
    for t in _GRAMMAR.terminals
    if t.pattern.type == "str" and re.fullmatch(r"[A-Za-z_]\w*", t.pattern.value)
}

QUICK = settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
LONG = settings(max_examples=20_000, deadline=None, suppress_health_check=list(HealthCheck))

# Text the lexer and the span arithmetic find hard: line breaks other than `\n`, a byte-order
# mark, a lone surrogate, NUL, quotes and escapes, huge numbers, the one recursive rule.
_NASTY = [
    "\r",
    "\r\n",
    "\f",
    "\x0b",
    "\x1c",
    "\x85",
    "\u2028",
    "\ufeff",
    "\ud800",
    "\udfff",
    "\0",
    '"',
    "\\",
    '\\"',
    "#",
    "{",
    "}",
    "(",
    ")",
    ",",
    "..",
    "--",
    "m/s",
    "%",
    "-",
    "9" * 309,
    "0." + "0" * 30 + "1",
    "center of ",
    "center of circle ",
    " radius 1 m",
    "\t",
    "\x1b[2J",
    "é",
    "🚁",
]


def _spaced(strategy):
    return strategy.map(lambda s: s + " ")


def _terminals() -> dict:
    """Like tests/dsl/test_properties.py's, with wilder numbers, strings and comments."""
    out = {}
    for t in _GRAMMAR.terminals:
        if t.name == "WS":
            out[t.name] = st.sampled_from([" ", "\n", "\t", "\r\n", "\f", "\r", "  \n\n"])
        elif t.name == "COMMENT":
            out[t.name] = st.from_regex(r"#[^\n]{0,20}", fullmatch=True).map(lambda s: s + "\n")
        elif t.pattern.type == "str":
            out[t.name] = _spaced(st.just(t.pattern.value))
        elif t.name == "NAME":
            out[t.name] = _spaced(
                st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,8}", fullmatch=True).filter(
                    lambda s: s not in _KEYWORDS
                )
            )
        elif t.name == "STRING":
            out[t.name] = _spaced(st.from_regex(r'"([^"\\\n]|\\[^\n]){0,12}"', fullmatch=True))
        elif t.name == "NUMBER":
            out[t.name] = _spaced(
                st.one_of(
                    st.from_regex(r"-?[0-9]{1,4}(\.[0-9]{1,3})?", fullmatch=True),
                    st.from_regex(r"-?[0-9]{1,330}(\.[0-9]{1,40})?", fullmatch=True),
                )
            )
    return out


programs = from_lark(_GRAMMAR, explicit=_terminals())


@st.composite
def mutated(draw) -> str:
    """A real program with a few insertions, deletions and duplications of characters."""
    text = draw(st.sampled_from(SEEDS))
    for _ in range(draw(st.integers(1, 5))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 16)))
        kind = draw(st.sampled_from(["delete", "insert", "nasty", "duplicate"]))
        if kind == "delete":
            text = text[:i] + text[j:]
        elif kind == "insert":
            text = text[:i] + draw(st.text(max_size=6)) + text[i:]
        elif kind == "nasty":
            text = text[:i] + draw(st.sampled_from(_NASTY)) * draw(st.integers(1, 3)) + text[i:]
        else:  # a slice repeated, up to deep nesting when it is a `center of`
            text = text[:j] + text[i:j] * draw(st.sampled_from([1, 2, 50])) + text[j:]
    return text


@st.composite
def mutated_bytes(draw) -> bytes:
    """A real program's UTF-8 with bytes inserted, deleted or overwritten."""
    data = bytearray(draw(st.sampled_from(SEEDS)).encode("utf-8"))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(data)))
        kind = draw(st.sampled_from(["insert", "delete", "overwrite"]))
        if kind == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=4))
        elif kind == "delete":
            del data[i : i + draw(st.integers(1, 8))]
        elif i < len(data):
            data[i] = draw(st.integers(0, 255))
    return bytes(data)


# -- the properties -----------------------------------------------------------------------------


def _assert_valid_span(d, text: str) -> None:
    s = d.span
    assert s is not None, d
    lines = text.removeprefix("\ufeff").split("\n")
    assert 1 <= s.line <= s.end_line <= len(lines), d
    assert s.column >= 1 and (s.end_line, s.end_column) > (s.line, s.column), d
    assert s.column <= len(lines[s.line - 1]) + 1, d  # at most just past the line (end of file)


def check_text(text: str) -> None:
    result = parse(text, "fuzz.crf")
    if result.program is None:
        assert result.diagnostics
    for d in result.diagnostics:
        assert d.code in CODES, d
        _assert_valid_span(d, text)
        render_human(d, text).encode("utf-8")  # printable: no lone surrogate reaches the output
    json.loads(render_json(result.diagnostics), parse_constant=_not_strict)
    if result.program is not None:
        formatted = format_program(result.program)
        formatted.encode("utf-8")
        again = parse(formatted, "fuzz.crf")
        assert again.program is not None, (formatted, again.diagnostics)
        assert strip_spans(again.program) == strip_spans(result.program)
        assert format_program(again.program) == formatted


def check_bytes(data: bytes) -> None:
    try:
        text = decode_source(data)
    except SourceError as exc:
        assert "\n" not in str(exc)
        return
    check_text(text)


_runner = CliRunner()


def check_fmt_command(text: str) -> None:
    """`crf fmt` on the text: a known exit code, one line for an error, and a rewrite only to
    a program equal to the one it read."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.crf"
        try:
            path.write_text(text, encoding="utf-8")
        except UnicodeEncodeError:
            path.write_bytes(text.encode("utf-8", "surrogatepass"))
        before = path.read_bytes()
        result = _runner.invoke(cli, ["fmt", str(path)])
        assert isinstance(result.exception, SystemExit | None), result.exception
        assert result.exit_code in (0, 1, 2), result.output
        if result.exit_code == 2:
            assert len(result.stderr.strip().splitlines()) == 1, result.stderr
            assert path.read_bytes() == before
        if path.read_bytes() != before:
            old, new = parse(before.decode("utf-8")), parse(path.read_bytes().decode("utf-8"))
            assert strip_spans(new.program) == strip_spans(old.program)


def check_verify_json(text: str, kb) -> None:
    """The whole `crf check` path without a scene: no exception, strict JSON out."""
    from verifier import verify

    v = verify(text, "fuzz.crf", None, kb)
    for d in v.diagnostics:
        assert d.code in CODES, d
        assert d.span is not None, d
    json.loads(strict_json(v.to_json()), parse_constant=_not_strict)


def _not_strict(constant: str):
    raise AssertionError(f"{constant} in JSON output")


# -- bounded runs (default) --------------------------------------------------------------------


@settings(QUICK, max_examples=100)  # the slowest to draw
@given(programs)
def test_fuzz_grammar_programs(text: str) -> None:
    check_text(text)


@QUICK
@given(mutated())
def test_fuzz_mutated_programs(text: str) -> None:
    check_text(text)


@QUICK
@given(mutated_bytes())
def test_fuzz_mutated_bytes(data: bytes) -> None:
    check_bytes(data)


@settings(QUICK, max_examples=40)
@given(st.one_of(mutated(), programs))
def test_fuzz_fmt_command(text: str) -> None:
    check_fmt_command(text)


def test_strict_json_helper_rejects_nothing_it_writes() -> None:
    doc = strict_json({"a": float("nan"), "b": [float("inf"), -0.0, 1e308]})
    assert json.loads(doc, parse_constant=_not_strict) == {"a": None, "b": [None, -0.0, 1e308]}


# -- the long sweep (-m slow) ------------------------------------------------------------------


@pytest.mark.slow
@LONG
@given(programs)
def test_fuzz_grammar_programs_long(text: str) -> None:
    check_text(text)


@pytest.mark.slow
@LONG
@given(mutated())
def test_fuzz_mutated_programs_long(text: str) -> None:
    check_text(text)


@pytest.mark.slow
@LONG
@given(mutated_bytes())
def test_fuzz_mutated_bytes_long(data: bytes) -> None:
    check_bytes(data)


@pytest.mark.slow
@settings(LONG, max_examples=2_000)
@given(st.one_of(mutated(), programs))
def test_fuzz_fmt_command_long(text: str) -> None:
    check_fmt_command(text)


@pytest.fixture(scope="module")
def kb():
    from knowledge_base.kb import load_kb

    return load_kb()


@pytest.mark.slow
@settings(LONG, max_examples=3_000)
@given(text=st.one_of(mutated(), programs))
def test_fuzz_check_without_scene_long(kb, text: str) -> None:
    check_verify_json(text, kb)
