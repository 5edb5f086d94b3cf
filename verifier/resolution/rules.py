"""The rules a plan is checked against: the knowledge base's rules merged with the program's
constraints, resolved to geometry and numbers (the checker's input besides the plan)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from dsl.span import Span

ANY_RELAY = "@relay"  # the other end of rule 3 when a mission has several relays


@dataclass(frozen=True, slots=True)
class LinkRule:
    """Whenever `a` is airborne outside the base area, `b` is airborne and within `max_m` (3-D).
    `b` may be "base" (the base station, always up), or ANY_RELAY: then the rule is met by any
    one of the relays `any_of` that is airborne and within `max_m` (rule 3, several relays)."""

    a: str
    b: str
    max_m: float
    span: Span | None = None  # None: the knowledge base's rule
    source: str = "kb"  # "kb" | "program"
    any_of: tuple[str, ...] = ()  # b == ANY_RELAY: the mission's relays, sorted

    @property
    def others(self) -> tuple[str, ...]:
        """Who can meet the rule: the relays of an any-relay rule, else (b,)."""
        return self.any_of if self.b == ANY_RELAY else (self.b,)

    @property
    def text(self) -> str:
        """How the rule reads in messages: `link UAV5 -- any relay (UAV3, UAV6)`."""
        if self.b == ANY_RELAY:
            return f"link {self.a} -- any relay ({', '.join(self.any_of)})"
        return f"link {self.a} -- {self.b}"


@dataclass(frozen=True, slots=True)
class AltitudeRule:
    """`uav` altitude `op` `limit_m` outside the base area; with over_unmapped only where the
    ground below the UAV is not yet mapped (rule 2)."""

    uav: str
    op: str  # ">=" | "<="
    limit_m: float
    over_unmapped: bool = False
    span: Span | None = None
    source: str = "kb"


@dataclass(frozen=True, slots=True)
class AltitudeBand:
    """While `task`'s scans and orbits run, `uav` flies within [low_m, high_m]."""

    uav: str
    low_m: float
    high_m: float
    task: str
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class AvoidRule:
    """No-fly region (2-D footprint, all altitudes), widened by margin_m."""

    region: Any  # knowledge_base.geometry.Region
    margin_m: float
    label: str
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class WindRule:
    """Stay out of every known wind zone (sphere, widened by margin_m) from its active_s on."""

    margin_m: float = 0.0
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class CoverRule:
    """Objective: by the end, `sensor` footprints cover >= fraction of the flyable part of region."""

    region: Any  # knowledge_base.geometry.Region
    sensor: str  # "scene" | "infrared"
    fraction: float  # 0..1
    label: str
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class Rules:
    links: tuple[LinkRule, ...] = ()
    relay_serves: tuple[tuple[str, str], ...] = ()  # (relay, UAV) of each `relay` action's list
    altitudes: tuple[AltitudeRule, ...] = ()
    bands: tuple[AltitudeBand, ...] = ()
    separation_m: float = 1.0  # collision distance unless a program states more
    separation_span: Span | None = None
    clearance_m: float = 5.0
    clearance_span: Span | None = None
    avoids: tuple[AvoidRule, ...] = ()
    wind: WindRule = field(default_factory=WindRule)
    geofence: Any = None  # knowledge_base.geometry.Region; None: the scene's operating area
    geofence_span: Span | None = None
    ceiling_m: float = 120.0
    deadline_s: float | None = None
    deadline_span: Span | None = None
    covers: tuple[CoverRule, ...] = ()
    # From the knowledge base, copied here so checks need nothing else:
    usable_endurance_s: float = 3240.0
    detour_allowance_s: float = 180.0
    tracking_margin_m: float = 3.0
    airframe_radius_m: float = 0.5
    base_area_radius_m: float = 50.0
    safe_transit_altitude_m: float = 60.0
    # The flyable bounds (the whole-plan flyability check):
    max_speed_mps: float = 10.0
    climb_rate_mps: float = 3.0
    descent_rate_mps: float = 2.0
    dv_max_mps: float = 2.0  # the KB acceleration over one second
