"""Who flies: how many drones the operator asks for, the relay's altitude words, and the
question to ask when the request is beyond what the fleet carries."""

from __future__ import annotations

import re
from dataclasses import dataclass

from crf_compiler.grounding.intent import Clarification, IntentConstraint
from crf_compiler.grounding.text import RE_HIGH_RELAY, normalise, split_clauses

NUMBERS = {"one": 1, "a single": 1, "a": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6}
NUMBERS.update({"a pair of": 2, "a pair": 2, "a couple of": 2, "both": 2, "both the": 2})
UNIT = r"(?:drones?|uavs?|aircraft|quadcopters?|copters?|units?|of (?:them|the drones|our drones))"
RE_COUNT = re.compile(
    r"\b(?P<n>\d+|one|two|three|four|five|six|a single|a pair of|a couple of|both the|both|a)"
    r"\s+(?:more\s+)?" + UNIT + r"\b"
)
RE_PAIR = re.compile(r"\b(?:send |use |with )?a pair\b")
RE_ALL = re.compile(
    r"\b(all of them|all (?:the |our |three |\d+ )?(?:drones|uavs)|the whole fleet|"
    r"the entire fleet|every (?:drone|uav)|everyone)\b"
)
RE_RELAY_CLAUSE = re.compile(r"\b(relay\w*|comms|communications?|radio|link)\b")
HIGH_RELAY_MARGIN_M = 5.0  # a "high" relay flies this far under the lower of ceiling and band


@dataclass(frozen=True, slots=True)
class Team:
    """The drones the words ask for: field UAVs on the task (None: not said) and the words."""

    count: int | None = None
    words: str = ""
    whole_fleet: bool = False


def requested_team(utterance: str) -> Team:
    """The field UAV count: numbers outside the relay's clause ("two drones", "a pair",
    "all of them"); a relay clause's "another drone" / "the third one" is the relay."""
    for clause in split_clauses(utterance):
        norm = normalise(clause)
        if RE_RELAY_CLAUSE.search(norm) and not re.search(r"\b(send|search|map|inspect)", norm):
            continue  # "have another drone provide a relay": that drone is the relay
        if (m := RE_ALL.search(norm)) is not None:
            return Team(None, m.group(0), whole_fleet=True)
        if (m := RE_COUNT.search(norm)) is not None:
            raw = m.group("n")
            n = int(raw) if raw.isdigit() else NUMBERS[raw]
            return Team(n, m.group(0))
        if (m := RE_PAIR.search(norm)) is not None:
            return Team(2, m.group(0).strip())
    return Team()


def _field_fleet(kb) -> list[tuple[str, object]]:
    fleet = getattr(kb, "fleet", None) or {}
    return [(uid, s) for uid, s in sorted(fleet.items()) if getattr(s, "role", "") != "relay"]


def _carriers(kb, sensor: str) -> list[str]:
    return [uid for uid, s in _field_fleet(kb) if s.has(sensor)]


def team_constraint(
    team: Team, task_type: str, kb, ground_known: bool
) -> IntentConstraint | Clarification | None:
    """The `team` constraint for this task, or one question when the fleet cannot do it."""
    field = _field_fleet(kb)
    if team.whole_fleet:
        return IntentConstraint("team", amount=float(len(field)), text=team.words)
    n = team.count
    if n is None:
        return None
    roster = ", ".join(f"{uid} ({s.role}, {'/'.join(s.payload)})" for uid, s in field)
    if n > len(field):
        return Clarification(
            f"You asked for {n} drones on the task, but the fleet has {len(field)} field UAVs "
            f"({roster}) and one more must relay the link to the base (rule 3). Should "
            f"{len(field)} drones do it?",
            team.words,
            (f"{len(field)} drones", "1 drone"),
        )
    if task_type == "map" and n > len(_carriers(kb, "scene")):
        cams = ", ".join(_carriers(kb, "scene")) or "none"
        return Clarification(
            f"Only {cams} carries the mapping camera, so {n} drones cannot all map. Should one "
            "drone map, or should the other search the mapped ground with infrared?",
            team.words,
            ("map with one drone", "map and search"),
        )
    if task_type in ("search", "map_and_search") and n == 1 and not ground_known:
        return Clarification(
            "A low search needs mapped ground first (rule 2), so it takes two drones: one maps "
            "with the camera, one searches with infrared. Is that fine, or should one drone "
            "only inspect a point?",
            team.words,
            ("two drones: map and search", "one drone: inspect"),
        )
    return IntentConstraint("team", amount=float(n), text=team.words)


def relay_altitude(utterance: str, kb, ceiling_m: float) -> IntentConstraint | None:
    """A `relay_altitude` constraint for "a high-altitude relay": the top of the relay's
    duty band, under the area's ceiling."""
    relay_clauses = [normalise(c) for c in split_clauses(utterance)]
    found = [RE_HIGH_RELAY.search(c) for c in relay_clauses if RE_RELAY_CLAUSE.search(c)]
    m = next((f for f in found if f is not None), None)
    if m is None:
        return None
    top = ceiling_m
    for spec in (getattr(kb, "fleet", None) or {}).values():
        if getattr(spec, "role", "") == "relay" and getattr(spec, "duty_band_m", None):
            top = min(top, float(spec.duty_band_m[1]))
    amount = min(top, ceiling_m - HIGH_RELAY_MARGIN_M)
    return IntentConstraint("relay_altitude", amount=amount, text=m.group(0))
