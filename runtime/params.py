"""Numbers the runtime flies by: the knowledge base's own typed limits and fleet (no copies, no
defaults of its own), plus the simulation's physics settings."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

from knowledge_base.kb import load_kb
from knowledge_base.kb_model import KnowledgeBase
from knowledge_base.kb_model import Limits as KbLimits

ROLES = ("inspector", "searcher", "relay")


@dataclass(frozen=True, slots=True)
class Limits:
    """A knowledge base as the runtime reads it: `kb` (its `kb_model.Limits`; every number there
    is read through by the KB's own name, e.g. `lim.tracking_margin_m`) and what the runtime
    derives from its fleet, sensors and objectives. Built by `limits_from_kb`."""

    kb: KbLimits
    roles: dict[str, str]  # UAV id -> role, from the fleet
    footprint_ratio: float  # the cameras' smallest footprint radius per metre of altitude
    coverage_fraction: float  # the smallest coverage objective
    detection_threshold: float  # infrared; a field so that a run may be stricter than the KB

    def __getattr__(self, name: str) -> Any:
        # Only reached for names that are not fields: the KB's own numbers and properties.
        if name.startswith("_") or name == "kb":
            raise AttributeError(name)
        return getattr(self.kb, name)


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


def limits_from_kb(kb: KnowledgeBase | Limits | None) -> Limits:
    """The runtime's view of a typed knowledge base (None: the built-in one)."""
    if isinstance(kb, Limits):
        return kb
    if kb is None:
        return _builtin()
    ratios = [s.footprint_ratio for s in kb.limits.sensors.values()]
    covers = [
        o.min_coverage for o in kb.objectives if o.kind == "coverage" and o.min_coverage is not None
    ]
    return Limits(
        kb=kb.limits,
        roles={uid: spec.role for uid, spec in kb.fleet.items()},
        footprint_ratio=min(ratios),
        coverage_fraction=min(covers) if covers else 1.0,  # none stated: judged on all cells
        detection_threshold=kb.limits.detection_threshold,
    )


@cache
def _builtin() -> Limits:
    return limits_from_kb(load_kb())
