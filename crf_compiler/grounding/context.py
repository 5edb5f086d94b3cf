"""The context package of a decision cycle: utterance, map marks, dialogue history, world state."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ANNOTATION_KINDS = ("point", "circle", "polygon")
# Marks are drawn by hand on the map. The bounds keep validation quick: the self-crossing test
# compares every pair of edges (3,000 vertices took 4.6 s; a 16 MiB file would take days).
MAX_MARKS = 50
MAX_POLYGON_VERTICES = 500


class AnnotationError(ValueError):
    """A marks file that cannot be used; `problems` names each bad field."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


@dataclass(frozen=True, slots=True)
class Annotation:
    """A mark the operator drew on the map, in scene coordinates (metres)."""

    id: str
    kind: str  # "point" | "circle" | "polygon"
    points: tuple[tuple[float, float], ...]  # point/circle: the centre; polygon: CCW vertices
    radius_m: float | None = None
    label: str = ""

    @property
    def center(self) -> tuple[float, float]:
        """The mark's centre (the vertex mean of a polygon)."""
        xs = [p[0] for p in self.points]
        ys = [p[1] for p in self.points]
        return (sum(xs) / len(xs), sum(ys) / len(ys))

    def region_text(self) -> str | None:
        """The mark as a mission-language region (None for a point, which is no region)."""
        if self.kind == "circle":
            return f"circle {fmt_point(self.points[0])} radius {fmt_num(self.radius_m)} m"
        if self.kind == "polygon":
            return "polygon " + " ".join(fmt_point(p) for p in self.points)
        return None

    def to_json(self) -> dict:
        out: dict[str, Any] = {"id": self.id, "kind": self.kind, "label": self.label}
        if self.kind == "polygon":
            out["vertices"] = [list(p) for p in self.points]
        else:
            out["center"] = list(self.points[0])
        if self.radius_m is not None:
            out["radius_m"] = self.radius_m
        return out


def fmt_num(x: float | None) -> str:
    """A number as the mission language writes it: no trailing `.0`, at most 1 mm precision."""
    if x is None:
        return ""
    r = round(float(x), 3)
    return str(int(r)) if r == int(r) else f"{r:g}"


def fmt_point(p: tuple[float, float]) -> str:
    """`(x, y)` in the mission language."""
    return f"({fmt_num(p[0])}, {fmt_num(p[1])})"


def _number(value: Any, where: str, problems: list[str]) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        problems.append(f"{where}: expected a number, got {json.dumps(value)}")
        return None
    return float(value)


def _xy(value: Any, where: str, problems: list[str]) -> tuple[float, float] | None:
    if not isinstance(value, list | tuple) or len(value) != 2:
        problems.append(f"{where}: expected [x, y], got {json.dumps(value)}")
        return None
    x = _number(value[0], f"{where}[0]", problems)
    y = _number(value[1], f"{where}[1]", problems)
    return None if x is None or y is None else (x, y)


def _signed_area(pts: list[tuple[float, float]]) -> float:
    n = len(pts)
    return 0.5 * sum(
        pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1] for i in range(n)
    )


def _segments_cross(p, q, r, s) -> bool:
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = orient(p, q, r), orient(p, q, s)
    d3, d4 = orient(r, s, p), orient(r, s, q)
    return d1 * d2 < 0 and d3 * d4 < 0


def _is_simple(pts: list[tuple[float, float]]) -> bool:
    n = len(pts)
    edges = [(pts[i], pts[(i + 1) % n]) for i in range(n)]
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            if _segments_cross(*edges[i], *edges[j]):
                return False
    return True


def _parse_mark(raw: Any, index: int, problems: list[str]) -> Annotation | None:
    where = f"marks[{index}]"
    if not isinstance(raw, dict):
        problems.append(f"{where}: expected an object, got {json.dumps(raw)}")
        return None
    kind = raw.get("kind")
    if kind not in ANNOTATION_KINDS:
        problems.append(
            f"{where}.kind: expected one of {', '.join(ANNOTATION_KINDS)}, got {json.dumps(kind)}"
        )
        return None
    mark_id = str(raw.get("id", f"mark-{index + 1}"))
    label = raw.get("label", "")
    if not isinstance(label, str):
        problems.append(f"{where}.label: expected a string, got {json.dumps(label)}")
        label = ""
    before = len(problems)
    radius = None
    if kind == "polygon":
        verts = raw.get("vertices")
        if not isinstance(verts, list) or len(verts) < 3:
            problems.append(f"{where}.vertices: expected at least 3 [x, y] points")
            return None
        if len(verts) > MAX_POLYGON_VERTICES:
            problems.append(
                f"{where}.vertices: {len(verts)} points, more than the "
                f"{MAX_POLYGON_VERTICES} a mark may have"
            )
            return None
        pts = [_xy(v, f"{where}.vertices[{k}]", problems) for k, v in enumerate(verts)]
        if len(problems) > before:
            return None
        area = _signed_area(pts)
        if abs(area) < 1e-6:
            problems.append(f"{where}.vertices: the polygon has no area")
            return None
        if not _is_simple(pts):
            problems.append(f"{where}.vertices: the polygon crosses itself")
            return None
        if area < 0:
            pts = pts[::-1]
        return Annotation(mark_id, kind, tuple(pts), None, label)
    center = _xy(raw.get("center", raw.get("position")), f"{where}.center", problems)
    if kind == "circle":
        radius = _number(raw.get("radius_m"), f"{where}.radius_m", problems)
        if radius is not None and radius <= 0:
            problems.append(f"{where}.radius_m: must be positive, got {fmt_num(radius)}")
    if len(problems) > before:
        return None
    return Annotation(mark_id, kind, (center,), radius, label)


def annotations_from_json(
    data: Any, bounds: tuple[float, float, float, float] | None = None
) -> tuple[Annotation, ...]:
    """Validate marks (`{"marks": [...]}` or a bare list); raise AnnotationError naming each
    bad field. With `bounds` (xmin, ymin, xmax, ymax) every coordinate must lie inside."""
    marks = data.get("marks") if isinstance(data, dict) else data
    if not isinstance(marks, list):
        raise AnnotationError(['expected {"marks": [...]} or a list of marks'])
    if len(marks) > MAX_MARKS:
        raise AnnotationError([f"marks: {len(marks)} marks, more than the {MAX_MARKS} allowed"])
    problems: list[str] = []
    out = [m for i, raw in enumerate(marks) if (m := _parse_mark(raw, i, problems)) is not None]
    ids = [m.id for m in out]
    for dup in sorted({i for i in ids if ids.count(i) > 1}):
        problems.append(f"marks: id {dup!r} is used twice")
    if bounds is not None:
        for i, m in enumerate(out):
            for x, y in m.points:
                if not (bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3]):
                    problems.append(
                        f"marks[{i}] ({m.id}): point ({fmt_num(x)}, {fmt_num(y)}) lies outside "
                        f"the operating area"
                    )
    if problems:
        raise AnnotationError(problems)
    return tuple(out)


def load_annotations(
    path: str | Path, bounds: tuple[float, float, float, float] | None = None
) -> tuple[Annotation, ...]:
    """Read and validate a marks JSON file (see annotations_from_json)."""
    from knowledge_base.safe_input import DuplicateKeyError, InputError, read_text, unique_keys

    p = Path(path)
    try:  # bounded and strictly UTF-8, as scene files are read; every key once
        data = json.loads(read_text(p), object_pairs_hook=unique_keys)
    except InputError as exc:
        raise AnnotationError([f"{p}: {q}" for q in exc.problems]) from None
    except json.JSONDecodeError as exc:
        raise AnnotationError([f"{p}:{exc.lineno}:{exc.colno}: not JSON: {exc.msg}"]) from exc
    except DuplicateKeyError as exc:
        raise AnnotationError([f"{p}: {exc}"]) from None
    try:
        return annotations_from_json(data, bounds)
    except AnnotationError as exc:
        raise AnnotationError([f"{p}: {q}" for q in exc.problems]) from exc


@dataclass(frozen=True, slots=True)
class DialogueTurn:
    """One turn of the conversation; the system's turns may carry the intent they grounded."""

    speaker: str  # "operator" | "system"
    text: str
    intent_xml: str | None = None


@dataclass(frozen=True, slots=True)
class UavState:
    """What is known of one UAV now."""

    id: str
    position: tuple[float, float, float]
    airborne: bool = False
    role: str = ""


@dataclass(frozen=True, slots=True)
class WorldState:
    """The site as the planner may know it: the scene (its hidden parts are never read here),
    UAV states, announced alerts and what has been mapped."""

    scene: Any
    uavs: tuple[UavState, ...] = ()
    alerts: tuple[str, ...] = ()
    mapped: str = "base area"
    t_s: float = 0.0

    def to_json(self) -> dict:
        return {
            "scene": getattr(self.scene, "name", None),
            "t_s": self.t_s,
            "uavs": [
                {"id": u.id, "position": list(u.position), "airborne": u.airborne, "role": u.role}
                for u in self.uavs
            ],
            "alerts": list(self.alerts),
            "mapped": self.mapped,
        }


def world_state_from_scene(scene: Any, kb: Any = None, t_s: float = 0.0) -> WorldState:
    """The world state before flight: UAVs on their pads, alerts announced by `t_s`."""
    fleet = getattr(kb, "fleet", {}) or {}
    uavs = []
    for u in getattr(scene, "uavs", ()):
        pos = tuple(float(c) for c in u.position) + (0.0,) * (3 - len(u.position))
        role = str(getattr(fleet.get(u.id), "role", "")) if u.id in fleet else ""
        uavs.append(UavState(u.id, pos[:3], False, role))
    alerts = []
    known_wind = getattr(scene, "known_wind_zones", None)
    for z in known_wind(t_s) if callable(known_wind) else ():
        alerts.append(
            f"wind zone {z.id} at {fmt_point(tuple(z.center[:2]))} radius {fmt_num(z.radius_m)} m"
        )
    known = getattr(scene, "known", None)
    mapped = "all ground (obstacles known)" if getattr(known, "obstacles", False) else "base area"
    return WorldState(scene, tuple(uavs), tuple(alerts), mapped, t_s)


@dataclass(frozen=True, slots=True)
class ContextPackage:
    """Everything a decision cycle reasons from (the paper's multi-model context package)."""

    latest_utterance: str
    world_state: WorldState
    annotations: tuple[Annotation, ...] = ()
    dialogue_history: tuple[DialogueTurn, ...] = field(default_factory=tuple)

    @property
    def scene(self) -> Any:
        return self.world_state.scene

    def to_json(self) -> dict:
        return {
            "latest_utterance": self.latest_utterance,
            "annotations": [a.to_json() for a in self.annotations],
            "dialogue_history": [
                {"speaker": t.speaker, "text": t.text, "intent_xml": t.intent_xml}
                for t in self.dialogue_history
            ],
            "world_state": self.world_state.to_json(),
        }
