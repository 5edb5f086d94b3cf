"""Exact re-verification of a relay track: links, base link, speed, acceleration, geofence,
avoided regions and wind zones, with the smallest link slack (the margin achieved)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from knowledge_base.distance import point_segment_distance

Timed = tuple[float, tuple[float, float, float]]
EPS = 1e-6


@dataclass(slots=True)
class RelayProblem:
    """Everything a relay track must satisfy, with every margin already applied."""

    served: dict[str, list[Timed]]  # uav -> breakpoints (t_s, xyz), sorted
    link_m: dict[str, float]  # uav -> 3-D limit, tightened by the UAV-UAV margin
    base_xyz: tuple[float, float, float]
    base_m: float  # tightened by the UAV-base margin
    altitude_m: float
    start_t_s: float
    start_xy: tuple[float, float]
    end_t_s: float
    max_speed_mps: float
    accel_limit_mps: float
    box: tuple[float, float, float, float]  # geofence tightened by the fixed-thing margin
    avoid: list[tuple[Any, float]] = field(default_factory=list)  # (region, margin_m)
    winds: list[tuple[tuple[float, float, float], float, float]] = field(default_factory=list)
    base_area_m: float = 50.0
    stop_at_end: bool = True  # the last velocity must be able to change to end_velocity
    start_velocity: tuple[float, float] = (0.0, 0.0)  # m/s; hover unless a window continues
    end_velocity: tuple[float, float] = (0.0, 0.0)  # m/s; hover unless a repair rejoins a track
    end_xy: tuple[float, float] | None = None  # where a repair must rejoin the track it mends


def position(points: Sequence[Timed], t_s: float) -> tuple[float, float, float]:
    """Linear interpolation in a timed polyline; it rests before its first and after its last point."""
    if t_s <= points[0][0]:
        return points[0][1]
    if t_s >= points[-1][0]:
        return points[-1][1]
    lo, hi = 0, len(points) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if points[mid][0] <= t_s:
            lo = mid
        else:
            hi = mid
    (ta, pa), (tb, pb) = points[lo], points[hi]
    s = 0.0 if tb <= ta else (t_s - ta) / (tb - ta)
    return (pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1]), pa[2] + s * (pb[2] - pa[2]))


def positions(points: Sequence[Timed], times: Sequence[float]) -> list[tuple[float, ...]]:
    """position() at many times at once: the same segment (the last point at or before t) and
    the same float operations, element by element, so the same tuples."""
    if not times:
        return []
    pt = np.array([t for t, _ in points], dtype=float)
    pp = np.array([p for _, p in points], dtype=float)
    ts = np.asarray(times, dtype=float)
    lo = np.clip(np.searchsorted(pt, ts, side="right") - 1, 0, len(pt) - 1)
    hi = np.minimum(lo + 1, len(pt) - 1)
    a, b = pp[lo], pp[hi]
    with np.errstate(divide="ignore", invalid="ignore"):  # the ends' rows are not used
        s = (ts - pt[lo]) / (pt[hi] - pt[lo])
        mid = (a + s[:, None] * (b - a)).tolist()
    first, last = points[0], points[-1]
    return [first[1] if t <= first[0] else last[1] if t >= last[0] else tuple(m)
            for t, m in zip(ts.tolist(), mid, strict=True)]  # fmt: skip


def outside_base(prob: RelayProblem, p: Sequence[float]) -> bool:
    """Airborne (z > 1 cm) and horizontally outside the base area."""
    bx, by, _ = prob.base_xyz
    return p[2] > 0.01 and math.hypot(p[0] - bx, p[1] - by) > prob.base_area_m


def constrained_times(prob: RelayProblem, uav: str, times: Sequence[float]) -> list[float]:
    """Merged times at which the link to `uav` must hold: both ends of every interval during
    which it may be airborne outside the base area (exact, as distance is convex there)."""
    pts = prob.served[uav]
    flags = [outside_base(prob, q) for q in positions(pts, times)]
    keep = set()
    for i in range(len(times) - 1):
        if flags[i] or flags[i + 1]:
            keep.update((i, i + 1))
    if len(times) == 1 and flags[0]:
        keep.add(0)
    return [times[i] for i in sorted(keep)]


def merged_times(prob: RelayProblem, knots: Sequence[float]) -> list[float]:
    """Relay knots and every served breakpoint inside the relay's time span."""
    ts = {round(t, 3) for t in knots}
    for pts in prob.served.values():
        ts.update(round(t, 3) for t, _ in pts if prob.start_t_s < t < prob.end_t_s)
    return sorted(ts)


Problem = tuple[float, str]  # (when, what): a violation of the exact check


def _kinematics(prob: RelayProblem, track: Sequence[Timed]) -> list[Problem]:
    problems = []
    vels = []
    for (ta, pa), (tb, pb) in zip(track, track[1:], strict=False):
        dt = tb - ta
        v = ((pb[0] - pa[0]) / dt, (pb[1] - pa[1]) / dt)
        vels.append(v)
        if math.hypot(*v) > prob.max_speed_mps + EPS:
            problems.append(
                (ta, f"speed {math.hypot(*v):.3f} m/s > {prob.max_speed_mps} at t={ta:g} s")
            )
    ends = [prob.start_velocity] + vels + ([prob.end_velocity] if prob.stop_at_end else [])
    for k, (u, w) in enumerate(zip(ends, ends[1:], strict=False)):
        dv = math.hypot(w[0] - u[0], w[1] - u[1])
        if dv > prob.accel_limit_mps + EPS:
            problems.append((track[k][0], f"velocity change {dv:.3f} m/s at knot {k}"))
    return problems


def _statics(prob: RelayProblem, track: Sequence[Timed]) -> list[Problem]:
    problems = []
    xmin, ymin, xmax, ymax = prob.box
    for t, p in track:
        if not (xmin - EPS <= p[0] <= xmax + EPS and ymin - EPS <= p[1] <= ymax + EPS):
            problems.append((t, f"geofence left at t={t:g} s, {p}"))
        if math.dist(p, prob.base_xyz) > prob.base_m + EPS:
            problems.append((t, f"base link {math.dist(p, prob.base_xyz):.3f} m at t={t:g} s"))
    for (ta, pa), (tb, pb) in zip(track, track[1:], strict=False):
        a, b = pa[:2], pb[:2]
        for k, (region, margin_m) in enumerate(prob.avoid):
            if region.segment_distance(a, b) < margin_m - EPS:
                problems.append((ta, f"avoided region #{k} entered between t={ta:g} and {tb:g} s"))
        for k, (c, radius_m, active_s) in enumerate(prob.winds):
            if tb <= active_s:
                continue
            d = math.hypot(point_segment_distance(c, a, b), prob.altitude_m - c[2])
            if d < radius_m - EPS:
                problems.append((ta, f"wind zone #{k} entered between t={ta:g} and {tb:g} s"))
    return problems


def link_slacks(prob: RelayProblem, track: Sequence[Timed]) -> tuple[float, list[Problem]]:
    """Smallest (limit - distance) over every link at every merged breakpoint, and violations."""
    times = merged_times(prob, [t for t, _ in track])
    slack = math.inf
    problems = []
    for q in positions(track, times):
        slack = min(slack, prob.base_m - math.dist(q, prob.base_xyz))
    for uav, limit_m in prob.link_m.items():
        ts = constrained_times(prob, uav, times)
        for t, q, r in zip(ts, positions(track, ts), positions(prob.served[uav], ts), strict=True):
            d = math.dist(q, r)
            slack = min(slack, limit_m - d)
            if d > limit_m + EPS:
                problems.append((t, f"link to {uav} {d:.3f} m > {limit_m:g} m at t={t:g} s"))
    return slack, problems


def timed_problems(prob: RelayProblem, track: Sequence[Timed]) -> tuple[float, list[Problem]]:
    """The exact check with each violation's time: (margin achieved in metres, violations)."""
    problems = []
    t0, t1 = track[0][0], track[-1][0]
    if t0 != round(prob.start_t_s, 3) or math.dist(track[0][1][:2], prob.start_xy) > 1e-3:
        problems.append((t0, f"track does not start at {prob.start_xy} at t={prob.start_t_s:g} s"))
    if abs(t1 - prob.end_t_s) > 1e-3:
        problems.append((t1, f"track ends at t={t1:g} s, not {prob.end_t_s:g} s"))
    if prob.end_xy is not None and math.dist(track[-1][1][:2], prob.end_xy) > 1e-3:
        problems.append((t1, f"track does not end at {prob.end_xy} at t={t1:g} s"))
    problems += _kinematics(prob, track) + _statics(prob, track)
    slack, link_problems = link_slacks(prob, track)
    return slack, problems + link_problems


def verify_track(prob: RelayProblem, track: Sequence[Timed]) -> tuple[float, list[str]]:
    """Exact re-verification: (margin achieved in metres, list of violations, empty if none)."""
    slack, problems = timed_problems(prob, track)
    return slack, [msg for _, msg in problems]
