"""Typed knowledge-base objects: fleet, limits (SI floats), rules, objectives, tactics, exemplars."""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

ROLES = ("inspector", "searcher", "relay")
PAYLOADS = ("scene", "infrared", "comms")

_DIGITS = re.compile(r"(\d+)")


def natural_key(uav_id: str) -> tuple:
    """Sort key for ids with numbers in them, in numeric order: UAV2 before UAV10."""
    parts = _DIGITS.split(str(uav_id))
    return tuple((0, int(p), p) if p.isdecimal() else (1, 0, p) for p in parts if p != "")


def fleet_order(uav_ids: Iterable[str]) -> list[str]:
    """UAV ids in fleet order: numeric order of the numbers in them (UAV1, UAV2, ..., UAV10)."""
    return sorted(uav_ids, key=natural_key)


@dataclass(frozen=True, slots=True)
class UavSpec:
    """One fleet UAV: role, speed limit, payload and the altitude band its duty flies in."""

    id: str
    role: str
    max_speed_mps: float
    cruise_speed_mps: float
    payload: tuple[str, ...]
    duty: str
    duty_band_m: tuple[float, float]

    def has(self, sensor: str) -> bool:
        """True when the payload carries this sensor ("scene", "infrared", "comms")."""
        return sensor in self.payload


@dataclass(frozen=True, slots=True)
class SensorSpec:
    """A downward camera whose footprint is a disc of radius altitude * tan(fov / 2)."""

    name: str
    field_of_view_rad: float
    maps: bool = False
    detection_threshold: float | None = None

    @property
    def footprint_ratio(self) -> float:
        """Footprint radius per metre of altitude (1.0 for a 90 deg camera)."""
        return round(math.tan(self.field_of_view_rad / 2), 12)

    def footprint_radius_m(self, altitude_m: float) -> float:
        """Footprint disc radius at this altitude."""
        return altitude_m * self.footprint_ratio


@dataclass(frozen=True, slots=True)
class Limits:
    """Every number of the spec's knowledge-base table, as floats in SI units."""

    cruise_speed_mps: float
    max_speed_mps: float  # the slowest fleet UAV's limit; per UAV see UavSpec.max_speed_mps
    climb_rate_mps: float
    descent_rate_mps: float
    accel_mps2: float
    endurance_s: float
    reserve_fraction: float
    sensors: dict[str, SensorSpec]
    lane_overlap: float
    airframe_radius_m: float
    tracking_margin_m: float
    collision_distance_m: float
    default_clearance_m: float
    safe_transit_altitude_m: float
    mapping_margin_m: float
    detour_allowance_s: float
    base_area_radius_m: float
    relay_link_m: float
    relay_base_m: float

    def __hash__(self) -> int:
        return hash((self.cruise_speed_mps, self.endurance_s, tuple(sorted(self.sensors))))

    @property
    def usable_endurance_s(self) -> float:
        """Endurance less the reserve (54 min = 3240 s with the built-in numbers)."""
        return self.endurance_s * (1.0 - self.reserve_fraction)

    @property
    def detection_threshold(self) -> float:
        """Thermal signature at or above which an infrared footprint detects a survivor."""
        value = self.sensors["infrared"].detection_threshold
        return 0.5 if value is None else value

    def footprint_radius_m(self, sensor: str, altitude_m: float) -> float:
        """Footprint radius of `sensor` at this altitude."""
        return self.sensors[sensor].footprint_radius_m(altitude_m)

    def lane_spacing_m(self, sensor: str, altitude_m: float) -> float:
        """Default scan lane spacing: footprint width less the overlap (1.8 x altitude)."""
        return 2.0 * self.footprint_radius_m(sensor, altitude_m) * (1.0 - self.lane_overlap)

    @property
    def obstacle_distance_m(self) -> float:
        """Minimum planned centre distance from a known obstacle: clearance + airframe + margin."""
        return self.default_clearance_m + self.airframe_radius_m + self.tracking_margin_m

    @property
    def uav_distance_m(self) -> float:
        """Minimum planned distance between two UAVs: collision distance + twice the margin."""
        return self.collision_distance_m + 2.0 * self.tracking_margin_m

    def ceiling_m(self, scene: Any) -> float:
        """The ceiling comes from the scene's area."""
        return float(scene.area.ceiling_m)


@dataclass(frozen=True, slots=True)
class Rule:
    """One hard rule of every mission."""

    id: int
    name: str
    text: str
    applies_to: tuple[str, ...]
    limits: tuple[str, ...]
    codes: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Objective:
    """One part of mission success (or a quality figure)."""

    name: str
    kind: str  # "coverage" | "rules" | "quality"
    role: str
    sensor: str | None = None
    region: str | None = None
    min_coverage: float | None = None  # fraction 0-1
    rules: tuple[int, ...] = ()
    code: str | None = None
    text: str = ""


@dataclass(frozen=True, slots=True)
class TacticParameter:
    name: str
    default: str | int | float
    text: str = ""


@dataclass(frozen=True, slots=True)
class Tactic:
    """A named, reusable way to do a duty, retrieved by keywords and task type."""

    name: str
    duty: str
    roles: tuple[str, ...]
    task_types: tuple[str, ...]
    keywords: tuple[str, ...]
    when: str
    parameters: tuple[TacticParameter, ...]
    template: str


@dataclass(frozen=True, slots=True)
class Reasoning:
    """The four reasoning steps of an exemplar (Algorithm 1)."""

    analyze: str
    retrieve: str
    assign: str
    sequence: str


@dataclass(frozen=True, slots=True)
class Exemplar:
    """An intent, its reasoning and the mission program it leads to, against a known scene."""

    id: str
    intent: str
    task_type: str
    keywords: tuple[str, ...]
    reasoning: Reasoning
    program_file: str
    program: str
    scene_seed: int


@dataclass(frozen=True)
class KnowledgeBase:
    """The whole knowledge base as typed objects; `digest()` identifies its content.

    `fleet` is in fleet order (`fleet_order`); `fleet_name` is the fleet it was loaded with
    (`load_kb(fleet=...)`: a shipped name or a file), None for the knowledge base's own."""

    fleet: dict[str, UavSpec]
    limits: Limits
    rules: tuple[Rule, ...]
    objectives: tuple[Objective, ...]
    tactics: tuple[Tactic, ...]
    exemplars: tuple[Exemplar, ...]
    source: str = "<built-in>"
    canonical: str = field(default="", repr=False)
    fleet_name: str | None = field(default=None, compare=False)  # content is what compares

    def __hash__(self) -> int:
        return hash(self.canonical)

    def digest(self) -> str:
        """`sha256:` of a canonical serialisation of the content (not of comments or layout)."""
        return "sha256:" + hashlib.sha256(self.canonical.encode("utf-8")).hexdigest()

    def uav(self, uav_id: str) -> UavSpec | None:
        """The fleet UAV with this id, or None."""
        return self.fleet.get(uav_id)

    def uavs_with_role(self, role: str) -> list[UavSpec]:
        """Fleet UAVs whose default role is `role`, in fleet order (UAV2 before UAV10)."""
        return [self.fleet[uid] for uid in fleet_order(self.fleet) if self.fleet[uid].role == role]

    def fleet_ids(self) -> list[str]:
        """The fleet's UAV ids in fleet order."""
        return fleet_order(self.fleet)

    def rule(self, rule_id: int) -> Rule | None:
        """Rule by its number (1-7)."""
        return next((r for r in self.rules if r.id == rule_id), None)

    def tactic(self, name: str) -> Tactic | None:
        """Tactic by name."""
        return next((t for t in self.tactics if t.name == name), None)

    def exemplar(self, exemplar_id: str) -> Exemplar | None:
        """Exemplar by id."""
        return next((e for e in self.exemplars if e.id == exemplar_id), None)
