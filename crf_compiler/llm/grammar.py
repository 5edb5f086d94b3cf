"""The generation grammar (Lark and its GBNF twin), read from the installed `dsl` package."""

from __future__ import annotations

import functools
from importlib import resources

import lark

from crf_compiler.llm.base import GenerationGrammar

LARK_FILE = "grammar/mission_gen.lark"
GBNF_FILE = "grammar/mission.gbnf"


def _read(name: str) -> str:
    return resources.files("dsl").joinpath(name).read_text(encoding="utf-8")


@functools.cache
def generation_grammar() -> GenerationGrammar:
    """Both texts of the generation grammar, as shipped."""
    return GenerationGrammar(lark=_read(LARK_FILE), gbnf=_read(GBNF_FILE))


@functools.cache
def generation_parser() -> lark.Lark:
    """A python-lark recogniser for the generation grammar (Earley: whitespace is explicit)."""
    return lark.Lark(generation_grammar().lark, parser="earley", lexer="dynamic")


def in_generation_language(text: str) -> bool:
    """Whether `text` is a sentence of the generation grammar (canonical layout, bounded)."""
    try:
        generation_parser().parse(text)
    except lark.exceptions.LarkError:
        return False
    return True
