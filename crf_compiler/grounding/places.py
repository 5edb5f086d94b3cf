"""Places the operator names: scene facts, and references (marks, coordinates, known objects,
sectors) resolved to targets, or to a question when a reference is unclear."""

from __future__ import annotations

import re
from dataclasses import dataclass

from crf_compiler.grounding.context import Annotation, ContextPackage, fmt_point
from crf_compiler.grounding.intent import Clarification, Intent, Target
from crf_compiler.grounding.text import content_words, normalise

COMPASS = {
    ("north", "east"): "NE",
    ("north", "west"): "NW",
    ("south", "west"): "SW",
    ("south", "east"): "SE",
}

RE_SECTOR = re.compile(r"\b(?:area|sector|quadrant|zone)\s+([A-Za-z])(?![A-Za-z0-9'])")
RE_COMPASS = re.compile(r"\b(north|south)\s*(east|west)(?:ern)?\b")
RE_HALF_COMPASS = re.compile(
    r"\b(north|south|east|west)(?:ern)?\s+(quadrant|sector|part|side|corner|quarter|half)\b"
)
RE_POINT = re.compile(r"\(\s*(-?\d+(?:\.\d+)?)\s*,\s*(-?\d+(?:\.\d+)?)\s*\)")
RE_MARK = re.compile(
    r"\b(marked|mark|marks|circled|drawn|drew|highlighted|outlined|pinned|pin|annotat\w*)\b"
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
    zone_center: tuple[float, float] = (0.0, 0.0)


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
    center = (float(scene.zone.center[0]), float(scene.zone.center[1]))
    return SceneFacts(tuple(objects), dict(scene.zone.sectors), uav_ids, roles, center)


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


RE_VICINITY = re.compile(
    r"\b(?:within (?P<n>\d+(?:\.\d+)?)\s*(?:m|metres|meters) (?:of|from|around)|near(?:by)?|"
    r"around|close to|next to|in the vicinity of|surrounding|the area around)\s+(?P<rest>.+)"
)


def resolve_vicinity(text: str, ctx: ContextPackage, facts: SceneFacts) -> Resolved | None:
    """`near the water tower` -> the point at its centre (the planner's search disc);
    `within 200 m of it` -> that circle; None when no vicinity word precedes a place."""
    m = RE_VICINITY.search(re.sub(r"\s+", " ", text.lower()))  # keeps `-453`
    if m is None:
        return None
    r = resolve_place(m.group("rest"), ctx, facts, object_required=False)
    if r is None or r.question is not None or r.target.coordinates is None:
        return r
    c, name = r.target.coordinates, r.target.label or fmt_point(r.target.coordinates)
    if m.group("n"):
        region = f"circle {fmt_point(c)} radius {m.group('n')} m"
        return Resolved(
            Target(
                "region", label=f"within {m.group('n')} m of {name}", coordinates=c, region=region
            )
        )
    return Resolved(Target("point", label=f"around {name}", coordinates=c, region=fmt_point(c)))


def quadrant_of(point: tuple[float, float], facts: SceneFacts) -> str:
    """The compass quadrant of the zone a point lies in."""
    dx, dy = point[0] - facts.zone_center[0], point[1] - facts.zone_center[1]
    return ("N" if dy >= 0 else "S") + ("E" if dx >= 0 else "W")


def sector_mismatch(text: str, target: Target, facts: SceneFacts) -> Clarification | None:
    """An object named together with a sector it is not in: ask which one is meant."""
    if target.kind != "object" or target.coordinates is None:
        return None
    r = resolve_sector(text, facts)
    if r is None or r.target is None:
        return None
    named = r.target.region.removeprefix("sector ")
    quadrant = facts.sectors.get(named, named)
    actual = quadrant_of(target.coordinates, facts)
    if quadrant == actual:
        return None
    where = next((f"sector {n}" for n, q in facts.sectors.items() if q == actual), actual)
    return Clarification(
        f"The {target.label!r} is in {where}, not in {r.target.region}; which do you mean: "
        f"the {target.label!r} or {r.target.region}?",
        target.label,
        (f'object "{target.label}"', r.target.region),
    )
