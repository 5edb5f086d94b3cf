"""The mission language: grammar, AST, parser, formatter and diagnostics."""

from dsl.diagnostics import Counterexample, Diagnostic, Related
from dsl.parser import ParseResult, grammar_text, parse
from dsl.span import Span

__all__ = [
    "Counterexample",
    "Diagnostic",
    "ParseResult",
    "Related",
    "Span",
    "grammar_text",
    "parse",
]

from dsl.formatter import format_program  # noqa: E402

__all__ += ["format_program"]
