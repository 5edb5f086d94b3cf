"""FastFence answers as the fence's own contains_array does, point for point, also on and a
hair away from the edges and vertices (where the shortcut hands over to the exact test)."""

from __future__ import annotations

import numpy as np

from knowledge_base.geometry import Circle, Polygon, rect
from verifier.geometry.convex import FastFence
from verifier.geometry.keepout import Intersection, grow


def _probe_points(poly: Polygon, rng) -> tuple[np.ndarray, np.ndarray]:
    """Random points around the polygon, plus points on, just inside and just outside every
    edge and vertex."""
    x0, y0, x1, y1 = poly.bounds()
    pad = 0.2 * max(x1 - x0, y1 - y0)
    pts = [rng.uniform((x0 - pad, y0 - pad), (x1 + pad, y1 + pad), size=(2000, 2))]
    v = np.asarray(poly.vertices)
    w = np.roll(v, -1, axis=0)
    for s in np.linspace(0.0, 1.0, 9):
        on = v + s * (w - v)
        for off in (0.0, 1e-12, 1e-10, 5e-10, 2e-9, 1e-7, 1e-5):
            for sign in (-1.0, 1.0):
                pts.append(on + sign * off * rng.normal(size=on.shape))
    pts.append(v)
    p = np.vstack(pts)
    return p[:, 0].copy(), p[:, 1].copy()


def test_fast_fence_matches_the_polygon():
    rng = np.random.default_rng(11)
    shapes = [rect((-120.0, -80.0), (997.0, 640.5))]
    shapes += [grow(rect((0.0, 0.0), (300.0, 200.0)), 25.0)]
    for _ in range(6):  # random convex hulls (grow's output) and a triangle
        cloud = rng.uniform(-500, 500, size=(int(rng.integers(3, 12)), 2))
        shapes.append(grow(Polygon(tuple(map(tuple, cloud[:3]))), float(rng.uniform(1, 60))))
    shapes.append(Polygon(((0.0, 0.0), (10.0, 0.0), (0.0, 10.0))))
    for poly in shapes:
        xs, ys = _probe_points(poly, rng)
        fast = FastFence(poly)
        assert fast.planes is not None
        assert fast.contains_array(xs, ys).tolist() == poly.contains_array(xs, ys).tolist()


def test_non_convex_and_other_regions_answer_themselves():
    rng = np.random.default_rng(2)
    u_shape = Polygon(((0, 0), (30, 0), (30, 30), (20, 30), (20, 10), (10, 10), (10, 30), (0, 30)))
    assert FastFence(u_shape).planes is None
    fence = Intersection(rect((-50.0, -50.0), (40.0, 40.0)), Circle((5.0, 5.0), 30.0))
    for region in (u_shape, fence):
        xs, ys = rng.uniform(-60, 60, 3000), rng.uniform(-60, 60, 3000)
        got = FastFence(region).contains_array(xs, ys)
        assert got.tolist() == region.contains_array(xs, ys).tolist()
