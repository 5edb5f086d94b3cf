"""Avoidance cuts against an avoided region that is not a disc (a sector, a polygon): one
half-plane, in the encoding's integer units, that holds both knots of a relay segment outside
the region widened by its margin. Only a guide for z3: every track is re-verified exactly.

Before, such a region was replaced by the disc round its bounding box: for a 500 m quarter
disc that is a 377 m disc reaching ~100 m beyond the sector on every side, and the relay's
windows around an avoided sector between the base and the zone ended unsat (CRF-U901)."""

from __future__ import annotations

import math

import numpy as np

NORMAL_SCALE = 20  # as verifier.relay.encode: small integer normals
SHRINK = 2e-4
_DIRECTIONS = 64  # candidate normals besides the polygon's own edge normals


def bad_runs(region, margin_m: float, track) -> list[tuple[int, int]]:
    """(k0, k1): runs of consecutive relay segments k0..k1 nearer the region than margin_m."""
    bad = [
        k
        for k in range(len(track) - 1)
        if region.segment_distance(track[k][1][:2], track[k + 1][1][:2]) < margin_m
    ]
    runs: list[tuple[int, int]] = []
    for k in bad:
        if runs and runs[-1][1] == k - 1:
            runs[-1] = (runs[-1][0], k)
        else:
            runs.append((k, k))
    return runs


def run_cuts(runs, track):
    """Per run k0..k1: (knot positions, segments) of the cuts to add: the entry and the exit
    segment each beyond its own line, the knots between them beyond one line for all (so the
    relay may round a corner: a line for the whole run held its first knot too, unsat)."""
    out = []
    for k0, k1 in runs:
        out.append(([w[1] for w in track[k0 : k0 + 2]], [k0]))
        if k1 > k0:
            out.append(([w[1] for w in track[k1 : k1 + 2]], [k1]))
        if k1 > k0 + 1:
            out.append(([w[1] for w in track[k0 + 1 : k1 + 1]], range(k0 + 1, k1)))
    return out


def region_cut(region, margin_m: float, pts) -> tuple[int, int, int] | None:
    """(ux, uy, rhs): u . x >= rhs (x in mm) for every knot of `pts` (a run of segments that
    cut into the region) keeps the run beyond one supporting line of the region's boundary
    polygon widened by margin_m: the line, among the local tangents at the polygon's points
    nearest the knots outside it, the edges' and 64 directions, that leaves the run least deep
    (one side for the whole crossing: per-segment tangents sent neighbouring knots to opposite
    sides, and z3 found no track)."""
    v = np.asarray(region.boundary(), dtype=float)
    p = np.asarray([q[:2] for q in pts], dtype=float)
    normals = []
    for q in p:
        if region.distance(float(q[0]), float(q[1])) > 1e-6:
            normals.append(q - _nearest_on(v, q))
    edges = np.roll(v, -1, axis=0) - v
    ang = 2 * math.pi * np.arange(_DIRECTIONS) / _DIRECTIONS
    normals = np.vstack([np.reshape(normals, (-1, 2)), np.column_stack([edges[:, 1], -edges[:, 0]]),
                         np.column_stack([-edges[:, 1], edges[:, 0]]),
                         np.column_stack([np.cos(ang), np.sin(ang)])])  # fmt: skip
    lens = np.hypot(normals[:, 0], normals[:, 1])
    keep = lens > 1e-9
    u = np.round(normals[keep] / lens[keep, None] * NORMAL_SCALE)
    u = u[np.hypot(u[:, 0], u[:, 1]) > 0]
    if len(u) == 0:
        return None
    support = (u @ (v * 1000.0).T).max(axis=1) + np.hypot(u[:, 0], u[:, 1]) * (
        margin_m * 1000 + 1
    ) * (1 + SHRINK)
    gap = (u @ (p * 1000.0).T).min(axis=1) - support
    best = int(np.argmax(gap))
    return int(u[best, 0]), int(u[best, 1]), math.ceil(float(support[best]))


def _nearest_on(v: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The point of the closed polygon v's boundary nearest p."""
    w = np.roll(v, -1, axis=0) - v
    l2 = np.maximum((w * w).sum(axis=1), 1e-18)
    t = np.clip(((p - v) * w).sum(axis=1) / l2, 0.0, 1.0)
    c = v + t[:, None] * w
    return c[int(np.argmin(np.hypot(c[:, 0] - p[0], c[:, 1] - p[1])))]
