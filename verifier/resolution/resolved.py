"""The resolved program: names bound to fleet UAVs, regions and points to scene geometry,
quantities to SI numbers. What lowering consumes."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from dsl import ast as A
from dsl.diagnostics import Diagnostic
from dsl.span import Span
from verifier.resolution.rules import Rules


@dataclass(frozen=True, slots=True)
class RCondition:
    """Conjunction of atoms: ("done", task) | ("covered", task, region, fraction, label) |
    ("time", t_s)."""

    atoms: tuple[tuple, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class RAction:
    kind: str  # takeoff goto scan orbit station relay hold return land
    span: Span
    altitude_m: float | None = None
    point: tuple[float, float] | None = None  # goto target, orbit centre, station point
    point_z: float | None = None  # a 3-D goto target's own altitude
    region: Any = None  # scan region (knowledge_base.geometry.Region)
    region_label: str = ""
    sensor: str | None = None
    pattern: str | None = None
    spacing_m: float | None = None
    speed_mps: float | None = None
    radius_m: float | None = None
    laps: int = 1
    served: tuple[str, ...] = ()
    until: RCondition | None = None
    duration_s: float | None = None


@dataclass(frozen=True, slots=True)
class RTask:
    name: str
    uav: str
    role: str
    after: RCondition | None
    actions: tuple[RAction, ...]
    span: Span


@dataclass(frozen=True)
class Resolved:
    program: A.Program
    roles: dict[str, str]  # uav -> role, from the fleet block
    tasks: tuple[RTask, ...]
    rules: Rules
    diagnostics: tuple[Diagnostic, ...] = field(default=())

    @property
    def ok(self) -> bool:
        return not any(d.is_error for d in self.diagnostics)
