"""Intent grounding by an LLM: the ground prompt, its JSON answer validated into an Intent.

The answer is untrusted: it must be one JSON object with the keys the ground prompt names;
the target must be a place the scene has (a known object by its exact label, a sector the
scene names, the zone, the area, coordinates or a circle/rect/polygon) and every constraint
must be one the rules can read. Anything else is not guessed at: the operator gets a
clarification question that says what was not understood.
"""

from __future__ import annotations

import json
import logging
import re
from typing import Any

import prompts
from crf_compiler.grounding.constraints import FeedbackConflict, parse_constraints
from crf_compiler.grounding.context import ContextPackage, fmt_point
from crf_compiler.grounding.intent import (
    PRIORITIES,
    TASK_TYPES,
    Clarification,
    Intent,
    IntentConstraint,
    IntentError,
    SpatialContext,
    Target,
)
from crf_compiler.grounding.places import SceneFacts, scene_facts, sector_mismatch
from crf_compiler.grounding.rules import _task_text  # the task clauses, as the rules read them
from crf_compiler.grounding.team import Team, team_constraint
from crf_compiler.grounding.text import RE_RELAY_LINK, RE_THERMAL, normalise
from crf_compiler.llm import LlmClient, make_request

log = logging.getLogger(__name__)

FLAG_CONSTRAINTS = ("use_thermal_imaging", "use_scene_camera", "keep_relay_link")
_NUM = r"(-?\d+(?:\.\d+)?)"
_POINT = re.compile(rf"\(\s*{_NUM}\s*,\s*{_NUM}\s*\)")
_CIRCLE = re.compile(rf"circle\s+\(\s*{_NUM}\s*,\s*{_NUM}\s*\)\s+radius\s+{_NUM}\s*m", re.I)
_SHAPE = re.compile(rf"(rect|polygon)((?:\s*\(\s*{_NUM}\s*,\s*{_NUM}\s*\))+)\s*", re.I)
_OBJECT = re.compile(r'object\s+"([^"]+)"', re.I)
# The Intention XML's own constraint phrases (IntentConstraint.describe), read back exactly.
_DESCRIBED = {
    "team": re.compile(rf"{_NUM} field UAVs?", re.I),
    "direct": re.compile(r"direct|straight to the target(?:, no mapping first)?", re.I),
    "relay_altitude": re.compile(rf"relay at {_NUM}\s*m", re.I),
    "altitude": re.compile(rf"altitude (UAV\d+) (>=|<=) {_NUM}\s*m", re.I),
    "clearance": re.compile(rf"clearance >= {_NUM}\s*m", re.I),
    "scan_altitude": re.compile(rf"(all|map|search|inspect) scans at {_NUM}\s*m", re.I),
    "pattern": re.compile(
        r"pattern (lawnmower|spiral|perimeter) \((all|map|search|inspect) scans\)"
    ),
    "schedule": re.compile(r"schedule (sequential|pipelined)", re.I),
    "deadline": re.compile(rf"deadline {_NUM} min", re.I),
    "avoid": re.compile(rf"avoid (.+?) margin {_NUM}\s*m", re.I),
}


class GroundingAnswerError(ValueError):
    """The model's grounding answer is malformed; the message names the field."""


def parse_answer(text: str) -> dict[str, Any]:
    """The first JSON object in the answer (fences and prose around it are allowed)."""
    start = text.find("{")
    if start < 0:
        raise GroundingAnswerError("the answer holds no JSON object")
    try:
        data, _ = json.JSONDecoder().raw_decode(text[start:])
    except json.JSONDecodeError as exc:
        raise GroundingAnswerError(f"the answer's JSON is malformed: {exc.msg}") from None
    if not isinstance(data, dict):
        raise GroundingAnswerError("the answer's JSON is not an object")
    return data


def _string(data: dict, key: str, required: bool = True) -> str:
    value = data.get(key)
    if value is None and not required:
        return ""
    if not isinstance(value, str) or (required and not value.strip()):
        raise GroundingAnswerError(f"{key!r}: expected a non-empty string, got {value!r}")
    return value.strip()


def target_from_text(text: str, facts: SceneFacts) -> Target | Clarification:
    """A mission-language region or point named by the model, checked against the scene."""
    t = text.strip()
    low = normalise(t)
    if low in ("zone", "the zone", "disaster zone", "the disaster zone"):
        return Target("zone", label="the disaster zone", region="zone")
    if low in ("area", "the area"):
        return Target("area", label="the site", region="area")
    m = _OBJECT.fullmatch(t)
    if m:
        return _object_target(m.group(1), facts)
    m = re.fullmatch(r"sector\s+(\w+)", t, re.I)
    if m:
        return _sector_target(m.group(1).upper(), facts)
    m = _CIRCLE.fullmatch(t)
    if m:
        x, y, r = (float(g) for g in m.groups())
        region = f"circle {fmt_point((x, y))} radius {r:g} m"
        return Target("region", label=region, coordinates=(x, y), region=region)
    m = _SHAPE.fullmatch(t)
    if m:
        pts = [(float(a), float(b)) for a, b in _POINT.findall(m.group(2))]
        if (m.group(1).lower() == "rect" and len(pts) == 2) or len(pts) >= 3:
            region = f"{m.group(1).lower()} " + " ".join(fmt_point(p) for p in pts)
            cx = sum(p[0] for p in pts) / len(pts)
            cy = sum(p[1] for p in pts) / len(pts)
            return Target("region", label=region, coordinates=(cx, cy), region=region)
    m = _POINT.fullmatch(t)
    if m:
        p = (float(m.group(1)), float(m.group(2)))
        return Target("point", coordinates=p, region=fmt_point(p))
    return _object_target(t, facts) if _known_label(t, facts) else _which_place(t, facts)


def _sector_target(name: str, facts: SceneFacts) -> Target | Clarification:
    """`sector B` or `sector NW`, as the scene names it; an unknown name is asked about."""
    quadrant = facts.sectors.get(name) or (name if name in facts.sectors.values() else None)
    if quadrant is None:
        options = tuple(f"sector {n}" for n in facts.sectors)
        return Clarification(
            f"The scene has no sector {name}; which do you mean: {', '.join(options)}?",
            f"sector {name}",
            options,
        )
    scene_name = next(n for n, q in facts.sectors.items() if q == quadrant)
    return Target("sector", label=f"{scene_name} ({quadrant})", region=f"sector {scene_name}")


def _known_label(label: str, facts: SceneFacts) -> bool:
    return any(o.label.lower() == label.strip().lower() for o in facts.objects)


def _object_target(label: str, facts: SceneFacts) -> Target | Clarification:
    for o in facts.objects:
        if o.label.lower() == label.strip().lower():
            region = f'object "{o.label}"'
            return Target("object", o.id, o.label, o.center, region)
    known = tuple(f'"{o.label}"' for o in facts.objects)
    return Clarification(
        f"I know no object {label!r}; the known objects are {', '.join(known) or 'none'}. "
        "Which one do you mean?",
        label,
        known,
    )


def _which_place(text: str, facts: SceneFacts) -> Clarification:
    options = ("zone", *(f"sector {n}" for n in facts.sectors))
    options += tuple(f'object "{o.label}"' for o in facts.objects)
    return Clarification(f"Which place do you mean by {text!r}?", text, options)


def described_constraint(
    phrase: str, ctx: ContextPackage, facts: SceneFacts, task_type: str = "", kb: Any = None
) -> IntentConstraint | Clarification | None:
    """A phrase in the Intention XML's own words (`2 field UAVs`, `relay at 115 m`,
    `altitude UAV1 <= 90 m`, `avoid object "X" margin 80 m`, ...) as its constraint, checked
    like the rules grounder checks it (the fleet for a team, the scene for a keep-out);
    None when the phrase is not one of these forms."""
    kind, m = next(
        ((k, m) for k, rx in _DESCRIBED.items() if (m := rx.fullmatch(phrase))), ("", None)
    )
    if m is None:
        return None
    g = m.groups()
    if kind == "team":
        n = float(g[0])
        if n != int(n) or n < 1:
            return Clarification(f"How many drones do you mean by {phrase!r}?", phrase)
        known = bool(getattr(ctx.scene.known, "obstacles", False))
        return team_constraint(Team(int(n), phrase), task_type, kb, known)
    if kind == "avoid":
        if g[0] == "wind_zones":  # the scene's wind zones, as the rules write them
            return IntentConstraint("avoid", value=g[0], amount=float(g[1]), text=phrase)
        place = target_from_text(g[0], facts)
        if isinstance(place, Clarification):
            return place
        return IntentConstraint("avoid", value=place.region, amount=float(g[1]), text=phrase)
    fields: dict[str, Any] = {}
    if kind in ("relay_altitude", "clearance"):
        fields = {"amount": float(g[0])}
    elif kind == "deadline":
        fields = {"amount": float(g[0]) * 60.0}
    elif kind == "altitude":
        uav = g[0].upper()
        if kb is not None and uav not in (getattr(kb, "fleet", None) or {uav: None}):
            return Clarification(f"The fleet has no {uav}; which UAV do you mean?", phrase)
        fields = {"uav": uav, "op": g[1], "amount": float(g[2])}
    elif kind == "scan_altitude":
        fields = {"applies_to": g[0].lower(), "amount": float(g[1])}
    elif kind == "pattern":
        fields = {"value": g[0], "applies_to": g[1]}
    elif kind == "schedule":
        fields = {"value": g[0].lower()}
    return IntentConstraint(kind, text=phrase, **fields)


def constraints_from(
    phrases: Any, ctx: ContextPackage, facts: SceneFacts, task_type: str = "", kb: Any = None
) -> list[IntentConstraint] | Clarification:
    """The model's constraint phrases as IntentConstraints: the Intention XML's own phrases
    read back (described_constraint), anything else read by the same rules that read the
    operator's words; a phrase neither can read is asked about, not dropped."""
    if phrases is None:
        return []
    if not isinstance(phrases, list) or not all(isinstance(p, str) for p in phrases):
        raise GroundingAnswerError(f"'constraints': expected a list of strings, got {phrases!r}")
    out: list[IntentConstraint] = []
    for phrase in (p.strip() for p in phrases if p.strip()):
        kind = phrase.lower().replace(" ", "_")
        if kind in FLAG_CONSTRAINTS:
            out.append(IntentConstraint(kind, text=phrase))
            continue
        described = described_constraint(phrase, ctx, facts, task_type, kb)
        if isinstance(described, Clarification):
            return described
        if described is not None:
            out.append(described)
            continue
        found = parse_constraints(phrase, ctx, facts, source="utterance")
        if isinstance(found, Clarification):
            return found
        if isinstance(found, FeedbackConflict):
            return Clarification(found.message, phrase)
        found = list(found)
        if RE_THERMAL.search(normalise(phrase)):
            found.append(IntentConstraint("use_thermal_imaging", text=phrase))
        if RE_RELAY_LINK.search(normalise(phrase)):
            found.append(IntentConstraint("keep_relay_link", text=phrase))
        if not found:
            return Clarification(
                f"I did not understand the condition {phrase!r}; could you say it another way?",
                phrase,
            )
        out.extend(found)
    return list(dict.fromkeys(out))


def intent_from_answer(
    data: dict, ctx: ContextPackage, facts: SceneFacts, kb: Any = None
) -> Intent | Clarification:
    """Validate the model's JSON into an Intent (or a question); GroundingAnswerError if the
    answer breaks the schema."""
    task_type = _string(data, "task_type")
    if task_type not in TASK_TYPES:
        raise GroundingAnswerError(f"'task_type': {task_type!r} is not one of {TASK_TYPES}")
    priority = _string(data, "priority", required=False) or "normal"
    if priority not in PRIORITIES:
        raise GroundingAnswerError(f"'priority': {priority!r} is not one of {PRIORITIES}")
    target = target_from_text(_string(data, "target"), facts)
    if isinstance(target, Clarification):
        return target
    # the operator's words name the landmark with a sector it is not in: ask, as the rules do
    question = sector_mismatch(_task_text(ctx.latest_utterance), target, facts)
    if question is not None:
        return question
    constraints = constraints_from(data.get("constraints"), ctx, facts, task_type, kb)
    if isinstance(constraints, Clarification):
        return constraints
    description = _string(data, "spatial_context", required=False) or target.label
    try:
        return Intent(
            task_type=task_type,
            target=target,
            spatial_context=SpatialContext(target.region, description or target.region),
            priority=priority,
            constraints=tuple(constraints),
            utterance=ctx.latest_utterance.strip(),
        )
    except IntentError as exc:
        raise GroundingAnswerError(str(exc)) from None


class LlmGrounder:
    """Grounder over any LlmClient (implements planning.backend.Grounder)."""

    def __init__(self, client: LlmClient, kb: Any, *, name: str | None = None, seed: int = 0):
        self.client = client
        self.kb = kb
        self.name = name or f"llm({client.name})"
        self.seed = seed
        self.last_error: str | None = None
        self.last_usage: dict[str, Any] = {}

    def ground(self, context: ContextPackage) -> Intent | Clarification:
        """Ask the model; a malformed answer becomes a clarification naming what was wrong."""
        utterance = context.latest_utterance.strip()
        if not utterance:
            return Clarification("What should the swarm do?")
        facts = scene_facts(context.scene, self.kb)
        request = make_request(
            [("system", prompts.render("system")), ("user", self._prompt(context, facts))],
            max_tokens=400,
            seed=self.seed,
        )
        reply = self.client.complete(request)
        self.last_usage = {
            "model": reply.model,
            "prompt_tokens": reply.usage.prompt_tokens,
            "completion_tokens": reply.usage.completion_tokens,
            "latency_s": round(reply.latency_s, 4),
        }
        self.last_error = None
        try:
            return intent_from_answer(parse_answer(reply.text), context, facts, self.kb)
        except GroundingAnswerError as exc:
            self.last_error = str(exc)
            log.warning("grounding answer rejected: %s", exc)
            return Clarification(
                f"I could not understand the request reliably ({exc}). Please say again what "
                "the swarm should do and where.",
                utterance,
                tuple(TASK_TYPES),
            )

    @staticmethod
    def _prompt(context: ContextPackage, facts: SceneFacts) -> str:
        history = "\n".join(f"{t.speaker}: {t.text}" for t in context.dialogue_history)
        world = dict(context.world_state.to_json())
        world["sectors"] = dict(facts.sectors)
        world["known_objects"] = [
            {"id": o.id, "label": o.label, "center": list(o.center)} for o in facts.objects
        ]
        world["marks"] = [a.to_json() for a in context.annotations]
        return prompts.render(
            "ground",
            utterance=context.latest_utterance.strip(),
            history=history or "(none)",
            world=json.dumps(world, indent=1, sort_keys=True),
            task_types=", ".join(f'"{t}"' for t in TASK_TYPES),
        )
