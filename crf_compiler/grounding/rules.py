"""Rules-based intent grounding: an utterance, its marks and the scene to an Intent, or a question.

Entry point: `RulesGrounder(kb).ground(context)`."""

from __future__ import annotations

import logging
import re

from crf_compiler.grounding.constraints import FeedbackConflict, parse_constraints
from crf_compiler.grounding.context import ContextPackage, fmt_point
from crf_compiler.grounding.intent import (
    Clarification,
    Intent,
    IntentConstraint,
    SpatialContext,
    Target,
    intent_from_xml,
)
from crf_compiler.grounding.places import (
    resolve_place,
    resolve_vicinity,
    scene_facts,
    sector_mismatch,
)
from crf_compiler.grounding.team import relay_altitude, requested_team, team_constraint
from crf_compiler.grounding.text import (
    RE_AVOID,
    RE_CAMERA,
    RE_NOT_SEARCH,
    RE_ONLY,
    RE_RELAY_LINK,
    RE_THERMAL,
    RE_URGENT,
    normalise,
    split_clauses,
)

log = logging.getLogger(__name__)

RE_MAP = re.compile(r"\b(map|maps|mapping|survey|surveying|reconnaissance|recon|chart)\b")
RE_SEARCH = re.compile(
    r"\b(search|searching|find|locate|look for|looking for|hunt for|survivors?|victims?|"
    r"casualties|people|anyone|trapped)\b"
)
RE_INSPECT = re.compile(
    r"\b(inspect|inspection|orbit|circle around|examine|investigate|take a look at|look over)\b"
)
RE_INSPECT_WEAK = re.compile(r"\b(check|look at|assess)\b")  # inspect unless a search is asked
RE_RELAY_TASK = re.compile(r"\b(station|relay|comms|communications)\b")
RE_HIGH = re.compile(r"\b(high priority|top priority)\b")
RE_LOW = re.compile(r"\b(low priority|when possible|no rush)\b")
RE_PRONOUN = re.compile(r"\b(there|same area|that area|the same place|it)\b")
RE_KEEP_OFF = re.compile(
    r"\b(keep|stay|remain|hold|no closer than)\b.*\d\s*m\b.*\b(from|of|to|around)\b"
)
RE_RELAY_ONLY = re.compile(r"\b(relay|comms|communications?|link)\b")
RE_FIELD_VERB = re.compile(r"\b(send|search|map|inspect|check|find|look|survey|photograph)")


# --- grounding ------------------------------------------------------------------------


def task_type_of(text: str) -> str | None:
    """The task type the words ask for, or None; `no search` / `just map it` exclude."""
    t = RE_NOT_SEARCH.sub(" ", normalise(text))
    has_map = RE_MAP.search(t) is not None or RE_CAMERA.search(t) is not None
    search = RE_SEARCH.search(t) is not None
    inspect = RE_INSPECT.search(t) is not None or (
        RE_INSPECT_WEAK.search(t) is not None and not search
    )
    if has_map and RE_ONLY.search(t):
        return "map"
    if inspect and not has_map:
        return "inspect"
    if has_map and search:
        return "map_and_search"
    if has_map:
        return "map"
    if search or RE_THERMAL.search(t):
        return "search"
    if RE_RELAY_TASK.search(t):
        return "relay"
    return None


def _priority(t: str) -> str:
    if RE_HIGH.search(t) or RE_URGENT.search(t):
        return "high"
    if RE_LOW.search(t):
        return "low"
    return "normal"


def _task_clause(clause: str) -> bool:
    """A clause that says what the task is (not where to stay away, not the relay's job)."""
    c = normalise(clause)
    if RE_AVOID.search(c) or RE_KEEP_OFF.search(c):
        return False
    return not (RE_RELAY_ONLY.search(c) and not RE_FIELD_VERB.search(c))


def _task_text(utterance: str) -> str:
    """The utterance without its avoid, keep-off and relay clauses."""
    kept = [c for c in split_clauses(utterance) if _task_clause(c)]
    return " , ".join(kept or split_clauses(utterance))


def _previous_context(ctx: ContextPackage) -> SpatialContext | None:
    for turn in reversed(ctx.dialogue_history):
        if turn.intent_xml:
            try:
                return intent_from_xml(turn.intent_xml).spatial_context
            except ValueError:
                log.warning("dialogue history: an unreadable intent was skipped")
    return None


def _default_target(ctx: ContextPackage, task_type: str, text: str):
    if task_type == "relay":
        return Target("area", region="zone", label="the disaster zone"), "the disaster zone"
    if RE_PRONOUN.search(normalise(text)):
        prev = _previous_context(ctx)
        if prev is not None:
            return Target("region", label=prev.description, region=prev.region), prev.description
    return Target("zone", label="the disaster zone", region="zone"), "the disaster zone"


def _place(task_type: str, task_text: str, ctx, facts):
    """The task's target and its description, or a question."""
    r = None
    if task_type != "inspect":
        r = resolve_vicinity(task_text, ctx, facts)
    if r is None:
        r = resolve_place(task_text, ctx, facts, object_required=task_type == "inspect")
    if r is not None and r.question is not None:
        return r.question
    if r is None:
        return _default_target(ctx, task_type, task_text)
    return r.target, r.target.label or r.target.region


def _shape(task_type: str, target: Target, text: str) -> tuple[str, Target, list]:
    """A landmark goal made concrete: urgent heat goals go straight there (an infrared
    orbit, no mapping first); other searches cover the ground around it; camera goals
    at a landmark are an orbit with the camera."""
    t = normalise(text)
    urgent = RE_URGENT.search(t) is not None
    extra: list[IntentConstraint] = []
    at_landmark = target.kind == "object" or (target.kind == "point" and urgent)
    if task_type in ("search", "map_and_search") and at_landmark:
        if urgent:
            heat = (RE_THERMAL.search(t) or RE_SEARCH.search(t)).group(0)
            extra.append(IntentConstraint("use_thermal_imaging", text=heat))
            return "inspect", target, extra
        c = target.coordinates
        return (
            task_type,
            Target("point", label=f"around {target.label}", coordinates=c, region=fmt_point(c)),
            extra,
        )
    if task_type == "map" and target.kind == "object":
        cam = (RE_CAMERA.search(t) or RE_MAP.search(t)).group(0)
        return "inspect", target, [IntentConstraint("use_scene_camera", text=cam)]
    return task_type, target, extra


def _sensor_constraints(task_type: str, task_text: str, team) -> list[IntentConstraint]:
    t = normalise(task_text)
    out = []
    if (m := RE_THERMAL.search(RE_NOT_SEARCH.sub(" ", t))) is not None:
        out.append(IntentConstraint("use_thermal_imaging", text=m.group(0)))
    if task_type == "inspect" and isinstance(team, IntentConstraint) and team.amount >= 2:
        # two at a landmark: complementary sensors, the camera and the infrared
        out += [
            IntentConstraint("use_thermal_imaging", text=team.text),
            IntentConstraint("use_scene_camera", text=team.text),
        ]
    elif task_type == "inspect" and (m := RE_CAMERA.search(t)) is not None:
        out.append(IntentConstraint("use_scene_camera", text=m.group(0)))
    return out


ASK_TASK = Clarification(
    "I could not tell the task: should the swarm map, search, inspect an object, "
    "or keep a relay link?",
    "",
    ("map", "search", "inspect", "relay"),
)
ASK_RELAY = Clarification(
    "A relay serves the UAVs doing a task; which task should it support: mapping, "
    "a search or an inspection (and where)?",
    "",
    ("map", "search", "inspect"),
)


class RulesGrounder:
    """The deterministic grounder of the offline backend (implements planning.backend.Grounder)."""

    name = "rules"

    def __init__(self, kb=None):
        self.kb = kb

    def ground(self, ctx: ContextPackage) -> Intent | Clarification:
        """Ground the latest utterance; ask instead of guessing."""
        utterance = ctx.latest_utterance.strip()
        if not utterance:
            return Clarification("What should the swarm do?")
        facts = scene_facts(ctx.scene, self.kb)
        task_text = _task_text(utterance)
        task_type = task_type_of(task_text)
        if task_type is None and task_type_of(utterance) == "relay":
            task_type = "relay"  # only a relay was asked for
        if task_type in (None, "relay"):
            ask = ASK_TASK if task_type is None else ASK_RELAY
            return Clarification(ask.question, utterance, ask.options)
        placed = _place(task_type, task_text, ctx, facts)
        if isinstance(placed, Clarification):
            return placed
        target, description = placed
        if task_type == "inspect" and target.kind not in ("object", "point", "region"):
            return Clarification("Which object or point should be inspected?", utterance)
        question = sector_mismatch(task_text, target, facts)
        if question is not None:
            return question
        task_type, target, shaped = _shape(task_type, target, task_text)
        if target.label.startswith("around "):
            description = target.label
        rest = self._constraints(utterance, task_text, task_type, target, ctx, facts)
        if isinstance(rest, Clarification):
            return rest
        return Intent(
            task_type=task_type,
            target=target,
            spatial_context=SpatialContext(target.region, description),
            priority=_priority(normalise(utterance)),
            constraints=_merge([*shaped, *rest]),
            utterance=utterance,
        )

    def _constraints(self, utterance, task_text, task_type, target, ctx, facts):
        """The sensors, team, relay and operator constraints, or the one question to ask."""
        parsed = parse_constraints(utterance, ctx, facts, source="utterance")
        if isinstance(parsed, Clarification):
            return parsed
        if isinstance(parsed, FeedbackConflict):
            return Clarification(parsed.message, utterance)
        known = bool(getattr(ctx.scene.known, "obstacles", False))
        team = team_constraint(requested_team(utterance), task_type, self.kb, known)
        if isinstance(team, Clarification):
            return team
        out = _sensor_constraints(task_type, task_text, team)
        out += list(parsed)
        if team is not None:
            out.append(team)
        if RE_RELAY_LINK.search(normalise(utterance)):
            out.append(IntentConstraint("keep_relay_link", text=_relay_words(utterance)))
        high = relay_altitude(utterance, self.kb, float(ctx.scene.area.ceiling_m))
        if high is not None:
            out.append(high)
        urgent = RE_URGENT.search(normalise(utterance))
        if urgent and task_type == "inspect" and target.kind in ("object", "point"):
            out.append(IntentConstraint("direct", text=urgent.group(0)))
        return out


def _relay_words(utterance: str) -> str:
    m = RE_RELAY_LINK.search(normalise(utterance))
    return "relay link" if m is None else m.group(0)


def _merge(constraints: list[IntentConstraint]) -> tuple[IntentConstraint, ...]:
    """One constraint per meaning (a flag said twice is one flag), in order."""
    seen: set = set()
    out = []
    for c in constraints:
        key = (c.kind, c.value, c.uav, c.op, c.amount, c.applies_to)
        if key not in seen:
            seen.add(key)
            out.append(c)
    return tuple(out)
