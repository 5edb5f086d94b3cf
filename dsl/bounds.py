"""What the grammar accepts but a program may not hold: checked on the parse tree, before the AST.

- Nesting. The one recursive rule is `center of REGION` (a point inside a region inside a
  point...). The AST builder, the formatter and the verifier all walk it recursively, so a
  deep chain would end in RecursionError; more than MAX_CENTER_NESTING levels is CRF-E001.
  MAX_TREE_DEPTH is a backstop for any recursive rule the grammar may gain later.
- Numbers. The grammar's NUMBER has no exponent, but 309 digits already overflow a float to
  infinity; a non-finite value never reaches the AST: CRF-E103 at the number.

The walk is iterative (an explicit stack), so it is safe at any depth.
"""

from __future__ import annotations

import math

from lark import Token, Tree

from dsl.diagnostics import Diagnostic
from dsl.span import Span

MAX_CENTER_NESTING = 32
MAX_TREE_DEPTH = 256


def check_tree(tree: Tree, filename: str) -> Diagnostic | None:
    """The first problem in source order, or None."""
    stack: list[tuple[Tree | Token, int, int]] = [(tree, 1, 0)]  # node, depth, center nesting
    while stack:
        node, depth, centers = stack.pop()
        if isinstance(node, Token):
            if node.type == "NUMBER" and not math.isfinite(float(node)):
                return _number_out_of_range(node, filename)
            continue
        if node.data == "center_p":
            centers += 1
            if centers > MAX_CENTER_NESTING:
                return _too_deep(
                    node,
                    filename,
                    len("center"),
                    f"`center of` is nested more than {MAX_CENTER_NESTING} levels deep",
                    "give the point as coordinates `(x, y)` instead",
                )
        if depth > MAX_TREE_DEPTH:
            return _too_deep(
                node, filename, 1, f"the program nests more than {MAX_TREE_DEPTH} levels deep", None
            )
        # Children pushed in reverse, so they are visited (and reported) in source order.
        stack.extend((child, depth + 1, centers) for child in reversed(node.children))
    return None


def _number_out_of_range(tok: Token, filename: str) -> Diagnostic:
    span = Span(tok.line, tok.column, tok.end_line, tok.end_column, filename)
    digits = len(str(tok).lstrip("-").split(".")[0])
    return Diagnostic(
        "CRF-E103",
        f"a number with {digits} digits before the point is outside "
        "the range of numbers (about 1.8e308)",
        span,
        hint="check the number for a typo",
    )


def _too_deep(node: Tree, filename: str, width: int, message: str, hint: str | None) -> Diagnostic:
    meta = node.meta
    # Where the limit was crossed (the keyword), not the whole, possibly huge, nested text.
    span = Span(meta.line, meta.column, meta.line, meta.column + width, filename)
    return Diagnostic("CRF-E001", message, span, hint=hint)
