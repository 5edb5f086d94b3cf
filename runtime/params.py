"""Numbers the runtime flies by: the knowledge base's limits, read defensively, plus physics settings."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace
from typing import Any

log = logging.getLogger(__name__)

ROLES = ("inspector", "searcher", "relay")


@dataclass(frozen=True, slots=True)
class Limits:
    """The knowledge base's quantities the runtime uses (defaults are spec/knowledge-base.md's)."""

    cruise_speed_mps: float = 9.5
    max_speed_mps: float = 10.0
    climb_rate_mps: float = 3.0
    descent_rate_mps: float = 2.0
    horizontal_accel_mps2: float = 2.0
    endurance_s: float = 3600.0
    reserve_fraction: float = 0.1
    footprint_ratio: float = 1.0  # footprint radius / altitude (90 deg field of view)
    ir_threshold: float = 0.5
    airframe_radius_m: float = 0.5
    tracking_margin_m: float = 3.0
    separation_m: float = 1.0
    clearance_m: float = 5.0
    safe_transit_altitude_m: float = 60.0
    base_area_radius_m: float = 50.0
    link_max_m: float = 400.0
    relay_base_max_m: float = 1000.0
    coverage_fraction: float = 0.95
    roles: dict[str, str] = field(
        default_factory=lambda: {"UAV1": "inspector", "UAV2": "searcher", "UAV3": "relay"}
    )

    @property
    def usable_endurance_s(self) -> float:
        """Flight time before the reserve is touched."""
        return self.endurance_s * (1.0 - self.reserve_fraction)


@dataclass(frozen=True, slots=True)
class SimSettings:
    """Physics and loop rates of the simulation (not knowledge: how we simulate)."""

    physics_dt_s: float = 0.01
    control_rate_hz: float = 25.0
    monitor_rate_hz: float = 10.0
    sensor_rate_hz: float = 10.0
    mapping_rate_hz: float = 1.0
    coverage_rate_hz: float = 1.0  # footprints swept as capsules between samples
    state_trace_rate_hz: float = 1.0
    mapping_rays_per_side: int = 24
    map_cell_m: float = 2.0
    coverage_cell_m: float = 2.0
    link_grace_s: float = 3.0
    link_hold_s: float = 15.0
    end_slack_s: float = 600.0
    mass_kg: float = 1.5
    drag_coef_kg_per_m: float = 0.03  # F = c |v_air| v_air
    gust_fraction: float = 0.1  # seeded gust amplitude, fraction of wind_mps

    def control_substeps(self) -> int:
        """Physics steps per control step; the control period must be a whole multiple of dt."""
        ratio = 1.0 / (self.control_rate_hz * self.physics_dt_s)
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-9:
            raise ValueError(
                f"control_rate_hz={self.control_rate_hz}: the control period must be a whole "
                f"multiple of physics_dt_s={self.physics_dt_s} (got ratio {ratio:.6g})"
            )
        return n

    def every(self, rate_hz: float) -> int:
        """Control steps between two runs of a task at rate_hz (at least 1)."""
        return max(1, round(self.control_rate_hz / rate_hz))


_NAMES: dict[str, tuple[str, ...]] = {
    "cruise_speed_mps": ("cruise_speed_mps", "cruise_mps", "cruise_speed"),
    "max_speed_mps": ("max_speed_mps", "max_speed"),
    "climb_rate_mps": ("climb_rate_mps", "climb_mps", "climb_rate"),
    "descent_rate_mps": ("descent_rate_mps", "descent_mps", "descent_rate"),
    "horizontal_accel_mps2": ("horizontal_accel_mps2", "accel_mps2", "acceleration_mps2"),
    "endurance_s": ("endurance_s",),
    "reserve_fraction": ("reserve_fraction", "endurance_reserve_fraction", "reserve"),
    "ir_threshold": ("detection_threshold", "ir_threshold", "infrared_threshold"),
    "airframe_radius_m": ("airframe_radius_m", "collision_radius_m"),
    "tracking_margin_m": ("tracking_margin_m", "tracking_error_margin_m"),
    "separation_m": ("separation_m", "collision_distance_m"),
    "clearance_m": ("clearance_m", "default_clearance_m", "obstacle_clearance_m"),
    "safe_transit_altitude_m": ("safe_transit_altitude_m", "transit_altitude_m"),
    "base_area_radius_m": ("base_area_radius_m", "base_radius_m"),
    "link_max_m": ("relay_link_m", "link_max_m", "link_range_m"),
    "relay_base_max_m": ("relay_base_m", "relay_base_max_m", "base_link_m"),
}


def _lookup(sources: list[Any], names: tuple[str, ...]) -> Any:
    for src in sources:
        for name in names:
            val = src.get(name) if isinstance(src, dict) else getattr(src, name, None)
            if isinstance(val, (int, float)) and not isinstance(val, bool):
                return float(val)
    return None


def limits_from_kb(kb: Any) -> Limits:
    """Read the runtime's numbers from a knowledge base (knowledge_base.kb.KnowledgeBase or a
    mapping); any quantity the KB does not state keeps the spec's default, which is logged."""
    if kb is None:
        return Limits()
    if isinstance(kb, Limits):
        return kb
    fleet = _get(kb, "fleet") or {}
    specs = list(fleet.values()) if isinstance(fleet, dict) else list(fleet)
    sources = [s for s in (_get(kb, "limits"), kb, *specs) if s is not None]
    found: dict[str, Any] = {}
    for attr, names in _NAMES.items():
        val = _lookup(sources, names)
        if val is None:
            log.debug("knowledge base states no %s; using the default", attr)
        else:
            found[attr] = val
    ratio = _footprint_ratio(_get(kb, "limits"))
    if ratio is not None:
        found["footprint_ratio"] = ratio
    cover = _coverage_fraction(_get(kb, "objectives"))
    if cover is not None:
        found["coverage_fraction"] = cover
    roles = {}
    if isinstance(fleet, dict):
        for uid, spec in fleet.items():
            role = _get(spec, "role")
            if isinstance(role, str):
                roles[uid] = role
    if roles:
        found["roles"] = roles
    return replace(Limits(), **found)


def _get(obj: Any, name: str) -> Any:
    return obj.get(name) if isinstance(obj, dict) else getattr(obj, name, None)


def _footprint_ratio(limits: Any) -> float | None:
    """The cameras' footprint radius per metre of altitude (the smallest, to be conservative)."""
    sensors = _get(limits, "sensors") if limits is not None else None
    if not isinstance(sensors, dict):
        return None
    ratios = [
        float(r)
        for r in (_get(s, "footprint_ratio") for s in sensors.values())
        if isinstance(r, (int, float))
    ]
    return min(ratios) if ratios else None


def _coverage_fraction(objectives: Any) -> float | None:
    """The smallest coverage threshold of the KB's coverage objectives."""
    vals = [
        float(_get(o, "min_coverage"))
        for o in (objectives or ())
        if _get(o, "kind") == "coverage" and isinstance(_get(o, "min_coverage"), (int, float))
    ]
    return min(vals) if vals else None
