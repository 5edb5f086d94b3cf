"""Geofences for an autopilot mission: the operating area as the inclusion polygon, and what is
known before flight (obstacles, wind zones) as exclusion polygons and circles.

A QGC fence holds at every altitude and at every time, while the verified plan may fly over a
low obstacle or through a wind zone's ground track before it is active. A hazard whose fence
the UAV's own track would cross is therefore left out (and listed in WARNINGS.txt): a fence
that the verified plan breaches would stop the mission."""

from __future__ import annotations

import math
from dataclasses import dataclass

from verifier.plan import UavTrack

FENCE_VERSION = 1


@dataclass(frozen=True, slots=True)
class Hazard:
    """A known hazard's 2-D footprint: a polygon (corners, east/north m) or a circle."""

    hazard_id: str
    corners: tuple[tuple[float, float], ...] = ()
    center: tuple[float, float] = (0.0, 0.0)
    radius_m: float = 0.0

    def hit_by(self, a, b) -> bool:
        """Does the 2-D segment a-b touch the footprint?"""
        if self.corners:
            return _segment_hits_polygon(a, b, self.corners)
        return _point_segment_m(self.center, a, b) <= self.radius_m


def known_hazards(view, airframe_radius_m: float) -> tuple[list[Hazard], list[str]]:
    """The footprints known before flight (grown by the airframe's radius), and a note per
    hazard that is not known then (so not fenced)."""
    out, notes = [], []
    for s in view.solids:
        if not s.known:
            continue  # learned by mapping: not the planner's, nor the fence's, to know
        if s.kind == "cylinder":
            out.append(Hazard(s.obstacle_id, center=s.center[:2], radius_m=s.half_extents[0] + airframe_radius_m))  # fmt: skip
            continue
        c, sn = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
        hx, hy = s.half_extents[0] + airframe_radius_m, s.half_extents[1] + airframe_radius_m
        corners = tuple(
            (s.center[0] + c * x - sn * y, s.center[1] + sn * x + c * y)
            for x, y in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
        )
        out.append(Hazard(s.obstacle_id, corners=corners))
    for w in view.wind_zones:
        if w.known_at_start:
            out.append(Hazard(w.zone_id, center=w.center[:2], radius_m=w.radius_m))
        else:
            notes.append(
                f"wind zone {w.zone_id} is announced in flight (at {w.alert_s:.0f} s): it is not "
                "in the fences; upload a new fence when the alert comes"
            )
    return out, notes


def split_hazards(view, track: UavTrack, airframe_radius_m: float) -> tuple[list[Hazard], list[Hazard]]:  # fmt: skip
    """(fenced, crossed): the known hazards this UAV's track stays clear of in 2-D, and those
    whose footprint it passes over or through (at a safe height or time, as verified)."""
    hazards, _ = known_hazards(view, airframe_radius_m)
    pts = [w.p for w in track.waypoints if w.p[2] > 0.0] or [track.waypoints[0].p]
    fenced, crossed = [], []
    for hz in hazards:
        hit = any(hz.hit_by(a, b) for a, b in zip(pts, pts[1:], strict=False)) or hz.hit_by(
            pts[0], pts[0]
        )
        (crossed if hit else fenced).append(hz)
    return fenced, crossed


def fences(view, tracks: list[UavTrack], origin, airframe_radius_m: float) -> tuple[list, list]:
    """QGC geoFence polygons (inclusion: the area; exclusions) and circles for these tracks."""
    from runtime.qgc import enu_to_geodetic

    def geo(x, y):
        la, lo = enu_to_geodetic(x, y, origin)
        return [round(la, 8), round(lo, 8)]

    lo, hi = view.area_min, view.area_max
    area = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    polygons = [{"inclusion": True, "polygon": [geo(*p) for p in area], "version": FENCE_VERSION}]
    circles = []
    fenced = {h.hazard_id: h for t in tracks for h in split_hazards(view, t, airframe_radius_m)[0]}
    for hz in fenced.values():
        if hz.corners:
            poly = [geo(*p) for p in hz.corners]
            polygons.append({"inclusion": False, "polygon": poly, "version": FENCE_VERSION})
        else:
            circle = {"center": geo(*hz.center), "radius": round(hz.radius_m, 3)}
            circles.append({"circle": circle, "inclusion": False, "version": FENCE_VERSION})
    return polygons, circles


def _point_segment_m(p, a, b) -> float:
    ax, ay, bx, by = a[0], a[1], b[0], b[1]
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    s = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / L2))
    return math.hypot(ax + s * dx - p[0], ay + s * dy - p[1])


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _inside(p, poly) -> bool:
    """Point in a convex polygon (either winding), boundary included."""
    signs = [_cross(poly[i], poly[(i + 1) % len(poly)], p) for i in range(len(poly))]
    return all(s >= 0 for s in signs) or all(s <= 0 for s in signs)


def _segments_cross(a, b, c, d) -> bool:
    d1, d2 = _cross(c, d, a), _cross(c, d, b)
    d3, d4 = _cross(a, b, c), _cross(a, b, d)
    return d1 * d2 <= 0 and d3 * d4 <= 0 and (d1, d2, d3, d4) != (0, 0, 0, 0)


def _segment_hits_polygon(a, b, poly) -> bool:
    if _inside(a, poly) or _inside(b, poly):
        return True
    n = len(poly)
    return any(_segments_cross(a, b, poly[i], poly[(i + 1) % n]) for i in range(n))
