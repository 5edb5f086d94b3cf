"""Flyable time parameterisation of 3-D polylines (speed and acceleration limits); the checker
and the limits are in verifier.lowering.flyability (re-exported here).

Flyable (the mission language's definition): no segment is faster than the limits (horizontal,
climb, descent; a mixed segment respects each component), and the velocity vectors of
consecutive segments differ by at most `dv_max_mps` (2 m/s: the KB acceleration over one second),
starting from rest and ending at rest unless told otherwise.

How `time_polyline` builds it:

1. Each edge gets a speed cap (commanded cruise, climb/descent components, an optional
   `speed_mps`). Each corner gets a corner speed: at most `dv / |u1 - u2|` (so the velocity
   jump at the corner is within the bound) and at most `sqrt(a * L / |u1 - u2|)` with L the
   shorter adjacent edge (centripetal limit of a finely discretised arc). The corner speed
   holds on a short "plateau" either side of the corner, so both pieces touching the corner fly
   exactly that speed.
2. A trapezoidal speed profile along the arc length (acceleration `a`) under those caps, by a
   forward and a backward pass on v^2.
3. The profile is cut into constant-velocity pieces: cruise phases are one piece; ramps are cut
   into equal time steps of at most `dv / a` seconds, each flown at the profile's mean speed
   over the step, so a ramp covers exactly the distance and time of the continuous trapezoid.
4. The result is checked; a corner that still breaks the bound gets a lower corner speed and
   the profile is recomputed (a full stop at a corner always satisfies it).

Guarantees of the returned points (after rounding to 1 mm / 1 ms): every segment within the
limits, every velocity jump within `dv_max_mps` (checked by `flyable_violations` before
returning; a failure raises KinematicsError). Also |dv| <= a * (T_k + T_{k+1}) / 2 (the
finite-difference acceleration between segment midpoints) holds on every ramp by construction
and at corners of finely discretised arcs; at sharp corners with short plateaus it is not
guaranteed (`flyable_violations(..., check_accel=True)` measures it).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from verifier.lowering.flyability import (
    FlightLimits,
    KinematicsError,
    Violation,
    flyable_violations,
)

log = logging.getLogger(__name__)

_EPS = 1e-9
_MAX_REPAIR_ROUNDS = 12
# A stretch of an edge between two corner plateaus shorter than this is a piece of a few ms,
# which rounding to 1 ms can lift over the velocity-step bound (a refined detour's fillets
# made one of 7 mm: dv 2.062 > 2.0, coordinated-rows seed 18 at 1,838 s); the second try.
_MIN_MIDDLE_M = 1.0


class _RoundingBreach(KinematicsError):
    """A bound broken away from any corner: rounding, not the profile (tried again)."""


# --- geometry of the path ------------------------------------------------------------------


@dataclass(slots=True)
class _Path:
    pts: np.ndarray  # (N, 3) vertices, no repeats
    cum: np.ndarray  # (N,) arc length at each vertex
    units: np.ndarray  # (N-1, 3) unit direction per edge
    lengths: np.ndarray  # (N-1,)
    caps: np.ndarray  # (N-1,) speed cap per edge
    src_edge: np.ndarray  # (N-1,) index of the input edge each edge came from


def _clean_points(points_3d: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validated (N, 3) array without consecutive repeats, and the input index of each point."""
    try:
        pts = np.asarray(points_3d, dtype=float)
    except (TypeError, ValueError) as exc:
        raise KinematicsError(f"points_3d: expected a list of (x, y, z), got {exc}") from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise KinematicsError(f"points_3d: expected shape (N, 3), got {pts.shape}")
    if len(pts) == 0:
        raise KinematicsError("points_3d: empty path")
    if not np.all(np.isfinite(pts)):
        bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
        raise KinematicsError(f"points_3d[{bad}]: not a finite point: {pts[bad].tolist()}")
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6
    return pts[keep], np.flatnonzero(keep)


def _edge_caps(units: np.ndarray, lim: FlightLimits, speed_mps: float | None) -> np.ndarray:
    """Largest speed along each edge that keeps each velocity component within its limit."""
    horiz = np.hypot(units[:, 0], units[:, 1])
    vz = units[:, 2]
    cruise = lim.cruise_mps if speed_mps is None else min(speed_mps, lim.cruise_mps)
    with np.errstate(divide="ignore"):
        cap_h = np.where(horiz > _EPS, cruise / np.maximum(horiz, _EPS), np.inf)
        cap_up = np.where(vz > _EPS, lim.climb_mps / np.maximum(vz, _EPS), np.inf)
        cap_dn = np.where(vz < -_EPS, lim.descent_mps / np.maximum(-vz, _EPS), np.inf)
    return np.minimum(np.minimum(cap_h, cap_up), cap_dn)


def _build_path(pts: np.ndarray, src: np.ndarray, lim: FlightLimits, speed_mps) -> _Path:
    d = np.diff(pts, axis=0)
    lengths = np.linalg.norm(d, axis=1)
    units = d / lengths[:, None]
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    caps = _edge_caps(units, lim, speed_mps) * _SPEED_MARGIN
    return _Path(pts, cum, units, lengths, caps, src[1:] - 1)


# Targets sit a little inside the limits so that rounding to 1 mm / 1 ms cannot break them.
_SPEED_MARGIN = 0.998
_DV_MARGIN = 0.96
_ACCEL_MARGIN = 0.98


def _corner_speeds(path: _Path, lim: FlightLimits, dv: float) -> tuple[np.ndarray, np.ndarray]:
    """Per interior vertex: corner speed and turn size |u1 - u2| (index i = vertex i + 1)."""
    u1, u2 = path.units[:-1], path.units[1:]
    turn = np.linalg.norm(u1 - u2, axis=1)
    shorter = np.minimum(path.lengths[:-1], path.lengths[1:])
    with np.errstate(divide="ignore"):
        by_jump = np.where(turn > _EPS, dv / np.maximum(turn, _EPS), np.inf)
        by_accel = np.where(
            turn > _EPS,
            np.sqrt(lim.accel_mps2 * _ACCEL_MARGIN * shorter / np.maximum(turn, _EPS)),
            np.inf,
        )
    caps = np.minimum(np.minimum(path.caps[:-1], path.caps[1:]), np.minimum(by_jump, by_accel))
    return caps, turn


# --- the speed profile ---------------------------------------------------------------------


def _knots(path: _Path, corner: np.ndarray, turn: np.ndarray, lim: FlightLimits,
           min_middle_m: float = _EPS):  # fmt: skip
    """Knot arc lengths and the speed cap of each knot interval (plateaus around corners); an
    edge's stretch between its two plateaus shorter than `min_middle_m` joins the second."""
    n_edges = len(path.lengths)
    before = np.zeros(n_edges + 1)  # plateau length before each vertex (on the edge ending there)
    after = np.zeros(n_edges + 1)  # and after it (on the edge starting there)
    v_corner = np.full(n_edges + 1, np.inf)
    for i in range(len(corner)):
        v_c = float(corner[i])
        if math.isfinite(v_c) and turn[i] > _EPS:
            # long enough that the jump v_c * turn stays within a * (mean piece duration)
            want = max(2 * v_c * v_c * turn[i] / lim.accel_mps2, v_c * 0.5, 0.5)
            before[i + 1] = min(want, path.lengths[i] / 2)
            after[i + 1] = min(want, path.lengths[i + 1] / 2)
            v_corner[i + 1] = v_c
    s_list: list[float] = [0.0]
    cap_list: list[float] = []
    for e in range(n_edges):
        base, length, cap = path.cum[e], path.lengths[e], path.caps[e]
        d0, d1 = after[e], before[e + 1]
        if d0 > 0:
            s_list.append(base + d0)
            cap_list.append(min(cap, v_corner[e]))
        if length - d1 > d0 + min_middle_m:
            s_list.append(base + length - d1 if d1 > 0 else base + length)
            cap_list.append(cap)
        if d1 > 0:
            s_list.append(base + length)
            cap_list.append(min(cap, v_corner[e + 1]))
        s_list[-1] = path.cum[e + 1]
    s = np.asarray(s_list)
    s[-1] = path.cum[-1]
    return s, np.asarray(cap_list)


def _profile(s: np.ndarray, caps: np.ndarray, v0: float, v1: float, a: float) -> np.ndarray:
    """Knot speeds of the fastest profile with |d(v^2)/ds| <= 2a under interval caps."""
    n = len(s)
    w = np.empty(n)
    w[0] = min(v0, caps[0])
    w[-1] = min(v1, caps[-1])
    w[1:-1] = np.minimum(caps[:-1], caps[1:])
    ds = np.diff(s)
    v = w.copy()
    for k in range(n - 1):
        v[k + 1] = min(v[k + 1], math.sqrt(v[k] * v[k] + 2 * a * ds[k]))
    for k in range(n - 2, -1, -1):
        v[k] = min(v[k], math.sqrt(v[k + 1] * v[k + 1] + 2 * a * ds[k]))
    return v


def _ramp(v_from: float, v_to: float, a: float, tau: float, out_ds: list, out_dt: list) -> None:
    """Constant-speed pieces approximating a linear speed ramp (mean speed per time step)."""
    duration = abs(v_to - v_from) / a
    if duration <= _EPS:
        return
    n = max(1, math.ceil(duration / tau - 1e-9))
    h = duration / n
    sign = 1.0 if v_to > v_from else -1.0
    for k in range(n):
        mean = v_from + sign * a * h * (k + 0.5)
        out_ds.append(mean * h)
        out_dt.append(h)


def _merge_short(ds: list, dt: list, min_dt: float = 0.1) -> tuple[list, list]:
    """Fold pieces shorter than min_dt into a neighbour (1 ms rounding would distort them)."""
    ds, dt = list(ds), list(dt)
    k = 0
    while len(dt) > 1 and k < len(dt):
        if dt[k] < min_dt:
            j = k + 1 if k + 1 < len(dt) else k - 1
            ds[j] += ds[k]
            dt[j] += dt[k]
            del ds[k], dt[k]
            k = 0
        else:
            k += 1
    return ds, dt


def _pieces(s: np.ndarray, caps: np.ndarray, v: np.ndarray, a: float, tau: float):
    """Piece boundaries (arc length) and durations of the whole profile."""
    bounds: list[float] = [0.0]
    durations: list[float] = []
    for j in range(len(s) - 1):
        length = s[j + 1] - s[j]
        vi, vf, cap = v[j], v[j + 1], caps[j]
        peak = math.sqrt(max(min(cap * cap, (vi * vi + vf * vf + 2 * a * length) / 2), 0.0))
        peak = max(peak, vi, vf)
        d_acc = (peak * peak - vi * vi) / (2 * a)
        d_dec = (peak * peak - vf * vf) / (2 * a)
        ds: list[float] = []
        dt: list[float] = []
        _ramp(vi, peak, a, tau, ds, dt)
        cruise = length - d_acc - d_dec
        if cruise > 1e-9:
            ds.append(cruise)
            dt.append(cruise / peak)
        _ramp(peak, vf, a, tau, ds, dt)
        ds, dt = _merge_short(ds, dt)
        total = sum(ds)
        scale = length / total if total > 0 else 1.0
        acc = s[j]
        for k, (d_k, t_k) in enumerate(zip(ds, dt, strict=True)):
            acc = s[j + 1] if k == len(ds) - 1 else acc + d_k * scale
            bounds.append(acc)
            durations.append(t_k)
    return np.asarray(bounds), np.asarray(durations)


def _locate(path: _Path, s_vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions and edge index at arc lengths (vertices land exactly on themselves)."""
    edge = np.clip(np.searchsorted(path.cum, s_vals, side="right") - 1, 0, len(path.lengths) - 1)
    frac = (s_vals - path.cum[edge]) / path.lengths[edge]
    pos = path.pts[edge] + frac[:, None] * (path.pts[edge + 1] - path.pts[edge])
    return pos, edge


def _merge(pos: np.ndarray, times: np.ndarray, edge: np.ndarray, keep_idx: set[int]):
    """Drop breakpoints between two pieces of equal velocity on the same edge."""
    n = len(times)
    if n <= 2:
        return np.arange(n)
    vel = np.diff(pos, axis=0) / np.diff(times)[:, None]
    same = np.linalg.norm(vel[1:] - vel[:-1], axis=1) < 1e-7
    keep = np.ones(n, dtype=bool)
    keep[1:-1] = ~same
    for i in keep_idx:
        keep[i] = True
    return np.flatnonzero(keep)


# --- the entry point -----------------------------------------------------------------------


def _validate_args(t0_s, v_start, v_end, speed_mps) -> None:
    for name, value in (("t0_s", t0_s), ("v_start", v_start), ("v_end", v_end)):
        if not (isinstance(value, int | float) and math.isfinite(value)):
            raise KinematicsError(f"{name}: expected a finite number, got {value!r}")
    if v_start < 0 or v_end < 0:
        raise KinematicsError(f"v_start/v_end: speeds must be >= 0, got {v_start}, {v_end}")
    if speed_mps is not None and not (isinstance(speed_mps, int | float) and speed_mps > 0):
        raise KinematicsError(f"speed_mps: expected a positive speed, got {speed_mps!r}")


def time_polyline(
    points_3d: Any,
    t0_s: float = 0.0,
    v_start: float = 0.0,
    limits: FlightLimits | None = None,
    *,
    v_end: float = 0.0,
    speed_mps: float | None = None,
    with_edges: bool = False,
) -> list[tuple[float, tuple[float, float, float]]] | tuple[list, list[int]]:
    """Time a 3-D polyline so that it is flyable; returns [(t_s, (x, y, z)), ...].

    Starts at `t0_s` moving at `v_start` along the first edge (0: at rest) and ends at `v_end`
    (0: stopped; give a positive value to chain into a following path). `speed_mps` caps the
    horizontal speed below the commanded cruise. The output contains every input vertex plus
    the ramp and corner breakpoints, rounded to 1 mm / 1 ms. With `with_edges`, also returns for
    each output segment the index of the input edge it lies on (for sensor/task labels).
    A single point (or all points equal) gives [(t0_s, p)]."""
    lim = limits or FlightLimits()
    _validate_args(t0_s, v_start, v_end, speed_mps)
    pts, src = _clean_points(points_3d)
    if len(pts) == 1:
        single = [(_r3(t0_s), _rp(pts[0]))]
        return (single, []) if with_edges else single
    path = _build_path(pts, src, lim, speed_mps)
    dv = lim.dv_max_mps * _DV_MARGIN
    tau = dv / (lim.accel_mps2 * _ACCEL_MARGIN)
    for min_middle_m in (_EPS, _MIN_MIDDLE_M):
        corner, turn = _corner_speeds(path, lim, dv)
        try:
            for _round in range(_MAX_REPAIR_ROUNDS):
                out, edges, bad = _attempt(
                    path, corner, turn, lim, t0_s, v_start, v_end, tau, min_middle_m
                )
                if not bad:
                    return (out, edges) if with_edges else out
                for i in bad:
                    corner[i] *= 0.6
                log.debug("time_polyline: slowing %d corners, round %d", len(bad), _round + 1)
            break
        except _RoundingBreach as exc:
            if min_middle_m == _MIN_MIDDLE_M:
                raise KinematicsError(str(exc)) from None
            log.debug("time_polyline: %s; again without stretches under %g m", exc, _MIN_MIDDLE_M)
    problems = flyable_violations(out, lim, start_at_rest=v_start == 0, end_at_rest=v_end == 0)
    raise KinematicsError(f"time_polyline: could not make the path flyable: {problems[:3]}")


def _attempt(path, corner, turn, lim, t0_s, v_start, v_end, tau, min_middle_m=_EPS):
    """One profile; returns the rounded points, edge labels and corners that broke the bound.
    Raises _RoundingBreach when a bound breaks away from a corner (a piece so short that
    rounding to 1 ms distorts its speed)."""
    s, caps = _knots(path, corner, turn, lim, min_middle_m)
    accel = lim.accel_mps2 * _ACCEL_MARGIN
    v = _profile(s, caps, v_start, v_end, accel)
    bounds, durations = _pieces(s, caps, v, accel, tau)
    times = t0_s + np.concatenate([[0.0], np.cumsum(durations)])
    pos, edge = _locate(path, bounds)
    vertex_idx = {int(i) for i in np.flatnonzero(np.isin(bounds, path.cum))}
    keep = _merge(pos, times, edge, vertex_idx)
    pos, times, edge, bounds = pos[keep], times[keep], edge[keep], bounds[keep]
    out = _slow_rounded([(_r3(t), _rp(p)) for t, p in zip(times, pos, strict=True)], lim)
    seg_src = [int(path.src_edge[e]) for e in edge[:-1]]
    problems = flyable_violations(out, lim, start_at_rest=v_start == 0, end_at_rest=v_end == 0)
    bad: set[int] = set()
    for prob in problems:
        at = bounds[min(prob.index, len(bounds) - 1)]
        vtx = int(np.argmin(np.abs(path.cum - at)))
        if prob.kind != "dv" or abs(path.cum[vtx] - at) > 1e-6 or not 0 < vtx < len(path.cum) - 1:
            raise _RoundingBreach(f"time_polyline: internal limit breach: {prob}")
        bad.add(vtx - 1)
    return out, seg_src, sorted(bad)


def _slow_rounded(out: list, lim) -> list:
    """Rounding to 1 mm and 1 ms can lift a short segment a little over a speed limit: lengthen
    such a segment by whole milliseconds (every later point keeps its place, a little later)."""
    shift, fixed = 0.0, [out[0]]
    for (_t0, p0), (t1, p1) in zip(out, out[1:], strict=False):
        t1 = _r3(t1 + shift)
        dt = t1 - fixed[-1][0]
        need = max(math.hypot(p1[0] - p0[0], p1[1] - p0[1]) / lim.max_horizontal_mps,
                   (p1[2] - p0[2]) / lim.climb_mps, (p0[2] - p1[2]) / lim.descent_mps)  # fmt: skip
        if dt > 0 and need > dt + 1e-9:
            extra = math.ceil((need - dt) * 1000.0 - 1e-9) / 1000.0
            shift, t1 = _r3(shift + extra), _r3(t1 + extra)
        fixed.append((t1, p1))
    return fixed


def _r3(x: float) -> float:
    v = round(float(x), 3)
    return 0.0 if v == 0 else v


def _rp(p) -> tuple[float, float, float]:
    return (_r3(p[0]), _r3(p[1]), _r3(p[2]))


def path_duration_s(timed: list[tuple[float, Any]]) -> float:
    """Duration of a timed path (last time minus first)."""
    return float(timed[-1][0] - timed[0][0]) if timed else 0.0


__all__ = [
    "FlightLimits",
    "KinematicsError",
    "Violation",
    "flyable_violations",
    "path_duration_s",
    "time_polyline",
]
