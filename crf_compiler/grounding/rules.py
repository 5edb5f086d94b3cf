"""Rules-based intent grounding: an utterance, its marks and the scene to an Intent, or a question.

Entry point: `RulesGrounder(kb).ground(context)`."""

from __future__ import annotations

import logging
import re

from crf_compiler.grounding.constraints import FeedbackConflict, parse_constraints
from crf_compiler.grounding.context import ContextPackage
from crf_compiler.grounding.intent import (
    Clarification,
    Intent,
    IntentConstraint,
    SpatialContext,
    Target,
    intent_from_xml,
)
from crf_compiler.grounding.places import resolve_place, scene_facts
from crf_compiler.grounding.text import (
    RE_AVOID,
    RE_RELAY_LINK,
    RE_THERMAL,
    normalise,
    split_clauses,
)

log = logging.getLogger(__name__)

RE_MAP = re.compile(r"\b(map|maps|mapping|survey|surveying|reconnaissance|recon)\b")
RE_SEARCH = re.compile(
    r"\b(search|searching|find|locate|look for|survivors?|victims?|casualties|people)\b"
)
RE_INSPECT = re.compile(r"\b(inspect|inspection|orbit|circle around|examine|investigate)\b")
RE_INSPECT_WEAK = re.compile(r"\b(check|look at|assess)\b")  # inspect unless a search is asked
RE_RELAY_TASK = re.compile(r"\b(station|relay|comms|communications)\b")
RE_HIGH = re.compile(r"\b(urgent|urgently|immediately|asap|emergency|high priority|top priority)\b")
RE_LOW = re.compile(r"\b(low priority|when possible|no rush)\b")
RE_PRONOUN = re.compile(r"\b(there|same area|that area|the same place)\b")


# --- grounding ------------------------------------------------------------------------


def task_type_of(text: str) -> str | None:
    """The task type the words ask for, or None."""
    t = normalise(text)
    has_map = RE_MAP.search(t) is not None
    search = RE_SEARCH.search(t) is not None
    inspect = RE_INSPECT.search(t) is not None or (
        RE_INSPECT_WEAK.search(t) is not None and not search
    )
    if inspect and not has_map:
        return "inspect"
    if has_map and search:
        return "map_and_search"
    if has_map:
        return "map"
    if search:
        return "search"
    if RE_RELAY_TASK.search(t):
        return "relay"
    return None


def _priority(t: str) -> str:
    if RE_HIGH.search(t):
        return "high"
    if RE_LOW.search(t):
        return "low"
    return "normal"


def _task_text(utterance: str) -> str:
    """The utterance without its avoid clauses (they name places to stay away from)."""
    return " , ".join(c for c in split_clauses(utterance) if not RE_AVOID.search(normalise(c)))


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
        if task_type is None:
            return Clarification(
                "I could not tell the task: should the swarm map, search, inspect an object, "
                "or keep a relay link?",
                utterance,
                ("map", "search", "inspect", "relay"),
            )
        if task_type == "relay":
            return Clarification(
                "A relay serves the UAVs doing a task; which task should it support: mapping, "
                "a search or an inspection (and where)?",
                utterance,
                ("map", "search", "inspect"),
            )
        resolved = resolve_place(task_text, ctx, facts, object_required=task_type == "inspect")
        if resolved is not None and resolved.question is not None:
            return resolved.question
        if resolved is None:
            target, description = _default_target(ctx, task_type, task_text)
        else:
            target, description = resolved.target, resolved.target.label or resolved.target.region
        if task_type == "inspect" and target.kind not in ("object", "point", "region"):
            return Clarification("Which object or point should be inspected?", utterance)
        constraints = parse_constraints(utterance, ctx, facts, source="utterance")
        if isinstance(constraints, Clarification):
            return constraints
        if isinstance(constraints, FeedbackConflict):
            return Clarification(constraints.message, utterance)
        if RE_THERMAL.search(normalise(task_text)):
            constraints = [IntentConstraint("use_thermal_imaging", text="thermal"), *constraints]
        if RE_RELAY_LINK.search(normalise(task_text)) and task_type != "relay":
            constraints.append(IntentConstraint("keep_relay_link", text="relay link"))
        return Intent(
            task_type=task_type,
            target=target,
            spatial_context=SpatialContext(target.region, description),
            priority=_priority(normalise(utterance)),
            constraints=tuple(dict.fromkeys(constraints)),
            utterance=utterance,
        )
