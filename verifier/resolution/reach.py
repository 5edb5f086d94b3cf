"""What a scene and a UAV can hold: values beyond which no flight can ever be planned.

A point far outside the operating area, an orbit wider than the scene, more laps or scan lanes
than the UAV's endurance can fly at its top speed: each is reported at resolution as CRF-E103
(a value outside what the scene or the fleet can hold), so the lowering never starts work it
could not finish. Every bound is a sound lower bound on what the plan would need: a value under
it resolves as before and its plan is checked as usual (E203, E307, ...)."""

from __future__ import annotations

import math

from knowledge_base.geometry import Circle, Polygon, QuarterDisc


def area_span_m(scene) -> float:
    """The operating area's larger side: how far outside it a point may be and still be a
    plausible (if invalid, E307) target."""
    (x0, y0), (x1, y1) = scene.area.min, scene.area.max
    return max(x1 - x0, y1 - y0)


def outside_area_m(scene, p: tuple[float, float]) -> float:
    """How far the point lies outside the operating area's rectangle (0 inside)."""
    (x0, y0), (x1, y1) = scene.area.min, scene.area.max
    dx = max(x0 - p[0], 0.0, p[0] - x1)
    dy = max(y0 - p[1], 0.0, p[1] - y1)
    return math.hypot(dx, dy)


def max_distance_m(endurance_s: float, max_speed_mps: float) -> float:
    """The farthest a UAV can fly on one charge."""
    return endurance_s * max_speed_mps


def region_area_m2(region) -> float | None:
    """The region's area, where its kind has a closed form; None otherwise."""
    if isinstance(region, Circle):
        return math.pi * region.radius**2
    if isinstance(region, QuarterDisc):
        return math.pi * region.radius**2 / 4.0
    if isinstance(region, Polygon):
        return region.area()
    return None


def min_sweep_length_m(region, footprint_radius_m: float) -> float | None:
    """A lower bound on the path a sensor must fly to cover the region: each metre flown covers
    at most a band as wide as its footprint's diameter."""
    area = region_area_m2(region)
    if area is None or footprint_radius_m <= 0:
        return None
    return area / (2.0 * footprint_radius_m)
