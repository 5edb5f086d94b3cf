"""GBNF (llama.cpp) to python-lark translation, so the GBNF twin can be checked with lark."""

from __future__ import annotations

import json
import re

_TOKEN = re.compile(
    r"""
    (?P<ws>[ \t]+|\#[^\n]*)
  | (?P<nl>\n)
  | (?P<define>::=)
  | (?P<name>[a-zA-Z][a-zA-Z0-9-]*)
  | (?P<string>"(?:[^"\\]|\\.)*")
  | (?P<cls>\[(?:[^\]\\]|\\.)*\])
  | (?P<rep>\{\s*\d+\s*(?:,\s*\d*\s*)?\})
  | (?P<op>[()|?*+.])
    """,
    re.VERBOSE,
)


class GbnfError(ValueError):
    """The GBNF text is malformed; the message gives the line."""


def gbnf_to_lark(text: str) -> str:
    """Translate a GBNF grammar to a python-lark grammar with the same language.

    Rules stay rules (`root` becomes `start`, dashes become underscores), character classes
    become inline regular expressions and `{m,n}` becomes lark's `~ m..n`.
    """
    out: list[str] = []
    line = 1
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise GbnfError(f"GBNF line {line}: cannot read {text[pos : pos + 20]!r}")
        pos = m.end()
        kind, value = m.lastgroup, m.group()
        if kind == "ws":
            continue
        if kind == "nl":
            line += 1
            if not _continues(text, pos):
                out.append("\n")
            continue
        out.append(_translate(kind, value, line))
    return " ".join(out).replace(" \n ", "\n").strip() + "\n"


def _continues(text: str, pos: int) -> bool:
    """A newline continues the rule unless the next line starts a new one (`name ::=`)."""
    rest = text[pos:].lstrip(" \t")
    if not rest or rest.startswith(("\n", "#")):
        return False
    return re.match(r"[a-zA-Z][a-zA-Z0-9-]*\s*::=", rest) is None


def _translate(kind: str | None, value: str, line: int) -> str:
    if kind == "define":
        return ":"
    if kind == "name":
        return "start" if value == "root" else value.replace("-", "_")
    if kind == "string":
        return json.dumps(json.loads(value))
    if kind == "cls":
        return "/" + value.replace("/", "\\/") + "/"
    if kind == "rep":
        lo, _, hi = value.strip("{} ").partition(",")
        if not _:
            return f"~ {int(lo)}"
        if not hi.strip():
            raise GbnfError(f"GBNF line {line}: open repetition {value} is not bounded")
        return f"~ {int(lo)}..{int(hi)}"
    if kind == "op":
        if value == ".":
            return r"/[^\n]/"
        return value
    raise GbnfError(f"GBNF line {line}: unexpected {value!r}")
