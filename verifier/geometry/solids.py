"""Exact planar geometry for routes at a fixed altitude: point and segment distances to solids
(the point-segment primitive is `knowledge_base.distance`'s)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from knowledge_base.distance import point_segment_distance, segment_circle_distance

Point2 = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Footprint:
    """An obstacle solid seen from above: a yawed rectangle or a disc, standing 0..top_m."""

    kind: str  # "box" | "cylinder"
    cx: float
    cy: float
    a: float  # box: half extent along the box x axis; cylinder: radius
    b: float  # box: half extent along the box y axis; cylinder: unused (0)
    yaw_rad: float
    top_m: float
    name: str


def footprint_of(solid: object, index: int) -> Footprint:
    """Read a `knowledge_base.geometry.Solid` (box or cylinder standing on the ground)."""
    name = str(getattr(solid, "id", None) or getattr(solid, "name", None) or f"solid #{index}")
    kind = getattr(solid, "kind", None)
    try:
        cx, cy, z_mid = (float(c) for c in solid.center)  # type: ignore[attr-defined]
        yaw = float(getattr(solid, "yaw_rad", 0.0) or 0.0)
        if kind == "box":
            hx, hy, hz = (float(c) for c in solid.half_extents)  # type: ignore[attr-defined]
            return Footprint("box", cx, cy, hx, hy, yaw, z_mid + hz, name)
        if kind == "cylinder":
            radius = getattr(solid, "radius", None)
            half_h = getattr(solid, "half_height", None)
            if radius is None or half_h is None:
                he = solid.half_extents  # type: ignore[attr-defined]
                radius, half_h = he[0], he[-1]
            return Footprint(
                "cylinder", cx, cy, float(radius), 0.0, yaw, z_mid + float(half_h), name
            )
    except (AttributeError, TypeError, ValueError) as exc:
        raise ValueError(f"obstacles[{index}] ({name}): malformed solid: {exc}") from exc
    raise ValueError(f"obstacles[{index}] ({name}): unknown solid kind {kind!r}")


def _to_local(fp: Footprint, x: float, y: float) -> Point2:
    c, s = math.cos(fp.yaw_rad), math.sin(fp.yaw_rad)
    dx, dy = x - fp.cx, y - fp.cy
    return (c * dx + s * dy, -s * dx + c * dy)


def _point_rect_distance(x: float, y: float, hx: float, hy: float) -> float:
    return math.hypot(max(abs(x) - hx, 0.0), max(abs(y) - hy, 0.0))


def _segment_hits_rect(a: Point2, b: Point2, hx: float, hy: float) -> bool:
    """Liang-Barsky: does segment ab meet the closed rectangle [-hx, hx] x [-hy, hy]?"""
    t0, t1 = 0.0, 1.0
    dx, dy = b[0] - a[0], b[1] - a[1]
    for p, q in ((-dx, a[0] + hx), (dx, hx - a[0]), (-dy, a[1] + hy), (dy, hy - a[1])):
        if p == 0:
            if q < 0:
                return False
            continue
        r = q / p
        if p < 0:
            t0 = max(t0, r)
        else:
            t1 = min(t1, r)
        if t0 > t1:
            return False
    return True


def planar_distance(fp: Footprint, a: Point2, b: Point2) -> float:
    """Exact 2-D distance from segment ab to the footprint (0 when they meet)."""
    if fp.kind == "cylinder":
        return segment_circle_distance(a, b, (fp.cx, fp.cy), fp.a)
    la, lb = _to_local(fp, *a), _to_local(fp, *b)
    if _segment_hits_rect(la, lb, fp.a, fp.b):
        return 0.0
    best = min(_point_rect_distance(*la, fp.a, fp.b), _point_rect_distance(*lb, fp.a, fp.b))
    for cx in (-fp.a, fp.a):
        for cy in (-fp.b, fp.b):
            best = min(best, point_segment_distance((cx, cy), la, lb))
    return best


def segment_distance_3d(fp: Footprint, a: Point2, b: Point2, altitude_m: float) -> float:
    """Exact 3-D distance from the horizontal segment ab at altitude_m to the standing solid."""
    d2 = planar_distance(fp, a, b)
    above = max(0.0, altitude_m - fp.top_m) + max(0.0, -altitude_m)
    return math.hypot(d2, above)


def point_distance_3d(fp: Footprint, p: Point2, altitude_m: float) -> float:
    """Exact 3-D distance from the point p at altitude_m to the standing solid."""
    return segment_distance_3d(fp, p, p, altitude_m)
