"""Diagnostics as values: one data model, a human renderer and a JSON renderer."""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from dsl.codes import CODES, severity_of
from dsl.span import Span


@dataclass(frozen=True, slots=True)
class Related:
    message: str
    span: Span

    def to_json(self) -> dict:
        return {"message": self.message, "span": self.span.to_json()}


@dataclass(frozen=True, slots=True)
class Counterexample:
    """What the verifier found: when, where, the measured value against its limit."""

    t_s: float | None = None
    window_s: tuple[float, float] | None = None
    positions: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)
    value: float | None = None
    limit: float | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict:
        out: dict[str, Any] = {}
        if self.t_s is not None:
            out["t_s"] = round(self.t_s, 3)
        if self.window_s is not None:
            out["window_s"] = [round(self.window_s[0], 3), round(self.window_s[1], 3)]
        if self.positions:
            out["positions"] = {
                k: [round(float(c), 3) for c in v] for k, v in sorted(self.positions.items())
            }
        if self.value is not None:
            out["value"] = round(self.value, 3)
        if self.limit is not None:
            out["limit"] = round(self.limit, 3)
        out.update(self.extra)
        return out


@dataclass(frozen=True, slots=True)
class Diagnostic:
    code: str
    message: str
    span: Span | None = None
    related: tuple[Related, ...] = ()
    hint: str | None = None
    counterexample: Counterexample | None = None
    severity: str = ""

    def __post_init__(self) -> None:
        if self.code not in CODES:
            raise ValueError(f"unknown diagnostic code {self.code}")
        if not self.severity:
            object.__setattr__(self, "severity", severity_of(self.code))

    @property
    def is_error(self) -> bool:
        return self.severity == "error"

    def to_json(self) -> dict:
        out: dict[str, Any] = {
            "code": self.code,
            "severity": self.severity,
            "message": self.message,
            "span": self.span.to_json() if self.span else None,
        }
        if self.related:
            out["related"] = [r.to_json() for r in self.related]
        if self.counterexample is not None:
            out["counterexample"] = self.counterexample.to_json()
        if self.hint:
            out["hint"] = self.hint
        return out


def sort_key(d: Diagnostic) -> tuple:
    s = d.span
    return (s.file if s else "", s.line if s else 0, s.column if s else 0, d.code, d.message)


def has_errors(diagnostics: Iterable[Diagnostic]) -> bool:
    return any(d.is_error for d in diagnostics)


def render_human(d: Diagnostic, source: str | None = None) -> str:
    """ruff-style: `file:line:col: CODE message`, the source line, a caret under the span."""
    lines = []
    if d.span is not None:
        where = f"{d.span.file}:{d.span.line}:{d.span.column}: "
    else:
        where = ""
    lines.append(f"{where}{d.code} [{d.severity}] {d.message}")
    if d.span is not None and source is not None:
        lines.extend(_snippet(source, d.span))
    for r in d.related:
        lines.append(f"  note: {r.span.file}:{r.span.line}:{r.span.column}: {r.message}")
        if source is not None and r.span.file == (d.span.file if d.span else r.span.file):
            lines.extend("    " + s for s in _snippet(source, r.span))
    if d.counterexample is not None:
        lines.append("  counterexample: " + _describe_counterexample(d.counterexample))
    if d.hint:
        lines.append(f"  hint: {d.hint}")
    return "\n".join(lines)


def _snippet(source: str, span: Span) -> list[str]:
    # Lines as the parser counts them: `\n` only (splitlines would also split at \f, \r, ...).
    src_lines = source.removeprefix("\ufeff").split("\n")
    if not 1 <= span.line <= len(src_lines):
        return []
    # A control character (\r, \f, a tab, an escape sequence) would move the cursor or drive the
    # terminal: each is shown as one space, which also keeps the caret under the span.
    text = "".join(c if c.isprintable() else " " for c in src_lines[span.line - 1].rstrip("\r"))
    width = len(str(span.line))
    if span.end_line == span.line:
        length = max(1, span.end_column - span.column)
    else:
        length = max(1, len(text) - span.column + 1)
    caret = " " * (span.column - 1) + "^" * length
    return [f"  {span.line:>{width}} | {text}", f"  {'':>{width}} | {caret}"]


def _describe_counterexample(c: Counterexample) -> str:
    parts = []
    if c.t_s is not None:
        parts.append(f"t = {c.t_s:.1f} s")
    if c.window_s is not None:
        parts.append(f"window {c.window_s[0]:.1f}-{c.window_s[1]:.1f} s")
    if c.value is not None and c.limit is not None:
        parts.append(f"value {c.value:.1f} vs limit {c.limit:.1f}")
    for uav, p in sorted(c.positions.items()):
        parts.append(f"{uav} at ({p[0]:.1f}, {p[1]:.1f}, {p[2]:.1f})")
    return ", ".join(parts)


def render_json(diagnostics: Iterable[Diagnostic]) -> str:
    return strict_json([d.to_json() for d in diagnostics])


def strict_json(data: Any, indent: int | None = 2) -> str:
    """JSON that every parser accepts: a non-finite number (a NaN or infinite measurement) is
    written as null, never as the `NaN` / `Infinity` that json.dumps writes by default."""
    return json.dumps(_finite(data), indent=indent, allow_nan=False, default=_real)


def _finite(data: Any) -> Any:
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, Mapping):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [_finite(v) for v in data]
    return data


def _real(obj: Any) -> Any:
    """numpy scalars and the like: a real number becomes a float (or null when not finite)."""
    if isinstance(obj, numbers.Integral):
        return int(obj)
    if isinstance(obj, numbers.Real):
        return _finite(float(obj))
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")
