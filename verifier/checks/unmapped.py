"""CRF-E304 (rule 2): below an `over unmapped` bound outside the base area over ground that is not
yet mapped, conservative with the tracking margin (all ground within it must be mapped)."""

from __future__ import annotations

import math

import numpy as np

from dsl.diagnostics import Diagnostic
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import Context
from verifier.geometry.exact import intersect, linear_violation, outside_disc_pieces

CODES = ("CRF-E304",)


def check(ctx: Context) -> list[Diagnostic]:
    """Every low piece of every segment: each cell near it was mapped before the UAV got near."""
    raster = ctx.mapped
    out: list[Diagnostic] = []
    if raster is None or raster.all_mapped:
        return out
    for i, rule in enumerate(ctx.rules.altitudes):
        if rule.over_unmapped and rule.uav in ctx.tracks:
            out.extend(_rule(ctx, i, rule))
    return out


def _rule(ctx: Context, i: int, rule) -> list[Diagnostic]:
    raster = ctx.mapped
    margin = ctx.rules.tracking_margin_m
    # planned this far from the base, a flown UAV may already be outside the base area
    base_r = max(0.0, ctx.rules.base_area_radius_m - margin)
    hits = []
    segs = ctx.segments(rule.uav)
    for k in _may_hit(raster, segs, rule.limit_m, margin + raster.half_diag_m):
        t0, t1, p0, p1 = (x[k] for x in segs)
        low = linear_violation(p0[2], p1[2], ">=", rule.limit_m)
        if low is None:
            continue
        for piece in outside_disc_pieces(p0, p1, ctx.base_xy, base_r):
            w = intersect(low, piece)
            if w is not None and w[1] > w[0]:
                hit = _piece_hit(raster, (i,), rule.uav, t0, t1, p0, p1, w, margin)
                if hit is not None:
                    hits.append(hit)

    def describe(h: Hit, w) -> str:
        cx, cy = h.info["cell"]
        when = h.info["mapped_s"]
        state = "is never mapped" if when is None else f"is mapped only at t = {when:.1f} s"
        return (
            f"{rule.uav} flies at {h.value:.1f} m over unmapped ground at t = {h.t_worst:.1f} s "
            f"(window {w[0]:.1f}-{w[1]:.1f} s), below {fmt_m(rule.limit_m)}: the ground at "
            f"({cx:.0f}, {cy:.0f}), within the {fmt_m(margin)} tracking margin, {state}"
        )

    return diagnostics_from_hits(
        "CRF-E304",
        hits,
        ctx,
        span=rule.span,
        limit=rule.limit_m,
        describe=describe,
        hint=f"start {rule.uav}'s low work after the mapping (`after mapping.done`) or fly "
        f"at {fmt_m(rule.limit_m)} or higher until the ground is mapped",
    )


_BOX_SLACK_M = 1e-6  # a piece's ends, p0 + s (p1 - p0), may lie this far outside the segment's box


def _may_hit(raster, segs, limit_m: float, reach: float) -> np.ndarray:
    """Indices of the segments that can give a hit: below the limit somewhere (the comparisons
    of linear_violation, vectorised) and not wholly over ground mapped by their start (the box
    around the segment, grown by `reach`, inside the raster and mapped by t0: each piece's box
    lies inside it and starts no earlier, so `_mapped_before` would pass it)."""
    t0, _t1, p0, p1 = segs
    lim = -limit_m
    lim += 1e-6  # linear_violation's tolerance, added as it adds it
    low = np.nonzero((-p0[:, 2] > lim) | (-p1[:, 2] > lim))[0]
    grow = reach + _BOX_SLACK_M
    lo = np.minimum(p0[low, :2], p1[low, :2]) - grow
    hi = np.maximum(p0[low, :2], p1[low, :2]) + grow
    x_end, y_end = raster.xmin + raster.nx * raster.cell_m, raster.ymin + raster.ny * raster.cell_m
    inside = (lo[:, 0] >= raster.xmin) & (lo[:, 1] >= raster.ymin)
    inside &= (hi[:, 0] <= x_end) & (hi[:, 1] <= y_end)
    i0 = np.floor((lo[:, 0] - raster.xmin) / raster.cell_m).astype(int)
    j0 = np.floor((lo[:, 1] - raster.ymin) / raster.cell_m).astype(int)
    i1 = np.floor((hi[:, 0] - raster.xmin) / raster.cell_m).astype(int) + 1
    j1 = np.floor((hi[:, 1] - raster.ymin) / raster.cell_m).astype(int) + 1
    tm, keep = raster.t_mapped, []
    for k, ok, a, b, c, d, t in zip(low, inside, i0, i1, j0, j1, t0[low], strict=True):
        if not (ok and tm[c:d, a:b].max() <= t):
            keep.append(k)
    return np.asarray(keep, dtype=int)


def _mapped_before(raster, a, b, reach: float, t_s: float) -> bool:
    """True when every cell in the box around the piece ab lies inside the raster and was mapped
    by t_s (then no cell near the piece can be unmapped while the UAV is there)."""
    xmin, ymin = min(a[0], b[0]) - reach, min(a[1], b[1]) - reach
    xmax, ymax = max(a[0], b[0]) + reach, max(a[1], b[1]) + reach
    if (
        xmin < raster.xmin
        or ymin < raster.ymin
        or xmax > raster.xmin + raster.nx * raster.cell_m
        or ymax > raster.ymin + raster.ny * raster.cell_m
    ):
        return False
    sl = raster._window(xmin, ymin, xmax, ymax)
    if sl is None:
        return False
    (i0, i1), (j0, j1) = sl
    return bool(raster.t_mapped[j0:j1, i0:i1].max() <= t_s)


def _piece_hit(raster, key, uav, t0, t1, p0, p1, w, margin) -> Hit | None:
    """The earliest instant on s in w where a cell within `margin` is not mapped yet."""
    s_lo, s_hi = w
    a = p0[:2] + s_lo * (p1[:2] - p0[:2])
    b = p0[:2] + s_hi * (p1[:2] - p0[:2])
    reach = margin + raster.half_diag_m  # a cell meets the margin disc if its centre is this near
    if _mapped_before(raster, a, b, reach, t0 + s_lo * (t1 - t0)):
        return None  # fast path: every cell of the box around the piece is mapped before it
    box = (min(a[0], b[0]) - reach, min(a[1], b[1]) - reach)
    box += (max(a[0], b[0]) + reach, max(a[1], b[1]) + reach)
    got, partly_outside = _cells_near(raster, box, a, b, reach + raster.cell_m)
    dt = t1 - t0
    if got is None:
        return _hit(key, uav, t0, dt, p0, p1, s_lo, s_hi, s_lo, (a[0], a[1]), None)
    cx, cy, tm = got
    d = b - a
    ex, ey = a[0] - cx, a[1] - cy
    aa = float(d @ d)
    if aa <= 0:
        near = ex * ex + ey * ey <= reach * reach
        u_first = np.where(near, 0.0, np.inf)
        u_last = np.where(near, 1.0, -np.inf)
    else:
        bb = 2.0 * (ex * d[0] + ey * d[1])
        cc = ex * ex + ey * ey - reach * reach
        disc = bb * bb - 4 * aa * cc
        sq = np.sqrt(np.maximum(disc, 0.0))
        r1, r2 = (-bb - sq) / (2 * aa), (-bb + sq) / (2 * aa)
        near = (disc >= 0) & (r2 >= 0) & (r1 <= 1)
        u_first = np.where(near, np.clip(r1, 0.0, 1.0), np.inf)
        u_last = np.where(near, np.clip(r2, 0.0, 1.0), -np.inf)
    s_first = np.where(near, s_lo + np.where(near, u_first, 0.0) * (s_hi - s_lo), np.inf)
    t_first = np.where(near, t0 + np.where(near, s_first, 0.0) * dt, np.inf)
    bad = near & (tm > t_first + 1e-9)
    if not bad.any():
        if partly_outside:  # ground beyond the raster is never mapped
            return _hit(key, uav, t0, dt, p0, p1, s_lo, s_hi, s_lo, (a[0], a[1]), None)
        return None
    j = np.unravel_index(np.argmin(np.where(bad, t_first, np.inf)), bad.shape)
    s_bad = float(s_first[j])
    s_last = s_lo + float(np.max(np.where(bad, u_last, -np.inf))) * (s_hi - s_lo)
    mapped = float(tm[j])
    cell = (float(cx[j]), float(cy[j]))
    # A real instant of the violation: that cell is within reach and still unmapped.
    s_end = s_lo + float(u_last[j]) * (s_hi - s_lo)
    if math.isfinite(mapped) and dt > 0:
        s_end = min(s_end, (mapped - t0) / dt)
    s_worst = 0.5 * (s_bad + max(s_bad, s_end))
    return _hit(
        key,
        uav,
        t0,
        dt,
        p0,
        p1,
        s_bad,
        max(s_bad, s_last),
        s_worst,
        cell,
        None if math.isinf(mapped) else mapped,
    )


def _cells_near(raster, box, a, b, pad: float):
    """raster.cells_near(*box) (centres x, y and mapped times, and whether the box reaches
    outside the raster) for only the cells whose centre may lie within `pad` of the piece ab,
    flattened in row-major order (the first of equal minima is the same cell): a long diagonal
    piece's box holds ~100k cells, the band around it a few hundred per metre."""
    xmin, ymin, xmax, ymax = box
    inside = xmin >= raster.xmin and ymin >= raster.ymin
    inside = inside and xmax <= raster.xmin + raster.nx * raster.cell_m
    inside = inside and ymax <= raster.ymin + raster.ny * raster.cell_m
    sl = raster._window(xmin, ymin, xmax, ymax)
    if sl is None:
        return None, not inside
    (i0, i1), (j0, j1) = sl
    # cell_centers' arithmetic: corner, then half a cell
    xs = raster.xmin + np.arange(i0, i1) * raster.cell_m + 0.5 * raster.cell_m
    ys = raster.ymin + np.arange(j0, j1) * raster.cell_m + 0.5 * raster.cell_m
    rows, cols = band(xs, ys, a, b, pad)
    return (xs[cols], ys[rows], raster.t_mapped[j0:j1, i0:i1][rows, cols]), not inside


def band(xs, ys, a, b, pad: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols), row-major, of the grid points (xs[col], ys[row]) that may lie within `pad`
    of the segment ab: a row meets the segment where |y(s) - y| <= pad, x linear in s, so the
    row's points are one column range (a superset of those within pad)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    if dy != 0.0:
        s1, s2 = (ys - pad - a[1]) / dy, (ys + pad - a[1]) / dy
        s_lo, s_hi = np.minimum(s1, s2), np.maximum(s1, s2)
        rows_ok = (s_lo <= 1.0) & (s_hi >= 0.0)
        s_lo, s_hi = np.clip(s_lo, 0.0, 1.0), np.clip(s_hi, 0.0, 1.0)
    else:
        rows_ok = np.abs(ys - a[1]) <= pad
        s_lo, s_hi = np.zeros(len(ys)), np.ones(len(ys))
    x_lo, x_hi = a[0] + s_lo * dx, a[0] + s_hi * dx
    c_lo = np.searchsorted(xs, np.minimum(x_lo, x_hi) - pad, side="left")
    c_hi = np.searchsorted(xs, np.maximum(x_lo, x_hi) + pad, side="right")
    counts = np.where(rows_ok, np.maximum(c_hi - c_lo, 0), 0)
    rows = np.repeat(np.arange(len(ys)), counts)
    cols = np.repeat(c_lo - (np.cumsum(counts) - counts), counts) + np.arange(int(counts.sum()))
    return rows, cols


def _hit(key, uav, t0, dt, p0, p1, s_lo, s_hi, s_worst, cell, mapped_s) -> Hit:
    p = p0 + s_worst * (p1 - p0)
    return Hit(
        key=key,
        t_lo=t0 + s_lo * dt,
        t_hi=t0 + s_hi * dt,
        t_worst=t0 + s_worst * dt,
        value=float(p[2]),
        badness=-(t0 + s_worst * dt),
        positions={uav: pos(p)},
        uav=uav,
        info={"cell": cell, "mapped_s": mapped_s},
    )
