"""In-flight refinement, re-routing: a conflicting motion piece's level runs taken around the
keep-outs of what they now violate (the pattern module's keep-out avoidance, with connectors
along the hull of the keep-outs, each edge certified by verifier.routing.router)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from knowledge_base.distance import closest_point
from knowledge_base.geometry import Polygon
from verifier.geometry.exact import segment_clear
from verifier.geometry.keepout import grow, grow_points, out_of_disc
from verifier.inflight.fast_way import fastest_way
from verifier.inflight.hover_move import move_column
from verifier.inflight.path import (
    Hazards,
    Piece,
    RefineError,
    conflicts,
    is_level,
    live_winds,
    move_start,
    path_length,
)
from verifier.lowering import patterns
from verifier.plan import Waypoint
from verifier.routing import router as routing

_SLACK_M = 1.0  # split keep-outs lie this far outside what the router certifies
_RING_STEP_M = 5.0  # hull points of a connector at least this far apart
# a way round longer than this times the straight line (more than half round a disc): the
# wider rings are tried too, and the shortest way kept
SHORT_WAY_FACTOR = 2.0


@dataclass(frozen=True)
class Router:
    """Connectors for the repair: verifier.routing.router with the lowering's world (FlightContext)
    plus the new footprints as avoided regions (2-D, hz.clear_2d_m)."""

    ctx: object
    hz: Hazards
    fast: bool = True  # ways round new obstacles flown at speed (fast_way); False: as cut

    def split_keepouts(self, ids: list[str], z_m: float) -> list:
        """Keep-outs (grown a little past the router's limits) of the hazards in `ids`."""
        out = [grow(fp, self.hz.clear_2d_m + _SLACK_M) for oid, _s, fp in self.hz.solids
               if oid in ids]  # fmt: skip
        for w in self.hz.winds:
            if w.id in ids:
                d = self.hz.disc(w, z_m, _SLACK_M)
                if d is not None:
                    out.append(d)
                out += self.hz.unmapped_keepouts(w, z_m, _SLACK_M)
        return out

    def connector(self, keep: list, p, q, z_m: float, t_end_s: float):
        """A short way from p to q around the keep-outs: along the hull of those the straight
        line crosses (each edge certified by the router, which detours where it must), the
        shorter way round first; then along the hull that also takes in every keep-out that
        hull overlaps (hull_ring), and the one that takes in the known obstacles too, while the
        way found is over SHORT_WAY_FACTOR times the straight line (the shortest found kept);
        the router's own route when none works."""
        hit = [k for k in keep if k.segment_distance(p, q) <= 0.0]
        rings, found = [], []
        if hit:
            rings.append(_grown_ring(hit))
            wide = hull_ring(keep, hit)
            if wide != rings[0]:
                rings.append(wide)
            # the known obstacles beside them too: a short way round a zone that passes too
            # near one is refused, and the long way round can cross ground mapped only later
            # (seed 14's searcher went 700 m round wind-1 instead of 70 m past an obstacle)
            solids = hull_ring([*keep, *self._solid_keepouts(z_m)], hit)
            if solids not in rings:
                rings.append(solids)
        for ring in rings:
            for way in _ways_round(ring, p, q):
                out = self._along(way, z_m, t_end_s)
                if out is not None:
                    found.append(out)
                    break
            if found and path_length(found[0]) <= SHORT_WAY_FACTOR * math.dist(p, q):
                break  # short enough: the wider rings cannot do much better
        if found:
            return min(found, key=path_length)
        return self.route(p, q, z_m, t_end_s)

    def _solid_keepouts(self, z_m: float) -> list:
        """The known obstacles' footprints at z_m, grown by the clearance and the slack."""
        ctx = self.ctx
        return [grow(s.footprint(), ctx.clearance_m + _SLACK_M) for s in ctx.solids
                if s.height_m + ctx.clearance_m > z_m]  # fmt: skip

    def _along(self, way: list, z_m: float, t_end_s: float):
        """The way, shortcut, each edge routed; None when the router certifies no edge."""
        way = self._shortcut(way, z_m, t_end_s)
        out = [tuple(way[0])]
        for a, b in zip(way, way[1:], strict=False):
            leg = self.route(a, b, z_m, t_end_s)
            if leg is None:
                return None
            out += [tuple(v) for v in leg[1:]]
        return out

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
        for w in live_winds(hz, t_end_s):
            d = hz.disc(w, z_m)
            if d is not None:
                avoid.append((d, 0.0))
            avoid += [(g, 0.0) for g in hz.unmapped_keepouts(w, z_m)]
        return avoid


def _grown_ring(regions: list) -> list:
    """The hull of the regions' boundaries, grown by the slack, as a ring of points."""
    return [tuple(v) for v in grow_points([v for k in regions for v in k.boundary()],
                                          _SLACK_M).boundary()]  # fmt: skip


def hull_ring(keep: list, hit: list) -> list:
    """The hull round the keep-outs `hit`, grown by the slack, with every other keep-out it
    overlaps taken in too (until none does): a hull edge through one leaves no way along it,
    and the router's own way round can be far longer (round a wind zone and the gap discs
    beside it, seed 2's searcher once flew 200 m out over ground mapped only later)."""
    hit = list(hit)
    while True:
        ring = _grown_ring(hit)
        more = [k for k in keep if k not in hit and _overlaps(k, ring)]
        if not more:
            return ring
        hit += more


def _ways_round(ring: list, p, q) -> list:
    """The two ways from p to q along the ring (nearest vertices), the shorter first."""
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring = ring[:-1]
    n = len(ring)
    i = min(range(n), key=lambda k: math.dist(ring[k], p))
    j = min(range(n), key=lambda k: math.dist(ring[k], q))
    fwd = [ring[(i + k) % n] for k in range((j - i) % n + 1)]
    back = [ring[(i - k) % n] for k in range((i - j) % n + 1)]
    return sorted((_unreverse([p, *w, q]) for w in (fwd, back)), key=path_length)


def _overlaps(region, ring: list) -> bool:
    """Does the region cross the closed convex ring, or lie inside it?"""
    closed = ring if ring[0] == ring[-1] else [*ring, ring[0]]
    if any(region.segment_distance(a, b) <= 0.0 for a, b in zip(closed, closed[1:], strict=False)):
        return True
    return Polygon(tuple(closed[:-1])).contains(*region.boundary()[0])


def _unreverse(way: list) -> list:
    """Drop the hull vertices next to the ends that would make the way turn back."""

    def back(a, b, c) -> bool:
        return float(np.dot(np.subtract(b, a), np.subtract(c, b))) < 0

    while len(way) > 2 and back(way[0], way[1], way[2]):
        del way[1]
    while len(way) > 2 and back(way[-3], way[-2], way[-1]):
        del way[-2]
    return way


def _rerouteis_level(router: Router, pts2: list, z_m: float, ids: list[str], t_end_s: float,
                     end_keep: list = ()):  # fmt: skip
    """Re-route one level polyline around the keep-outs of `ids`: (points, source edge per new
    edge, -1 for a connector). A path that ends inside them ends where it enters them or
    `end_keep` (those at the height a climb or descent from its end leads to)."""
    keep = router.split_keepouts(ids, z_m)
    kinds = [str(k) for k in range(len(pts2) - 1)]
    head: list = []
    if any(k.contains(*pts2[0]) for k in keep):
        # inside a zone that is not active yet: leave it the shortest way first, then join the
        # path where it comes out (the check confirms the way out ends before the zone is live)
        e, out_p = _first_exit(keep, pts2)
        head, pts2 = [tuple(pts2[0])], [_escape(keep, pts2[0]), out_p, *pts2[e + 1 :]]
        kinds = ["0", str(e), *kinds[e:]]
    if any(k.contains(*pts2[-1]) for k in keep):
        # ends inside (the leg's last stretch lies too near what is now known): end where the
        # path last enters the keep-out; the caller moves what follows to the new end
        e, in_p = _first_exit([*keep, *end_keep], pts2[::-1])
        f = len(pts2) - 2 - e  # the same edge, counted forwards
        pts2, kinds = [*pts2[: f + 1], in_p], kinds[: f + 1]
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
    if router.fast and set(ids) <= {oid for oid, _s, _fp in router.hz.solids}:  # obstacles only
        out = fastest_way(router, cand, keep, z_m, t_end_s, out)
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
    return closest_point(p, a, b)


def repair_points(router: Router, piece: Piece, below: bool = False) -> tuple[list, list[Waypoint]]:
    """New 3-D points of a conflicting motion piece and, per new edge, the waypoint whose
    attributes it carries (a connector carries those of the edge it leaves). With `below`, a
    level run cut short where a climb or descent follows ends outside the keep-outs at the
    height that leads to as well (`_keep_below`)."""
    pts = [w.p for w in piece.wps] + [piece.end_p]
    times = [w.t_s for w in piece.wps[1:]] + [piece.old_t1]
    wps = list(piece.wps)  # the attributes of each segment (a moved column's level leg: its own)
    new_pts: list = [pts[0]]
    attrs: list[Waypoint] = []
    k = 0
    while k < len(pts) - 1:
        j = k
        while j < len(pts) - 1 and is_level(pts[j], pts[j + 1]) and pts[j][2] == pts[k][2]:
            j += 1
        if j == k:  # a climb or descent: clear as it is, else moved aside at its start height
            bad = conflicts(router.hz, pts[k], pts[k + 1], times[k])
            if bad:
                pts = move_column(router, pts, k, bad, times[k])
                wps.insert(k, wps[k])
                times.insert(k, times[k])
                piece.notes.append(f"climb or descent moved out of {', '.join(bad)} to "
                                   f"({pts[k + 1][0]:.0f}, {pts[k + 1][1]:.0f})")  # fmt: skip
                continue  # the level leg to it is checked next, like any other
            new_pts.append(pts[k + 1])
            attrs.append(wps[k])
            k += 1
            continue
        ids = []
        for e in range(k, j):
            ids += [h for h in conflicts(router.hz, pts[e], pts[e + 1], times[e]) if h not in ids]
        z = pts[k][2]
        if not ids:
            new_pts += pts[k + 1 : j + 1]
            attrs += wps[k:j]
        else:
            pts2, src = _rerouteis_level(router, [p[:2] for p in pts[k : j + 1]], z, ids,
                                         times[j - 1], _keep_below(router, pts, j, ids) if below else [])  # fmt: skip
            new_pts += [(x, y, z) for x, y in pts2[1:]]
            attrs += [wps[k + (s if s >= 0 else -1 - s)] for s in src]
            piece.notes.append(f"re-routed at {z:g} m around {', '.join(ids)}")
            if (
                math.dist(pts2[-1], pts[j][:2]) > 1e-6
            ):  # it ends short: a climb from there moves with it
                piece.notes.append("ends where it enters the keep-out")
                pts = pts[:j] + move_start(pts[j:], pts[j], pts2[-1])
        k = j
    return new_pts, attrs


def _keep_below(router: Router, pts: list, j: int, ids: list[str]) -> list:
    """The keep-outs of `ids` at the height the climb or descent from pts[j] leads to (none
    when none follows): a level run cut short there must end outside them too, or the next
    level run (a lower one keeps farther from a zone: its unmapped ground) would start inside
    and have to leave it the short way, perhaps into another margin."""
    k = j
    while k + 1 < len(pts) and math.dist(pts[k + 1][:2], pts[j][:2]) < 1e-9:
        k += 1
    if k == j or abs(pts[k][2] - pts[j][2]) < 1e-6:
        return []
    return router.split_keepouts(ids, pts[k][2])


def ends_blocked(hz: Hazards, piece: Piece) -> bool:
    """Does the motion piece end where it now may not be (inside a keep-out when it gets there)?"""
    return bool(conflicts(hz, piece.end_p, piece.end_p, piece.old_t1))


def repair_joined(router: Router, pieces: list[Piece],
                  below: bool = False) -> list[tuple[list, list[Waypoint]] | None]:  # fmt: skip
    """Consecutive motion pieces whose joints lie inside keep-outs re-routed as one polyline,
    then cut again where the edges' attributes pass from one piece to the next: the joint moves
    to where the path leaves the keep-out. (points, attributes) per piece; None for a transit
    the way round the keep-out replaced whole (only a transit may go: it does no task's work)."""
    joined = Piece([w for p in pieces for w in p.wps], pieces[-1].end_p, pieces[-1].old_t1, False)
    pts, attrs = repair_points(router, joined, below)
    owner = {id(w): m for m, p in enumerate(pieces) for w in p.wps}
    which = [owner[id(a)] for a in attrs]
    gone = [p for m, p in enumerate(pieces) if m not in which]
    if which != sorted(which) or any(
        p.head.action != "transit" and not _all_inside(router.hz, p) for p in gone
    ):
        raise RefineError("the re-routed leg leaves out a part of the legs it joins")
    out, lo = [], 0
    for m, p in enumerate(pieces):
        hi = lo + which.count(m)
        out.append((pts[lo : hi + 1], attrs[lo:hi]) if hi > lo else None)
        lo = hi
        p.notes.extend(n for n in joined.notes if n not in p.notes)
        if m:
            p.notes.append("starts where the leg before it left the keep-out")
    return out


def _all_inside(hz: Hazards, piece: Piece) -> bool:
    """Does every point of the piece lie inside a keep-out when it gets there? Its work cannot
    be done (a new zone covers the whole of it) and the coverage check counts that ground as
    not flyable, so the way round may leave it out."""
    pts = [w.p for w in piece.wps] + [piece.end_p]
    times = [w.t_s for w in piece.wps] + [piece.old_t1]
    return all(conflicts(hz, p, p, t) for p, t in zip(pts, times, strict=True))


def unless_collapsed(piece: Piece, part: tuple[list, list]) -> tuple[list, list] | None:
    """None for a transit whose way round collapsed onto its start: it started at the edge of a
    keep-out its end lies in (where the leg before it was cut), so no transit is left and what
    followed it starts where it started. Any other piece keeps its part (no length: declined)."""
    pts = part[0]
    if piece.head.action == "transit" and path_length(pts) < 1e-6:
        return None
    return part
