"""Operator feedback: free text to high-priority constraints, checked against the KB's rules.

Entry point: `apply_feedback(intent, text, context, facts, kb)`."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field

from crf_compiler.grounding.constraints import FeedbackConflict, parse_constraints
from crf_compiler.grounding.context import fmt_num
from crf_compiler.grounding.intent import Clarification, Intent, IntentConstraint

# --- conflicts with the rules ---------------------------------------------------------


def _limit(kb, name: str, default: float) -> float:
    limits = getattr(kb, "limits", None)
    value = getattr(limits, name, None)
    return float(value) if isinstance(value, int | float) else default


def find_conflict(intent: Intent, new: list[IntentConstraint], ctx, kb) -> FeedbackConflict | None:
    """A new constraint that cannot hold with the KB rules, the scene or the intent itself."""
    scene = ctx.scene
    ceiling = float(scene.area.ceiling_m)
    transit = _limit(kb, "safe_transit_altitude_m", 60.0)
    all_known = bool(scene.known.obstacles)
    merged = [c for c in intent.constraints if c not in new] + new
    for c in new:
        if c.kind == "altitude" and c.op == ">=" and c.amount > ceiling:
            return FeedbackConflict(
                f"{c.describe()} cannot hold: the ceiling of the operating area is "
                f"{fmt_num(ceiling)} m (rule 6)",
                "rule 6",
            )
        if c.kind == "altitude" and c.op == "<=" and c.amount < transit and not all_known:
            return FeedbackConflict(
                f"{c.describe()} cannot hold: {c.uav} must cross unmapped ground to reach the "
                f"zone, and no UAV may fly below the safe transit altitude ({fmt_num(transit)} m) "
                "over unmapped ground (rule 2)",
                "rule 2",
            )
        if c.kind == "avoid" and c.value in ("zone", "area"):
            return FeedbackConflict(
                f"{c.describe()} cannot hold with the mission: the task is in the {c.value}",
                "objective",
            )
        if c.kind == "avoid" and c.value == intent.spatial_context.region:
            return FeedbackConflict(
                f"{c.describe()} contradicts the task, which is about {c.value}; "
                "say which part to keep",
                "intent",
            )
        if c.kind == "scan_altitude" and c.amount > ceiling:
            return FeedbackConflict(
                f"{c.describe()} is above the ceiling ({fmt_num(ceiling)} m, rule 6)", "rule 6"
            )
    return _bound_conflict(merged)


def _bound_conflict(constraints: list[IntentConstraint]) -> FeedbackConflict | None:
    lows: dict[str, IntentConstraint] = {}
    highs: dict[str, IntentConstraint] = {}
    for c in constraints:
        if c.kind != "altitude":
            continue
        book = lows if c.op == ">=" else highs
        prev = book.get(c.uav)
        if prev is None or (c.amount > prev.amount if c.op == ">=" else c.amount < prev.amount):
            book[c.uav] = c
    for uav, low in lows.items():
        high = highs.get(uav)
        if high is not None and low.amount > high.amount:
            return FeedbackConflict(
                f"{low.describe()} and {high.describe()} contradict each other", "constraints"
            )
    return None


@dataclass(frozen=True, slots=True)
class FeedbackOutcome:
    """What one piece of operator feedback did."""

    text: str
    added: tuple[IntentConstraint, ...] = ()
    conflict: FeedbackConflict | None = None
    clarification: Clarification | None = None
    changes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def honoured(self) -> bool:
        return self.conflict is None and self.clarification is None and bool(self.added)

    def to_json(self) -> dict:
        return {
            "text": self.text,
            "constraints": [c.describe() for c in self.added],
            "conflict": self.conflict.to_json() if self.conflict else None,
            "clarification": self.clarification.to_json() if self.clarification else None,
            "changes": list(self.changes),
        }


def apply_feedback(intent: Intent, text: str, ctx, facts, kb) -> tuple[Intent, FeedbackOutcome]:
    """Turn feedback into high-priority constraints on the intent; the intent is unchanged
    when the feedback asks something unclear or conflicts with the rules."""
    parsed = parse_constraints(text, ctx, facts, source="feedback")
    if isinstance(parsed, Clarification):
        return intent, FeedbackOutcome(text, clarification=parsed)
    if not parsed:
        q = Clarification(
            "I could not turn this feedback into a constraint; say e.g. `avoid sector B`, "
            "`keep UAV3 above 80 m` or `use a spiral`.",
            text,
        )
        return intent, FeedbackOutcome(text, clarification=q)
    conflict = find_conflict(intent, parsed, ctx, kb)
    if conflict is not None:
        return intent, FeedbackOutcome(text, tuple(parsed), conflict=conflict)
    return intent.with_constraints(tuple(parsed)), FeedbackOutcome(text, tuple(parsed))


def program_diff(before: str, after: str) -> tuple[str, ...]:
    """The changed lines between two programs (`- old`, `+ new`)."""
    out = []
    for line in difflib.unified_diff(before.splitlines(), after.splitlines(), lineterm="", n=0):
        if line.startswith(("---", "+++", "@@")):
            continue
        out.append(line)
    return tuple(out)
