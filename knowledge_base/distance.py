"""Exact planar distances: point to segment, segment to segment, point and segment to polygon.

The one implementation every package uses (the knowledge base's regions, the verifier's checks,
routing footprints and relay tracks). Semantics, shared by every function here:

- Points are sequences of length >= 2; only x = p[0] and y = p[1] are read, so the checks may
  pass 3-D positions (numpy rows or tuples) without slicing.
- A degenerate segment (a == b) is the point a.
- The distance is computed relative to the segment's start, hypot((p - a) - s (b - a)), so it
  is exactly 0.0 when p is either end of the segment.
- `tol` says when two sets touch: closed sets touch when they share a point or come within tol
  metres of each other. tol=0.0 (the verifier's checks) means an exactly zero computed distance;
  the knowledge base's regions pass 1e-9 so that their boundaries belong to them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Pt = Sequence[float]  # (x, y, ...): only x and y are read


def _param(p: Pt, a: Pt, b: Pt) -> tuple[float, float, float]:
    """(s, dx, dy): the parameter in [0, 1] of p's foot on ab, and the segment's direction."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    den = dx * dx + dy * dy
    if den == 0.0:
        return 0.0, dx, dy
    return min(1.0, max(0.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / den)), dx, dy


def closest_point(p: Pt, a: Pt, b: Pt) -> tuple[float, float]:
    """The point of the segment ab closest to p (a when the segment is degenerate)."""
    s, dx, dy = _param(p, a, b)
    return (a[0] + s * dx, a[1] + s * dy)


def point_segment_distance(p: Pt, a: Pt, b: Pt) -> float:
    """Exact distance from the point p to the segment ab (0.0 at either end)."""
    s, dx, dy = _param(p, a, b)
    return math.hypot(p[0] - a[0] - s * dx, p[1] - a[1] - s * dy)


def point_segment_distance_array(xs: np.ndarray, ys: np.ndarray, a: Pt, b: Pt) -> np.ndarray:
    """`point_segment_distance` of many points (xs, ys) to one segment ab, the same formula."""
    ax, ay = a[0], a[1]
    dx, dy = b[0] - ax, b[1] - ay
    den = dx * dx + dy * dy
    if den <= 0:
        return np.hypot(xs - ax, ys - ay)
    s = np.clip(((xs - ax) * dx + (ys - ay) * dy) / den, 0.0, 1.0)
    return np.hypot(xs - ax - s * dx, ys - ay - s * dy)


def _cross(o: Pt, a: Pt, b: Pt) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def segments_intersect(p: Pt, q: Pt, a: Pt, b: Pt, tol: float = 0.0) -> bool:
    """True when the closed segments pq and ab cross, or touch (an end within tol of the other)."""
    d1, d2 = _cross(a, b, p), _cross(a, b, q)
    d3, d4 = _cross(p, q, a), _cross(p, q, b)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return (
        point_segment_distance(p, a, b) <= tol
        or point_segment_distance(q, a, b) <= tol
        or point_segment_distance(a, p, q) <= tol
        or point_segment_distance(b, p, q) <= tol
    )


def segment_segment_distance(p: Pt, q: Pt, a: Pt, b: Pt, tol: float = 0.0) -> float:
    """Exact minimum distance between the segments pq and ab (0.0 when they touch)."""
    if segments_intersect(p, q, a, b, tol):
        return 0.0
    return min(
        point_segment_distance(p, a, b),
        point_segment_distance(q, a, b),
        point_segment_distance(a, p, q),
        point_segment_distance(b, p, q),
    )


def _edges(vertices: Sequence[Pt]):
    n = len(vertices)
    return ((vertices[i], vertices[(i + 1) % n]) for i in range(n))


def polygon_contains(vertices: Sequence[Pt], p: Pt, tol: float = 0.0) -> bool:
    """True inside the simple polygon (even-odd rule) or within tol of its boundary."""
    x, y = p[0], p[1]
    inside = False
    for a, b in _edges(vertices):
        if point_segment_distance(p, a, b) <= tol:
            return True
        if (a[1] > y) != (b[1] > y):
            if x < a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]):
                inside = not inside
    return inside


def point_polygon_distance(vertices: Sequence[Pt], p: Pt, tol: float = 0.0) -> float:
    """Exact distance from p to the polygon (0.0 inside or within tol of the boundary)."""
    if polygon_contains(vertices, p, tol):
        return 0.0
    return min(point_segment_distance(p, a, b) for a, b in _edges(vertices))


def segment_polygon_distance(p: Pt, q: Pt, vertices: Sequence[Pt], tol: float = 0.0) -> float:
    """Exact minimum distance from the segment pq to the polygon (0.0 if it enters or touches)."""
    if polygon_contains(vertices, p, tol) or polygon_contains(vertices, q, tol):
        return 0.0
    return min(segment_segment_distance(p, q, a, b, tol) for a, b in _edges(vertices))


def segment_circle_distance(p: Pt, q: Pt, center: Pt, radius: float) -> float:
    """Exact minimum distance from the segment pq to a disc (0.0 if it enters it)."""
    return max(0.0, point_segment_distance(center, p, q) - radius)
