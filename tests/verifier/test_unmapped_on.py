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


def _textbook_add_segment(raster: MappedRaster, t0, t1, p0, p1) -> None:
    """add_segment as first written (-b -/+ sqrt(disc) over 2a on the corner grid)."""
    r = min(float(p0[2]), float(p1[2]))
    sl = raster._window(min(p0[0], p1[0]) - r, min(p0[1], p1[1]) - r,
                        max(p0[0], p1[0]) + r, max(p0[1], p1[1]) + r)  # fmt: skip
    if r <= 0.0 or sl is None:
        return
    (i0, i1), (j0, j1) = sl
    xs = raster.xmin + np.arange(i0, i1 + 1) * raster.cell_m
    ys = raster.ymin + np.arange(j0, j1 + 1) * raster.cell_m
    ex, ey = float(p0[0]) - xs[None, :], float(p0[1]) - ys[:, None]
    dx, dy = float(p1[0] - p0[0]), float(p1[1] - p0[1])
    a = dx * dx + dy * dy
    c = ex * ex + ey * ey - r * r
    if a <= 0.0:
        lo_c, hi_c = np.where(c <= 0, 0.0, 2.0), np.where(c <= 0, 1.0, -1.0)
    else:
        b = 2.0 * (ex * dx + ey * dy)
        disc = b * b - 4 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        lo_c = np.where(disc >= 0, (-b - sq) / (2 * a), 2.0)
        hi_c = np.where(disc >= 0, (-b + sq) / (2 * a), -1.0)
    lo = np.maximum(
        np.maximum(lo_c[:-1, :-1], lo_c[1:, :-1]), np.maximum(lo_c[:-1, 1:], lo_c[1:, 1:])
    )
    hi = np.minimum(
        np.minimum(hi_c[:-1, :-1], hi_c[1:, :-1]), np.minimum(hi_c[:-1, 1:], hi_c[1:, 1:])
    )
    lo, hi = np.maximum(lo, 0.0), np.minimum(hi, 1.0)
    t = np.where(lo <= hi, t0 + lo * (t1 - t0), np.inf)
    block = raster.t_mapped[j0:j1, i0:i1]
    np.minimum(block, t, out=block)


def test_add_segment_gives_the_textbook_floats():
    rng = np.random.default_rng(4)
    for _ in range(20):
        fast, slow = (MappedRaster(-300.0, -250.0, 300, 260) for _ in range(2))
        t, p = 0.0, np.array([*rng.uniform(-200, 200, 2), rng.choice([0.0, 20.0, 100.0])])
        for _ in range(20):
            q = p + np.array([*rng.normal(0, 60 if rng.random() < 0.7 else 2, 2), 0.0])
            q = p.copy() if rng.random() < 0.1 else q  # a hover
            dt = float(rng.uniform(0, 30))
            fast.add_segment(t, t + dt, tuple(p), tuple(q))
            _textbook_add_segment(slow, t, t + dt, tuple(p), tuple(q))
            t, p = t + dt, q
        assert np.array_equal(fast.t_mapped, slow.t_mapped)
