"""Spiral and perimeter scans on convex regions: rings are inward offsets of the boundary (see
verifier.lowering.patterns for the coverage rule and the candidate order)."""

from __future__ import annotations

import math

import numpy as np

from verifier.lowering.scan_candidate import (
    PatternError,
    Point,
    ScanCandidate,
    pt_tuple,
    region_boundary,
)


def convex_ccw(bnd: np.ndarray) -> np.ndarray:
    """The boundary as an open CCW vertex array; PatternError if it is not convex."""
    v = bnd[:-1]
    area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
    if area2 < 0:
        v = v[::-1]
    e1 = np.roll(v, -1, axis=0) - v
    e2 = np.roll(e1, -1, axis=0)
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    if np.any(cross < -1e-9 * np.maximum(scale, 1.0)):
        raise PatternError("spiral and perimeter scans need a convex region; use lawnmower")
    return v


def min_corner_angle(v: np.ndarray) -> float:
    e_in = v - np.roll(v, 1, axis=0)
    e_out = np.roll(v, -1, axis=0) - v
    cos_turn = np.sum(e_in * e_out, axis=1) / (
        np.linalg.norm(e_in, axis=1) * np.linalg.norm(e_out, axis=1)
    )
    turn = np.arccos(np.clip(cos_turn, -1.0, 1.0))
    return float(np.min(math.pi - turn))


def _inset(v: np.ndarray, d: float) -> np.ndarray:
    """Inward offset by d of a convex CCW polygon (half-plane clipping); may be empty."""
    poly = v.copy()
    n = len(v)
    for i in range(n):
        a, b = v[i], v[(i + 1) % n]
        e = b - a
        normal = np.array([-e[1], e[0]]) / np.linalg.norm(e)  # inward for CCW
        c = float(normal @ a) + d
        poly = _clip_halfplane(poly, normal, c)
        if len(poly) == 0:
            break
    return poly


def _clip_halfplane(poly: np.ndarray, normal: np.ndarray, c: float) -> np.ndarray:
    """Keep the part of poly with normal . p >= c (Sutherland-Hodgman)."""
    if len(poly) == 0:
        return poly
    side = poly @ normal - c
    out = []
    for i in range(len(poly)):
        j = (i + 1) % len(poly)
        if side[i] >= 0:
            out.append(poly[i])
        if (side[i] >= 0) != (side[j] >= 0):
            t = side[i] / (side[i] - side[j])
            out.append(poly[i] + t * (poly[j] - poly[i]))
    return np.asarray(out).reshape(-1, 2)


def _max_inset(v: np.ndarray) -> float:
    """Largest inset that is not empty (the inscribed circle's radius), by bisection."""
    lo, hi = 0.0, float(np.max(np.ptp(v, axis=0)))
    for _ in range(24):
        mid = (lo + hi) / 2
        if len(_inset(v, mid)) >= 1:
            lo = mid
        else:
            hi = mid
    return lo


def _ring_from(ring: np.ndarray, near: Point, ccw: bool) -> list[Point]:
    """Closed loop over the ring's vertices, starting at the point nearest `near`."""
    pts = ring if ccw else ring[::-1]
    k = int(np.argmin(np.hypot(pts[:, 0] - near[0], pts[:, 1] - near[1])))
    order = np.roll(pts, -k, axis=0)
    return [tuple(p) for p in order] + [tuple(order[0])]


def _dense_ring(ring: np.ndarray, max_step: float) -> np.ndarray:
    """Ring vertices with long edges left alone (corners stay corners); tiny edges merged."""
    keep = [ring[0]]
    for p in ring[1:]:
        if np.linalg.norm(p - keep[-1]) > 1e-6:
            keep.append(p)
    return np.asarray(keep)


def ring_candidates(region, spacing, r, start_xy, kind) -> list[ScanCandidate]:
    v = convex_ccw(region_boundary(region))
    phi = min_corner_angle(v)
    first = min(spacing / 2, r * math.sin(phi / 2))
    if kind == "perimeter":
        insets = [min(r, r * math.sin(phi / 2))]
    else:
        e_max = _max_inset(v)
        insets = []
        d = first
        while d < e_max:
            insets.append(d)
            d += spacing
        if not insets:
            insets = [e_max * 0.5]
        elif e_max - insets[-1] > 0.5 * r:
            insets.append(max(insets[-1], e_max - min(0.3 * r, (e_max - insets[-1]) / 2)))
    rings = [_dense_ring(_inset(v, d), spacing) for d in insets]
    rings = [g for g in rings if len(g) >= 1]
    out = []
    for ccw in (True, False):
        pts: list[Point] = []
        kinds: list[str] = []
        near = start_xy
        for g in rings:
            loop = _ring_from(g, near, ccw) if len(g) >= 3 else [tuple(p) for p in g]
            if pts:
                kinds.append("turn")
            pts.extend(loop)
            kinds.extend(["lane"] * (len(loop) - 1))
            near = pts[-1]
        label = f"{kind} {'counter-clockwise' if ccw else 'clockwise'}, {len(rings)} ring(s)"
        out.append(ScanCandidate(kind, label, pt_tuple(pts), tuple(kinds), spacing))
    return out
