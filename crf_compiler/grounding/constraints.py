"""The constraint parser: an utterance's or feedback's words to IntentConstraints (altitudes,
avoided places, margins, deadlines, patterns, schedule), or a question when unclear."""

from __future__ import annotations

import re
from dataclasses import dataclass

from crf_compiler.grounding.context import ContextPackage
from crf_compiler.grounding.intent import Clarification, IntentConstraint
from crf_compiler.grounding.places import resolve_place
from crf_compiler.grounding.text import RE_AVOID, normalise, split_clauses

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


RE_KEEP_DISTANCE = re.compile(
    r"\b(?:(?:keep|stay|remain|hold|fly)\s+(?:at least\s+|a minimum of\s+|a\s+|some\s+)?"
    r"(?P<a>\d+(?:\.\d+)?)\s*(?:m|metres|meters)\s+(?:away\s+)?(?:from|clear of|off|of)|"
    r"no closer than\s+(?P<b>\d+(?:\.\d+)?)\s*(?:m|metres|meters)\s+(?:to|from)|"
    r"(?:a|an)\s+(?P<c>\d+(?:\.\d+)?)\s*(?:m|metres|meters)\s+(?:buffer|margin|keep out)\s+"
    r"(?:around|from|of))\s+(?P<rest>.+)"
)
RE_GENERIC = re.compile(r"(?:the\s+)?(?:obstacles|buildings|everything|structures)\b")


def _keep_distance(norm: str, clause: str, ctx, facts, source: str):
    """`keep at least 80 m from the hospital` -> a keep-out of 80 m around that place."""
    m = RE_KEEP_DISTANCE.search(norm)
    if m is None or RE_GENERIC.match(m.group("rest")):
        return None
    r = resolve_place(m.group("rest"), ctx, facts, object_required=True)
    if r.question is not None:
        return r.question
    amount = float(m.group("a") or m.group("b") or m.group("c"))
    return IntentConstraint(
        "avoid", value=r.target.region, amount=amount, source=source, text=clause.strip()
    )


def _clause_constraints(clause: str, original: str, ctx, facts, source: str) -> list:
    norm = normalise(clause)
    out: list = []
    kept = _keep_distance(norm, clause, ctx, facts, source)
    if kept is not None:
        return [kept]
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
    found: list[IntentConstraint] = []
    for clause in split_clauses(text):
        for item in _clause_constraints(clause, clause, ctx, facts, source):
            if isinstance(item, Clarification):
                return item
            found.append(item)
    return found
