"""2-D regions and 3-D obstacle solids: the one geometric source of truth for every stage."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from knowledge_base.distance import (
    closest_point,
    point_polygon_distance,
    point_segment_distance,
    point_segment_distance_array,
    polygon_contains,
    segment_circle_distance,
    segment_polygon_distance,
    segment_segment_distance,
    segments_intersect,
)

Point = tuple[float, float]
Bounds = tuple[float, float, float, float]

# Quadrants as (sign of dx, sign of dy) and their angular range [start, end] in radians.
QUADRANTS: dict[str, tuple[int, int]] = {"NE": (1, 1), "NW": (-1, 1), "SW": (-1, -1), "SE": (1, -1)}
_QUADRANT_START_RAD = {"NE": 0.0, "NW": math.pi / 2, "SW": math.pi, "SE": 1.5 * math.pi}
_EPS = 1e-9  # regions are closed: a point this near the boundary is on it


@runtime_checkable
class Region(Protocol):
    """A closed 2-D region of the ground (its boundary belongs to it)."""

    def contains(self, x: float, y: float) -> bool: ...

    def distance(self, x: float, y: float) -> float: ...

    def bounds(self) -> Bounds: ...

    def boundary(self) -> list[Point]: ...

    def segment_distance(self, p: Point, q: Point) -> float: ...

    def contains_array(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray: ...


# --- primitive helpers (distances: knowledge_base.distance) ------------------------------


def _circle_points(cx: float, cy: float, r: float, start: float, end: float, n: int) -> list[Point]:
    return [
        (
            cx + r * math.cos(start + (end - start) * k / n),
            cy + r * math.sin(start + (end - start) * k / n),
        )
        for k in range(n + 1)
    ]


# --- regions -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Circle:
    """A closed disc."""

    center: Point
    radius: float

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise ValueError(f"Circle radius must be > 0, got {self.radius}")

    def contains(self, x: float, y: float) -> bool:
        """True inside or on the circle."""
        return math.hypot(x - self.center[0], y - self.center[1]) <= self.radius + _EPS

    def distance(self, x: float, y: float) -> float:
        """Distance to the disc (0 inside)."""
        return max(0.0, math.hypot(x - self.center[0], y - self.center[1]) - self.radius)

    def bounds(self) -> Bounds:
        """(xmin, ymin, xmax, ymax)."""
        cx, cy, r = self.center[0], self.center[1], self.radius
        return (cx - r, cy - r, cx + r, cy + r)

    def boundary(self, n: int = 72) -> list[Point]:
        """Closed polyline through n+1 points of the circle (first == last), CCW from east."""
        pts = _circle_points(self.center[0], self.center[1], self.radius, 0.0, 2 * math.pi, n)
        pts[-1] = pts[0]
        return pts

    def segment_distance(self, p: Point, q: Point) -> float:
        """Exact distance from the segment pq to the disc."""
        return segment_circle_distance(p, q, self.center, self.radius)

    def contains_array(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Vectorised `contains`."""
        return np.hypot(np.asarray(xs) - self.center[0], np.asarray(ys) - self.center[1]) <= (
            self.radius + _EPS
        )


@dataclass(frozen=True, slots=True)
class Polygon:
    """A closed simple polygon; vertices are stored counter-clockwise (reordered if given CW)."""

    vertices: tuple[Point, ...]

    def __post_init__(self) -> None:
        verts = tuple((float(x), float(y)) for x, y in self.vertices)
        if len(verts) >= 2 and verts[0] == verts[-1]:
            verts = verts[:-1]
        if len(verts) < 3:
            raise ValueError(f"Polygon needs at least 3 vertices, got {len(verts)}")
        area2 = sum(
            verts[i][0] * verts[(i + 1) % len(verts)][1]
            - verts[(i + 1) % len(verts)][0] * verts[i][1]
            for i in range(len(verts))
        )
        if abs(area2) <= _EPS:
            raise ValueError("Polygon has zero area")
        if area2 < 0:
            verts = tuple(reversed(verts))
        object.__setattr__(self, "vertices", verts)

    def edges(self) -> list[tuple[Point, Point]]:
        """The polygon's edges (a, b), CCW."""
        v = self.vertices
        return [(v[i], v[(i + 1) % len(v)]) for i in range(len(v))]

    def area(self) -> float:
        """Area in m^2."""
        return 0.5 * sum(a[0] * b[1] - b[0] * a[1] for a, b in self.edges())

    def contains(self, x: float, y: float) -> bool:
        """True inside or on the boundary."""
        return polygon_contains(self.vertices, (x, y), _EPS)

    def distance(self, x: float, y: float) -> float:
        """Distance to the polygon (0 inside)."""
        return point_polygon_distance(self.vertices, (x, y), _EPS)

    def bounds(self) -> Bounds:
        """(xmin, ymin, xmax, ymax)."""
        xs = [v[0] for v in self.vertices]
        ys = [v[1] for v in self.vertices]
        return (min(xs), min(ys), max(xs), max(ys))

    def boundary(self) -> list[Point]:
        """Closed polyline (first vertex repeated at the end), CCW."""
        return [*self.vertices, self.vertices[0]]

    def segment_distance(self, p: Point, q: Point) -> float:
        """Exact distance from the segment pq to the polygon (0 if it touches or crosses)."""
        return segment_polygon_distance(p, q, self.vertices, _EPS)

    def contains_array(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Vectorised `contains` (even-odd rule, boundary counted inside)."""
        xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
        if xs.ndim == 1 and xs.shape == ys.shape and xs.size * len(self.vertices) <= _GRID_MAX:
            return self._contains_grid(xs, ys)
        inside = np.zeros(np.broadcast(xs, ys).shape, dtype=bool)
        on_edge = np.zeros_like(inside)
        for (ax, ay), (bx, by) in self.edges():
            crosses = (ay > ys) != (by > ys)
            with np.errstate(divide="ignore", invalid="ignore"):
                x_cross = ax + (ys - ay) * (bx - ax) / (by - ay)
            inside ^= crosses & (xs < x_cross)
            on_edge |= point_segment_distance_array(xs, ys, (ax, ay), (bx, by)) <= _EPS
        return inside | on_edge

    def _contains_grid(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """`contains_array` with every edge at once (an edges x points grid): the same float
        operations as the loop above, element by element, so the same answers, without a
        Python loop over the edges (the lowering asks this of short point lists many times)."""
        v = np.asarray(self.vertices, dtype=float)
        ax, ay = v[:, :1], v[:, 1:]
        w = np.roll(v, -1, axis=0)
        bx, by = w[:, :1], w[:, 1:]
        crosses = (ay > ys) != (by > ys)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = ax + (ys - ay) * (bx - ax) / (by - ay)
            inside = np.logical_xor.reduce(crosses & (xs < x_cross), axis=0)
            dx, dy = bx - ax, by - ay
            den = dx * dx + dy * dy
            s = np.clip(((xs - ax) * dx + (ys - ay) * dy) / den, 0.0, 1.0)
            d = np.where(den > 0, np.hypot(xs - ax - s * dx, ys - ay - s * dy),
                         np.hypot(xs - ax, ys - ay))  # fmt: skip
        return inside | (d <= _EPS).any(axis=0)


_GRID_MAX = 4_000  # edges x points: above it the loop over edges is faster (measured)


def rect(p: Point, q: Point) -> Polygon:
    """The axis-aligned rectangle with opposite corners p and q."""
    x0, x1 = sorted((float(p[0]), float(q[0])))
    y0, y1 = sorted((float(p[1]), float(q[1])))
    return Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def oriented_rect(center: Point, half_x: float, half_y: float, yaw_rad: float) -> Polygon:
    """A rectangle of half sizes (half_x, half_y) along its own axes, turned by yaw_rad (CCW)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    corners = [(half_x, -half_y), (half_x, half_y), (-half_x, half_y), (-half_x, -half_y)]
    return Polygon(
        tuple((center[0] + c * u - s * v, center[1] + s * u + c * v) for u, v in corners)
    )


@dataclass(frozen=True, slots=True)
class QuarterDisc:
    """One quadrant of a disc around `center`: NE (dx >= 0, dy >= 0), NW, SW or SE.

    Closed: points on the dividing axes belong to both adjacent quadrants (and the centre to all
    four), so sectors overlap only on their shared edges, which have zero area."""

    center: Point
    radius: float
    quadrant: str

    def __post_init__(self) -> None:
        if self.quadrant not in QUADRANTS:
            raise ValueError(f"quadrant must be one of NE, NW, SW, SE, got {self.quadrant!r}")
        if not self.radius > 0:
            raise ValueError(f"QuarterDisc radius must be > 0, got {self.radius}")

    def _corners(self) -> tuple[Point, Point, Point]:
        """(centre, end of the first radius, end of the second radius), CCW."""
        cx, cy, r = self.center[0], self.center[1], self.radius
        first = {"NE": (cx + r, cy), "NW": (cx, cy + r), "SW": (cx - r, cy), "SE": (cx, cy - r)}
        second = {"NE": (cx, cy + r), "NW": (cx - r, cy), "SW": (cx, cy - r), "SE": (cx + r, cy)}
        return (self.center, first[self.quadrant], second[self.quadrant])

    def _in_wedge(self, x: float, y: float) -> bool:
        sx, sy = QUADRANTS[self.quadrant]
        return (x - self.center[0]) * sx >= -_EPS and (y - self.center[1]) * sy >= -_EPS

    def contains(self, x: float, y: float) -> bool:
        """True inside or on the boundary (the axes included)."""
        return self._in_wedge(x, y) and (
            math.hypot(x - self.center[0], y - self.center[1]) <= self.radius + _EPS
        )

    def _arc_distance(self, x: float, y: float) -> float:
        """Distance to the arc when the point lies in the wedge (radially), else inf."""
        if not self._in_wedge(x, y):
            return math.inf
        return abs(math.hypot(x - self.center[0], y - self.center[1]) - self.radius)

    def distance(self, x: float, y: float) -> float:
        """Distance to the quarter disc (0 inside)."""
        if self.contains(x, y):
            return 0.0
        c, a, b = self._corners()
        return min(
            point_segment_distance((x, y), c, a),
            point_segment_distance((x, y), c, b),
            self._arc_distance(x, y),
        )

    def bounds(self) -> Bounds:
        """(xmin, ymin, xmax, ymax)."""
        c, a, b = self._corners()
        xs, ys = (c[0], a[0], b[0]), (c[1], a[1], b[1])
        return (min(xs), min(ys), max(xs), max(ys))

    def boundary(self, n: int = 24) -> list[Point]:
        """Closed polyline: centre, the arc CCW, back to the centre."""
        start = _QUADRANT_START_RAD[self.quadrant]
        arc = _circle_points(
            self.center[0], self.center[1], self.radius, start, start + math.pi / 2, n
        )
        c, a, b = self._corners()
        arc[0], arc[-1] = a, b
        return [c, *arc, c]

    def _segment_hits_arc(self, p: Point, q: Point) -> bool:
        cx, cy, r = self.center[0], self.center[1], self.radius
        dx, dy = q[0] - p[0], q[1] - p[1]
        fx, fy = p[0] - cx, p[1] - cy
        a = dx * dx + dy * dy
        b = 2 * (fx * dx + fy * dy)
        disc = b * b - 4 * a * (fx * fx + fy * fy - r * r)
        if a == 0.0 or disc < 0:
            return False
        for s in ((-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)):
            if -_EPS <= s <= 1 + _EPS and self._in_wedge(p[0] + s * dx, p[1] + s * dy):
                return True
        return False

    def segment_distance(self, p: Point, q: Point) -> float:
        """Exact distance from the segment pq to the quarter disc (0 if it touches or crosses)."""
        c, a, b = self._corners()
        if (
            self.contains(*p)
            or self.contains(*q)
            or segments_intersect(p, q, c, a, _EPS)
            or segments_intersect(p, q, c, b, _EPS)
            or self._segment_hits_arc(p, q)
        ):
            return 0.0
        # Both sets are convex and disjoint: the closest pair has an endpoint of the segment,
        # a corner of the quarter disc, or the foot of the centre on the segment (arc interior).
        foot = closest_point(self.center, p, q)
        return min(
            self.distance(*p),
            self.distance(*q),
            point_segment_distance(c, p, q),
            point_segment_distance(a, p, q),
            point_segment_distance(b, p, q),
            self._arc_distance(*foot),
        )

    def contains_array(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Vectorised `contains`."""
        sx, sy = QUADRANTS[self.quadrant]
        dx = np.asarray(xs, dtype=float) - self.center[0]
        dy = np.asarray(ys, dtype=float) - self.center[1]
        return (dx * sx >= -_EPS) & (dy * sy >= -_EPS) & (np.hypot(dx, dy) <= self.radius + _EPS)


# --- solids --------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Solid:
    """An obstacle's volume: a yawed box or an upright cylinder standing on the ground.

    `center` is the volume's middle, (x, y, height / 2); a box has `half_extents` (hx, hy, hz)
    along its own axes, turned by `yaw_rad` (CCW about z); a cylinder has `radius` and
    `half_height`. FCL objects, MJCF geoms and OMPL validity checks are all built from this."""

    kind: str  # "box" | "cylinder"
    center: tuple[float, float, float]
    half_extents: tuple[float, float, float] | None = None
    radius: float | None = None
    half_height: float | None = None
    yaw_rad: float = 0.0

    @property
    def height_m(self) -> float:
        """Top of the solid above the ground."""
        return self.center[2] + self.half_z

    @property
    def half_z(self) -> float:
        """Half the vertical extent."""
        if self.kind == "box":
            assert self.half_extents is not None
            return self.half_extents[2]
        assert self.half_height is not None
        return self.half_height

    def footprint(self) -> Region:
        """The solid's shadow on the ground."""
        if self.kind == "cylinder":
            assert self.radius is not None
            return Circle((self.center[0], self.center[1]), self.radius)
        assert self.half_extents is not None
        hx, hy, _ = self.half_extents
        return oriented_rect((self.center[0], self.center[1]), hx, hy, self.yaw_rad)

    def distance(self, x: float, y: float, z: float) -> float:
        """Exact 3-D distance from a point to the solid (0 inside)."""
        horizontal = self.footprint().distance(x, y)
        vertical = max(0.0, abs(z - self.center[2]) - self.half_z)
        return math.hypot(horizontal, vertical)


# --- relations between footprints --------------------------------------------------------


def region_gap(a: Circle | Polygon, b: Circle | Polygon) -> float:
    """Exact distance between two footprints (discs or polygons); 0 when they touch or overlap."""
    if isinstance(a, Circle) and isinstance(b, Circle):
        d = math.hypot(a.center[0] - b.center[0], a.center[1] - b.center[1])
        return max(0.0, d - a.radius - b.radius)
    if isinstance(a, Circle):
        a, b = b, a
    if isinstance(b, Circle):
        return max(0.0, a.distance(*b.center) - b.radius)
    if any(b.contains(*v) for v in a.vertices) or any(a.contains(*v) for v in b.vertices):
        return 0.0
    return min(
        segment_segment_distance(p, q, u, v, _EPS) for p, q in a.edges() for u, v in b.edges()
    )


def region_inside_circle(region: Circle | Polygon, circle: Circle, margin_m: float = 0.0) -> bool:
    """True when the footprint lies wholly inside the disc, at least margin_m from its edge."""
    cx, cy = circle.center
    limit = circle.radius - margin_m + _EPS
    if isinstance(region, Circle):
        return math.hypot(region.center[0] - cx, region.center[1] - cy) + region.radius <= limit
    return all(math.hypot(x - cx, y - cy) <= limit for x, y in region.vertices)
