"""Flyable (the mission language's definition), the checker and the limits it checks against:
no segment is faster than the limits (horizontal, climb, descent; a mixed segment respects each
component), and the velocity vectors of consecutive segments differ by at most `dv_max_mps`
(2 m/s: the KB acceleration over one second), starting from rest and ending at rest unless told
otherwise. verifier.lowering.kinematics.time_polyline builds paths that pass it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


class KinematicsError(ValueError):
    """A path that cannot be timed (bad input), or a result that fails its own check."""


@dataclass(frozen=True, slots=True)
class FlightLimits:
    """Speed and acceleration limits of a UAV, SI units (defaults: the knowledge base's)."""

    cruise_mps: float = 9.5  # commanded horizontal speed
    max_horizontal_mps: float = 10.0  # the hard limit the checker uses
    climb_mps: float = 3.0
    descent_mps: float = 2.0
    accel_mps2: float = 2.0
    dv_max_mps: float = 2.0  # max velocity jump between consecutive segments

    def __post_init__(self) -> None:
        for name in (
            "cruise_mps",
            "max_horizontal_mps",
            "climb_mps",
            "descent_mps",
            "accel_mps2",
            "dv_max_mps",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise KinematicsError(
                    f"FlightLimits.{name}: expected a positive number, got {value!r}"
                )
        if self.cruise_mps > self.max_horizontal_mps:
            raise KinematicsError(
                f"FlightLimits.cruise_mps ({self.cruise_mps}) exceeds max_horizontal_mps "
                f"({self.max_horizontal_mps})"
            )


@dataclass(frozen=True, slots=True)
class Violation:
    """One flyability problem: at waypoint `index` (segment index for speeds, the joint for dv)."""

    index: int
    t_s: float
    kind: str  # "time_order" | "horizontal_speed" | "climb" | "descent" | "dv" | "accel"
    value: float
    limit: float

    def __str__(self) -> str:
        return (
            f"{self.kind} at waypoint {self.index} (t={self.t_s:.3f} s): "
            f"{self.value:.3f} > {self.limit:.3f}"
        )


# --- the checker -----------------------------------------------------------------------------


def _as_tp(waypoints: Any) -> tuple[np.ndarray, np.ndarray]:
    """Times and positions from Waypoint objects or (t_s, p) pairs."""
    ts, ps = [], []
    for w in waypoints:
        if hasattr(w, "t_s"):
            ts.append(float(w.t_s))
            ps.append(tuple(float(c) for c in w.p))
        else:
            t, p = w[0], w[1]
            ts.append(float(t))
            ps.append(tuple(float(c) for c in p))
    return np.asarray(ts, dtype=float), np.asarray(ps, dtype=float).reshape(-1, 3)


def flyable_violations(
    waypoints: Any,
    limits: FlightLimits | None = None,
    *,
    start_at_rest: bool = True,
    end_at_rest: bool = True,
    check_accel: bool = False,
    tol: float = 1e-6,
) -> list[Violation]:
    """Every way the timed polyline breaks the flyable definition (empty list: flyable).

    `waypoints`: Waypoint objects or (t_s, (x, y, z)) pairs. Speeds are checked against the
    hard horizontal limit, climb and descent; velocity jumps against `dv_max_mps`, including
    from rest before the first segment and to rest after the last (unless disabled). With
    `check_accel`, also |dv| <= a * (T_k + T_{k+1}) / 2 between segment midpoints."""
    lim = limits or FlightLimits()
    ts, ps = _as_tp(waypoints)
    out: list[Violation] = []
    if len(ts) < 2:
        return out
    dt = np.diff(ts)
    dp = np.diff(ps, axis=0)
    moving = np.linalg.norm(dp, axis=1) > 1e-9
    bad_time = (dt < 0) | ((dt <= 0) & moving)
    for k in np.flatnonzero(bad_time):
        out.append(Violation(int(k), float(ts[k]), "time_order", float(-dt[k]), 0.0))
    safe_dt = np.where(dt > 0, dt, np.inf)
    vel = dp / safe_dt[:, None]
    vel[dt <= 0] = 0.0
    h = np.hypot(vel[:, 0], vel[:, 1])
    checks = (
        ("horizontal_speed", h, lim.max_horizontal_mps),
        ("climb", vel[:, 2], lim.climb_mps),
        ("descent", -vel[:, 2], lim.descent_mps),
    )
    for kind, values, limit in checks:
        for k in np.flatnonzero(values > limit + tol):
            out.append(Violation(int(k), float(ts[k]), kind, float(values[k]), limit))
    # Joints: rest before, each interior waypoint, rest after. Zero-duration segments are
    # skipped (a repeated point), so their neighbours are compared directly.
    seq = [(vel[k], float(dt[k]), int(k)) for k in np.flatnonzero(dt > 0)]
    if start_at_rest:
        seq.insert(0, (np.zeros(3), 0.0, 0))
    if end_at_rest:
        seq.append((np.zeros(3), 0.0, len(ts) - 1))
    for (v_a, t_a, _), (v_b, t_b, joint) in zip(seq[:-1], seq[1:], strict=True):
        jump = float(np.linalg.norm(v_b - v_a))
        if jump > lim.dv_max_mps + tol:
            out.append(Violation(joint, float(ts[joint]), "dv", jump, lim.dv_max_mps))
        if check_accel:
            allowed = lim.accel_mps2 * (t_a + t_b) / 2
            if jump > allowed + max(tol, 1e-3):
                out.append(Violation(joint, float(ts[joint]), "accel", jump, allowed))
    out.sort(key=lambda v: (v.index, v.kind))
    return out
