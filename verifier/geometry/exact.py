"""Exact geometric primitives: segment-to-solid distances (box, vertical cylinder), segment-to-
region distances and the closed-form quadratic minima and windows that the checks and the router
use. Point and segment distances in the plane are `knowledge_base.distance`'s."""

from __future__ import annotations

import math

import numpy as np

from knowledge_base.distance import segment_polygon_distance

# Golden-section iterations for the cylinder: the bracket shrinks to 0.618**80 ~ 2e-17 of the
# segment, so the certified lower bound is below the true minimum by < 1e-12 m per km of segment.
_GOLDEN_ITERATIONS = 80
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


def solid_params(solid) -> tuple[str, np.ndarray, float, np.ndarray]:
    """(kind, centre (x, y, z_mid), yaw_rad, half sizes) of a `knowledge_base` Solid.

    Half sizes are (hx, hy, hz) for a box and (radius, radius, half_height) for a cylinder."""
    kind, center, yaw, half = solid_floats(solid)
    return kind, np.array(center), yaw, np.array(half)


def solid_floats(solid) -> tuple[str, tuple[float, ...], float, tuple[float, ...]]:
    """solid_params as plain floats (for tables of many solids, built without numpy calls)."""
    kind = str(solid.kind)
    center = tuple(float(c) for c in solid.center)
    yaw = float(getattr(solid, "yaw_rad", 0.0) or 0.0)
    if kind == "box":
        half = tuple(float(h) for h in solid.half_extents)
    elif kind == "cylinder":
        radius = getattr(solid, "radius", None)
        half_height = getattr(solid, "half_height", None)
        if radius is None or half_height is None:
            he = tuple(solid.half_extents)
            radius, half_height = he[0], he[-1]
        half = (float(radius), float(radius), float(half_height))
    else:
        raise ValueError(f"solid kind: expected 'box' or 'cylinder', got {kind!r}")
    if len(center) != 3 or len(half) != 3:
        raise ValueError(f"solid: expected 3 coordinates, got centre {center}, sizes {half}")
    return kind, center, yaw, half


def _to_local(points: np.ndarray, center: np.ndarray, yaw: float) -> np.ndarray:
    """Points (N, 3) in the solid's frame (translated to its centre, rotated by -yaw)."""
    rel = points - center
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.empty_like(rel)
    out[:, 0] = c * rel[:, 0] + s * rel[:, 1]
    out[:, 1] = -s * rel[:, 0] + c * rel[:, 1]
    out[:, 2] = rel[:, 2]
    return out


def _box_point_distance(x: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Distance from local points (..., 3) to the centred box with half sizes `half`."""
    excess = np.maximum(np.abs(x) - half, 0.0)
    return np.sqrt(np.sum(excess * excess, axis=-1))


def _segments_box(p: np.ndarray, d: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact minimum distance from local segments p + s d (s in [0, 1]) to a centred box.

    The squared distance is piecewise quadratic in s with breakpoints where a coordinate
    crosses a face plane; its minimum is at a breakpoint, an end or a piece's stationary point."""
    n = p.shape[0]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # tiny d: inf, dropped
        bps = np.concatenate([(half - p) / d, (-half - p) / d], axis=1)  # (N, 6)
    bps = np.where(np.isfinite(bps), np.clip(bps, 0.0, 1.0), 0.0)
    cand = np.sort(np.concatenate([np.zeros((n, 1)), np.ones((n, 1)), bps], axis=1), axis=1)
    lo, hi = cand[:, :-1], cand[:, 1:]  # (N, 7) pieces
    mid = 0.5 * (lo + hi)
    xm = p[:, None, :] + mid[:, :, None] * d[:, None, :]  # (N, 7, 3)
    face = np.where(xm > half, half, np.where(xm < -half, -half, np.nan))
    active = ~np.isnan(face)
    off = np.where(active, p[:, None, :] - np.nan_to_num(face), 0.0)
    dd = np.where(active, d[:, None, :], 0.0)
    a = np.sum(dd * dd, axis=-1)
    b = np.sum(off * dd, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        stat = np.where(a > 0, -b / a, lo)
    stat = np.clip(stat, lo, hi)
    s_all = np.concatenate([cand, stat], axis=1)
    pts = p[:, None, :] + s_all[:, :, None] * d[:, None, :]
    dist = _box_point_distance(pts, half)
    k = np.argmin(dist, axis=1)
    rows = np.arange(n)
    return dist[rows, k], s_all[rows, k]


def _cyl_point_distance(x: np.ndarray, half: np.ndarray) -> np.ndarray:
    radial = np.maximum(np.hypot(x[..., 0], x[..., 1]) - half[0], 0.0)
    vertical = np.maximum(np.abs(x[..., 2]) - half[2], 0.0)
    return np.hypot(radial, vertical)


def _segments_cylinder(
    p: np.ndarray, d: np.ndarray, half: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Minimum distance from local segments to a centred vertical cylinder, certified from below.

    The distance to a convex solid is convex along a segment, so golden-section search brackets
    the minimiser; the returned value is lowered by |d| x the final bracket width, so it never
    exceeds the true minimum (and is below it by < 1e-12 m per km of segment)."""

    def f(s: np.ndarray) -> np.ndarray:
        return _cyl_point_distance(p + s[:, None] * d, half)

    n = p.shape[0]
    lo, hi = np.zeros(n), np.ones(n)
    x1 = hi - _INV_PHI * (hi - lo)
    x2 = lo + _INV_PHI * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(_GOLDEN_ITERATIONS):
        left = f1 <= f2  # convex: a minimiser lies in [lo, x2], else in [x1, hi]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        xn = np.where(left, hi - _INV_PHI * (hi - lo), lo + _INV_PHI * (hi - lo))
        fn = f(xn)
        x1, x2 = np.where(left, xn, x2), np.where(left, x1, xn)
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
    s_best = np.where(f1 <= f2, x1, x2)
    cands = np.stack([np.zeros(n), np.ones(n), s_best], axis=1)
    vals = np.stack([f(cands[:, 0]), f(cands[:, 1]), np.minimum(f1, f2)], axis=1)
    k = np.argmin(vals, axis=1)
    rows = np.arange(n)
    best, s = vals[rows, k], cands[rows, k]
    slack = np.linalg.norm(d, axis=1) * (hi - lo)
    return np.maximum(best - np.where(k == 2, slack, 0.0), 0.0), s


def segments_solid_distance(p, q, solid) -> tuple[np.ndarray, np.ndarray]:
    """Minimum distance from each segment p[i]q[i] (arrays (N, 3)) to `solid`, and its s in [0, 1].

    Exact for boxes (closed form); for cylinders a certified lower bound within 1e-12 m/km."""
    kind, center, yaw, half = solid_params(solid)
    lp, ld = local_segments(p, q, center, yaw)
    return local_segments_distance(lp, ld, half, kind == "box")


def local_segments(p, q, center, yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Segments p[i]q[i] (N, 3) in a solid's frame: start points and motions (N, 3) each."""
    lp = _to_local(np.atleast_2d(np.asarray(p, dtype=float)), center, yaw)
    return lp, _to_local(np.atleast_2d(np.asarray(q, dtype=float)), center, yaw) - lp


def local_segments_distance(lp, ld, half, box: bool) -> tuple[np.ndarray, np.ndarray]:
    """`segments_solid_distance` of segments already in the solid's frame (local_segments)."""
    return _segments_box(lp, ld, half) if box else _segments_cylinder(lp, ld, half)


def segments_near_solids(p, lo, hi, solids, limit: float, slack: float):
    """(solid index, k) of every segment k, from p[k] to p[k + 1], that may come within `limit`
    of solid i: a superset of those whose distance (segments_solid_distance) is below it, in
    solid then segment order. lo, hi (3, M) are the segments' bounds per coordinate.

    All solids at once, since on a plan's few candidates numpy's calls cost more than their
    arithmetic: the segment's box against the solid's grown by `limit`; then, grown by
    limit + slack, a lower bound of the distance to the solid's own box (a cylinder's box holds
    it), from the supporting planes at the ends (the distance is convex along a segment, so it
    is above its tangents there; tight on short segments); the separating-axis test of segment
    and box (long segments); for a cylinder its axis within radius + reach in the plane."""
    table = [solid_floats(s) for s in solids]
    boxes = np.array([_aabb_floats(*row, limit) for row in table])  # (O, 2, 3)
    overlap = (hi[None] >= boxes[:, 0, :, None]) & (lo[None] <= boxes[:, 1, :, None])
    o, k = np.logical_and.reduce(overlap, axis=1).nonzero()
    if len(o) == 0:
        return o, k
    reach = limit + slack
    # per solid: centre, the rotation into its frame (transposed, for row vectors), its box
    center, turn, half = (
        np.array(col)
        for col in zip(
            *(
                (c, ((math.cos(y), -math.sin(y), 0.0), (math.sin(y), math.cos(y), 0.0),
                     (0.0, 0.0, 1.0)), h)
                for _, c, y, h in table
            ),
            strict=True,
        )
    )  # fmt: skip
    ext = half[o]  # (P, 3) the solid's own box
    loc = np.matmul(p[k[:, None] + np.arange(2)] - center[o][:, None, :], turn[o])  # (P, 2, 3)
    e = loc - np.minimum(np.maximum(loc, -ext[:, None]), ext[:, None])  # from the nearest point
    dist = np.sqrt(np.add.reduce(e * e, axis=2))  # (P, 2)
    d = loc[:, 1] - loc[:, 0]
    rate = np.add.reduce(e * d[:, None], axis=2) / np.maximum(dist, 1e-300)  # 0 for one inside
    b0, b1, g0, g1 = dist[:, 0], dist[:, 1], rate[:, 0], rate[:, 1]
    # plane 0: b0 + s g0; plane 1: b1 - (1 - s) g1; the bound is their maximum's minimum
    slope = g0 - g1
    cross = np.minimum(np.maximum((b1 - g1 - b0) / np.where(slope != 0.0, slope, np.inf), 0), 1)
    bound = np.minimum(
        np.minimum(np.maximum(b0, b1 - g1), np.maximum(b0 + g0, b1)),
        np.maximum(b0 + cross * g0, b1 - (1.0 - cross) * g1),
    )
    keep = (bound <= reach).nonzero()[0]
    if len(keep):
        cyl = np.array([kind == "cylinder" for kind, _, _, _ in table])[o[keep]]
        ek = ext[keep]
        keep = keep[_near_box(loc[keep, 0], d[keep], ek + reach, cyl, ek[:, 0] + reach)]
    return o[keep], k[keep]


def _near_box(lp, d, ext, cylinder, radius) -> np.ndarray:
    """Which local segments meet their box of half sizes ext (N, 3): the separating-axis test
    (along each box axis, and each cross product of the segment with one, the two do not
    overlap exactly when their projections do not); and for those of a `cylinder` (N,) bool,
    whose horizontal path comes within `radius` (N,) of the axis."""
    h = 0.5 * d  # the segment: centre m, half motion h
    m = lp + h
    ah = np.abs(h)
    near = np.logical_and.reduce(np.abs(m) <= ext + ah, axis=1)
    (m0, m1, m2), (h0, h1, h2), (a0, a1, a2), (e0, e1, e2) = m.T, h.T, ah.T, ext.T
    near &= np.abs(m1 * h2 - m2 * h1) <= e1 * a2 + e2 * a1
    near &= np.abs(m2 * h0 - m0 * h2) <= e0 * a2 + e2 * a0
    near &= np.abs(m0 * h1 - m1 * h0) <= e0 * a1 + e1 * a0
    if np.logical_or.reduce(cylinder):
        x, y, dx, dy = lp[:, 0], lp[:, 1], d[:, 0], d[:, 1]
        a, b = dx * dx + dy * dy, x * dx + y * dy
        s = np.minimum(np.maximum(-b / np.maximum(a, 1e-300), 0.0), 1.0)  # a = 0: s = 0
        cx, cy = x + s * dx, y + s * dy
        near &= ~cylinder | (cx * cx + cy * cy <= radius * radius)
    return near


def segment_solid_distance(p, q, solid) -> tuple[float, float]:
    """Minimum distance from the 3-D segment pq to `solid` and the segment parameter s where it is."""
    d, s = segments_solid_distance([p], [q], solid)
    return float(d[0]), float(s[0])


def segment_clear(p, q, solid, clearance_m: float) -> bool:
    """True when every point of segment pq is at least clearance_m from `solid` (exact test)."""
    return segment_solid_distance(p, q, solid)[0] >= clearance_m


def solid_aabb(solid, grow_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds (lo, hi) of `solid` grown by grow_m, for cheap pre-filtering."""
    return _aabb_of(*solid_params(solid), grow_m)


def _aabb_floats(kind, center, yaw, half, grow_m: float) -> tuple[tuple, tuple]:
    """_aabb_of on plain floats: the same operations in the same order, so the same floats."""
    if kind == "box":
        c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
        ext = (c * half[0] + s * half[1], s * half[0] + c * half[1], half[2])
    else:
        ext = half
    lo = tuple(a - e - grow_m for a, e in zip(center, ext, strict=True))
    return lo, tuple(a + e + grow_m for a, e in zip(center, ext, strict=True))


def _aabb_of(kind, center, yaw, half, grow_m: float) -> tuple[np.ndarray, np.ndarray]:
    """solid_aabb from solid_params."""
    if kind == "box":
        c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
        ext = np.array([c * half[0] + s * half[1], s * half[0] + c * half[1], half[2]])
    else:
        ext = half.copy()
    return center - ext - grow_m, center + ext + grow_m


# ---- 2-D segment helpers (the primitives: knowledge_base.distance) -------------------------


def segment_region_distance(p, q, region) -> float:
    """Minimum distance from the 2-D segment pq to a `Region` (0 if it enters it).

    Uses the region's own exact `segment_distance` when it has one; otherwise its polygonal
    boundary (exact for polygons; touching means an exactly zero distance)."""
    p2, q2 = (float(p[0]), float(p[1])), (float(q[0]), float(q[1]))
    if hasattr(region, "segment_distance"):
        return float(region.segment_distance(p2, q2))
    return segment_polygon_distance(p2, q2, [tuple(v[:2]) for v in region.boundary()], tol=0.0)


# ---- quadratics along linear motion ---------------------------------------------------------


def closest_approach(d0: np.ndarray, dd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For relative motion d0 + s dd (arrays (N, k)), s in [0, 1]: minimum distance and its s."""
    # np.add.reduce is what np.sum and np.linalg.norm compute, without their wrappers
    a = np.add.reduce(dd * dd, axis=-1)
    b = np.add.reduce(d0 * dd, axis=-1)
    s = np.divide(-b, a, out=np.zeros(a.shape), where=a > 0)  # 0 where a = 0, no warning
    s = s.clip(0.0, 1.0)
    x = d0 + s[..., None] * dd
    return np.sqrt(np.add.reduce(x * x, axis=-1)), s


def roots_at_distance(d0, dd, r: float) -> tuple[float, float] | None:
    """The s values (unclipped, s1 <= s2) where |d0 + s dd| = r, or None when never."""
    d0 = np.asarray(d0, dtype=float)
    dd = np.asarray(dd, dtype=float)
    a = float(dd @ dd)
    b = 2.0 * float(d0 @ dd)
    c = float(d0 @ d0) - r * r
    if a <= 0.0:
        return None
    disc = b * b - 4 * a * c
    if disc < 0:
        return None
    sq = math.sqrt(disc)
    return (-b - sq) / (2 * a), (-b + sq) / (2 * a)


def solid_point_distance(points, solid) -> np.ndarray:
    """Exact distance from points (N, 3) to `solid` (0 inside)."""
    kind, center, yaw, half = solid_params(solid)
    local = _to_local(np.atleast_2d(np.asarray(points, dtype=float)), center, yaw)
    if kind == "box":
        return _box_point_distance(local, half)
    return _cyl_point_distance(local, half)


def local_distance(local: np.ndarray, half: np.ndarray, box: bool) -> np.ndarray:
    """`solid_point_distance` of points already in the solid's frame (the same arithmetic)."""
    return _box_point_distance(local, half) if box else _cyl_point_distance(local, half)


def sublevel_interval(f, s_star: float, level: float, iterations: int = 40) -> tuple[float, float]:
    """For a convex f on [0, 1] with f(s_star) < level: the interval of s where f(s) < level.

    Bisection on each side of s_star (the ends are exact to 2**-iterations of the segment)."""

    def edge(outer: float) -> float:
        if f(outer) < level:
            return outer
        inside, outside = s_star, outer
        for _ in range(iterations):
            mid = 0.5 * (inside + outside)
            if f(mid) < level:
                inside = mid
            else:
                outside = mid
        return outside

    return edge(0.0), edge(1.0)


def sublevel_intervals(
    f, s_star: np.ndarray, level: float, iterations: int = 40
) -> tuple[np.ndarray, np.ndarray]:
    """`sublevel_interval` for many convex functions at once: f maps an array of s (one per
    function) to their values; s_star (N,) has f < level. The same bisection steps element by
    element, so each end is bit for bit the one-at-a-time answer."""
    s_star = np.asarray(s_star, dtype=float)

    def edge(outer: float) -> np.ndarray:
        out = np.full(len(s_star), outer)
        already = f(out) < level
        inside, outside = s_star.copy(), out.copy()
        for _ in range(iterations):
            mid = 0.5 * (inside + outside)
            below = f(mid) < level
            inside = np.where(below, mid, inside)
            outside = np.where(below, outside, mid)
        return np.where(already, out, outside)

    return edge(0.0), edge(1.0)


def disc_inside_interval(p0, p1, center, radius: float) -> tuple[float, float] | None:
    """The s in [0, 1] where the 2-D point p0 + s (p1 - p0) is inside the disc, or None."""
    d0 = np.array([p0[0] - center[0], p0[1] - center[1]], dtype=float)
    dd = np.array([p1[0] - p0[0], p1[1] - p0[1]], dtype=float)
    if float(dd @ dd) <= 0.0:
        return (0.0, 1.0) if float(d0 @ d0) <= radius * radius else None
    roots = roots_at_distance(d0, dd, radius)
    if roots is None:
        return None
    lo, hi = max(0.0, roots[0]), min(1.0, roots[1])
    return (lo, hi) if lo <= hi else None


def outside_disc_pieces(p0, p1, center, radius: float) -> list[tuple[float, float]]:
    """The pieces [lo, hi] (lo < hi) of s in [0, 1] where the 2-D point is outside the disc."""
    inside = disc_inside_interval(p0, p1, center, radius)
    if inside is None:
        return [(0.0, 1.0)]
    pieces = [(0.0, inside[0]), (inside[1], 1.0)]
    return [(lo, hi) for lo, hi in pieces if hi - lo > 1e-12]


def linear_violation(v0: float, v1: float, op: str, limit: float, tol: float = 1e-6):
    """For v moving linearly from v0 to v1 on s in [0, 1]: the interval where `v op limit` fails.

    `op` is ">=" (fails where v < limit - tol) or "<=" (fails where v > limit + tol)."""
    if op == ">=":
        a, b, lim = -v0, -v1, -limit
    elif op == "<=":
        a, b, lim = v0, v1, limit
    else:
        raise ValueError(f"altitude operator: expected '>=' or '<=', got {op!r}")
    lim += tol
    if a <= lim and b <= lim:
        return None
    if a > lim and b > lim:
        return (0.0, 1.0)
    cross = (lim - a) / (b - a)
    return (cross, 1.0) if b > lim else (0.0, cross)


def intersect(a: tuple[float, float] | None, b: tuple[float, float]) -> tuple[float, float] | None:
    """Intersection of two closed intervals (None if empty)."""
    if a is None:
        return None
    lo, hi = max(a[0], b[0]), min(a[1], b[1])
    return (lo, hi) if lo <= hi else None
