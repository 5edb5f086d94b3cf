"""Scan geometry: lawnmower, spiral and perimeter paths over a region, orbits, and lane overlap.

Coverage rule (lawnmower): in a frame turned so that lanes run along x, the region's y-extent H
gets n = ceil(H / spacing) lanes, centred, `spacing` apart, so the outer lanes lie at most half
a spacing inside the extremes. Lane i owns the band |y - y_i| <= spacing / 2; its ends are
placed so that the footprint disc (radius r) reaches every boundary point of the band:
x_end = max over the band's boundary points p of (p.x - sqrt(r^2 - (p.y - y_i)^2)) (mirrored at
the other end). That makes the whole band covered whenever spacing < 2r, so the region is
covered up to its boundary; lanes reach past the boundary where the band is wider than the
region at the lane. Lanes stop at their coverage ends (not equalised); consecutive lanes are
joined by the fastest tangent arc-line-arc turn that stays inside the geofence
(`verifier.lowering.scan_turns`), else a straight connector. Lane ends are clipped to the geofence.
Detours around keep-outs get their corners filleted where a fillet stays clear of them.

Spiral and perimeter work on convex regions (verifier.lowering.rings): rings are inward
offsets of the boundary. The first ring (and the perimeter loop) is inset by
min(spacing / 2, r * sin(phi / 2)), phi the sharpest corner, so the corners are covered too;
the spiral's default spacing is reduced to r * (1 + sin(phi / 2)) where corners need it.

Candidate order (fixed): lawnmower lane directions 0, 90, 45, 135 degrees (from the x axis);
for each, the four start corners sorted by distance from `start_xy` (ties: first lane at low y,
heading +x first). Spiral and perimeter: counter-clockwise then clockwise, starting at the ring
point nearest `start_xy`. Each candidate exposes its end point and length so the caller can
prefer one that ends near the base.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np

from verifier.geometry.convex import FastFence
from verifier.lowering import scan_turns
from verifier.lowering.cells import cell_lawnmower
from verifier.lowering.rings import convex_ccw, min_corner_angle, ring_candidates
from verifier.lowering.scan_candidate import (
    Connector,
    PatternError,
    Point,
    ScanCandidate,
    pt_tuple,
    region_boundary,
)

log = logging.getLogger(__name__)

PATTERNS = ("lawnmower", "spiral", "perimeter")
DEFAULT_DIRECTIONS_DEG = (0.0, 90.0, 45.0, 135.0)
DEFAULT_OVERLAP = 0.10
_SAMPLE_STEP_M = 1.0


# --- small geometry helpers ----------------------------------------------------------------


def _rot(points: np.ndarray, angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return points @ np.array([[c, s], [-s, c]])


def default_spacing_m(footprint_radius_m: float, overlap: float = DEFAULT_OVERLAP) -> float:
    """Footprint width less the overlap: 2 r (1 - overlap), 1.8 x altitude for the KB's cameras."""
    return 2.0 * footprint_radius_m * (1.0 - overlap)


def lane_overlap(spacing_m: float, footprint_radius_m: float) -> float:
    """Overlap of neighbouring lanes as a fraction of the footprint width (0 if they do not
    overlap). CRF-W604 applies when it exceeds 0.5 (more than half the footprint)."""
    width = 2.0 * footprint_radius_m
    return max(0.0, (width - spacing_m) / width)


def overlap_exceeds_half(spacing_m: float, footprint_radius_m: float) -> bool:
    """True when lanes overlap by more than half the footprint (CRF-W604)."""
    return lane_overlap(spacing_m, footprint_radius_m) > 0.5


# --- lawnmower -----------------------------------------------------------------------------


def _band_ends(bnd: np.ndarray, y: float, half: float, r: float) -> tuple[float, float] | None:
    """Lane ends [x_lo, x_hi] at height y covering the band |y' - y| <= half (rotated frame)."""
    a, b = bnd[:-1], bnd[1:]
    d = b - a
    lo_y, hi_y = y - half, y + half
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = np.where(np.abs(d[:, 1]) > 1e-12, (lo_y - a[:, 1]) / d[:, 1], -np.inf)
        t_hi = np.where(np.abs(d[:, 1]) > 1e-12, (hi_y - a[:, 1]) / d[:, 1], np.inf)
    t0 = np.clip(np.minimum(t_lo, t_hi), 0.0, 1.0)
    t1 = np.clip(np.maximum(t_lo, t_hi), 0.0, 1.0)
    flat_in = (np.abs(d[:, 1]) <= 1e-12) & (a[:, 1] >= lo_y) & (a[:, 1] <= hi_y)
    t0 = np.where(flat_in, 0.0, t0)
    t1 = np.where(flat_in, 1.0, t1)
    ok = t1 >= t0
    if not ok.any():
        return None
    pts = np.vstack([a[ok] + t0[ok, None] * d[ok], a[ok] + t1[ok, None] * d[ok]])
    inside = (pts[:, 1] >= lo_y - 1e-9) & (pts[:, 1] <= hi_y + 1e-9)
    pts = pts[inside]
    if len(pts) == 0:
        return None
    reach = np.sqrt(np.maximum(r * r - (pts[:, 1] - y) ** 2, 0.0))
    x_hi = float(np.max(pts[:, 0] - reach))
    x_lo = float(np.min(pts[:, 0] + reach))
    if x_lo > x_hi:  # a narrow tip: any x in [x_hi, x_lo] covers the band
        x_lo = x_hi = (x_lo + x_hi) / 2
    return x_lo, x_hi


def _lanes(bnd_rot: np.ndarray, spacing: float, r: float) -> list[tuple[float, float, float]]:
    """(y, x_lo, x_hi) of every lane, low y first, in the rotated frame."""
    ymin, ymax = float(bnd_rot[:, 1].min()), float(bnd_rot[:, 1].max())
    height = ymax - ymin
    n = max(1, math.ceil(height / spacing - 1e-9))
    y0 = ymin + (height - (n - 1) * spacing) / 2
    lanes = []
    for i in range(n):
        y = y0 + i * spacing
        ends = _band_ends(bnd_rot, y, spacing / 2, r)
        if ends is not None:
            lanes.append((y, ends[0], ends[1]))
    return lanes


def _clip_to_geofence(geofence, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Move b towards a until it is inside the geofence (bisection, 1 cm)."""
    if geofence is None or geofence.contains(float(b[0]), float(b[1])):
        return b
    if not geofence.contains(float(a[0]), float(a[1])):
        return b
    lo, hi = 0.0, 1.0  # fraction from a: lo inside, hi outside
    while (hi - lo) * np.linalg.norm(b - a) > 0.01:
        mid = (lo + hi) / 2
        p = a + mid * (b - a)
        if geofence.contains(float(p[0]), float(p[1])):
            lo = mid
        else:
            hi = mid
    return a + lo * (b - a)


def _variant_ends(lanes, angle, geofence, reverse_order, first_dir):
    """Rotated-frame (start, end, direction) of every lane for one start corner: lanes to their
    coverage ends, clipped to the geofence."""
    order = list(reversed(lanes)) if reverse_order else list(lanes)
    rot_ends: list[tuple[np.ndarray, np.ndarray, float]] = []
    for i, (y, x_lo, x_hi) in enumerate(order):
        direction = first_dir if i % 2 == 0 else -first_dir
        start, end = (x_lo, x_hi) if direction > 0 else (x_hi, x_lo)
        mid = _from_rot(((start + end) / 2, y), angle)
        a = _clip_to_geofence(geofence, mid, _from_rot((start, y), angle))
        b = _clip_to_geofence(geofence, mid, _from_rot((end, y), angle))
        rot_ends.append((_rot(a[None, :], angle)[0], _rot(b[None, :], angle)[0], direction))
    return rot_ends


def _turn_requests(rot_ends) -> list[tuple[Point, Point, float]]:
    """(end of lane i, start of lane i + 1, direction of lane i) of every turn."""
    return [
        (tuple(rot_ends[i - 1][1]), tuple(rot_ends[i][0]), rot_ends[i - 1][2])
        for i in range(1, len(rot_ends))
    ]


def _variant_path(rot_ends, turns, angle):
    """Polyline (world frame) and segment kinds of one start corner: its lanes joined by its
    turns (scan_turns.smooth_turns, one list of points per turn)."""
    pts: list[Point] = []
    kinds: list[str] = []
    for i, (a, b, _direction) in enumerate(rot_ends):
        if i == 0:
            pts.append(tuple(a))
        else:
            for p in turns[i - 1]:
                pts.append(p)
                kinds.append("turn")
        if np.linalg.norm(b - a) > 1e-9:
            pts.append(tuple(b))
            kinds.append("lane")
    world = _rot(np.asarray(pts, dtype=float), -angle)
    return [tuple(p) for p in world], kinds


def _fence_test(fast, angle):
    """Which rotated-frame points (N, 2) the fence holds (all of them without a fence)."""

    def inside(pts_rot: np.ndarray) -> np.ndarray:
        if fast is None:
            return np.ones(len(pts_rot), dtype=bool)
        world = _rot(pts_rot, -angle)
        return np.asarray(fast.contains_array(world[:, 0], world[:, 1]), dtype=bool)

    return inside


def _from_rot(p: Point, angle: float) -> np.ndarray:
    return _rot(np.asarray([p], dtype=float), -angle)[0]


def _lawnmower(region, spacing, r, start_xy, geofence, directions) -> list[ScanCandidate]:
    bnd = region_boundary(region)
    fast = FastFence(geofence) if geofence is not None else None
    out: list[ScanCandidate] = []
    for deg in directions:
        angle = math.radians(deg)
        lanes = _lanes(_rot(bnd, angle), spacing, r)
        ends = [
            _variant_ends(lanes, angle, geofence, rev, first_dir)
            for rev, first_dir in ((False, 1.0), (False, -1.0), (True, 1.0), (True, -1.0))
        ]
        # The turns of the four start corners share one fence: laid out together.
        requests = [_turn_requests(e) for e in ends]
        flat = scan_turns.smooth_turns([q for r in requests for q in r], _fence_test(fast, angle))
        variants = []
        for idx, e in enumerate(ends):
            turns, flat = flat[: len(requests[idx])], flat[len(requests[idx]) :]
            pts, kinds = _variant_path(e, turns, angle)
            dist = math.hypot(pts[0][0] - start_xy[0], pts[0][1] - start_xy[1])
            variants.append((dist, idx, pts, kinds))
        variants.sort(key=lambda v: (round(v[0], 6), v[1]))
        for rank, (_, idx, pts, kinds) in enumerate(variants):
            label = f"lawnmower {deg:g} deg, start corner {idx + 1} (rank {rank + 1} of 4)"
            out.append(ScanCandidate("lawnmower", label, pt_tuple(pts), tuple(kinds), spacing))
    return out


# --- keep-outs -----------------------------------------------------------------------------


def in_keepout(keepouts, xs, ys) -> np.ndarray:
    """Which points (xs, ys) lie in some keep-out."""
    hit = np.zeros(len(xs), dtype=bool)
    for k in keepouts:
        # Test only the points inside the keep-out's bounding box: most are far away.
        x0, y0, x1, y1 = k.bounds()
        near = (xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1)
        if near.any():
            hit[near] |= k.contains_array(xs[near], ys[near])
    return hit


def boundary(keepouts, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point between a (outside) and b (inside) where the path enters a keep-out (1 cm),
    on a's side."""
    lo, hi = 0.0, 1.0
    while (hi - lo) * np.linalg.norm(b - a) > 0.01:
        mid = (lo + hi) / 2
        p = a + mid * (b - a)
        if in_keepout(keepouts, np.array([p[0]]), np.array([p[1]]))[0]:
            hi = mid
        else:
            lo = mid
    return a + lo * (b - a)


def _sampled_hits(pts: np.ndarray, keepouts):
    """Per segment of the polyline: its samples (xs, ys), _SAMPLE_STEP_M apart, and which lie in
    a keep-out (one in_keepout call for all; its answer for a point does not depend on the
    others)."""
    xs_all, ys_all = [], []
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(2, math.ceil(np.linalg.norm(b - a) / _SAMPLE_STEP_M) + 1)
        ts = np.linspace(0.0, 1.0, n)
        xs_all.append(a[0] + ts * (b[0] - a[0]))
        ys_all.append(a[1] + ts * (b[1] - a[1]))
    if not xs_all:
        return []
    hits = in_keepout(keepouts, np.concatenate(xs_all), np.concatenate(ys_all))
    cuts = np.cumsum([len(x) for x in xs_all])[:-1]
    return zip(xs_all, ys_all, np.split(hits, cuts), strict=True)


def avoid_keepouts(cand: ScanCandidate, keepouts, connector, fillet: bool = True
                   ) -> ScanCandidate | None:  # fmt: skip
    """Split the path where it crosses keep-outs and join the pieces with the connector (its
    corners filleted unless `fillet` is False: the caller rounds them its own way)."""
    pts = np.asarray(cand.points, dtype=float)
    new_pts: list[Point] = [tuple(pts[0])]
    new_kinds: list[str] = []
    if in_keepout(keepouts, pts[:1, 0], pts[:1, 1])[0]:
        raise PatternError(f"{cand.label}: the scan starts inside a keep-out region")
    exit_pt = None  # where the path entered a keep-out (waiting for it to come out)
    for k, (xs, ys, hit) in enumerate(_sampled_hits(pts, keepouts)):
        b = pts[k + 1]
        for j in (np.flatnonzero(hit[1:] != hit[:-1]) + 1).tolist():  # only where hit changes
            p_prev, p_cur = np.array([xs[j - 1], ys[j - 1]]), np.array([xs[j], ys[j]])
            if exit_pt is None and hit[j] and not hit[j - 1]:
                exit_pt = boundary(keepouts, p_prev, p_cur)
                new_pts.append(tuple(exit_pt))
                new_kinds.append(cand.kinds[k])
            elif exit_pt is not None and not hit[j] and hit[j - 1]:
                back = boundary(keepouts, p_cur, p_prev)
                if connector is None:
                    raise PatternError(
                        f"{cand.label}: crosses a keep-out region and no connector was given"
                    )
                route = connector(tuple(exit_pt), tuple(back))
                if route is None:
                    return None
                for q in list(route)[1:]:
                    new_pts.append((float(q[0]), float(q[1])))
                    new_kinds.append("connector")
                new_pts[-1] = tuple(back)
                exit_pt = None
        if exit_pt is None and (new_pts[-1] != tuple(b)):
            new_pts.append(tuple(b))
            new_kinds.append(cand.kinds[k])
    if exit_pt is not None:
        raise PatternError(f"{cand.label}: the scan ends inside a keep-out region")
    if fillet and "connector" in new_kinds:

        def blocked(xs, ys):
            return in_keepout(keepouts, np.asarray(xs), np.asarray(ys))

        new_pts, new_kinds = scan_turns.fillet_detours(new_pts, new_kinds, blocked)
    return ScanCandidate(
        cand.pattern, cand.label, pt_tuple(new_pts), tuple(new_kinds), cand.spacing_m
    )


# --- entry points --------------------------------------------------------------------------


def _check_params(pattern, altitude_m, spacing_m, footprint_radius_m) -> tuple[float, float]:
    if pattern not in PATTERNS:
        raise PatternError(f"pattern: expected one of {', '.join(PATTERNS)}, got {pattern!r}")
    if not (isinstance(altitude_m, int | float) and altitude_m > 0):
        raise PatternError(f"altitude_m: expected a positive altitude, got {altitude_m!r}")
    r = float(altitude_m if footprint_radius_m is None else footprint_radius_m)
    if not r > 0:
        raise PatternError(f"footprint_radius_m: expected > 0, got {footprint_radius_m!r}")
    s = default_spacing_m(r) if spacing_m is None else float(spacing_m)
    if not s > 0:
        raise PatternError(f"spacing_m: expected > 0, got {spacing_m!r}")
    return r, s


def scan_paths(
    region,
    pattern: str,
    altitude_m: float,
    spacing_m: float | None = None,
    footprint_radius_m: float | None = None,
    start_xy: Point = (0.0, 0.0),
    geofence=None,
    keepouts: Sequence = (),
    connector: Connector | None = None,
    directions_deg: Sequence[float] = DEFAULT_DIRECTIONS_DEG,
    holes: Sequence = (),
    core=None,
) -> list[ScanCandidate]:
    """Every candidate path for a scan, in the fixed order the caller should try them.

    `region`: a knowledge_base.geometry Region. The footprint radius defaults to the altitude
    (the KB's 90-degree cameras), the spacing to 2 r (1 - overlap). `keepouts`: 2-D regions
    (already inflated) the path must not enter: the path is split where it would, and the
    pieces are joined by `connector(a, b) -> [a, ..., b] | None` (None: no route, the candidate
    is dropped). Spiral with no explicit spacing uses the corner-safe spacing (module doc).
    `holes`: 2-D regions (grown) taken out of the region: a lawnmower is then laid out in
    boustrophedon cells of what is left (verifier.lowering.cells); `core`: the region before
    a mapping margin grew it (cells of margin alone are not scanned)."""
    r, s = _check_params(pattern, altitude_m, spacing_m, footprint_radius_m)
    if pattern == "lawnmower" and holes:
        cands = cell_lawnmower(region, core or region, holes, s, r, start_xy, geofence,
                               directions_deg, _lanes, _rot, _clip_to_geofence)  # fmt: skip
    elif pattern == "lawnmower":
        cands = _lawnmower(region, s, r, start_xy, geofence, directions_deg)
    else:
        if pattern == "spiral" and spacing_m is None:
            phi = min_corner_angle(convex_ccw(region_boundary(region)))
            s = min(s, r * (1 + math.sin(phi / 2)) * 0.99)
        cands = ring_candidates(region, s, r, start_xy, pattern)
    if keepouts:
        kept = []
        for c in cands:
            routed = avoid_keepouts(c, keepouts, connector)
            if routed is None:
                log.info("scan candidate %s dropped: no connector route", c.label)
            else:
                kept.append(routed)
        cands = kept
    return cands


def orbit_path(
    center: Point,
    radius_m: float,
    laps: int = 1,
    entry_from_xy: Point = (0.0, 0.0),
    step_rad: float = math.radians(5.0),
    ccw: bool = True,
) -> list[Point]:
    """Closed circle(s) around `center`, entered at the circle point nearest `entry_from_xy`
    and ending there after `laps` laps (chords of `step_rad`)."""
    if not (isinstance(radius_m, int | float) and radius_m > 0):
        raise PatternError(f"orbit radius_m: expected > 0, got {radius_m!r}")
    if not (isinstance(laps, int) and laps >= 1):
        raise PatternError(f"orbit laps: expected an integer >= 1, got {laps!r}")
    dx, dy = entry_from_xy[0] - center[0], entry_from_xy[1] - center[1]
    theta0 = math.atan2(dy, dx) if math.hypot(dx, dy) > 1e-9 else 0.0
    n = max(8, math.ceil(2 * math.pi / step_rad))
    sign = 1.0 if ccw else -1.0
    pts = [
        (
            center[0] + radius_m * math.cos(theta0 + sign * 2 * math.pi * k / n),
            center[1] + radius_m * math.sin(theta0 + sign * 2 * math.pi * k / n),
        )
        for k in range(n * laps + 1)
    ]
    pts[-1] = pts[0]
    return pts


def coverage_fraction(
    region,
    path_xy: Sequence[Point],
    footprint_radius_m: float,
    cell_m: float = 2.0,
    keepouts: Sequence = (),
) -> float:
    """Fraction of the region's raster cell centres (minus keep-outs) within the footprint of
    the path (a reference measure for tests and diagnostics, not the verifier's rule check)."""
    xmin, ymin, xmax, ymax = region.bounds()
    xs = np.arange(xmin + cell_m / 2, xmax, cell_m)
    ys = np.arange(ymin + cell_m / 2, ymax, cell_m)
    gx, gy = np.meshgrid(xs, ys)
    gx, gy = gx.ravel(), gy.ravel()
    mask = region.contains_array(gx, gy) & ~in_keepout(keepouts, gx, gy)
    gx, gy = gx[mask], gy[mask]
    if len(gx) == 0:
        return 1.0
    best = np.full(len(gx), np.inf)
    pts = np.asarray(path_xy, dtype=float)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        d = b - a
        l2 = float(d @ d)
        if l2 == 0:
            dist = np.hypot(gx - a[0], gy - a[1])
        else:
            t = np.clip(((gx - a[0]) * d[0] + (gy - a[1]) * d[1]) / l2, 0.0, 1.0)
            dist = np.hypot(gx - a[0] - t * d[0], gy - a[1] - t * d[1])
        np.minimum(best, dist, out=best)
    return float(np.mean(best <= footprint_radius_m))
