"""Scan patterns: footprint coverage against an independent raster oracle, order, keep-outs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from knowledge_base.geometry import Circle, Polygon, QuarterDisc
from verifier.lowering.patterns import (
    PatternError,
    lane_overlap,
    orbit_path,
    overlap_exceeds_half,
    scan_paths,
)

ALT = 30.0
REGIONS = {
    "circle": Circle((100.0, -50.0), 260.0),
    "polygon": Polygon(((0.0, 0.0), (400.0, -80.0), (470.0, 260.0), (130.0, 330.0))),
    "quarter_disc": QuarterDisc((0.0, 0.0), 300.0, "SW"),
}


def _grid(region, cell=2.0):
    xmin, ymin, xmax, ymax = region.bounds()
    gx, gy = np.meshgrid(
        np.arange(xmin + cell / 2, xmax, cell), np.arange(ymin + cell / 2, ymax, cell)
    )
    gx, gy = gx.ravel(), gy.ravel()
    inside = region.contains_array(gx, gy)
    return gx[inside], gy[inside]


def _dist_to_path(gx, gy, pts):
    best = np.full(len(gx), np.inf)
    for (ax, ay), (bx, by) in zip(pts[:-1], pts[1:], strict=True):
        dx, dy = bx - ax, by - ay
        l2 = dx * dx + dy * dy
        t = np.zeros_like(gx) if l2 == 0 else np.clip(((gx - ax) * dx + (gy - ay) * dy) / l2, 0, 1)
        best = np.minimum(best, np.hypot(gx - ax - t * dx, gy - ay - t * dy))
    return best


def _oracle_coverage(region, pts, r):
    gx, gy = _grid(region)
    return float(np.mean(_dist_to_path(gx, gy, pts) <= r))


@pytest.mark.parametrize("name", sorted(REGIONS))
@pytest.mark.parametrize("pattern", ["lawnmower", "spiral"])
def test_first_candidate_covers_region(name, pattern):
    region = REGIONS[name]
    cands = scan_paths(region, pattern, ALT, start_xy=(-500.0, -500.0))
    assert cands
    assert _oracle_coverage(region, cands[0].points, ALT) >= 0.995


@pytest.mark.parametrize("name", sorted(REGIONS))
def test_every_lawnmower_direction_covers(name):
    region = REGIONS[name]
    cands = scan_paths(region, "lawnmower", ALT)
    for cand in cands[::4]:  # one per direction
        assert _oracle_coverage(region, cand.points, ALT) >= 0.995, cand.label


@pytest.mark.parametrize("name", sorted(REGIONS))
def test_perimeter_covers_the_boundary_strip(name):
    region = REGIONS[name]
    cand = scan_paths(region, "perimeter", ALT)[0]
    gx, gy = _grid(region)
    bnd = region.boundary()
    strip = _dist_to_path(gx, gy, bnd) <= ALT
    covered = _dist_to_path(gx[strip], gy[strip], cand.points) <= ALT
    assert covered.mean() >= 0.995
    assert cand.points[0] == cand.points[-1]  # one closed loop


def test_coverage_test_can_fail_with_too_wide_spacing():
    region = REGIONS["circle"]
    cand = scan_paths(region, "lawnmower", ALT, spacing_m=3 * ALT)[0]
    assert _oracle_coverage(region, cand.points, ALT) < 0.95


def test_lawnmower_candidate_order_and_lanes():
    region = REGIONS["polygon"]
    start = (600.0, 400.0)
    cands = scan_paths(region, "lawnmower", ALT, start_xy=start)
    assert len(cands) == 16
    assert [c.label.split(" deg")[0] for c in cands[::4]] == [
        "lawnmower 0",
        "lawnmower 90",
        "lawnmower 45",
        "lawnmower 135",
    ]
    for k in range(0, 16, 4):
        d = [math.dist(c.start_xy, start) for c in cands[k : k + 4]]
        assert d == sorted(d)
    c0 = cands[0]
    lanes = [(c0.points[i], c0.points[i + 1]) for i, k in enumerate(c0.kinds) if k == "lane"]
    ys = sorted({round(a[1], 6) for a, b in lanes})
    gaps = np.diff(ys)
    assert np.allclose(gaps, 1.8 * ALT)
    ymin, ymax = region.bounds()[1], region.bounds()[3]
    assert ys[0] - ymin <= 0.9 * ALT + 1e-6 and ymax - ys[-1] <= 0.9 * ALT + 1e-6
    assert c0.length_m > 0 and c0.end_xy == c0.points[-1]


def test_geofence_keeps_lanes_and_turns_inside():
    region = Circle((0.0, 0.0), 200.0)
    fence = Circle((0.0, 0.0), 215.0)
    for cand in scan_paths(region, "lawnmower", ALT, geofence=fence):
        pts = np.asarray(cand.points)
        assert np.all(fence.contains_array(pts[:, 0], pts[:, 1])), cand.label


def _detour_connector(keepout_center, radius):
    calls = []

    def connect(a, b):
        calls.append((a, b))
        cx, cy = keepout_center
        # go around on the circle of `radius` (outside the keep-out) through 32 chords
        ta, tb = math.atan2(a[1] - cy, a[0] - cx), math.atan2(b[1] - cy, b[0] - cx)
        dt = (tb - ta + math.pi) % (2 * math.pi) - math.pi
        mids = [
            (cx + radius * math.cos(ta + dt * k / 32), cy + radius * math.sin(ta + dt * k / 32))
            for k in range(1, 32)
        ]
        return [a, *mids, b]

    return connect, calls


def test_keepouts_split_lanes_and_use_connector():
    region = Circle((0.0, 0.0), 250.0)
    keep = Circle((20.0, 10.0), 60.0)
    connect, calls = _detour_connector((20.0, 10.0), 75.0)
    cands = scan_paths(region, "lawnmower", ALT, keepouts=[keep], connector=connect)
    assert calls and len(cands) == 16
    c = cands[0]
    assert "connector" in c.kinds
    for (a, b), kind in zip(zip(c.points[:-1], c.points[1:], strict=True), c.kinds, strict=True):
        if kind != "connector":
            mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
            assert not keep.contains(*mid)
    gx, gy = _grid(region)
    outside = ~keep.contains_array(gx, gy)
    d = _dist_to_path(gx[outside], gy[outside], c.points)
    assert np.mean(d <= ALT) >= 0.995


def test_keepout_without_connector_is_an_error_and_none_drops():
    region = Circle((0.0, 0.0), 250.0)
    keep = Circle((0.0, 0.0), 60.0)
    with pytest.raises(PatternError, match="no connector"):
        scan_paths(region, "lawnmower", ALT, keepouts=[keep])
    assert scan_paths(region, "lawnmower", ALT, keepouts=[keep], connector=lambda a, b: None) == []


def test_bad_parameters_and_nonconvex_rings():
    region = REGIONS["circle"]
    with pytest.raises(PatternError, match="pattern"):
        scan_paths(region, "zigzag", ALT)
    with pytest.raises(PatternError, match="altitude_m"):
        scan_paths(region, "lawnmower", -5.0)
    with pytest.raises(PatternError, match="spacing_m"):
        scan_paths(region, "lawnmower", ALT, spacing_m=0.0)
    u_shape = Polygon(
        ((0, 0), (300, 0), (300, 300), (200, 300), (200, 100), (100, 100), (100, 300), (0, 300))
    )
    with pytest.raises(PatternError, match="convex"):
        scan_paths(u_shape, "spiral", ALT)
    assert _oracle_coverage(u_shape, scan_paths(u_shape, "lawnmower", ALT)[0].points, ALT) >= 0.995


def test_overlap_w604():
    assert lane_overlap(54.0, 30.0) == pytest.approx(0.1)
    assert lane_overlap(80.0, 30.0) == 0.0
    assert not overlap_exceeds_half(30.0, 30.0)
    assert overlap_exceeds_half(29.0, 30.0)


def test_orbit_entry_laps_and_determinism():
    pts = orbit_path((100.0, 0.0), 50.0, laps=2, entry_from_xy=(100.0, 300.0))
    assert pts[0] == pytest.approx((100.0, 50.0))
    assert pts[-1] == pts[0]
    radii = [math.dist(p, (100.0, 0.0)) for p in pts]
    assert np.allclose(radii, 50.0)
    turned = np.unwrap([math.atan2(p[1], p[0] - 100.0) for p in pts])
    assert turned[-1] - turned[0] == pytest.approx(4 * math.pi)
    with pytest.raises(PatternError):
        orbit_path((0.0, 0.0), 0.0)
    a = scan_paths(REGIONS["quarter_disc"], "spiral", ALT, start_xy=(5.0, 5.0))
    b = scan_paths(REGIONS["quarter_disc"], "spiral", ALT, start_xy=(5.0, 5.0))
    assert a == b
