"""Operator feedback: free text to high-priority constraints, checked against the KB's rules."""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field

from crf_compiler.context import ContextPackage, fmt_num
from crf_compiler.intent import Clarification, Intent, IntentConstraint

UAV_RE = r"(?P<uav>uav\s?\d+|the relay|the searcher|the inspector|the mapper|relay|searcher|inspector|mapper)"
OPS = {
    "above": ">=",
    "over": ">=",
    "higher than": ">=",
    "at least": ">=",
    "no lower than": ">=",
    "not below": ">=",
    "below": "<=",
    "under": "<=",
    "lower than": "<=",
    "at most": "<=",
    "no higher than": "<=",
    "not above": "<=",
}
RE_ALT = re.compile(
    UAV_RE
    + r"\s+(?:at\s+|flying\s+|fly\s+)?(?P<op>"
    + "|".join(sorted(OPS, key=len, reverse=True))
    + r")\s+(?P<n>\d+(?:\.\d+)?)\s*(?P<u>m|metres|meters|ft|feet|foot)\b"
)
RE_SCAN_ALT = re.compile(
    r"\b(?P<duty>search|scan|map|mapping|searching)\w*\s+(?:at|from|with)\s+"
    r"(?:an? altitude of\s+)?(?P<n>\d+(?:\.\d+)?)\s*(?P<u>m|metres|meters|ft|feet)\b"
)
RE_CLEARANCE = re.compile(
    r"(?:clearance (?:of )?(?:at least )?(?P<a>\d+(?:\.\d+)?)\s*m\b)|"
    r"(?:(?P<b>\d+(?:\.\d+)?)\s*m\s+(?:of\s+)?(?:clearance|away from (?:the )?(?:obstacles|buildings)))"
)
RE_DEADLINE = re.compile(
    r"\b(?:within|in under|in less than|deadline(?: of)?|finish (?:in|within)|done (?:in|within)|"
    r"no more than)\s+(?P<n>\d+(?:\.\d+)?)\s*(?P<u>min|mins|minutes|s|seconds|h|hours?)\b"
)
RE_PATTERN = re.compile(r"\b(spiral|lawnmower|lawn mower|zigzag|z shaped|perimeter)\b")
RE_MARGIN = re.compile(r"\b(?:by|margin(?: of)?|with a margin of)\s+(?P<n>\d+(?:\.\d+)?)\s*m\b")
RE_SEQUENTIAL = re.compile(
    r"\b(map everything first|one after the other|sequential(ly)?|"
    r"no pipelin\w*|do not pipeline|don't pipeline|finish mapping first)\b"
)
RE_PIPELINED = re.compile(r"\b(pipelin\w*|sector by sector|follow the mapper)\b")
ROLE_WORDS = {
    "relay": "relay",
    "searcher": "searcher",
    "inspector": "inspector",
    "mapper": "inspector",
}
DURATION_S = {
    "min": 60,
    "mins": 60,
    "minutes": 60,
    "s": 1,
    "seconds": 1,
    "h": 3600,
    "hour": 3600,
    "hours": 3600,
}
DEFAULT_OBJECT_MARGIN_M = 20.0


@dataclass(frozen=True, slots=True)
class FeedbackConflict:
    """Feedback that cannot hold together with the rules: the answer names the conflict."""

    message: str
    rule: str = ""

    def to_json(self) -> dict:
        return {"message": self.message, "rule": self.rule}


def _uav_id(word: str, facts) -> str | Clarification:
    w = word.replace("the ", "").replace(" ", "")
    if w.startswith("uav"):
        uid = "UAV" + w[3:]
        if uid not in facts.uav_ids:
            return Clarification(
                f"There is no {uid}; the fleet is {', '.join(facts.uav_ids)}.", word
            )
        return uid
    role = ROLE_WORDS[w]
    uid = facts.roles.get(role)
    if uid is None:
        return Clarification(f"No UAV has the role {role}; name the UAV (e.g. UAV3).", word)
    return uid


def _metres(n: str, unit: str, said: str) -> float | Clarification:
    if unit in ("ft", "feet", "foot"):
        return Clarification(f"Please give {said!r} in metres: the mission language uses m.", said)
    return float(n)


DEFAULT_REGION_MARGIN_M = 20.0  # an avoided sector or area, unless the operator gives one


def _avoid(clause: str, original: str, ctx, facts, source: str):
    from crf_compiler.grounding import RE_AVOID, normalise, resolve_place

    norm = normalise(clause)
    m = RE_AVOID.search(norm)
    rest = norm[m.end() :]
    orig_rest = original[m.end() :] if len(original) >= m.end() else rest
    if re.search(r"\bwind( zones?)?\b|\bgusts?\b", rest):
        return IntentConstraint(
            "avoid", value="wind_zones", amount=20.0, source=source, text=clause
        )
    r = resolve_place(orig_rest, ctx, facts, object_required=False)
    if r is None and re.search(r"\b(zone|disaster area|whole area)\b", rest):
        return IntentConstraint("avoid", value="zone", source=source, text=clause.strip())
    if r is None:
        r = resolve_place(orig_rest, ctx, facts, object_required=True)
    if r.question is not None:
        return r.question
    margin = RE_MARGIN.search(rest)
    amount = float(margin.group("n")) if margin else None
    if amount is None:
        # An operator who says "avoid" means keep well clear: a margin unless one is given.
        amount = DEFAULT_OBJECT_MARGIN_M if r.target.kind == "object" else DEFAULT_REGION_MARGIN_M
    return IntentConstraint(
        "avoid", value=r.target.region, amount=amount, source=source, text=clause.strip()
    )


def _clause_constraints(clause: str, original: str, ctx, facts, source: str) -> list:
    from crf_compiler.grounding import RE_AVOID, normalise

    norm = normalise(clause)
    out: list = []
    if RE_AVOID.search(norm):
        return [_avoid(clause, original, ctx, facts, source)]
    for m in RE_ALT.finditer(norm):
        uid = _uav_id(m.group("uav"), facts)
        h = _metres(m.group("n"), m.group("u"), m.group(0))
        if isinstance(uid, Clarification) or isinstance(h, Clarification):
            return [uid if isinstance(uid, Clarification) else h]
        out.append(
            IntentConstraint(
                "altitude", uav=uid, op=OPS[m.group("op")], amount=h, source=source, text=m.group(0)
            )
        )
    for m in RE_SCAN_ALT.finditer(norm):
        h = _metres(m.group("n"), m.group("u"), m.group(0))
        if isinstance(h, Clarification):
            return [h]
        duty = "search" if m.group("duty").startswith("search") else "map"
        if duty == "map" and m.group("duty") == "scan":
            duty = "all"
        out.append(
            IntentConstraint(
                "scan_altitude", applies_to=duty, amount=h, source=source, text=m.group(0)
            )
        )
    if (m := RE_CLEARANCE.search(norm)) is not None:
        out.append(
            IntentConstraint(
                "clearance",
                amount=float(m.group("a") or m.group("b")),
                source=source,
                text=m.group(0),
            )
        )
    if (m := RE_DEADLINE.search(norm)) is not None:
        seconds = float(m.group("n")) * DURATION_S[m.group("u")]
        out.append(IntentConstraint("deadline", amount=seconds, source=source, text=m.group(0)))
    if (m := RE_PATTERN.search(norm)) is not None:
        word = m.group(1)
        pattern = {"lawn mower": "lawnmower", "zigzag": "lawnmower", "z shaped": "lawnmower"}.get(
            word, word
        )
        scope = (
            "search"
            if re.search(r"\bsearch", norm)
            else "map"
            if re.search(r"\bmap", norm)
            else "all"
        )
        out.append(
            IntentConstraint(
                "pattern", value=pattern, applies_to=scope, source=source, text=m.group(0)
            )
        )
    if RE_SEQUENTIAL.search(norm):
        out.append(IntentConstraint("schedule", value="sequential", source=source, text=clause))
    elif RE_PIPELINED.search(norm) and source == "feedback":
        out.append(IntentConstraint("schedule", value="pipelined", source=source, text=clause))
    return out


def parse_constraints(text: str, ctx: ContextPackage, facts, source: str = "feedback"):
    """Every constraint or preference stated in the text, in order; a Clarification when a
    reference or unit cannot be resolved."""
    from crf_compiler.grounding import split_clauses

    found: list[IntentConstraint] = []
    for clause in split_clauses(text):
        for item in _clause_constraints(clause, clause, ctx, facts, source):
            if isinstance(item, Clarification):
                return item
            found.append(item)
    return found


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
