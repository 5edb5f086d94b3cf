"""A faster `contains_array` for fences the lowering asks about thousands of times (a scan's
turns): points clearly inside or outside a convex polygon are decided by its edge half-planes
in one matrix product; only points near an edge go to the polygon's own test. Clear points
are the same for every exact test, so the answers are the polygon's own, bit for bit."""

from __future__ import annotations

import numpy as np

from knowledge_base.geometry import Polygon
from verifier.geometry.keepout import Intersection

_MIN_TURN = 1e-9  # sine of the smallest turn at a vertex for the polygon to count as convex
_REL_TOL = 1e-9  # how near an edge (relative to the coordinates' size) a point is "near"


class FastFence:
    """`contains_array` of a region, with the half-plane shortcut for convex polygons (also
    inside an Intersection); any other region answers itself."""

    def __init__(self, region) -> None:
        self.region = region
        self.parts = None
        if isinstance(region, Intersection):
            self.parts = (FastFence(region.a), FastFence(region.b))
        self.planes = _half_planes(region) if isinstance(region, Polygon) else None

    def contains_array(self, xs, ys) -> np.ndarray:
        xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
        if self.parts is not None:
            return self.parts[0].contains_array(xs, ys) & self.parts[1].contains_array(xs, ys)
        if self.planes is None or xs.ndim != 1:
            return self.region.contains_array(xs, ys)
        normals, offsets, scale = self.planes
        depth = (np.column_stack([xs, ys]) @ normals - offsets).min(axis=1)
        tol = _REL_TOL * (scale + float(np.abs(xs).max(initial=0.0) + np.abs(ys).max(initial=0.0)))
        out = depth > tol
        near = np.flatnonzero(np.abs(depth) <= tol)
        if len(near):
            out[near] = self.region.contains_array(xs[near], ys[near])
        return out


def _half_planes(poly: Polygon):
    """(inward unit normals (2, N), offsets (N,), coordinate scale) of a convex CCW polygon's
    edges, or None when some vertex is reflex or nearly straight (then no shortcut)."""
    v = np.asarray(poly.vertices, dtype=float)
    d = np.roll(v, -1, axis=0) - v
    length = np.hypot(d[:, 0], d[:, 1])
    if np.any(length <= 0):
        return None
    u = d / length[:, None]
    nxt = np.roll(u, -1, axis=0)
    if np.any(u[:, 0] * nxt[:, 1] - u[:, 1] * nxt[:, 0] <= _MIN_TURN):
        return None
    normals = np.stack([-u[:, 1], u[:, 0]])  # left of a CCW edge is inside
    offsets = (v * normals.T).sum(axis=1)
    return normals, offsets, 1e3 + float(np.abs(v).max())
