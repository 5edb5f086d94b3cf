"""A verified track as few timed legs as an autopilot can fly: straight lines at constant speed,
holds on the ground and in the air, each leg within `tol_m` of the plan at every instant.

The plan's segments are already straight and at constant speed, but many (ramps are split into
0.25 s pieces). Merging runs of segments is a Douglas-Peucker simplification in space-time: a
leg replaces segments i..j by moving from p_i at t_i to p_j at t_j at constant speed, and the
distance from the plan is largest at one of the plan's waypoints (both are piecewise linear in
t), so checking those bounds the error everywhere. Legs never mix holds, vertical and
horizontal motion, because an autopilot commands those speeds separately."""

from __future__ import annotations

import math
from dataclasses import dataclass

from verifier.plan import UavTrack

STILL_M = 1e-3  # a segment that moves less than this is a hold
AXIS_M = 0.05  # horizontal (or vertical) motion below this is none (climb, descent, level flight)


@dataclass(frozen=True, slots=True)
class Leg:
    """From `a` at `t0_s` to `b` at `t1_s` in a straight line at constant speed."""

    t0_s: float
    t1_s: float
    a: tuple[float, float, float]
    b: tuple[float, float, float]

    @property
    def duration_s(self) -> float:
        return self.t1_s - self.t0_s

    @property
    def horizontal_m(self) -> float:
        return math.hypot(self.b[0] - self.a[0], self.b[1] - self.a[1])

    @property
    def vertical_m(self) -> float:
        return self.b[2] - self.a[2]

    @property
    def is_hold(self) -> bool:
        return math.dist(self.a, self.b) < STILL_M


def _kind(a, b) -> str:
    if math.dist(a, b) < STILL_M:
        return "hold"
    h = math.hypot(b[0] - a[0], b[1] - a[1])
    v = abs(b[2] - a[2])
    return "vertical" if h < AXIS_M else "level" if v < AXIS_M else "sloped"


def _error(ts, ps, i: int, j: int) -> tuple[float, int]:
    """Largest distance between the plan and the straight leg i -> j, at a waypoint k in (i, j)."""
    worst, at = 0.0, -1
    t0, t1, a, b = ts[i], ts[j], ps[i], ps[j]
    span = t1 - t0
    for k in range(i + 1, j):
        s = 0.0 if span <= 0 else (ts[k] - t0) / span
        q = (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]))
        d = math.dist(q, ps[k])
        if d > worst:
            worst, at = d, k
    return worst, at


def _simplify(ts, ps, i: int, j: int, tol_m: float) -> list[int]:
    """Breakpoints in [i, j] keeping every waypoint within tol_m (iterative: long tracks)."""
    keep = {i, j}
    stack = [(i, j)]
    while stack:
        lo, hi = stack.pop()
        worst, at = _error(ts, ps, lo, hi)
        if worst > tol_m:
            keep.add(at)
            stack += [(lo, at), (at, hi)]
    return sorted(keep)


def timed_legs(track: UavTrack, tol_m: float) -> list[Leg]:
    """The track as legs: holds kept exactly, moving runs simplified to within tol_m."""
    src = track.waypoints
    wps = [w for k, w in enumerate(src) if k == 0 or (w.t_s, w.p) != (src[k - 1].t_s, src[k - 1].p)]
    ts = [w.t_s for w in wps]
    ps = [w.p for w in wps]
    n = len(wps)
    if n < 2:
        return []
    # Forced breakpoints where the kind of motion changes (and where the UAV leaves or
    # touches the ground, which a kind change always marks: the pad is a hold or a climb).
    kinds = [_kind(ps[k], ps[k + 1]) for k in range(n - 1)]
    cuts = [0] + [k for k in range(1, n - 1) if kinds[k] != kinds[k - 1]] + [n - 1]
    points: list[int] = [0]
    for lo, hi in zip(cuts, cuts[1:], strict=False):
        inner = [lo, hi] if kinds[lo] == "hold" else _simplify(ts, ps, lo, hi, tol_m)
        points += inner[1:]
    return [Leg(ts[i], ts[j], ps[i], ps[j]) for i, j in zip(points, points[1:], strict=False)]


def max_deviation_m(track: UavTrack, legs: list[Leg]) -> float:
    """The largest distance between the legs and the plan at the plan's waypoints (for tests
    and the export's own check)."""
    worst = 0.0
    k = 0
    for w in track.waypoints:
        while k < len(legs) - 1 and legs[k].t1_s < w.t_s:
            k += 1
        leg = legs[k]
        s = 0.0 if leg.duration_s <= 0 else min(1.0, max(0.0, (w.t_s - leg.t0_s) / leg.duration_s))
        q = tuple(leg.a[i] + s * (leg.b[i] - leg.a[i]) for i in range(3))
        worst = max(worst, math.dist(q, w.p))
    return worst
