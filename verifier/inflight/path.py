"""In-flight refinement, one UAV's path: split a track at the current time, cut its future into
pieces (rest-to-rest motion runs and hovers), find the segments that conflict with what is known
now, and re-route and re-time the affected runs (OMPL connectors, time_polyline)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from verifier.geometry.exact import closest_approach, segment_clear
from verifier.geometry.keepout import grow, out_of_disc, wind_disc
from verifier.lowering import patterns
from verifier.lowering.kinematics import KinematicsError, time_polyline
from verifier.plan import UavTrack, Waypoint
from verifier.routing import router as routing

_LEVEL_EPS_M = 1e-6
_SLACK_M = 1.0  # split keep-outs lie this far outside what the router certifies
_RING_STEP_M = 5.0  # hull points of a connector at least this far apart
_LEAD_M = 40.0  # re-timed windows reach this far (path length) before and after a change
UNMAPPED_M = 10.0  # a low leg keeps at least this far outside the disc a mapping scan went around


class RefineError(ValueError):
    """A refinement that cannot be made: the reason, in words, for the log and the trace."""


@dataclass
class Piece:
    """Consecutive segments of one kind: a motion run (flown rest to rest) or a hover.
    `wps` are the waypoints starting each segment; `end_p` is where the piece ends."""

    wps: list[Waypoint]
    end_p: tuple[float, float, float]
    old_t1: float
    hover: bool
    changed: bool = False
    notes: list[str] = field(default_factory=list)

    @property
    def old_t0(self) -> float:
        return self.wps[0].t_s

    @property
    def duration_s(self) -> float:
        return self.old_t1 - self.wps[0].t_s

    @property
    def head(self) -> Waypoint:
        return self.wps[0]


@dataclass(frozen=True)
class Hazards:
    """What a future segment must now keep clear of: the newly known obstacle solids (with their
    footprints) and the wind zones announced by now."""

    solids: list  # [(obstacle id, Solid, footprint Region)]
    winds: list  # WindZone
    clearance_m: float  # 3-D, from the solid (rule + airframe + tracking margin)
    clear_2d_m: float  # horizontal distance kept from a new footprint wherever it matters
    wind_margin_m: float  # added to a zone's radius (rule margin + tracking margin)
    low_m: float = 0.0  # below this (safe transit + tracking margin) legs need mapped ground ...
    map_alts_m: tuple = ()  # ... and mapping at these altitudes skips the zones' discs there
    unmapped_m: dict = field(default_factory=dict)  # zone id -> how far past (UNMAPPED_M)

    def disc(self, zone, z_m: float, extra_m: float = 0.0):
        """The zone's keep-out disc at z_m; below low_m also its disc at every mapping altitude
        (the ground there was not mapped), the largest of them."""
        discs = [wind_disc(zone, z_m, self.wind_margin_m + extra_m)]
        if z_m < self.low_m:  # the unmapped ground reaches a little past the mapping disc
            past = self.unmapped_m.get(zone.id, UNMAPPED_M)
            discs += [wind_disc(zone, a, self.wind_margin_m + extra_m + past)
                      for a in self.map_alts_m]  # fmt: skip
        discs = [d for d in discs if d is not None]
        return max(discs, key=lambda d: d.radius) if discs else None


def split_at(track: UavTrack, t_now: float) -> tuple[list[Waypoint], list[Waypoint], float]:
    """(past, future, speed at t_now): past ends and future starts with the waypoint at t_now
    (interpolated inside the segment in progress, which it splits)."""
    wps = list(track.waypoints)
    if t_now >= wps[-1].t_s:
        return wps, [wps[-1]], 0.0
    k = max(0, int(np.searchsorted([w.t_s for w in wps], t_now, side="right")) - 1)
    a, b = wps[k], wps[k + 1]
    if abs(a.t_s - t_now) < 1e-9 or t_now < a.t_s:
        # at a waypoint: moving on only if it lies inside a motion run
        same_run = k > 0 and _key(wps[k - 1]) == _key(a)
        return wps[: k + 1], wps[k:], _speed(wps[k - 1], a) if same_run else 0.0
    speed = _speed(a, b)
    s = (t_now - a.t_s) / (b.t_s - a.t_s)
    p = tuple(round(a.p[i] + s * (b.p[i] - a.p[i]), 3) + 0.0 for i in range(3))
    mid = replace(a, t_s=round(t_now, 3), p=p)
    return wps[: k + 1] + [mid], [mid] + wps[k + 1 :], speed


def velocity_at(track: UavTrack, t_s: float) -> tuple[float, float, float]:
    """The track's velocity on the segment flown at t_s (at rest outside it)."""
    wps = track.waypoints
    for a, b in zip(wps, wps[1:], strict=False):
        if a.t_s <= t_s < b.t_s:
            dt = b.t_s - a.t_s
            return ((b.p[0] - a.p[0]) / dt, (b.p[1] - a.p[1]) / dt, (b.p[2] - a.p[2]) / dt)
    return (0.0, 0.0, 0.0)


def _speed(a: Waypoint, b: Waypoint) -> float:
    dt = b.t_s - a.t_s
    return 0.0 if dt <= 0 else math.dist(a.p, b.p) / dt


def _key(w: Waypoint) -> tuple:
    return (w.task, w.action, w.span, w.sensor)


def pieces_of(future: list[Waypoint]) -> list[Piece]:
    """Group the future's segments: same (task, action, span, sensor) and the same kind (hover
    or motion) make one piece, which the lowering flew rest to rest."""
    out: list[Piece] = []
    for a, b in zip(future, future[1:], strict=False):
        hover = math.dist(a.p, b.p) < 1e-9
        last = out[-1] if out else None
        if last is not None and last.hover == hover and _key(last.head) == _key(a):
            last.wps.append(a)
            last.end_p, last.old_t1 = b.p, b.t_s
        else:
            out.append(Piece([a], b.p, b.t_s, hover))
    return out


# --- conflicts -------------------------------------------------------------------------------


def _level(a, b) -> bool:
    return abs(a[2] - b[2]) < _LEVEL_EPS_M and a[2] > _LEVEL_EPS_M


def _live_winds(hz: Hazards, t_end_s: float) -> list:
    return [w for w in hz.winds if t_end_s > w.active_s]


def conflicts(hz: Hazards, a, b, t_end_s: float) -> list[str]:
    """What the segment a -> b (ending at t_end_s) now violates: obstacle and wind-zone ids.
    Level segments are tested in 2-D against the footprints (every new solid tall enough to
    matter at that altitude) and the zones' discs; climbs and descents exactly in 3-D."""
    out = []
    if _level(a, b):
        z = a[2]
        for oid, solid, fp in hz.solids:
            if solid.height_m + hz.clearance_m > z and (
                fp.segment_distance(a[:2], b[:2]) < hz.clear_2d_m
            ):
                out.append(oid)
        for w in _live_winds(hz, t_end_s):
            disc = hz.disc(w, z)
            if disc is not None and disc.segment_distance(a[:2], b[:2]) <= 1e-9:
                out.append(w.id)
        return out
    for oid, solid, _fp in hz.solids:
        if not segment_clear(a, b, solid, hz.clearance_m):
            out.append(oid)
    for w in _live_winds(hz, t_end_s):
        c = np.asarray(w.center, dtype=float)
        d0 = np.asarray(a, dtype=float)[None, :] - c
        dd = (np.asarray(b, dtype=float) - np.asarray(a, dtype=float))[None, :]
        if float(closest_approach(d0, dd)[0][0]) < w.radius_m + hz.wind_margin_m:
            out.append(w.id)
    return out


def piece_conflicts(hz: Hazards, piece: Piece) -> list[str]:
    """Every hazard id some segment of a motion piece now violates (empty: piece is fine)."""
    pts = [w.p for w in piece.wps] + [piece.end_p]
    times = [w.t_s for w in piece.wps[1:]] + [piece.old_t1]
    found: list[str] = []
    for a, b, t1 in zip(pts, pts[1:], times, strict=False):
        found += [h for h in conflicts(hz, a, b, t1) if h not in found]
    return found


# --- repair ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Router:
    """Connectors for the repair: verifier.routing.router with the lowering's world (FlightContext)
    plus the new footprints as avoided regions (2-D, hz.clear_2d_m)."""

    ctx: object
    hz: Hazards

    def split_keepouts(self, ids: list[str], z_m: float) -> list:
        """Keep-outs (grown a little past the router's limits) of the hazards in `ids`."""
        out = [grow(fp, self.hz.clear_2d_m + _SLACK_M) for oid, _s, fp in self.hz.solids
               if oid in ids]  # fmt: skip
        for w in self.hz.winds:
            if w.id in ids:
                d = self.hz.disc(w, z_m, _SLACK_M)
                if d is not None:
                    out.append(d)
        return out

    def connector(self, keep: list, p, q, z_m: float, t_end_s: float):
        """A short way from p to q around the keep-outs: along the hull of those the straight
        line crosses (each edge certified by the router, which detours where it must), the
        shorter way round first; the router's own route when neither works."""
        hit = [k for k in keep if k.segment_distance(p, q) <= 0.0]
        ways = []
        if hit:
            ring = grow(_Cloud([v for k in hit for v in k.boundary()]), _SLACK_M).boundary()
            ring = [tuple(v) for v in ring]
            if len(ring) > 1 and ring[0] == ring[-1]:
                ring = ring[:-1]
            n = len(ring)
            i = min(range(n), key=lambda k: math.dist(ring[k], p))
            j = min(range(n), key=lambda k: math.dist(ring[k], q))
            fwd = [ring[(i + k) % n] for k in range((j - i) % n + 1)]
            back = [ring[(i - k) % n] for k in range((i - j) % n + 1)]
            ways = sorted((_unreverse([p, *w, q]) for w in (fwd, back)), key=_length)
        for way in ways:
            way = self._shortcut(way, z_m, t_end_s)
            out = [tuple(p)]
            for a, b in zip(way, way[1:], strict=False):
                leg = self.route(a, b, z_m, t_end_s)
                if leg is None:
                    break
                out += [tuple(v) for v in leg[1:]]
            else:
                return out
        return self.route(p, q, z_m, t_end_s)

    def _shortcut(self, way: list, z_m: float, t_end_s: float) -> list:
        """Greedy: from each kept point, straight to the farthest later point the router
        certifies as a straight line (ring points closer than 5 m apart are skipped)."""
        pts = [way[0]]
        for v in way[1:-1]:
            if math.dist(v, pts[-1]) >= _RING_STEP_M:
                pts.append(v)
        pts.append(way[-1])
        out, i = [pts[0]], 0
        while i < len(pts) - 1:
            j = len(pts) - 1
            while j > i + 1 and not self.straight_ok(pts[i], pts[j], z_m, t_end_s):
                j -= 1
            out.append(pts[j])
            i = j
        return out

    def straight_ok(self, p, q, z_m: float, t_end_s: float) -> bool:
        """The straight edge p -> q keeps every limit the router keeps (exact tests)."""
        x0, y0, x1, y1 = self.ctx.bounds
        if not all(x0 <= v[0] <= x1 and y0 <= v[1] <= y1 for v in (p, q)):
            return False
        if any(r.segment_distance(p, q) < m + 0.05 for r, m in self._avoid(z_m, t_end_s)):
            return False
        a, b = (p[0], p[1], z_m), (q[0], q[1], z_m)
        return all(segment_clear(a, b, s, self.ctx.clearance_m + 0.05) for s in self.ctx.solids
                   if s.height_m + self.ctx.clearance_m > z_m)  # fmt: skip

    def route(self, p, q, z_m: float, t_end_s: float):
        ctx = self.ctx
        avoid = self._avoid(z_m, t_end_s)
        res = routing.route(p, q, z_m, ctx.solids, avoid, ctx.clearance_m, ctx.bounds)
        return res.points

    def _avoid(self, z_m: float, t_end_s: float) -> list:
        ctx, hz = self.ctx, self.hz
        avoid = list(ctx.avoids)
        avoid += [(fp, hz.clear_2d_m) for _oid, s, fp in hz.solids
                  if s.height_m + hz.clearance_m > z_m]  # fmt: skip
        for w in _live_winds(hz, t_end_s):
            d = hz.disc(w, z_m)
            if d is not None:
                avoid.append((d, 0.0))
        return avoid


class _Cloud:
    """Points standing in for a region, for keepout.grow (which reads only the boundary)."""

    def __init__(self, points) -> None:
        self.points = points

    def boundary(self):
        return self.points


def _unreverse(way: list) -> list:
    """Drop the hull vertices next to the ends that would make the way turn back."""

    def back(a, b, c) -> bool:
        return float(np.dot(np.subtract(b, a), np.subtract(c, b))) < 0

    while len(way) > 2 and back(way[0], way[1], way[2]):
        del way[1]
    while len(way) > 2 and back(way[-3], way[-2], way[-1]):
        del way[-2]
    return way


def _length(pts) -> float:
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))


def _reroute_level(router: Router, pts2: list, z_m: float, ids: list[str], t_end_s: float):
    """Re-route one level polyline around the keep-outs of `ids`: (points, source edge per new
    edge, -1 for a connector)."""
    keep = router.split_keepouts(ids, z_m)
    kinds = [str(k) for k in range(len(pts2) - 1)]
    head: list = []
    if any(k.contains(*pts2[0]) for k in keep):
        # inside a zone that is not active yet: leave it the shortest way first, then join the
        # path where it comes out (the check confirms the way out ends before the zone is live)
        e, out_p = _first_exit(keep, pts2)
        head, pts2 = [tuple(pts2[0])], [_escape(keep, pts2[0]), out_p, *pts2[e + 1 :]]
        kinds = ["0", str(e), *kinds[e:]]
    cand = patterns.ScanCandidate("refine", "refined leg", tuple(map(tuple, pts2)),
                                  tuple(kinds), 0.0)  # fmt: skip
    try:
        out = patterns.avoid_keepouts(
            cand, keep, lambda p, q: router.connector(keep, p, q, z_m, t_end_s)
        )
    except patterns.PatternError as exc:
        raise RefineError(f"cannot re-route the leg at {z_m:g} m: {exc}") from None
    if out is None:
        raise RefineError(f"no route at {z_m:g} m around {', '.join(ids)}")
    if head:
        out = replace(out, points=(head[0], *out.points), kinds=("0", *out.kinds))
    src, last = [], 0
    for kind in out.kinds:
        last = int(kind) if kind != "connector" else last
        src.append(last if kind != "connector" else -1 - last)
    return list(out.points), src


def _escape(keep: list, p) -> tuple[float, float]:
    """The nearest point just outside the keep-out holding p (radially out of a disc)."""
    k = next(k for k in keep if k.contains(*p))
    if hasattr(k, "radius") and hasattr(k, "center"):
        q = out_of_disc(k, p, _SLACK_M)
    else:
        ring = [tuple(v[:2]) for v in k.boundary()]
        c = min((_nearest_on(a, b, p) for a, b in zip(ring, ring[1:], strict=False)),
                key=lambda c: math.dist(c, p))  # fmt: skip
        d = math.dist(c, p) or 1.0
        q = (c[0] + _SLACK_M * (c[0] - p[0]) / d, c[1] + _SLACK_M * (c[1] - p[1]) / d)
    if any(o.contains(*q) for o in keep):
        raise RefineError(f"no short way out of a keep-out from ({p[0]:.0f}, {p[1]:.0f})")
    return q


def _first_exit(keep: list, pts2: list) -> tuple[int, tuple[float, float]]:
    """Where a polyline that starts inside the keep-outs first comes out: (edge, point just
    outside), sampled every metre along each edge, then found to 1 cm (patterns.boundary)."""
    for e, (a, b) in enumerate(zip(pts2, pts2[1:], strict=False)):
        n = max(2, math.ceil(math.dist(a, b)) + 1)
        s = np.linspace(0.0, 1.0, n)
        xs, ys = a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])
        out = np.flatnonzero(~patterns.in_keepout(keep, xs, ys))
        if len(out):
            j = int(out[0])  # inside at j - 1, outside at j
            q = patterns.boundary(keep, np.array([xs[j], ys[j]]), np.array([xs[j - 1], ys[j - 1]]))
            return e, (float(q[0]), float(q[1]))
    raise RefineError("the leg lies inside a keep-out from where it is now to its end")


def _nearest_on(a, b, p) -> tuple[float, float]:
    dx, dy = b[0] - a[0], b[1] - a[1]
    den = dx * dx + dy * dy
    s = 0.0 if den == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / den))
    return (a[0] + s * dx, a[1] + s * dy)


def repair_points(router: Router, piece: Piece) -> tuple[list, list[Waypoint]]:
    """New 3-D points of a conflicting motion piece and, per new edge, the waypoint whose
    attributes it carries (a connector carries those of the edge it leaves)."""
    pts = [w.p for w in piece.wps] + [piece.end_p]
    times = [w.t_s for w in piece.wps[1:]] + [piece.old_t1]
    new_pts: list = [pts[0]]
    attrs: list[Waypoint] = []
    k = 0
    while k < len(pts) - 1:
        j = k
        while j < len(pts) - 1 and _level(pts[j], pts[j + 1]) and pts[j][2] == pts[k][2]:
            j += 1
        if j == k:  # a climb or descent: it must be clear as it is
            bad = conflicts(router.hz, pts[k], pts[k + 1], times[k])
            if bad:
                raise RefineError(
                    f"a climb or descent at ({pts[k][0]:.0f}, {pts[k][1]:.0f}) now conflicts "
                    f"with {', '.join(bad)}"
                )
            new_pts.append(pts[k + 1])
            attrs.append(piece.wps[k])
            k += 1
            continue
        ids = []
        for e in range(k, j):
            ids += [h for h in conflicts(router.hz, pts[e], pts[e + 1], times[e]) if h not in ids]
        z = pts[k][2]
        if not ids:
            new_pts += pts[k + 1 : j + 1]
            attrs += piece.wps[k:j]
        else:
            pts2, src = _reroute_level(
                router, [p[:2] for p in pts[k : j + 1]], z, ids, times[j - 1]
            )
            new_pts += [(x, y, z) for x, y in pts2[1:]]
            attrs += [piece.wps[k + (s if s >= 0 else -1 - s)] for s in src]
            piece.notes.append(f"re-routed at {z:g} m around {', '.join(ids)}")
        k = j
    return new_pts, attrs


def _same_edge(u: Waypoint, w: Waypoint) -> bool:
    return (u.sensor, u.task, u.action, u.span, u.provisional) == (
        w.sensor, w.task, w.action, w.span, w.provisional)  # fmt: skip


def _straight(a, b, c) -> bool:
    u, v = np.subtract(b, a), np.subtract(c, b)
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    return nu > 0 and nv > 0 and float(u @ v) / (nu * nv) > 1 - 1e-9


def drop_collinear(pts: list, attrs: list[Waypoint]) -> tuple[list, list[Waypoint]]:
    """Remove the points inside straight runs of like edges (the old timing's ramp breaks), so
    that the new timing sees the geometry the lowering timed."""
    out_p, out_a = [pts[0]], []
    for k in range(1, len(pts)):
        out_p.append(pts[k])
        out_a.append(attrs[k - 1])
        if (len(out_p) >= 3 and _same_edge(out_a[-2], out_a[-1])
                and _straight(out_p[-3], out_p[-2], out_p[-1])):  # fmt: skip
            del out_p[-2]
            del out_a[-1]
    return out_p, out_a


def _tags(old: list, new: list) -> list[int | None]:
    """For each new point, the index of the same original point (None: a new point)."""
    out: list[int | None] = []
    at = 0
    for q in new:
        k = next((k for k in range(at, len(old)) if old[k] == q), None)
        out.append(k)
        if k is not None:
            at = k + 1
    return out


def _windows(pts: list, tags: list) -> list[tuple[int, int]]:
    """Index ranges [lo, hi] of the new polyline to re-time: every run of new points, widened
    to original points at least _LEAD_M of path away (merged where they meet)."""
    n, out = len(pts), []
    changed = [t is None or (k > 0 and tags[k - 1] is not None and t != tags[k - 1] + 1)
               for k, t in enumerate(tags)]  # fmt: skip
    k = 0
    while k < n:
        if not changed[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and changed[j + 1]:
            j += 1
        lo, hi = max(0, k - 1), min(n - 1, j + 1)
        while lo > 0 and (tags[lo] is None or _length(pts[lo : k + 1]) < _LEAD_M):
            lo -= 1
        while hi < n - 1 and (tags[hi] is None or _length(pts[j : hi + 1]) < _LEAD_M):
            hi += 1
        if out and lo <= out[-1][1]:
            lo = out.pop()[0]
        out.append((lo, hi))
        k = j + 1
    return out


def retime_local(piece: Piece, pts: list, attrs: list[Waypoint], v0: float, flimits,
                 speed_mps) -> Piece:  # fmt: skip
    """Re-time only the windows around the changes, chained into the old timing at their ends
    (the old speeds there); the rest keeps its old timing, shifted by the delays before it."""
    old = [w.p for w in piece.wps] + [piece.end_p]
    old_t = [w.t_s for w in piece.wps] + [piece.old_t1]
    tags = _tags(old, pts)
    if tags[0] != 0 or tags[-1] != len(old) - 1:
        return retime(piece, pts, attrs, piece.old_t0, v0, flimits, speed_mps)

    def speed(k: int) -> float:  # old speed of segment k (k -> k + 1)
        if k < 0 or k >= len(old) - 1:
            return 0.0
        dt = old_t[k + 1] - old_t[k]
        return 0.0 if dt <= 0 else math.dist(old[k], old[k + 1]) / dt

    wps: list[Waypoint] = []
    shift, at = 0.0, 0
    for lo, hi in _windows(pts, tags):
        for k in range(at, lo):  # unchanged: old times, shifted
            wps.append(replace(attrs[k], t_s=round(old_t[tags[k]] + shift, 3), p=pts[k]))
        t0 = round(old_t[tags[lo]] + shift, 3)
        v_in = v0 if tags[lo] == 0 else speed(tags[lo])
        sub_p, sub_a = drop_collinear(pts[lo : hi + 1], attrs[lo:hi])
        try:
            timed, edges = time_polyline(sub_p, t0_s=t0, v_start=v_in, limits=flimits,
                                         v_end=speed(tags[hi]), speed_mps=speed_mps,
                                         with_edges=True)  # fmt: skip
        except KinematicsError:
            return retime(piece, pts, attrs, piece.old_t0, v0, flimits, speed_mps)
        wps += [replace(sub_a[e], t_s=t, p=p) for (t, p), e in zip(timed[:-1], edges, strict=True)]
        shift = timed[-1][0] - old_t[tags[hi]]
        at = hi
    for k in range(at, len(pts) - 1):
        wps.append(replace(attrs[k], t_s=round(old_t[tags[k]] + shift, 3), p=pts[k]))
    wps[0] = replace(piece.head, t_s=wps[0].t_s, p=wps[0].p)
    end_t = round(piece.old_t1 + shift, 3)
    return Piece(wps, piece.end_p, end_t, False, True, piece.notes)


def retime(piece: Piece, pts: list, attrs: list[Waypoint], t0_s: float, v0: float,
           flimits, speed_mps) -> Piece:  # fmt: skip
    """The piece flown along `pts` from t0_s (moving at v0 along the first edge), to rest."""
    pts, attrs = drop_collinear(pts, attrs)
    try:
        timed, edges = time_polyline(pts, t0_s=t0_s, v_start=v0, limits=flimits,
                                     speed_mps=speed_mps, with_edges=True)  # fmt: skip
    except KinematicsError as exc:
        raise RefineError(f"cannot time the refined leg: {exc}") from None
    if len(timed) < 2:
        raise RefineError("the refined leg has no length")
    wps = [replace(attrs[e], t_s=t, p=p) for (t, p), e in zip(timed[:-1], edges, strict=True)]
    wps[0] = replace(piece.head, t_s=timed[0][0], p=timed[0][1])
    return Piece(wps, timed[-1][1], timed[-1][0], False, True, piece.notes)
