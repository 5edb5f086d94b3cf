"""CRF-E305: every UAV stays inside the geofence by the tracking margin (the base area always
allowed): exact for convex polygons and discs, conservative for other regions."""

from __future__ import annotations

import math

import numpy as np

from dsl.diagnostics import Diagnostic
from knowledge_base.distance import point_segment_distance, segment_segment_distance
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import Context
from verifier.geometry.exact import disc_inside_interval, outside_disc_pieces

CODES = ("CRF-E305",)


def fence_of(ctx: Context):
    """The stated geofence, else the scene's operating area (None when neither exists)."""
    if ctx.rules.geofence is not None:
        return ctx.rules.geofence
    if ctx.scene is not None and hasattr(ctx.scene, "area_region"):
        return ctx.scene.area_region()
    return None


def check(ctx: Context) -> list[Diagnostic]:
    """Every piece of every segment outside the base area, against the fence."""
    fence = fence_of(ctx)
    if fence is None:
        return []
    margin = ctx.rules.tracking_margin_m
    depth_fn, pieces_fn = _strategy(fence, margin)
    concave = _has_concave_depth(fence)
    hits = []
    arrays = ctx.plan_arrays
    if len(arrays.t) < 2:
        return []
    t, p = arrays.t, arrays.p
    if concave and _box_is_deep(arrays.columns, depth_fn, margin):
        todo = np.zeros(0, dtype=np.intp)
    elif concave:  # depth is concave along a segment: both ends deep enough -> all of it
        d = _depths(fence, depth_fn, p, margin)  # every UAV's waypoints in one pass
        todo = (~((d[:-1] >= margin) & (d[1:] >= margin)) & arrays.real).nonzero()[0]
    else:
        todo = arrays.real.nonzero()[0]
    for k in todo:  # in UAV then segment order, as one UAV after the other
        uav = arrays.names[arrays.owner[k]]
        t0, t1, p0, p1 = t[k], t[k + 1], p[k], p[k + 1]
        for piece in outside_disc_pieces(p0, p1, ctx.base_xy, ctx.rules.base_area_radius_m):
            for w in pieces_fn(p0, p1, piece):
                hits.append(_hit(uav, t0, t1, p0, p1, w, depth_fn))

    def describe(h: Hit, w) -> str:
        where = (
            f"{-h.value:.1f} m outside it"
            if h.value < 0
            else f"only {h.value:.1f} m inside its edge"
        )
        return (
            f"{h.uav} leaves the geofence at t = {h.t_worst:.1f} s "
            f"(window {w[0]:.1f}-{w[1]:.1f} s): {where}, limit {fmt_m(margin)} inside "
            f"with the tracking margin"
        )

    return diagnostics_from_hits(
        "CRF-E305",
        hits,
        ctx,
        span=ctx.rules.geofence_span,
        limit=margin,
        describe=describe,
        hint="keep every point of the task inside the geofence",
    )


_BORDER_M = 1e-6  # vectorised depths this close to the margin are recomputed one by one


def _box_is_deep(columns: np.ndarray, depth_fn, margin: float) -> bool:
    """Whether the box of every waypoint (columns (3, N)) lies deeper than the margin, by more
    than _BORDER_M: the depth is concave, so its least over the box is at a corner. Then every
    waypoint's depth, vectorised or one by one, is at least the margin, and no segment is
    examined (the plan well inside its fence, the usual case, costs four depths)."""
    (x0, y0), (x1, y1) = (
        np.minimum.reduce(columns[:2], axis=1),
        np.maximum.reduce(columns[:2], axis=1),
    )
    corners = ((x0, y0), (x1, y0), (x0, y1), (x1, y1))
    return bool(min(depth_fn(c) for c in corners) >= margin + _BORDER_M)


def _depths(fence, depth_fn, pts: np.ndarray, margin: float) -> np.ndarray:
    """depth_fn at every point (N, 3), vectorised; a depth near the margin (where numpy's and
    Python's last bits could disagree) is recomputed by depth_fn itself, so the comparison with
    the margin is exactly the one point by point."""
    x, y = pts[:, 0], pts[:, 1]
    if hasattr(fence, "center") and hasattr(fence, "radius"):
        c = fence.center
        d = float(fence.radius) - np.hypot(x - c[0], y - c[1])
    else:
        d = np.full(len(pts), np.inf)
        for (nx, ny), (ux, uy) in _normals(fence):
            d = np.minimum(d, nx * (x - ux) + ny * (y - uy))
    for k in np.nonzero(np.abs(d - margin) <= _BORDER_M)[0]:
        d[k] = depth_fn(pts[k])
    return d


def _normals(fence) -> list:
    """Inward unit normals and a point of each edge of a CCW convex polygon."""
    normals = []
    for (ux, uy), (vx, vy) in fence.edges():
        ex, ey = vx - ux, vy - uy
        n = math.hypot(ex, ey)
        normals.append(((-ey / n, ex / n), (ux, uy)))  # inward for CCW vertices
    return normals


def _hit(uav, t0, t1, p0, p1, w, depth_fn) -> Hit:
    ends = [w[0], w[1]]
    depths = [depth_fn(p0 + s * (p1 - p0)) for s in ends]
    k = int(np.argmin(depths))
    s, dt = ends[k], t1 - t0
    return Hit(
        key=(uav,),
        t_lo=t0 + w[0] * dt,
        t_hi=t0 + w[1] * dt,
        t_worst=t0 + s * dt,
        value=float(depths[k]),
        badness=-float(depths[k]),
        positions={uav: pos(p0 + s * (p1 - p0))},
        uav=uav,
    )


def _strategy(fence, margin: float):
    """(signed depth of a point, violating pieces of a sub-segment) for this fence."""
    if hasattr(fence, "center") and hasattr(fence, "radius") and not hasattr(fence, "quadrant"):
        return _disc_strategy(fence, margin)
    if hasattr(fence, "edges") and _is_convex(fence.vertices):
        return _convex_strategy(fence, margin)
    return _general_strategy(fence, margin)


def _has_concave_depth(fence) -> bool:
    """Discs and convex polygons: the signed depth is concave along any segment."""
    if hasattr(fence, "center") and hasattr(fence, "radius") and not hasattr(fence, "quadrant"):
        return True
    return hasattr(fence, "edges") and _is_convex(fence.vertices)


def _disc_strategy(fence, margin):
    c, r = fence.center, float(fence.radius)

    def depth(p) -> float:
        return r - math.hypot(p[0] - c[0], p[1] - c[1])

    def pieces(p0, p1, piece):
        a, b = _sub(p0, p1, piece)
        inner = disc_inside_interval(a, b, c, r - margin) if r > margin else None
        return _complement(_scale(inner, piece), piece)

    return depth, pieces


def _convex_strategy(fence, margin):
    normals = _normals(fence)

    def depth(p) -> float:
        return min(nx * (p[0] - ux) + ny * (p[1] - uy) for (nx, ny), (ux, uy) in normals)

    def pieces(p0, p1, piece):
        a, b = _sub(p0, p1, piece)
        lo, hi = 0.0, 1.0
        for (nx, ny), (ux, uy) in normals:
            da = nx * (a[0] - ux) + ny * (a[1] - uy) - margin
            db = nx * (b[0] - ux) + ny * (b[1] - uy) - margin
            if da < 0 and db < 0:
                lo, hi = 1.0, 0.0
                break
            if da < 0 or db < 0:
                cross = da / (da - db)
                lo, hi = (max(lo, cross), hi) if da < 0 else (lo, min(hi, cross))
        inner = (lo, hi) if lo <= hi else None
        inner = _scale(inner, piece)
        return _complement(inner, piece)

    return depth, pieces


def _general_strategy(fence, margin):
    ring = [tuple(v[:2]) for v in fence.boundary()]

    def depth(p) -> float:
        d = min(_point_edge(p, ring[i], ring[i + 1]) for i in range(len(ring) - 1))
        return d if fence.contains(float(p[0]), float(p[1])) else -max(d, 1e-9)

    def pieces(p0, p1, piece):
        a, b = _sub(p0, p1, piece)
        near = min(
            segment_segment_distance(a, b, ring[i], ring[i + 1]) for i in range(len(ring) - 1)
        )
        inside = fence.contains(float(a[0]), float(a[1])) and fence.contains(
            float(b[0]), float(b[1])
        )
        return [] if inside and near >= margin else [piece]

    return depth, pieces


def _point_edge(p, u, v) -> float:
    return point_segment_distance((float(p[0]), float(p[1])), u, v)


def _sub(p0, p1, piece):
    return p0[:2] + piece[0] * (p1[:2] - p0[:2]), p0[:2] + piece[1] * (p1[:2] - p0[:2])


def _scale(inner, piece):
    if inner is None:
        return None
    span = piece[1] - piece[0]
    return (piece[0] + inner[0] * span, piece[0] + inner[1] * span)


def _complement(inner, piece) -> list[tuple[float, float]]:
    """The parts of piece (lo, hi) outside `inner` (both in the segment's parameter)."""
    if inner is None:
        return [piece]
    return [(lo, hi) for lo, hi in ((piece[0], inner[0]), (inner[1], piece[1])) if hi - lo > 1e-12]


def _is_convex(vertices) -> bool:
    n = len(vertices)
    for i in range(n):
        (ax, ay), (bx, by), (cx, cy) = vertices[i], vertices[(i + 1) % n], vertices[(i + 2) % n]
        if (bx - ax) * (cy - by) - (by - ay) * (cx - bx) < -1e-9:
            return False
    return True
