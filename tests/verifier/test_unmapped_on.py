"""The lowering's vectorised rule-2 test of a polyline gives the answers of the plain loop it
replaced (every sample, its four neighbours a margin away, one raster lookup each)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from verifier.geometry.raster import MappedRaster
from verifier.lowering.context import FlightContext, polyline_samples
from verifier.plan import Plan, UavTrack, Waypoint

_STEP = 4.0


def _reference(ctx, pts_xy, t_s: float) -> bool:
    """The loop FlightContext.unmapped_on replaced, point by point."""
    base_r = ctx.limits.base_area_radius_m - ctx.limits.tracking_margin_m
    m = ctx.limits.tracking_margin_m + 1.0
    for (ax, ay), (bx, by) in zip(pts_xy, pts_xy[1:], strict=False):
        n = max(1, int(math.hypot(bx - ax, by - ay) / _STEP))
        for k in range(n + 1):
            x, y = ax + (bx - ax) * k / n, ay + (by - ay) * k / n
            if math.hypot(x - ctx.scene.base[0], y - ctx.scene.base[1]) <= base_r:
                continue
            for ox, oy in ((0, 0), (m, 0), (-m, 0), (0, m), (0, -m)):
                if ctx.raster.mapped_time(x + ox, y + oy) > t_s:
                    return True
    return False


def _context(rng) -> tuple[SimpleNamespace, list]:
    wps = []
    for k in range(12):
        wps.append(Waypoint(10.0 * k, (*rng.uniform(-150, 150, 2), 30.0), "scene"))
    plan = Plan("m", "s", {"UAV1": UavTrack("UAV1", "mapper", tuple(wps))})
    scene = SimpleNamespace(base=(5.0, -3.0, 0.0), known=SimpleNamespace(obstacles=()))
    raster = MappedRaster.from_plan(plan, scene, base_radius_m=40.0, bounds=(-200, -200, 200, 200))
    limits = SimpleNamespace(base_area_radius_m=40.0, tracking_margin_m=3.0)
    lanes = [w.p[:2] for w in wps]
    return SimpleNamespace(scene=scene, limits=limits, raster=raster), lanes


def test_vectorised_unmapped_on_matches_the_loop():
    rng = np.random.default_rng(17)
    for _ in range(20):
        ctx, lanes = _context(rng)
        for _ in range(15):
            pts = [tuple(map(float, rng.uniform(-220, 220, 2))) for _ in range(rng.integers(2, 6))]
            if rng.random() < 0.3:  # short legs near the base, exact multiples of the step
                pts = [(5.0 + 8.0 * i, -3.0 + 4.0 * (i % 2)) for i in range(4)]
            elif rng.random() < 0.5:  # along the mapping lanes: mapped at some time
                k = int(rng.integers(0, len(lanes) - 2))
                pts = [tuple(map(float, p + rng.normal(0, 2, 2))) for p in lanes[k : k + 2]]
            for t in (0.0, 35.0, 70.0, 200.0, math.inf):
                got = FlightContext.unmapped_on(ctx, pts, t)
                assert got == _reference(ctx, pts, t)


def test_samples_are_the_floats_of_the_loop():
    rng = np.random.default_rng(3)
    pts = [tuple(map(float, rng.uniform(-500, 500, 2))) for _ in range(40)] + [
        (0.0, 0.0),
        (8.0, 0.0),
    ]
    xs, ys = polyline_samples(pts, _STEP)
    ref = []
    for (ax, ay), (bx, by) in zip(pts, pts[1:], strict=False):
        n = max(1, int(math.hypot(bx - ax, by - ay) / _STEP))
        ref += [(ax + (bx - ax) * k / n, ay + (by - ay) * k / n) for k in range(n + 1)]
    assert list(zip(xs.tolist(), ys.tolist(), strict=True)) == ref


def test_mapped_times_match_one_lookup_at_a_time():
    rng = np.random.default_rng(5)
    ctx, _ = _context(rng)
    xs, ys = rng.uniform(-260, 260, 500), rng.uniform(-260, 260, 500)
    got = ctx.raster.mapped_times(xs, ys)
    assert got.tolist() == [ctx.raster.mapped_time(x, y) for x, y in zip(xs, ys, strict=True)]
