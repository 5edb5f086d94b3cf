"""What a relay track is asked to do: one frozen request, built by the lowering
(verifier.lowering.relay_setup.relay_request) for a lowered and a refined relay alike."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

DEFAULT_RLIMIT = 5_000_000  # z3 resource count per check (deterministic, not a timer)
# A finer knot period: a track's velocity may change by the flyability bound at every knot, so
# finer knots turn sharper (a follower track at 5 s knots cut into an avoided sector's margin
# where one at 2.5 s keeps out: avoid-northwest seed 16)
FINE_KNOT_S = 2.5


@dataclass(frozen=True)
class RelayRequest:
    """A relay track at `altitude_m` from `start` = (t_s, xyz) until `end_t_s`.

    It keeps every served UAV (while airborne outside the base area, `base_area_m`) within its
    link limit less margin_uav_m, the base within base_limit_m less margin_base_m, the geofence
    box (xmin, ymin, xmax, ymax) less margin_base_m, the speed and velocity-change limits (hover
    at both ends), and stays out of avoided regions (region, margin_m) and known wind zones
    (radius + wind_margin_m, from active_s on). `start_velocity_mps` (vx, vy): the relay's
    velocity at `start` (a track re-made in flight continues from the relay's state).
    `knot_period_s`, `rlimit` and `method` ("auto": a follower candidate first, then z3; "z3":
    straight to z3; "follow": the follower candidates, mended by z3 where they fail, and no
    more) steer the solver."""

    served: Sequence[tuple[str, Any]]  # (uav, a UavTrack or [(t_s, (x, y, z)), ...])
    link_limits_m: Mapping[str, float]
    base_xyz: Sequence[float]
    base_limit_m: float
    altitude_m: float
    start: tuple[float, Sequence[float]]
    end_t_s: float
    max_speed_mps: float
    accel_limit_mps: float
    geofence: Sequence[float]
    margin_uav_m: float = 6.0
    margin_base_m: float = 3.0
    avoid: Sequence[tuple[Any, float]] = ()
    wind_zones: Sequence[Any] = ()
    wind_margin_m: float = 0.0
    ceiling_m: float | None = None
    base_area_m: float = 50.0
    start_velocity_mps: Sequence[float] = (0.0, 0.0)
    knot_period_s: float = 5.0
    rlimit: int = DEFAULT_RLIMIT
    method: str = "auto"
