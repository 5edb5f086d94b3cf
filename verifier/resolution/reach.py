"""What a scene and a UAV can hold: values beyond which no flight can ever be planned, and lanes
that overlap so much that flight time is wasted (CRF-W604).

A point far outside the operating area, an orbit wider than the scene, more laps or scan lanes
than the UAV's endurance can fly at its top speed: each is reported at resolution as CRF-E103
(a value outside what the scene or the fleet can hold), so the lowering never starts work it
could not finish. Every bound is a sound lower bound on what the plan would need: a value under
it resolves as before and its plan is checked as usual (E203, E307, ...)."""

from __future__ import annotations

import math

from dsl import ast as A
from dsl.diagnostics import Diagnostic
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


def orbit_problems(a: A.Orbit, spec, radius_m: float | None, laps: int, scene, kb) -> list:
    """CRF-E103: an orbit wider than the scene, or more laps than one charge can fly."""
    if radius_m is None:
        return []
    if scene is not None and radius_m > area_span_m(scene):
        return [
            Diagnostic(
                "CRF-E103",
                f"an orbit radius of {radius_m:g} m is wider than the "
                f"operating area ({area_span_m(scene):g} m across)",
                a.radius.span,
            )
        ]
    far = max_distance_m(kb.limits.endurance_s, spec.max_speed_mps)
    flown = laps * 2 * math.pi * radius_m
    if flown <= far:
        return []
    return [
        Diagnostic(
            "CRF-E103",
            f"{laps} laps of {radius_m:g} m are {flown / 1000:.3g} km of "
            f"flight; {spec.id} flies at most {far / 1000:.3g} km on one charge",
            a.span,
            hint="fewer laps",
        )
    ]


def scan_problems(
    sensor: str, span, spec, region, altitude_m: float | None, kb, spacing_m: float | None = None
) -> list:
    """CRF-E103: a scan whose lanes alone are longer than one charge can fly. The lanes are at
    least area / (2 x spacing) long (half the area / spacing their chords sum to, for slack at
    the region's edges), with the stated spacing or the KB's default one (its lane overlap)."""
    lim = kb.limits
    if region is None or altitude_m is None or sensor not in lim.sensors:
        return []
    need = min_sweep_length_m(region, lim.footprint_radius_m(sensor, altitude_m))
    area = region_area_m2(region)
    if spacing_m is None:
        spacing_m = lim.lane_spacing_m(sensor, altitude_m)
    if spacing_m > 0 and area is not None:
        need = max(need or 0.0, area / (2.0 * spacing_m))
    far = max_distance_m(lim.endurance_s, spec.max_speed_mps)
    if need is None or need <= far:
        return []
    return [
        Diagnostic(
            "CRF-E103",
            f"scanning this region at {altitude_m:g} m needs at least "
            f"{need / 1000:.3g} km of lanes; {spec.id} flies at most {far / 1000:.3g} "
            "km on one charge",
            span,
            hint="scan higher (a wider footprint) or a smaller region",
        )
    ]


def lane_overlap(a: A.Scan, spacing_m: float | None, lim) -> list:
    """CRF-W604: lanes closer than half the footprint width waste flight time."""
    if spacing_m is None or a.pattern != "lawnmower" or a.altitude.kind != "length":
        return []
    if a.sensor not in lim.sensors:
        return []
    footprint = lim.footprint_radius_m(a.sensor, a.altitude.si)
    if footprint <= 0:  # a scan on the ground: its altitude is reported on its own
        return []
    overlap = 1.0 - spacing_m / (2.0 * footprint)
    if overlap <= 0.5:
        return []
    return [
        Diagnostic(
            "CRF-W604",
            f"lanes {spacing_m:g} m apart overlap by {100 * overlap:.0f} % of the "
            f"{2 * footprint:g} m footprint: flight time is wasted",
            a.span,
            hint=f"leave out `spacing` (default {lim.lane_spacing_m(a.sensor, a.altitude.si):g} m)",
        )
    ]


def altitude_problems(action, scene) -> list:
    """CRF-E103: an altitude higher than the operating area is wide. Far above the ceiling it is
    invalid anyway (E303 on the plan); this bound keeps the footprints of such a plan (a disc as
    wide as the altitude) from sizing the check's rasters."""
    if scene is None:
        return []
    top = area_span_m(scene)
    heights = [h for h in (action.altitude_m, action.point_z) if h is not None]
    if not any(h > top for h in heights):
        return []
    h = max(heights)
    return [
        Diagnostic(
            "CRF-E103",
            f"an altitude of {h:g} m is higher than the operating area is "
            f"wide ({top:g} m); the ceiling is {scene.area.ceiling_m:g} m",
            action.span,
        )
    ]
