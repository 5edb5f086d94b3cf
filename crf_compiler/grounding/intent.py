"""The structured intent (the paper's "Intention XML"): a validated value, to XML and back."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace

TASK_TYPES = ("map_and_search", "map", "search", "inspect", "relay")
TARGET_KINDS = ("zone", "area", "sector", "object", "point", "region")
PRIORITIES = ("high", "normal", "low")
SOURCES = ("utterance", "annotation", "feedback", "dialogue")
PATTERNS = ("lawnmower", "spiral", "perimeter")
SCOPES = ("all", "map", "search", "inspect")

# kind -> the fields it needs (besides kind)
CONSTRAINT_KINDS: dict[str, tuple[str, ...]] = {
    "use_thermal_imaging": (),
    "use_scene_camera": (),
    "keep_relay_link": (),
    "avoid": ("value",),  # value: a mission-language region; amount: margin in m
    "altitude": ("uav", "op", "amount"),  # amount in m
    "scan_altitude": ("applies_to", "amount"),  # the altitude of the scans of one duty
    "clearance": ("amount",),
    "deadline": ("amount",),  # amount in s
    "pattern": ("value", "applies_to"),
    "schedule": ("value",),  # "sequential" | "pipelined"
    "team": ("amount",),  # how many field UAVs (not counting the relay) work on the task
    "relay_altitude": ("amount",),  # the relay's altitude in m ("a high-altitude relay")
    "direct": (),  # urgent: straight to the landmark, no mapping first
}


class IntentError(ValueError):
    """An intent that breaks the schema; the message names the field."""


@dataclass(frozen=True, slots=True)
class IntentConstraint:
    """A condition or preference that affects tactical choice (`use_thermal_imaging`,
    `avoid sector B`, `altitude UAV3 >= 80 m`, `pattern spiral`)."""

    kind: str
    value: str = ""
    uav: str = ""
    op: str = ""
    amount: float | None = None
    applies_to: str = ""
    source: str = "utterance"
    text: str = ""

    def __post_init__(self) -> None:
        need = CONSTRAINT_KINDS.get(self.kind)
        if need is None:
            raise IntentError(f"constraint.kind: unknown kind {self.kind!r}")
        for name in need:
            if getattr(self, name) in ("", None):
                raise IntentError(f"constraint {self.kind}: field {name!r} is required")
        if self.source not in SOURCES:
            raise IntentError(f"constraint {self.kind}.source: unknown source {self.source!r}")
        if self.op and self.op not in (">=", "<="):
            raise IntentError(f"constraint {self.kind}.op: expected >= or <=, got {self.op!r}")
        if self.amount is not None and self.amount < 0:
            raise IntentError(f"constraint {self.kind}.amount: must not be negative")
        if self.kind == "pattern" and self.value not in PATTERNS:
            raise IntentError(f"constraint pattern.value: expected one of {PATTERNS}")
        if self.applies_to and self.applies_to not in SCOPES:
            raise IntentError(f"constraint {self.kind}.applies_to: expected one of {SCOPES}")
        if self.kind == "schedule" and self.value not in ("sequential", "pipelined"):
            raise IntentError("constraint schedule.value: expected sequential or pipelined")

    def describe(self) -> str:
        """A short human phrase, as the mission language would say it where it can."""
        k = self.kind
        if k == "avoid":
            margin = f" margin {_num(self.amount)} m" if self.amount else ""
            return f"avoid {self.value}{margin}"
        if k == "altitude":
            return f"altitude {self.uav} {self.op} {_num(self.amount)} m"
        if k == "scan_altitude":
            return f"{self.applies_to} scans at {_num(self.amount)} m"
        if k == "clearance":
            return f"clearance >= {_num(self.amount)} m"
        if k == "deadline":
            return f"deadline {_num(self.amount / 60.0)} min"
        if k == "pattern":
            return f"pattern {self.value} ({self.applies_to} scans)"
        if k == "schedule":
            return f"schedule {self.value}"
        if k == "team":
            return f"{_num(self.amount)} field UAVs"
        if k == "relay_altitude":
            return f"relay at {_num(self.amount)} m"
        if k == "direct":
            return "straight to the target, no mapping first"
        return k.replace("_", " ")


def _num(x: float | None) -> str:
    if x is None:
        return ""
    r = round(float(x), 3)
    return str(int(r)) if r == int(r) else f"{r:g}"


@dataclass(frozen=True, slots=True)
class Target:
    """What the task is about: an object of the scene, coordinates, or a region."""

    kind: str
    object_id: str = ""
    label: str = ""
    coordinates: tuple[float, float] | None = None
    region: str = ""  # the mission-language region or point the planner uses

    def __post_init__(self) -> None:
        if self.kind not in TARGET_KINDS:
            raise IntentError(f"target.kind: expected one of {TARGET_KINDS}, got {self.kind!r}")
        if self.kind == "object" and not (self.object_id and self.label):
            raise IntentError("target: an object target needs object_id and label")
        if self.kind == "point" and self.coordinates is None:
            raise IntentError("target: a point target needs coordinates")
        if not self.region:
            raise IntentError("target.region: required")


@dataclass(frozen=True, slots=True)
class SpatialContext:
    """The geospatial scope of the task: a mission-language region and how it was named."""

    region: str
    description: str = ""

    def __post_init__(self) -> None:
        if not self.region:
            raise IntentError("spatial_context.region: required")


@dataclass(frozen=True, slots=True)
class Intent:
    """The grounded intent that planning starts from."""

    task_type: str
    target: Target
    spatial_context: SpatialContext
    priority: str = "normal"
    constraints: tuple[IntentConstraint, ...] = field(default_factory=tuple)
    utterance: str = ""

    def __post_init__(self) -> None:
        if self.task_type not in TASK_TYPES:
            raise IntentError(f"task_type: expected one of {TASK_TYPES}, got {self.task_type!r}")
        if self.priority not in PRIORITIES:
            raise IntentError(f"priority: expected one of {PRIORITIES}, got {self.priority!r}")

    def has(self, kind: str) -> bool:
        """Whether a constraint of this kind is present."""
        return any(c.kind == kind for c in self.constraints)

    def of_kind(self, kind: str) -> tuple[IntentConstraint, ...]:
        """The constraints of one kind, in order."""
        return tuple(c for c in self.constraints if c.kind == kind)

    def with_constraints(self, extra: tuple[IntentConstraint, ...]) -> Intent:
        """A copy with constraints added (duplicates dropped, later ones kept last)."""
        merged = [c for c in self.constraints if c not in extra] + list(extra)
        return replace(self, constraints=tuple(merged))

    def to_xml(self) -> str:
        """The paper's Intention XML."""
        root = ET.Element("intent")
        ET.SubElement(root, "task_type").text = self.task_type
        t = ET.SubElement(root, "target", kind=self.target.kind)
        if self.target.object_id:
            ET.SubElement(t, "object_id").text = self.target.object_id
        if self.target.label:
            ET.SubElement(t, "label").text = self.target.label
        if self.target.coordinates is not None:
            x, y = self.target.coordinates
            ET.SubElement(t, "coordinates", x=_num(x), y=_num(y))
        ET.SubElement(t, "region").text = self.target.region
        ET.SubElement(root, "priority").text = self.priority
        cs = ET.SubElement(root, "constraints")
        for c in self.constraints:
            attrs = {"kind": c.kind, "source": c.source}
            for name in ("value", "uav", "op", "applies_to"):
                if getattr(c, name):
                    attrs[name] = getattr(c, name)
            if c.amount is not None:
                attrs["amount"] = _num(c.amount)
            ET.SubElement(cs, "constraint", attrs).text = c.text or None
        sc = ET.SubElement(root, "spatial_context", region=self.spatial_context.region)
        sc.text = self.spatial_context.description or None
        if self.utterance:
            ET.SubElement(root, "utterance").text = self.utterance
        ET.indent(root, "  ")
        return ET.tostring(root, encoding="unicode") + "\n"

    def to_json(self) -> dict:
        return {
            "task_type": self.task_type,
            "target": {
                "kind": self.target.kind,
                "object_id": self.target.object_id,
                "label": self.target.label,
                "coordinates": list(self.target.coordinates) if self.target.coordinates else None,
                "region": self.target.region,
            },
            "priority": self.priority,
            "constraints": [
                {"kind": c.kind, "description": c.describe(), "source": c.source, "text": c.text}
                for c in self.constraints
            ],
            "spatial_context": {
                "region": self.spatial_context.region,
                "description": self.spatial_context.description,
            },
            "utterance": self.utterance,
        }


def _text(el: ET.Element, tag: str, required: bool = True) -> str:
    child = el.find(tag)
    if child is None or not (child.text or "").strip():
        if required:
            raise IntentError(f"intent XML: <{tag}> is missing or empty")
        return ""
    return child.text.strip()


def _float(raw: str | None, where: str) -> float:
    try:
        return float(raw)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise IntentError(f"intent XML: {where} is not a number: {raw!r}") from None


def _target_from_xml(t: ET.Element | None) -> Target:
    if t is None:
        raise IntentError("intent XML: <target> is missing")
    coords = None
    c = t.find("coordinates")
    if c is not None:
        coords = (_float(c.get("x"), "coordinates@x"), _float(c.get("y"), "coordinates@y"))
    return Target(
        kind=t.get("kind", ""),
        object_id=_text(t, "object_id", False),
        label=_text(t, "label", False),
        coordinates=coords,
        region=_text(t, "region"),
    )


def _constraint_from_xml(c: ET.Element) -> IntentConstraint:
    amount = c.get("amount")
    return IntentConstraint(
        kind=c.get("kind", ""),
        value=c.get("value", ""),
        uav=c.get("uav", ""),
        op=c.get("op", ""),
        amount=None if amount is None else _float(amount, "constraint@amount"),
        applies_to=c.get("applies_to", ""),
        source=c.get("source", "utterance"),
        text=(c.text or "").strip(),
    )


def intent_from_xml(text: str) -> Intent:
    """Parse and validate Intention XML; raise IntentError naming what is wrong."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise IntentError(f"intent XML: not well-formed: {exc}") from None
    if root.tag != "intent":
        raise IntentError(f"intent XML: root element is <{root.tag}>, expected <intent>")
    sc = root.find("spatial_context")
    if sc is None:
        raise IntentError("intent XML: <spatial_context> is missing")
    cs = root.find("constraints")
    constraints = () if cs is None else tuple(_constraint_from_xml(c) for c in cs)
    return Intent(
        task_type=_text(root, "task_type"),
        target=_target_from_xml(root.find("target")),
        spatial_context=SpatialContext(sc.get("region", ""), (sc.text or "").strip()),
        priority=_text(root, "priority", False) or "normal",
        constraints=constraints,
        utterance=_text(root, "utterance", False),
    )


@dataclass(frozen=True, slots=True)
class Clarification:
    """A question back to the operator instead of a guess."""

    question: str
    reference: str = ""
    options: tuple[str, ...] = ()

    def to_json(self) -> dict:
        return {
            "question": self.question,
            "reference": self.reference,
            "options": list(self.options),
        }
