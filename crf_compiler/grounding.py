"""Rules-based intent grounding: an utterance, its marks and the scene to an Intent, or a question."""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass

from crf_compiler.context import Annotation, ContextPackage, fmt_num, fmt_point
from crf_compiler.intent import (
    Clarification,
    Intent,
    IntentConstraint,
    SpatialContext,
    Target,
    intent_from_xml,
)

log = logging.getLogger(__name__)

STOPWORDS = frozenset(
    "a an the of to in on at for with and or then it its this that these those is are be "
    "please now also all any some my our your their me us we you i do does from by near "
    "around over about up down keep stay".split()
)
# Words that grounding already gives a meaning; they never identify a scene object.
KEYWORDS = frozenset(
    "map mapping mapped search searching find locate survivor survivors victim victims zone "
    "area sector quadrant disaster thermal infrared heat relay link uav inspect inspection "
    "orbit circle examine check look avoid north south east west site region".split()
)
COMPASS = {
    ("north", "east"): "NE",
    ("north", "west"): "NW",
    ("south", "west"): "SW",
    ("south", "east"): "SE",
}

RE_MAP = re.compile(r"\b(map|maps|mapping|survey|surveying|reconnaissance|recon)\b")
RE_SEARCH = re.compile(
    r"\b(search|searching|find|locate|look for|survivors?|victims?|casualties|people)\b"
)
RE_INSPECT = re.compile(r"\b(inspect|inspection|orbit|circle around|examine|investigate)\b")
RE_INSPECT_WEAK = re.compile(r"\b(check|look at|assess)\b")  # inspect unless a search is asked
RE_RELAY_TASK = re.compile(r"\b(station|relay|comms|communications)\b")
RE_THERMAL = re.compile(r"\b(thermal|infrared|ir|heat|heat signatures?)\b")
RE_RELAY_LINK = re.compile(
    r"\b(relay|comms|communications?|radio contact|in contact|link to (the )?base)\b"
)
RE_HIGH = re.compile(r"\b(urgent|urgently|immediately|asap|emergency|high priority|top priority)\b")
RE_LOW = re.compile(r"\b(low priority|when possible|no rush)\b")
RE_SECTOR = re.compile(r"\b(?:area|sector|quadrant|zone)\s+([A-Za-z])(?![A-Za-z0-9'])")
RE_COMPASS = re.compile(r"\b(north|south)\s*(east|west)(?:ern)?\b")
RE_HALF_COMPASS = re.compile(
    r"\b(north|south|east|west)(?:ern)?\s+(quadrant|sector|part|side|corner|quarter|half)\b"
)
RE_POINT = re.compile(r"\(\s*(-?\d+(?:\.\d+)?)\s*,\s*(-?\d+(?:\.\d+)?)\s*\)")
RE_MARK = re.compile(
    r"\b(marked|mark|marks|circled|drawn|drew|highlighted|outlined|pinned|pin|annotat\w*)\b"
)
RE_PRONOUN = re.compile(r"\b(there|same area|that area|the same place)\b")
RE_AVOID = re.compile(
    r"\b(avoid|stay out of|stay away from|keep out of|keep away from|keep clear of|"
    r"steer clear of|do not fly over|don't fly over|no fly over|never fly over)\b"
)


@dataclass(frozen=True, slots=True)
class KnownObject:
    id: str
    label: str
    center: tuple[float, float]


@dataclass(frozen=True, slots=True)
class SceneFacts:
    """What grounding may read of a scene: known objects, sector names, fleet ids."""

    objects: tuple[KnownObject, ...]
    sectors: dict[str, str]  # scene name -> compass quadrant
    uav_ids: tuple[str, ...]
    roles: dict[str, str]  # role -> first UAV id with it


def scene_facts(scene, kb=None) -> SceneFacts:
    """Collect the known, nameable parts of a scene (hidden obstacles are never read)."""
    objects = []
    for o in scene.known_obstacles():
        if o.label:
            c = o.center() if callable(o.center) else o.center
            objects.append(KnownObject(o.id, o.label, (float(c[0]), float(c[1]))))
    roles: dict[str, str] = {}
    fleet = getattr(kb, "fleet", None) or {}
    for uid, spec in fleet.items():
        roles.setdefault(str(getattr(spec, "role", "")), uid)
    uav_ids = tuple(u.id for u in scene.uavs)
    return SceneFacts(tuple(objects), dict(scene.zone.sectors), uav_ids, roles)


def normalise(text: str) -> str:
    """Lower case, hyphens and underscores as spaces, single spaces."""
    t = text.lower().replace("-", " ").replace("_", " ")
    return re.sub(r"\s+", " ", t).strip()


_NO_STEM = frozenset({"infrared", "red", "hundred", "speed", "shed", "bed", "always", "this"})


def stem(word: str) -> str:
    """A crude, deterministic stemmer: enough to match `roofed` with `roof`."""
    if word in _NO_STEM:
        return word
    for suffix in ("ing", "ed", "es", "s"):
        if len(word) > len(suffix) + 2 and word.endswith(suffix):
            root = word[: -len(suffix)]
            if suffix in ("ing", "ed") and len(root) > 2 and root[-1] == root[-2] not in "lsz":
                root = root[:-1]  # mapping -> map, planned -> plan
            return root
    return word


def content_words(text: str) -> list[str]:
    """Stemmed words of a text that could name an object."""
    words = re.findall(r"[a-z0-9]+", normalise(text))
    return [stem(w) for w in words if w not in STOPWORDS and w not in KEYWORDS]


def split_clauses(text: str) -> list[str]:
    """Clauses of an utterance: split at `, ; .` and at `then` / `and then`."""
    verbs = r"keep|stay|avoid|use|search|map|inspect|orbit|fly|hold|return|do|don't|never|make"
    parts = re.split(
        rf"[,;.!?]|\band then\b|\bthen\b|\bbut\b|\band (?=(?:{verbs})\b)", text, flags=re.I
    )
    return [p.strip() for p in parts if p.strip()]


# --- references -----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Resolved:
    """A reference resolved to a target (or a question)."""

    target: Target | None = None
    question: Clarification | None = None


def _sector_target(name: str, facts: SceneFacts, said: str) -> Resolved:
    quadrant = facts.sectors.get(name, name)
    if name not in facts.sectors and name not in ("NE", "NW", "SW", "SE"):
        options = tuple(f"sector {n}" for n in facts.sectors)
        return Resolved(
            question=Clarification(
                f"The scene has no {said!r}; which sector do you mean: {', '.join(options)}?",
                said,
                options,
            )
        )
    scene_name = next((n for n, q in facts.sectors.items() if q == quadrant), name)
    return Resolved(
        Target("sector", label=f"{scene_name} ({quadrant})", region=f"sector {scene_name}")
    )


def resolve_sector(original: str, facts: SceneFacts) -> Resolved | None:
    """`area B`, `sector B`, `the north-west quadrant` -> a sector target; None if unnamed."""
    for m in RE_SECTOR.finditer(original):
        letter = m.group(1)
        follow = original[m.end() :].lstrip()[:12].lower()
        if letter.islower() and (
            letter in ("i", "a") and not re.match(r"(for|with|and|$)", follow)
        ):
            continue
        return _sector_target(letter.upper(), facts, m.group(0))
    text = normalise(original)
    m = RE_COMPASS.search(text)
    if m:
        return _sector_target(COMPASS[(m.group(1), m.group(2))], facts, m.group(0))
    for q in ("NE", "NW", "SW", "SE"):
        if re.search(rf"\b{q.lower()}\s+(quadrant|sector|corner|quarter)\b", text):
            return _sector_target(q, facts, q)
    m = RE_HALF_COMPASS.search(text)
    if m:
        word = m.group(1)
        options = tuple(
            f"sector {n} ({q})" for n, q in facts.sectors.items() if word[0].upper() in q
        )
        return Resolved(
            question=Clarification(
                f"{m.group(0)!r} covers two sectors; which one do you mean: {', '.join(options)}?",
                m.group(0),
                options,
            )
        )
    return None


def object_scores(text: str, facts: SceneFacts) -> list[tuple[int, KnownObject]]:
    """Known objects whose label shares words with the text, best first."""
    words = set(content_words(text))
    scored = []
    for o in facts.objects:
        label_words = set(content_words(o.label))
        score = len(words & label_words)
        if score:
            scored.append((score, o))
    scored.sort(key=lambda s: (-s[0], s[1].label))
    return scored


def resolve_object(text: str, facts: SceneFacts, required: bool) -> Resolved | None:
    """An object named by words of its label; ties and (when required) misses ask."""
    scored = object_scores(text, facts)
    known = tuple(f'"{o.label}"' for o in facts.objects)
    if not scored:
        if not required:
            return None
        if known:
            q = f"Which object do you mean? The known objects are {', '.join(known)}."
        else:
            q = "No object of this scene is known before flight; give coordinates or mark it."
        return Resolved(question=Clarification(q, text, known))
    best = [o for s, o in scored if s == scored[0][0]]
    if len(best) > 1:
        opts = tuple(f'"{o.label}"' for o in best)
        return Resolved(
            question=Clarification(
                f"That could be {' or '.join(opts)}; which one do you mean?", text, opts
            )
        )
    o = best[0]
    return Resolved(
        Target(
            "object",
            object_id=o.id,
            label=o.label,
            coordinates=o.center,
            region=f'object "{o.label}"',
        )
    )


def resolve_mark(text: str, marks: tuple[Annotation, ...]) -> Resolved | None:
    """`the marked area`, `mark 2`, a mark's label -> that mark; several without a name ask."""
    norm = normalise(text)
    if not RE_MARK.search(norm) and not re.search(r"\b(here|this (area|point|spot))\b", norm):
        return None
    if not marks:
        return Resolved(
            question=Clarification(
                "You refer to a mark on the map, but none came with the request; please mark it.",
                text,
            )
        )
    chosen = [
        m for m in marks if m.label and set(content_words(m.label)) & set(content_words(text))
    ]
    for m in marks:
        num = re.search(r"\bmark\s+(\w+)", norm)
        if num and num.group(1) in (m.id.lower(), m.id.lower().removeprefix("mark ")):
            chosen = [m]
    if not chosen:
        chosen = list(marks) if len(marks) == 1 else []
    if len(chosen) != 1:
        opts = tuple(f"{m.id} ({m.kind}{', ' + m.label if m.label else ''})" for m in marks)
        return Resolved(
            question=Clarification(f"Which mark do you mean: {', '.join(opts)}?", text, opts)
        )
    m = chosen[0]
    if m.kind == "point":
        return Resolved(
            Target("point", label=m.label or m.id, coordinates=m.center, region=fmt_point(m.center))
        )
    return Resolved(
        Target("region", label=m.label or m.id, coordinates=m.center, region=m.region_text() or "")
    )


def resolve_point(text: str) -> Resolved | None:
    """Coordinates written in the text: `(300, 200)`."""
    m = RE_POINT.search(text)
    if not m:
        return None
    p = (float(m.group(1)), float(m.group(2)))
    return Resolved(Target("point", coordinates=p, region=fmt_point(p)))


def resolve_place(text: str, ctx: ContextPackage, facts: SceneFacts, object_required: bool):
    """The first reference found: a mark, coordinates, an object named by two or more words
    of its label ("perimeter wall, west side" before the compass word), a sector, an object;
    None if none."""
    for r in (resolve_mark(text, ctx.annotations), resolve_point(text)):
        if r is not None:
            return r
    scored = object_scores(text, facts)
    if scored and scored[0][0] >= 2:
        return resolve_object(text, facts, True)
    r = resolve_sector(text, facts)
    if r is not None:
        return r
    return resolve_object(text, facts, object_required)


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
        from crf_compiler.feedback import FeedbackConflict, parse_constraints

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


def describe_target(target: Target) -> str:
    """A short phrase for summaries."""
    if target.kind == "object":
        return f"the {target.label} ({target.object_id})"
    if target.kind == "point" and target.coordinates:
        return f"the point {fmt_point(target.coordinates)}"
    if target.kind == "sector":
        return f"sector {target.label}"
    return target.label or target.region


__all__ = ["RulesGrounder", "SceneFacts", "scene_facts", "describe_target", "fmt_num"]


def check_intent(intent: Intent, facts: SceneFacts) -> Clarification | None:
    """Any grounder's intent (an LLM's included) checked against the scene: an object must be
    a known one, a sector one the scene names; else a question, never a silent guess."""
    t = intent.target
    if t.kind == "object" and not any(
        o.id == t.object_id and o.label == t.label for o in facts.objects
    ):
        known = tuple(f'"{o.label}"' for o in facts.objects)
        return Clarification(
            f"I know no object {t.label!r} ({t.object_id}); the known objects "
            f"are {', '.join(known) or 'none'}.",
            t.label,
            known,
        )
    regions = [intent.spatial_context.region] + [c.value for c in intent.of_kind("avoid")]
    for region in regions:
        m = re.fullmatch(r"sector (\w+)", region)
        if m and m.group(1) not in facts.sectors and m.group(1) not in COMPASS.values():
            options = tuple(f"sector {n}" for n in facts.sectors)
            return Clarification(
                f"The scene has no {region!r}; it has {', '.join(options)}.", region, options
            )
    return None
