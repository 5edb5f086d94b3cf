"""Grown regions for planning: keep-outs around obstacles and avoided regions, and the
region a mapping scan must cover (its region grown by the mapping margin)."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from knowledge_base.geometry import Circle, Polygon

_SIDES = 32


def grow(region, d_m: float):
    """A region containing every point within d_m of `region` (exact for circles; for other
    regions the convex hull of the boundary grown by circumscribed discs: never smaller)."""
    if d_m <= 0:
        return region
    if isinstance(region, Circle):
        return Circle(tuple(region.center), region.radius + d_m)
    try:
        return _grown_hull(region, d_m)
    except TypeError:  # an unhashable region: no cache
        return _grow_hull(region, d_m)


@lru_cache(maxsize=512)
def _grown_hull(region, d_m: float):
    """grow() of a hashable region, remembered: the relay's follower and the lowering grow
    the same few regions by the same margins hundreds of times (the result is immutable)."""
    return _grow_hull(region, d_m)


def _grow_hull(region, d_m: float):
    return grow_points(region.boundary(), d_m)


def grow_points(points, d_m: float) -> Polygon:
    """The convex hull of `points` grown by d_m > 0 as grow() grows a region's boundary (not
    remembered: a cloud of points is seldom grown twice)."""
    pts = np.asarray(points, dtype=float)
    r = d_m / math.cos(math.pi / _SIDES)  # circumscribed polygon of the disc
    ang = np.linspace(0.0, 2 * math.pi, _SIDES, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1) * r
    cloud = (pts[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    return Polygon(tuple(map(tuple, _hull(cloud))))


def _hull(points: np.ndarray) -> list[tuple[float, float]]:
    """Andrew's monotone chain, counter-clockwise, rounded to 1 mm."""
    pts = sorted({(round(float(x), 3), round(float(y), 3)) for x, y in points})
    if len(pts) <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def clip_to_box(region, box: tuple[float, float, float, float]):
    """The part of `region` inside the box (x0, y0, x1, y1): the region itself when it lies
    inside, else its boundary polygon clipped to the box; the region itself when nothing of it
    is inside (the caller's checks then say where it is)."""
    x0, y0, x1, y1 = box
    bx0, by0, bx1, by1 = region.bounds()
    if bx0 >= x0 and by0 >= y0 and bx1 <= x1 and by1 <= y1:
        return region
    pts = [(float(p[0]), float(p[1])) for p in region.boundary()]
    if pts[0] == pts[-1]:
        pts = pts[:-1]
    for a, b, c in ((1.0, 0.0, x1), (-1.0, 0.0, -x0), (0.0, 1.0, y1), (0.0, -1.0, -y0)):
        pts = clip_half_plane(pts, a, b, c)
        if len(pts) < 3:
            return region
    try:
        return Polygon(tuple(pts))
    except ValueError:  # a sliver of no area inside
        return region


def clip_half_plane(pts: list, a: float, b: float, c: float) -> list:
    """Sutherland-Hodgman: the polygon `pts` (vertices in order) cut to a * x + b * y <= c."""
    out = []
    for p, q in zip(pts, pts[1:] + pts[:1], strict=True):
        fp, fq = a * p[0] + b * p[1] - c, a * q[0] + b * q[1] - c
        if fp <= 0.0:
            out.append(p)
        if (fp < 0.0 < fq) or (fq < 0.0 < fp):
            s = fp / (fp - fq)
            out.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
    return out


def out_of_disc(disc, p, slack_m: float) -> tuple[float, float]:
    """The point slack_m outside the disc, straight away from its centre (east from the centre)."""
    dx, dy = p[0] - disc.center[0], p[1] - disc.center[1]
    d = math.hypot(dx, dy)
    if d == 0.0:
        dx, dy, d = 1.0, 0.0, 1.0
    r = disc.radius + slack_m
    return (disc.center[0] + r * dx / d, disc.center[1] + r * dy / d)


def wind_disc(zone, altitude_m: float, margin_m: float):
    """The horizontal cross-section at altitude_m of a wind sphere widened by margin_m, or None."""
    r = zone.radius_m + margin_m
    dz = altitude_m - zone.center[2]
    if abs(dz) >= r:
        return None
    return Circle((zone.center[0], zone.center[1]), math.sqrt(r * r - dz * dz))


class Intersection:
    """Points in both regions (for a scan's fence: the geofence and the mapped ground)."""

    def __init__(self, a, b) -> None:
        self.a, self.b = a, b

    def contains(self, x: float, y: float) -> bool:
        return self.a.contains(x, y) and self.b.contains(x, y)

    def contains_array(self, xs, ys):
        return self.a.contains_array(xs, ys) & self.b.contains_array(xs, ys)

    def bounds(self) -> tuple[float, float, float, float]:
        a, b = self.a.bounds(), self.b.bounds()
        return (max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3]))
