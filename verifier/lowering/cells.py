"""Lawnmower over a region with holes (avoided regions) by boustrophedon cell decomposition.

Lanes are laid as for the whole region (`patterns._lanes`: same directions, spacing, lane
heights). Each lane's band |y - y_i| <= spacing / 2 (rotated frame) is sampled on a 1 m grid;
the free part (in the region, in no hole) falls into runs along x, and each run gets its own
lane on a line in no hole (the centre line, else the clear row nearest it), its ends placed so
that the footprint reaches every free sample of the run (the coverage rule of `patterns`, less
a sample step for the grid). A run continues the cell of the run
below it when each overlaps only the other; otherwise a new cell starts (the classic
boustrophedon split where a hole opens or closes). Each cell is swept on its own, lanes joined
by the same turns as a whole-region lawnmower; cells are visited nearest entry first (any of a
cell's four corners), the joins between cells are "connector" segments that the caller routes
around keep-outs. Before, the lanes of the whole region were cut by the hole and rejoined round
it: their pieces beyond the hole were flown to cover only avoided ground, and the mapper's way
round an avoided sector took it over 1,100 m from the base (no relay track, CRF-U901).
"""

from __future__ import annotations

import math

import numpy as np

from verifier.geometry.convex import FastFence
from verifier.lowering import scan_turns
from verifier.lowering.scan_candidate import Point, ScanCandidate, pt_tuple, region_boundary

STEP_M = 1.0  # sample step along a lane
ROWS = 9  # sample rows across a band
MIN_SIDE_FREE = 0.3  # a lane off the centre line: free share of its band's samples it needs


def in_holes(holes, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    hit = np.zeros(len(xs), dtype=bool)
    for h in holes:
        x0, y0, x1, y1 = h.bounds()
        near = (xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1)
        if near.any():
            hit[near] |= np.asarray(h.contains_array(xs[near], ys[near]), dtype=bool)
    return hit


def _free(region, holes, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    return np.asarray(region.contains_array(xs, ys), dtype=bool) & ~in_holes(holes, xs, ys)


def _band_runs(region, core, holes, angle, y, x_lo, x_hi, half, r, unrot):
    """Per run of the band at y: (x_start, x_end, run_x0, run_x1, lane_y), rotated frame; None
    when no hole touches the band (the caller keeps the exact whole-region lane).

    A lane flies on a line in no hole: the centre line where it is clear, else the clear row
    nearest it (a band the hole's edge crosses keeps its free side covered). Columns with free
    ground go to the first such row; each row's runs of columns get a lane whose footprint
    reaches their free samples. A run with no free sample of `core` (the region before a
    mapping margin grew it) is dropped: past an avoided sector's arc the margin alone is left,
    a crescent no lane needs to reach."""
    xs = np.arange(x_lo - r, x_hi + r + STEP_M, STEP_M)
    dys = np.linspace(-half, half, ROWS)
    gx, gy = np.meshgrid(xs, y + dys)
    world = unrot(np.column_stack([gx.ravel(), gy.ravel()]), angle)
    inside = np.asarray(region.contains_array(world[:, 0], world[:, 1]), dtype=bool)
    blocked = in_holes(holes, world[:, 0], world[:, 1])
    if not (inside & blocked).any():
        return None
    free = (inside & ~blocked).reshape(gx.shape)
    needed = _free(core, holes, world[:, 0], world[:, 1]).reshape(gx.shape).any(axis=0)
    clear = ~blocked.reshape(gx.shape)
    todo = free.any(axis=0)
    runs = []
    for m in sorted(range(ROWS), key=lambda i: (abs(dys[i]), i)):
        col = todo & clear[m]
        todo &= ~col
        for k, j in _spans(col):
            if not needed[k : j + 1].any():
                continue
            if m != ROWS // 2 and free[:, k : j + 1].mean() < MIN_SIDE_FREE:
                continue  # a strip along a hole's edge: the lane below or above reaches most
            rows, cols = np.nonzero(free[:, k : j + 1])
            px = xs[k + cols]
            # the footprint must reach each sample's neighbourhood: a step less
            reach = np.sqrt(np.maximum(r * r - (dys[rows] - dys[m]) ** 2, 0.0)) - STEP_M
            a, b = float(np.min(px + reach)), float(np.max(px - reach))
            if a > b:
                a = b = (a + b) / 2
            # the lane stays on its run's clear line
            lo, hi = float(xs[k]), float(xs[j])
            a, b = min(max(a, lo), hi), max(min(b, hi), lo)
            runs.append((a, b, lo, hi, float(y + dys[m])))
    return sorted(runs, key=lambda q: q[2])


def _spans(col: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of every run of True in col."""
    d = np.diff(np.concatenate([[0], col.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _cells(lane_runs, joins_clear) -> list[list[tuple[float, float, float]]]:
    """Group lanes' runs into cells: lists of (lane_y, x_start, x_end), low y first. A run
    continues the cell of the one run below it that overlaps it, if that run overlaps no other
    above and `joins_clear(lower lane, upper lane)` (the joins at both ends stay out of the
    holes)."""
    cells: list[list[tuple[float, float, float]]] = []
    below: list[tuple[float, float, int]] = []  # (run_x0, run_x1, cell) of the lane below
    for runs in lane_runs:
        now = []
        for a, b, x0, x1, y in runs:
            under = [(u0, u1, c) for u0, u1, c in below if u0 <= x1 and x0 <= u1]
            c = -1
            if len(under) == 1:
                u0, u1, c0 = under[0]
                if sum(1 for q in runs if q[2] <= u1 and u0 <= q[3]) == 1 and joins_clear(
                    cells[c0][-1], (y, a, b)
                ):
                    c = c0
            if c < 0:
                cells.append([])
                c = len(cells) - 1
            cells[c].append((y, a, b))
            now.append((x0, x1, c))
        below = now
    return cells


def _sweeps(cell, first_lane_low: bool, first_dir: float, clip):
    """(start, end, direction) per lane of one cell swept from one of its corners, rotated
    frame; `clip(a, b)` moves a lane end b (rotated) inside the geofence from a."""
    lanes = cell if first_lane_low else list(reversed(cell))
    out = []
    for i, (y, a, b) in enumerate(lanes):
        d = first_dir if i % 2 == 0 else -first_dir
        s, e = (a, b) if d > 0 else (b, a)
        mid = np.array([(s + e) / 2, y])
        out.append((clip(mid, np.array([s, y])), clip(mid, np.array([e, y])), d))
    return out


def cell_lawnmower(
    region, core, holes, spacing, r, start_xy, geofence, directions, lanes_of, rot, clip
) -> list[ScanCandidate]:
    """Candidates of a lawnmower over region minus holes: per direction, the first cell entered
    from each of its four corners (nearest the start first), the rest nearest entry first.
    `lanes_of`, `rot`, `clip`: the pattern module's lanes, rotation and geofence clipping."""
    fast = FastFence(geofence) if geofence is not None else None
    bnd = region_boundary(region)
    out: list[ScanCandidate] = []
    for deg in directions:
        angle = math.radians(deg)
        lanes = lanes_of(rot(bnd, angle), spacing, r)
        lane_runs = []
        for y, x_lo, x_hi in lanes:
            runs = _band_runs(region, core, holes, angle, y, x_lo, x_hi, spacing / 2, r, _unrot)
            lane_runs.append([(x_lo, x_hi, x_lo - r, x_hi + r, y)] if runs is None else runs)

        def joins_clear(lo, hi, angle=angle):
            pts = []
            for k in (1, 2):
                a, b = np.array([lo[k], lo[0]]), np.array([hi[k], hi[0]])
                pts.append(a + np.linspace(0.0, 1.0, 50)[:, None] * (b - a))
            w = _unrot(np.vstack(pts), angle)
            return not in_holes(holes, w[:, 0], w[:, 1]).any()

        cells = [c for c in _cells(lane_runs, joins_clear) if c]
        if not cells:
            continue

        def clip_rot(a, b, angle=angle):
            w = clip(geofence, _unrot(a[None, :], angle)[0], _unrot(b[None, :], angle)[0])
            return rot(np.asarray(w)[None, :], angle)[0]

        variants = []
        for corner in range(4):
            order = _visit(cells, corner, start_xy, angle, clip_rot)
            pts, kinds = _path(order, angle, fast, holes)
            dist = math.hypot(pts[0][0] - start_xy[0], pts[0][1] - start_xy[1])
            variants.append((dist, corner, pts, kinds))
        variants.sort(key=lambda v: (round(v[0], 6), v[1]))
        for rank, (_, corner, pts, kinds) in enumerate(variants):
            label = (
                f"lawnmower {deg:g} deg in {len(cells)} cells, first cell from corner "
                f"{corner + 1} (rank {rank + 1} of 4)"
            )
            out.append(ScanCandidate("lawnmower", label, pt_tuple(pts), tuple(kinds), spacing))
    return out


def _unrot(pts: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(-angle), math.sin(-angle)
    return pts @ np.array([[c, s], [-s, c]])


def _world(p: np.ndarray, angle: float) -> Point:
    w = _unrot(np.asarray([p], dtype=float), angle)[0]
    return float(w[0]), float(w[1])


def _visit(cells, corner: int, start_xy, angle, clip):
    """The cells' sweeps in visiting order: the first cell (nearest the start) from `corner`,
    then each time the unvisited cell whose nearest corner is nearest where the last ended."""
    corners = ((True, 1.0), (True, -1.0), (False, 1.0), (False, -1.0))

    def nearest_cell(at):
        best = None
        for i in left:
            for k, (low, d) in enumerate(corners):
                s = _sweeps(cells[i], low, d, clip)
                w = _world(s[0][0], angle)
                dist = math.hypot(w[0] - at[0], w[1] - at[1])
                if best is None or round(dist, 6) < round(best[0], 6):
                    best = (dist, i, k, s)
        return best

    left = list(range(len(cells)))
    _, first, _, _ = nearest_cell(start_xy)
    order = [_sweeps(cells[first], *corners[corner], clip)]
    left.remove(first)
    while left:
        _, i, _, s = nearest_cell(_world(order[-1][-1][1], angle))
        order.append(s)
        left.remove(i)
    return order


def _path(order, angle, fast, holes):
    """Polyline (world frame) and kinds: each cell's lanes joined by turns (inside the fence,
    out of the holes), cells by connectors."""

    def inside(pts_rot: np.ndarray) -> np.ndarray:
        w = _unrot(pts_rot, angle)
        ok = ~in_holes(holes, w[:, 0], w[:, 1])
        if fast is not None:
            ok &= np.asarray(fast.contains_array(w[:, 0], w[:, 1]), dtype=bool)
        return ok

    requests = [(tuple(s[i - 1][1]), tuple(s[i][0]), s[i - 1][2])
                for s in order for i in range(1, len(s))]  # fmt: skip
    flat = scan_turns.smooth_turns(requests, inside) if requests else []
    pts: list = []
    kinds: list[str] = []
    for s in order:
        for i, (a, b, _d) in enumerate(s):
            if i == 0:
                if pts:
                    kinds.append("connector")
                pts.append(tuple(a))
            else:
                for p in flat.pop(0):
                    pts.append(p)
                    kinds.append("turn")
            if np.linalg.norm(b - a) > 1e-9:
                pts.append(tuple(b))
                kinds.append("lane")
    world = _unrot(np.asarray(pts, dtype=float), angle)
    return [tuple(p) for p in world], kinds
