"""The verifier's report: verdict, sorted diagnostics, stats, provisional legs and coverage."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from dsl.diagnostics import Diagnostic, sort_key
from dsl.span import Span


@dataclass(frozen=True, slots=True)
class ProvisionalLeg:
    """A run of provisional segments of one UAV: re-routed after mapping, re-verified before flown."""

    uav: str
    start_s: float
    end_s: float
    span: Span | None = None

    def to_json(self) -> dict:
        out: dict[str, Any] = {
            "uav": self.uav,
            "window_s": [round(self.start_s, 3), round(self.end_s, 3)],
        }
        if self.span is not None:
            out["span"] = self.span.to_json()
        return out


@dataclass(frozen=True, slots=True)
class CoverageResult:
    """One cover objective: the fraction achieved of the flyable part of its region."""

    label: str
    sensor: str
    required: float
    achieved: float
    region_area_m2: float
    flyable_area_m2: float
    excluded_area_m2: float
    excluded: dict[str, float] = field(default_factory=dict)  # why -> m2
    cell_m: float = 2.0

    def to_json(self) -> dict:
        return {
            "region": self.label,
            "sensor": self.sensor,
            "required": round(self.required, 4),
            "achieved": round(self.achieved, 4),
            "region_area_m2": round(self.region_area_m2, 1),
            "flyable_area_m2": round(self.flyable_area_m2, 1),
            "excluded_area_m2": round(self.excluded_area_m2, 1),
            "excluded": {k: round(v, 1) for k, v in sorted(self.excluded.items())},
            "cell_m": self.cell_m,
        }


def verdict_of(diagnostics: tuple[Diagnostic, ...]) -> str:
    """Any error: invalid; else any unknown (U901): unknown; else valid. Warnings never count."""
    if any(d.severity == "error" for d in diagnostics):
        return "invalid"
    if any(d.severity == "unknown" for d in diagnostics):
        return "unknown"
    return "valid"


@dataclass(frozen=True)
class Report:
    verdict: str
    diagnostics: tuple[Diagnostic, ...]
    stats: dict[str, float]
    mission: str = ""
    provisional: tuple[ProvisionalLeg, ...] = ()
    coverage: tuple[CoverageResult, ...] = ()

    @classmethod
    def make(cls, diagnostics, stats, mission="", provisional=(), coverage=()) -> Report:
        """Sort the diagnostics deterministically and derive the verdict."""
        diags = tuple(sorted(diagnostics, key=_full_key))
        return cls(
            verdict_of(diags), diags, dict(stats), mission, tuple(provisional), tuple(coverage)
        )

    @property
    def errors(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if d.is_error)

    def codes(self) -> list[str]:
        """The diagnostic codes in report order (handy in tests)."""
        return [d.code for d in self.diagnostics]

    def to_json(self) -> dict:
        """The `crf check --format json` document (verdict, mission, diagnostics, stats, ...)."""
        return {
            "verdict": self.verdict,
            "mission": self.mission,
            "diagnostics": [d.to_json() for d in self.diagnostics],
            "stats": {
                k: (round(v, 3) if isinstance(v, float) else v) for k, v in self.stats.items()
            },
            "provisional": [p.to_json() for p in self.provisional],
            "coverage": [c.to_json() for c in self.coverage],
        }

    def dumps(self) -> str:
        return json.dumps(self.to_json(), indent=2) + "\n"


def _full_key(d: Diagnostic) -> tuple:
    cex = d.counterexample
    t = cex.t_s if cex is not None and cex.t_s is not None else -1.0
    return (*sort_key(d), t)
