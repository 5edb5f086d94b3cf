"""`parse(text, filename)`: source text -> Program or diagnostics. Never raises on bad input."""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import os
import re
import sys
import tempfile
import threading
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import lark
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken, VisitError

from dsl import ast as A
from dsl.ast import UNITS_OF_KIND
from dsl.bounds import check_tree
from dsl.diagnostics import Diagnostic
from dsl.span import Span
from dsl.transform import build_ast

_UNIT_TERMINALS = {"M", "KM", "S", "MIN", "MPS", "PERCENT"}
_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
# The quantity kind a keyword's number must have, for the missing-unit hint.
_KIND_AFTER = {
    "TAKEOFF": "length",
    "ALTITUDE": "length",
    "RADIUS": "length",
    "SPACING": "length",
    "MARGIN": "length",
    "SEPARATION": "length",
    "CLEARANCE": "length",
    "LINK": "length",
    "__ANON_1": "length",
    "DEADLINE": "duration",
    "HOLD": "duration",
    "TIME": "duration",
    "SPEED": "speed",
    "COVER": "percentage",
    "COVERED": "percentage",
}
# A lone surrogate is not a character: it cannot be encoded, printed or written back by `fmt`.
_SURROGATE_RE = re.compile("[\ud800-\udfff]")
_BOM = "\ufeff"
_SHOWN_MAX = 40  # longest token text quoted in a message
_UNKNOWN_UNITS = {
    "ft",
    "feet",
    "foot",
    "mi",
    "mph",
    "kn",
    "kt",
    "kts",
    "h",
    "hr",
    "hrs",
    "sec",
    "secs",
    "meter",
    "meters",
    "metre",
    "metres",
    "mins",
    "minute",
    "minutes",
    "kmh",
    "deg",
    "percent",
    "pct",
    "cm",
    "mm",
    "ms",
    "nm",
    "yd",
}


@dataclass(frozen=True, slots=True)
class ParseResult:
    program: A.Program | None
    diagnostics: tuple[Diagnostic, ...]

    @property
    def ok(self) -> bool:
        return self.program is not None


def grammar_text() -> str:
    """The full parsing grammar (Lark), as shipped in the package."""
    return resources.files("dsl").joinpath("grammar/mission.lark").read_text()


# The parser's options; with the grammar and the versions of lark and Python they key the cache.
_LARK_OPTIONS = {"parser": "lalr", "lexer": "basic", "propagate_positions": True}


def cache_dir() -> Path:
    """Where the built LALR tables are kept: $CRF_CACHE_DIR, else $XDG_CACHE_HOME/crf, else
    ~/.cache/crf. Nothing else is stored there; deleting it is always safe."""
    explicit = os.environ.get("CRF_CACHE_DIR")
    if explicit:
        return Path(explicit)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "crf"


def _cache_path(grammar: str) -> Path:
    key = repr((grammar, sorted(_LARK_OPTIONS.items()), lark.__version__, sys.version_info[:2]))
    return cache_dir() / f"mission-lalr-{hashlib.sha256(key.encode()).hexdigest()[:32]}.pickle"


def _build_lark(callbacks: dict) -> lark.Lark:
    """The mission grammar's LALR parser. Building its tables costs about 0.1-0.2 s, so they are
    cached per grammar hash in cache_dir(): loaded when present (the same tables, so the same
    trees), else built and written atomically. An unreadable, stale or corrupt cache, or a
    read-only directory, only means building them again; CRF_NO_CACHE=1 never reads or writes
    the cache."""
    grammar = grammar_text()
    path = None
    if os.environ.get("CRF_NO_CACHE") != "1":
        try:
            path = _cache_path(grammar)
            with path.open("rb") as f:
                # Lark.load with the callbacks, as lark's own `cache=` loads (callbacks are
                # functions, so they are given again, never pickled).
                return lark.Lark.__new__(lark.Lark)._load(f, lexer_callbacks=callbacks)
        except Exception:  # missing, partial, foreign, or another lark's: build instead
            pass
    built = lark.Lark(grammar, lexer_callbacks=callbacks, **_LARK_OPTIONS)
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".mission-", suffix=".tmp")
            try:
                with os.fdopen(fd, "wb") as f:
                    built.save(f, exclude_options=("lexer_callbacks",))
                os.replace(tmp, path)
            finally:
                if os.path.exists(tmp):
                    os.unlink(tmp)
        except Exception:  # a read-only or full cache directory: the parser still works
            pass
    return built


class _Parser:
    def __init__(self) -> None:
        self._comments: list[lark.Token] = []
        self._lock = threading.Lock()
        self.lark = _build_lark({"COMMENT": self._comments.append})

    def parse(self, text: str, filename: str) -> ParseResult:
        # Editors show the text after a byte-order mark from column 1, so it goes before lexing:
        # every span stays where the user sees it.
        if text.startswith(_BOM):
            text = text[1:]
        bad = _SURROGATE_RE.search(text)
        if bad is not None:
            return ParseResult(None, (_surrogate(text, bad.start(), filename),))
        with self._lock:
            self._comments.clear()
            try:
                tree = self.lark.parse(text)
            except (UnexpectedCharacters, UnexpectedToken, UnexpectedEOF) as exc:
                return ParseResult(None, (self._diagnose(exc, text, filename),))
            comments = tuple(
                A.Comment(
                    str(t).rstrip(), Span(t.line, t.column, t.end_line, t.end_column, filename)
                )
                for t in self._comments
            )
        problem = check_tree(tree, filename)
        if problem is not None:
            return ParseResult(None, (problem,))
        try:
            program = build_ast(tree, filename)
        except VisitError as exc:  # a grammar rule without a builder: our bug, said plainly
            raise exc.orig_exc from None
        return ParseResult(dataclasses.replace(program, comments=comments), ())

    # -- error messages ---------------------------------------------------------------------------
    def _describe_terminal(self, name: str) -> str:
        special = {
            "NAME": "a name",
            "NUMBER": "a number",
            "STRING": "a string",
            "$END": "end of file",
        }
        if name in special:
            return special[name]
        try:
            pattern = self.lark.get_terminal(name).pattern
        except KeyError:
            return name
        return f"`{pattern.value}`" if pattern.type == "str" else name

    def _keywords(self, expected: set[str]) -> list[str]:
        out = []
        for name in expected:
            try:
                pattern = self.lark.get_terminal(name).pattern
            except KeyError:
                continue
            if pattern.type == "str" and _NAME_RE.match(pattern.value):
                out.append(pattern.value)
        return sorted(out)

    def _tokens_before(self, text: str, line: int, column: int) -> list[lark.Token]:
        toks = []
        try:
            for tok in self.lark.lex(text):
                if (tok.line, tok.column) >= (line, column):
                    break
                toks.append(tok)
        except (UnexpectedCharacters, UnexpectedToken):
            pass
        return toks

    def _diagnose(self, exc: Exception, text: str, filename: str) -> Diagnostic:
        if isinstance(exc, UnexpectedCharacters):
            return self._lexical(exc, text, filename)
        if isinstance(exc, UnexpectedEOF):
            end = _end_position(text)
            span = Span(end[0], end[1], end[0], end[1] + 1, filename)
            return Diagnostic(
                "CRF-E001",
                "unexpected end of file",
                span,
                hint="a block may be missing its closing `}`",
            )
        assert isinstance(exc, UnexpectedToken)
        return self._syntax(exc, text, filename)

    def _lexical(self, exc: UnexpectedCharacters, text: str, filename: str) -> Diagnostic:
        span = Span(exc.line, exc.column, exc.line, exc.column + 1, filename)
        char = exc.char
        if char == '"':
            # Lines as the lexer counts them (`\n` only): a form feed or a lone `\r` is inside
            # the line, and the string runs to its end.
            line_text = text.split("\n")[exc.line - 1].rstrip("\r")
            end = max(exc.column + 1, len(line_text) + 1)
            span = Span(exc.line, exc.column, exc.line, end, filename)
            return Diagnostic(
                "CRF-E002",
                "unterminated string",
                span,
                hint='close the string with `"` on the same line',
            )
        if char == "=":
            toks = self._tokens_before(text, exc.line, exc.column)
            in_fleet = _innermost_block(toks) == "FLEET"
            hint = (
                "bind a role with `as`: `UAV1 as inspector`"
                if in_fleet
                else "comparisons are written `<=` or `>=`"
            )
            return Diagnostic("CRF-E002", "`=` is not part of the language", span, hint=hint)
        return Diagnostic("CRF-E002", f"the character {char!r} starts no token", span)

    def _syntax(self, exc: UnexpectedToken, text: str, filename: str) -> Diagnostic:
        tok = exc.token
        expected = set(exc.accepts or exc.expected)
        if tok.type == "$END":
            line, col = _end_position(text)
            span = Span(line, col, line, col + 1, filename)
            found = "end of file"
        else:
            span = Span(tok.line, tok.column, tok.end_line, tok.end_column, filename)
            found = f"`{_shown(tok)}`"
        wanted = sorted({self._describe_terminal(e) for e in expected})
        expected_text = ", ".join(wanted[:12]) + (", ..." if len(wanted) > 12 else "")
        message = f"unexpected {found}, expected {expected_text}"
        toks = self._tokens_before(text, span.line, span.column)
        hint = None

        if expected & _UNIT_TERMINALS:
            kind = _kind_before(toks)
            units = " or ".join(
                f"`{u}`" for u in UNITS_OF_KIND.get(kind, ("m", "km", "s", "min", "m/s", "%"))
            )
            if tok.type == "NAME":
                return Diagnostic(
                    "CRF-E002",
                    f"unit `{_shown(tok)}` does not exist",
                    span,
                    hint=f"units here: {units}" if kind else "units: m, km, s, min, m/s, %",
                )
            what = f"a {kind}" if kind else "a quantity"
            if toks and toks[-1].type == "NUMBER":
                num = toks[-1]
                span = Span(num.line, num.column, num.end_line, num.end_column, filename)
                found = f"`{_shown(num)}` with no unit"
            return Diagnostic(
                "CRF-E001",
                f"{what} needs a unit: {found}",
                span,
                hint=f"write the unit after the number: {units}",
            )
        if "NAME" in expected and tok.type != "NAME" and _NAME_RE.match(str(tok)):
            return Diagnostic(
                "CRF-E001",
                f"`{_shown(tok)}` is a reserved keyword and cannot be used as a name",
                span,
                hint="choose another name",
            )
        if "AS" in expected and tok.type == "NAME":
            hint = "bind a role with `as`: `UAV1 as inspector`"
        elif (
            tok.type == "NAME"
            and str(tok).lower() in _UNKNOWN_UNITS
            and toks
            and toks[-1].type == "NUMBER"
        ):
            return Diagnostic(
                "CRF-E002",
                f"unit `{_shown(tok)}` does not exist",
                span,
                hint="units: m, km, s, min, m/s, %",
            )
        elif tok.type == "NAME":
            close = difflib.get_close_matches(str(tok), self._keywords(expected), n=1, cutoff=0.6)
            if close:
                hint = f"did you mean `{close[0]}`?"
        if (
            hint is None
            and "RBRACE" in expected
            and tok.type in {"$END", "TASK", "FLEET", "CONSTRAINTS", "MISSION"}
        ):
            opened = _open_brace_line(toks)
            where = f" opened on line {opened}" if opened else ""
            hint = f"missing `}}` closing the block{where}"
        return Diagnostic("CRF-E001", message, span, hint=hint)


def _shown(tok: object) -> str:
    """Token text for a message: control characters escaped (a diagnostic must not drive the
    terminal) and a long token cut, so that one huge name cannot make a huge message."""
    text = str(tok)
    cut = len(text) > _SHOWN_MAX
    text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text[:_SHOWN_MAX])
    return text + "..." if cut else text


def _surrogate(text: str, index: int, filename: str) -> Diagnostic:
    line = text.count("\n", 0, index) + 1
    column = index - (text.rfind("\n", 0, index) + 1) + 1
    return Diagnostic(
        "CRF-E002",
        f"U+{ord(text[index]):04X} is a lone surrogate, not a character",
        Span(line, column, line, column + 1, filename),
        hint="the text is not valid Unicode; re-save it as UTF-8",
    )


def _end_position(text: str) -> tuple[int, int]:
    lines = text.split("\n")
    return len(lines), len(lines[-1]) + 1


def _kind_before(toks: list[lark.Token]) -> str | None:
    for tok in reversed(toks[-6:]):
        if tok.type in _KIND_AFTER:
            return _KIND_AFTER[tok.type]
    return None


def _innermost_block(toks: list[lark.Token]) -> str | None:
    stack: list[str] = []
    last_kw = None
    for tok in toks:
        if tok.type in {"FLEET", "CONSTRAINTS", "TASK"}:
            last_kw = tok.type
        elif tok.type == "LBRACE":
            stack.append(last_kw or "")
        elif tok.type == "RBRACE" and stack:
            stack.pop()
    return stack[-1] if stack else None


def _open_brace_line(toks: list[lark.Token]) -> int | None:
    stack: list[int] = []
    for tok in toks:
        if tok.type == "LBRACE":
            stack.append(tok.line)
        elif tok.type == "RBRACE" and stack:
            stack.pop()
    return stack[-1] if stack else None


@lru_cache(maxsize=1)
def _parser() -> _Parser:
    return _Parser()


def parse(text: str, filename: str = "<input>") -> ParseResult:
    """Parse mission source. Never raises on bad input: syntax and lexical errors come back as
    CRF-E001 / CRF-E002 (too deep a nesting is CRF-E001), a number too large for a float as
    CRF-E103. A leading byte-order mark is ignored."""
    return _parser().parse(text, filename)
