"""Coverage of a region by a sensor's nominal footprints (disc of radius = altitude), on a raster
(2 m cells, counted by their centres), over the flyable part of the region."""

from __future__ import annotations

import math

import numpy as np

from knowledge_base.distance import point_segment_distance_array
from verifier.report import CoverageResult

CELL_M = 2.0


def within_array(region, xs: np.ndarray, ys: np.ndarray, margin_m: float) -> np.ndarray:
    """Points inside `region` grown by margin_m (exact for discs; for other regions the
    distance to the region's boundary polyline)."""
    if hasattr(region, "radius") and hasattr(region, "center") and not hasattr(region, "quadrant"):
        return np.hypot(xs - region.center[0], ys - region.center[1]) <= region.radius + margin_m
    inside = inside_array(region, xs, ys)
    if margin_m <= 0:
        return inside
    ring = np.asarray([tuple(v[:2]) for v in region.boundary()], dtype=float)
    near = np.zeros_like(inside)
    for (ax, ay), (bx, by) in zip(ring[:-1], ring[1:], strict=True):
        near |= point_segment_distance_array(xs, ys, (ax, ay), (bx, by)) <= margin_m
    return inside | near


def inside_array(region, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Vectorised `contains`: half-plane tests for convex polygons, else the region's own."""
    verts = getattr(region, "vertices", None)
    if verts is not None and hasattr(region, "edges") and _convex_ccw(verts):
        inside = np.ones(xs.shape, dtype=bool)
        for (ax, ay), (bx, by) in region.edges():
            inside &= (bx - ax) * (ys - ay) - (by - ay) * (xs - ax) >= -1e-9
        return inside
    return np.asarray(region.contains_array(xs, ys), dtype=bool)


def _convex_ccw(verts) -> bool:
    n = len(verts)
    return all(
        (verts[(i + 1) % n][0] - verts[i][0]) * (verts[(i + 2) % n][1] - verts[(i + 1) % n][1])
        - (verts[(i + 1) % n][1] - verts[i][1]) * (verts[(i + 2) % n][0] - verts[(i + 1) % n][0])
        >= -1e-9
        for i in range(n)
    )


def sensor_segments(plan, sensor: str) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """(p0, p1, action) of every airborne segment with `sensor` on, in UAV then time order."""
    out = []
    for uav in sorted(plan.uavs):
        wps = plan.uavs[uav].waypoints
        for k in range(len(wps) - 1):
            if wps[k].sensor == sensor:
                out.append(
                    (
                        np.asarray(wps[k].p, float),
                        np.asarray(wps[k + 1].p, float),
                        wps[k].action or "",
                    )
                )
    return out


def scan_altitudes(segments) -> list[float]:
    """The distinct level altitudes (1 m) the sensor works at (for wind exclusions)."""
    alts = {
        round(float(p0[2])) for p0, p1, _ in segments if abs(p0[2] - p1[2]) < 1e-6 and p0[2] > 0
    }
    return sorted(alts)


def wind_excluded(xs, ys, zones, altitudes, margin_m: float) -> np.ndarray:
    """Ground over which a UAV at one of the altitudes would be inside a zone grown by margin_m."""
    mask = np.zeros(xs.shape, dtype=bool)
    for zone in zones:
        reach = zone.radius_m + margin_m
        # discs around one centre: their union is the widest of them
        widths = [reach * reach - (h - zone.center[2]) ** 2 for h in altitudes]
        widest = max((w for w in widths if w > 0), default=0.0)
        if widest > 0:
            mask |= np.hypot(xs - zone.center[0], ys - zone.center[1]) < math.sqrt(widest)
    return mask


def _region_grid(region, avoids, cell_m: float):
    """Cell centres of the region's bounds, the region mask, and the avoided-region masks."""
    xmin, ymin, xmax, ymax = region.bounds()
    xs = np.arange(math.floor(xmin / cell_m) * cell_m, xmax, cell_m) + cell_m / 2
    ys = np.arange(math.floor(ymin / cell_m) * cell_m, ymax, cell_m) + cell_m / 2
    gx, gy = np.meshgrid(xs, ys)
    in_region = inside_array(region, gx, gy)
    masks = [(av.label, within_array(av.region, gx, gy, av.margin_m) & in_region) for av in avoids]
    return xs, ys, gx, gy, in_region, masks


def coverage_of(
    plan,
    rule,
    avoids=(),
    wind_zones=(),
    wind_margin_m: float = 0.0,
    cell_m: float = CELL_M,
    cache: dict | None = None,
) -> tuple[CoverageResult, tuple[float, float] | None]:
    """The fraction of the flyable part of rule.region covered by rule.sensor's footprints, and
    one uncovered flyable point (None if all is covered). `cache` (a dict) shares the region's
    raster between objectives on the same region."""
    key = (id(rule.region), cell_m)
    if cache is not None and key in cache:
        xs, ys, gx, gy, in_region, masks = cache[key]
    else:
        xs, ys, gx, gy, in_region, masks = _region_grid(rule.region, avoids, cell_m)
        if cache is not None:
            cache[key] = (xs, ys, gx, gy, in_region, masks)
    cell_area = cell_m * cell_m
    excluded: dict[str, float] = {}
    flyable = in_region.copy()
    for label, m in masks:
        excluded[f"avoid {label}"] = float(m.sum()) * cell_area
        flyable &= ~m
    segs = sensor_segments(plan, rule.sensor)
    if wind_zones:
        m = wind_excluded(gx, gy, wind_zones, scan_altitudes(segs), wind_margin_m) & in_region
        excluded["wind zones"] = float(m.sum()) * cell_area
        flyable &= ~m
    covered = _paint(gx, gy, xs, ys, cell_m, segs)
    n_fly = int(flyable.sum())
    got = int((covered & flyable).sum())
    achieved = got / n_fly if n_fly else 0.0
    miss = flyable & ~covered
    example = None
    if miss.any():
        j = np.unravel_index(int(np.argmax(miss)), miss.shape)
        example = (float(gx[j]), float(gy[j]))
    n_region = int(in_region.sum())
    result = CoverageResult(
        label=rule.label,
        sensor=rule.sensor,
        required=float(rule.fraction),
        achieved=achieved,
        region_area_m2=n_region * cell_area,
        flyable_area_m2=n_fly * cell_area,
        excluded_area_m2=(n_region - n_fly) * cell_area,
        excluded=excluded,
        cell_m=cell_m,
    )
    return result, example


def _paint(gx, gy, xs, ys, cell_m, segs) -> np.ndarray:
    """Cells whose centre some footprint holds: the footprint of a segment is the stadium of
    radius = its lower end altitude around it. Convex, so each raster row meets it in one
    interval (the union of its two end discs and its rectangle); the rows' intervals of every
    segment are painted at once with a difference array."""
    ny, nx = gx.shape
    covered = np.zeros((ny, nx), dtype=bool)
    if nx == 0 or ny == 0 or not segs:
        return covered
    a = np.array([p0[:2] for p0, _, _ in segs], dtype=float)
    b = np.array([p1[:2] for _, p1, _ in segs], dtype=float)
    r = np.array([min(p0[2], p1[2]) for p0, p1, _ in segs], dtype=float)
    keep = r > 0
    a, b, r = a[keep], b[keep], r[keep]
    if len(r) == 0:
        return covered
    y0 = ys[0]
    j_lo = np.clip(np.ceil((np.minimum(a[:, 1], b[:, 1]) - r - y0) / cell_m), 0, ny).astype(int)
    j_hi = np.clip(np.floor((np.maximum(a[:, 1], b[:, 1]) + r - y0) / cell_m), -1, ny - 1)
    counts = np.maximum(j_hi.astype(int) - j_lo + 1, 0)
    seg = np.repeat(np.arange(len(r)), counts)
    if len(seg) == 0:
        return covered
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    row = j_lo[seg] + (np.arange(len(seg)) - starts)
    y = y0 + row * cell_m
    xl, xr = _row_intervals(a[seg], b[seg], r[seg], y)
    x0 = xs[0]
    i_lo = np.clip(np.ceil((xl - x0) / cell_m), 0, nx).astype(int)
    i_hi = np.clip(np.floor((xr - x0) / cell_m), -1, nx - 1).astype(int)
    ok = i_lo <= i_hi
    size = ny * (nx + 1)
    flat = row[ok] * (nx + 1)
    diff = np.bincount(flat + i_lo[ok], minlength=size) - np.bincount(
        flat + i_hi[ok] + 1, minlength=size
    )
    return np.cumsum(diff.reshape(ny, nx + 1), axis=1)[:, :nx] > 0


def _row_intervals(a, b, r, y):
    """[xl, xr] where the horizontal line at y meets the stadium (empty: xl > xr)."""
    xl = np.full(len(y), np.inf)
    xr = np.full(len(y), -np.inf)
    for c in (a, b):
        h = r * r - (y - c[:, 1]) ** 2
        w = np.sqrt(np.maximum(h, 0.0))
        xl = np.where(h >= 0, np.minimum(xl, c[:, 0] - w), xl)
        xr = np.where(h >= 0, np.maximum(xr, c[:, 0] + w), xr)
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.where(length[:, None] > 0, np.stack([-d[:, 1], d[:, 0]], 1) / length[:, None], 0.0)
    off = n * r[:, None]
    quad = [a + off, b + off, b - off, a - off]
    for k in range(4):
        p, q = quad[k], quad[(k + 1) % 4]
        lo, hi = np.minimum(p[:, 1], q[:, 1]), np.maximum(p[:, 1], q[:, 1])
        dy = q[:, 1] - p[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(dy != 0, p[:, 0] + (y - p[:, 1]) / dy * (q[:, 0] - p[:, 0]), p[:, 0])
        hit = (y >= lo) & (y <= hi) & (length > 0)
        flat = hit & (dy == 0)  # an edge lying on the row: both its ends count
        xl = np.where(hit, np.minimum(xl, np.where(flat, np.minimum(p[:, 0], q[:, 0]), x)), xl)
        xr = np.where(hit, np.maximum(xr, np.where(flat, np.maximum(p[:, 0], q[:, 0]), x)), xr)
    return xl, xr
