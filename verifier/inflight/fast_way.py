"""In-flight refinement, re-routes flown at speed: a way round revealed obstacles whose corners
can be taken near cruise.

The way round a keep-out as cut (reroute._rerouteis_level) leaves and rejoins the lane where
the lane meets the keep-out and hugs the keep-out's hull, so it turns 45-90 degrees within a
metre or two of it; the fillets that fit there are 3-7 m in radius and flown at 2-4 m/s (the
corner speed a 2 m/s velocity step allows), 10-30 s per obstacle for some 10-60 m more path.
Here the way round is also tried leaving and rejoining the lane a little earlier and later
(LEADS_M: shallower corners there, the way between shortcut by the router), its corners
filleted up to 46 m (a 9.5 m/s turn at 2 m/s^2) where a fillet stays out of the keep-outs.
Every edge between where it leaves the lane and where it rejoins it is certified by the
router's exact straight-edge test; of these and the way as cut, the one the lowering's timing
flies fastest is kept. The refined plan is checked whole as ever."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from verifier.lowering import patterns, scan_turns
from verifier.lowering.flight import flight_limits
from verifier.lowering.kinematics import FlightLimits, KinematicsError, time_polyline

# the way round leaves (rejoins) the lane this far before (after) the keep-out: 10 m makes the
# corners there shallow enough to keep most of the speed; a longer lead is faster still but its
# swath misses more of the ground beyond the obstacle (scene 0: 25-80 m cost 1.1 pp coverage)
LEADS_M = (0.0, 10.0)
FILLET_RADII_M = (46.0, 34.0, 24.0, 16.0, 11.0, 7.0, 4.5, 3.0)
_CONNECTOR = "connector"


def fastest_way(router, cand, keep: list, z_m: float, t_end_s: float, base):
    """`base` (cand's way round the keep-outs `keep` as cut) or a way round them at z_m that
    the lowering's timing flies faster (a patterns.ScanCandidate either way)."""
    limits = flight_limits(router.ctx)
    best, best_s = base, _flight_s(base.points, z_m, limits)

    def blocked(xs, ys):
        return patterns.in_keepout(keep, np.asarray(xs), np.asarray(ys))

    try:
        out = patterns.avoid_keepouts(
            cand, keep, lambda p, q: router.connector(keep, p, q, z_m, t_end_s), fillet=False
        )
    except patterns.PatternError:
        return best
    if out is None:
        return best
    for lead in LEADS_M:
        pts, kinds = _led(router, list(out.points), list(out.kinds), lead, z_m, t_end_s)
        pts, kinds = scan_turns.fillet_detours(pts, kinds, blocked, FILLET_RADII_M)
        if not _certified(router, pts, kinds, z_m, t_end_s):
            continue
        t = _flight_s(pts, z_m, limits)
        if t < best_s - 1e-3:
            best, best_s = replace(out, points=tuple(map(tuple, pts)), kinds=tuple(kinds)), t
    return best


def _led(router, pts: list, kinds: list, lead_m: float, z_m: float, t_end_s: float):
    """Each connector run begun `lead_m` earlier on the lane edge before it and ended as much
    later on the one after (at most a metre short of those edges' other ends), the way between
    shortcut by the router: (points, kinds)."""
    if lead_m <= 0:
        return pts, kinds
    out_p, out_k, e = [pts[0]], [], 0
    while e < len(kinds):
        if kinds[e] != _CONNECTOR or e == 0 or kinds[e - 1] == _CONNECTOR:
            out_p.append(pts[e + 1])
            out_k.append(kinds[e])
            e += 1
            continue
        f = e
        while f + 1 < len(kinds) and kinds[f + 1] == _CONNECTOR:
            f += 1
        if f + 1 >= len(kinds):  # no lane after it to rejoin
            out_p += pts[e + 1 : f + 2]
            out_k += kinds[e : f + 1]
            e = f + 1
            continue
        a = _along(out_p[-1], out_p[-2], lead_m)  # back along the lane edge before
        b = _along(pts[f + 1], pts[f + 2], lead_m)  # on along the lane edge after
        way = router._shortcut([a, *pts[e : f + 2], b], z_m, t_end_s)
        out_p[-1] = a
        out_p += [tuple(v) for v in way[1:]]
        out_k += [_CONNECTOR] * (len(way) - 1)
        out_p.append(pts[f + 2])  # the rest of the lane edge after
        out_k.append(kinds[f + 1])
        e = f + 2
    return out_p, out_k


def _along(p, toward, lead_m: float):
    """The point lead_m from p toward `toward`, at most a metre short of it (p itself when the
    edge is shorter)."""
    d = math.dist(p, toward)
    s = min(lead_m, d - 1.0)
    if s <= 0:
        return tuple(p)
    return (p[0] + s * (toward[0] - p[0]) / d, p[1] + s * (toward[1] - p[1]) / d)


def _certified(router, pts: list, kinds: list, z_m: float, t_end_s: float) -> bool:
    """Every edge of a connector run and the lane edges that join it keep every limit the
    router keeps (its exact straight-edge test)."""
    for e, kind in enumerate(kinds):
        near = kind == _CONNECTOR or _CONNECTOR in kinds[max(0, e - 1) : e + 2]
        if near and not router.straight_ok(pts[e], pts[e + 1], z_m, t_end_s):
            return False
    return True


def _flight_s(pts, z_m: float, limits: FlightLimits) -> float:
    """How long the lowering's timing takes to fly the level polyline, rest to rest."""
    try:
        timed = time_polyline([(x, y, z_m) for x, y in pts], limits=limits)
    except KinematicsError:
        return math.inf
    return timed[-1][0] - timed[0][0]
