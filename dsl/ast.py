"""The mission language's AST: frozen, slotted dataclasses, each ending with its source span."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from dsl.span import NO_SPAN, Span

LENGTH_UNITS = {"m": 1.0, "km": 1000.0}
DURATION_UNITS = {"s": 1.0, "min": 60.0}
SPEED_UNITS = {"m/s": 1.0}
PERCENT_UNITS = {"%": 0.01}
UNIT_KINDS = {
    **{u: "length" for u in LENGTH_UNITS},
    **{u: "duration" for u in DURATION_UNITS},
    **{u: "speed" for u in SPEED_UNITS},
    **{u: "percentage" for u in PERCENT_UNITS},
}
UNITS_OF_KIND = {
    "length": ("m", "km"),
    "duration": ("s", "min"),
    "speed": ("m/s",),
    "percentage": ("%",),
}
_SCALE = {**LENGTH_UNITS, **DURATION_UNITS, **SPEED_UNITS, **PERCENT_UNITS}


@dataclass(frozen=True, slots=True)
class Name:
    text: str
    span: Span


@dataclass(frozen=True, slots=True)
class Quantity:
    value: float
    unit: str
    span: Span

    @property
    def kind(self) -> str:
        return UNIT_KINDS[self.unit]

    @property
    def si(self) -> float:
        """The value in SI (m, s, m/s) or as a fraction for %."""
        return round(self.value * _SCALE[self.unit], 9)


# ---- points -----------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Coord:
    x: float
    y: float
    z: float | None
    span: Span


@dataclass(frozen=True, slots=True)
class BasePoint:
    span: Span


@dataclass(frozen=True, slots=True)
class CenterOf:
    region: Region
    span: Span


@dataclass(frozen=True, slots=True)
class ObjectPoint:
    label: str
    span: Span


Point = Coord | BasePoint | CenterOf | ObjectPoint


# ---- regions ----------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ZoneRegion:
    span: Span


@dataclass(frozen=True, slots=True)
class AreaRegion:
    span: Span


@dataclass(frozen=True, slots=True)
class SectorRegion:
    name: Name
    span: Span


@dataclass(frozen=True, slots=True)
class CircleRegion:
    center: Point
    radius: Quantity
    span: Span


@dataclass(frozen=True, slots=True)
class RectRegion:
    corner_a: Point
    corner_b: Point
    span: Span


@dataclass(frozen=True, slots=True)
class PolygonRegion:
    vertices: tuple[Point, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class ObjectRegion:
    label: str
    span: Span


Region = (
    ZoneRegion
    | AreaRegion
    | SectorRegion
    | CircleRegion
    | RectRegion
    | PolygonRegion
    | ObjectRegion
)


# ---- conditions -------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class DoneCond:
    task: Name
    span: Span


@dataclass(frozen=True, slots=True)
class CoveredCond:
    task: Name
    region: Region
    percent: Quantity
    span: Span


@dataclass(frozen=True, slots=True)
class TimeCond:
    at: Quantity
    span: Span


CondAtom = DoneCond | CoveredCond | TimeCond


@dataclass(frozen=True, slots=True)
class Condition:
    atoms: tuple[CondAtom, ...]
    span: Span


# ---- declarations and constraints ---------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Binding:
    uav: Name
    role: Name
    span: Span


@dataclass(frozen=True, slots=True)
class FleetBlock:
    bindings: tuple[Binding, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class LinkConstraint:
    a: Name
    b: Name  # text "base" for the base station
    limit: Quantity
    span: Span


@dataclass(frozen=True, slots=True)
class AltitudeConstraint:
    uav: Name
    op: str  # ">=" | "<="
    limit: Quantity
    over_unmapped: bool
    span: Span


@dataclass(frozen=True, slots=True)
class BandConstraint:
    uav: Name
    low: Quantity
    high: Quantity
    task: Name
    span: Span


@dataclass(frozen=True, slots=True)
class SeparationConstraint:
    distance: Quantity
    span: Span


@dataclass(frozen=True, slots=True)
class ClearanceConstraint:
    distance: Quantity
    span: Span


@dataclass(frozen=True, slots=True)
class AvoidConstraint:
    region: Region
    margin: Quantity | None
    span: Span


@dataclass(frozen=True, slots=True)
class AvoidWindConstraint:
    margin: Quantity | None
    span: Span


@dataclass(frozen=True, slots=True)
class GeofenceConstraint:
    region: Region
    span: Span


@dataclass(frozen=True, slots=True)
class DeadlineConstraint:
    limit: Quantity
    span: Span


@dataclass(frozen=True, slots=True)
class CoverConstraint:
    region: Region
    sensor: str
    percent: Quantity
    span: Span


Constraint = (
    LinkConstraint
    | AltitudeConstraint
    | BandConstraint
    | SeparationConstraint
    | ClearanceConstraint
    | AvoidConstraint
    | AvoidWindConstraint
    | GeofenceConstraint
    | DeadlineConstraint
    | CoverConstraint
)


@dataclass(frozen=True, slots=True)
class ConstraintsBlock:
    constraints: tuple[Constraint, ...]
    span: Span


# ---- actions ----------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Option:
    """An optional setting of an action: key is altitude, speed, spacing, laps or with."""

    key: str
    value: Quantity | float | str
    span: Span


@dataclass(frozen=True, slots=True)
class Takeoff:
    altitude: Quantity
    span: Span


@dataclass(frozen=True, slots=True)
class Goto:
    target: Point
    options: tuple[Option, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Scan:
    region: Region
    sensor: str
    pattern: str
    altitude: Quantity
    options: tuple[Option, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Orbit:
    center: Point
    radius: Quantity
    altitude: Quantity
    options: tuple[Option, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Station:
    point: Point
    altitude: Quantity
    until: Condition | None
    span: Span


@dataclass(frozen=True, slots=True)
class Relay:
    served: tuple[Name, ...]
    altitude: Quantity
    until: Condition | None
    span: Span


@dataclass(frozen=True, slots=True)
class Hold:
    duration: Quantity | None
    until: Condition | None
    span: Span


@dataclass(frozen=True, slots=True)
class Return:
    span: Span


@dataclass(frozen=True, slots=True)
class Land:
    span: Span


Action = Takeoff | Goto | Scan | Orbit | Station | Relay | Hold | Return | Land


@dataclass(frozen=True, slots=True)
class Task:
    name: Name
    uav: Name
    after: Condition | None
    actions: tuple[Action, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Comment:
    text: str  # including the leading '#'
    span: Span


Item = FleetBlock | ConstraintsBlock | Task


@dataclass(frozen=True, slots=True)
class Program:
    name: str
    items: tuple[Item, ...]
    comments: tuple[Comment, ...]
    span: Span

    @property
    def bindings(self) -> tuple[Binding, ...]:
        return tuple(b for i in self.items if isinstance(i, FleetBlock) for b in i.bindings)

    @property
    def constraints(self) -> tuple[Constraint, ...]:
        return tuple(
            c for i in self.items if isinstance(i, ConstraintsBlock) for c in i.constraints
        )

    @property
    def tasks(self) -> tuple[Task, ...]:
        return tuple(i for i in self.items if isinstance(i, Task))


def option(options: tuple[Option, ...], key: str) -> Option | None:
    """The first option with this key, or None."""
    return next((o for o in options if o.key == key), None)


def strip_spans(node):
    """A copy of an AST with every span replaced by NO_SPAN: for comparing structure."""
    if isinstance(node, tuple):
        return tuple(strip_spans(n) for n in node)
    if not dataclasses.is_dataclass(node) or isinstance(node, Span):
        return node
    changes = {}
    for f in dataclasses.fields(node):
        value = getattr(node, f.name)
        changes[f.name] = NO_SPAN if f.name == "span" else strip_spans(value)
    return dataclasses.replace(node, **changes)
