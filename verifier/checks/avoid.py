"""CRF-E306: no UAV enters an avoided region (all altitudes), its margin and the tracking margin
included; the verdict uses the region's exact segment distance."""

from __future__ import annotations

import numpy as np

from dsl.diagnostics import Diagnostic
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import Context
from verifier.geometry.exact import segment_region_distance, sublevel_interval

CODES = ("CRF-E306",)
_GOLDEN = 0.6180339887498949


def check(ctx: Context) -> list[Diagnostic]:
    """Every segment against every avoided region."""
    out: list[Diagnostic] = []
    for i, rule in enumerate(ctx.rules.avoids):
        out.extend(_rule(ctx, i, rule))
    return out


def _rule(ctx: Context, i: int, rule) -> list[Diagnostic]:
    tracking = ctx.rules.tracking_margin_m
    limit = rule.margin_m + tracking
    xmin, ymin, xmax, ymax = rule.region.bounds()
    hits = []
    for uav in ctx.tracks:
        t0s, t1s, p0s, p1s = ctx.segments(uav)
        lo, hi = np.minimum(p0s, p1s), np.maximum(p0s, p1s)
        near = (
            (hi[:, 0] >= xmin - limit)
            & (lo[:, 0] <= xmax + limit)
            & (hi[:, 1] >= ymin - limit)
            & (lo[:, 1] <= ymax + limit)
        )
        for k in np.nonzero(near)[0]:
            p0, p1 = p0s[k], p1s[k]
            d = segment_region_distance(p0[:2], p1[:2], rule.region)
            if d < limit:
                hits.append(_hit((i, uav), uav, t0s[k], t1s[k], p0, p1, rule.region, limit, d))

    def describe(h: Hit, w) -> str:
        where = "inside it" if h.value <= 0 else f"{h.value:.1f} m from it"
        return (
            f"{h.uav} enters the avoided region {rule.label} at t = {h.t_worst:.1f} s "
            f"(window {w[0]:.1f}-{w[1]:.1f} s): {where}, limit {fmt_m(limit)} "
            f"({fmt_m(rule.margin_m)} margin + {fmt_m(tracking)} tracking margin)"
        )

    return diagnostics_from_hits(
        "CRF-E306",
        hits,
        ctx,
        span=rule.span,
        limit=limit,
        describe=describe,
        hint=f"keep the task out of {rule.label} (scan only the part that may be flown, or "
        "route around it)",
    )


def _hit(key, uav, t0, t1, p0, p1, region, limit, d_exact) -> Hit:
    def f(s: float) -> float:
        p = p0 + s * (p1 - p0)
        return float(region.distance(float(p[0]), float(p[1])))

    s = _argmin(f)
    if f(s) >= limit:  # the search missed (non-convex region): the exact distance still holds
        s = 0.0 if f(0.0) <= f(1.0) else 1.0
    w = sublevel_interval(f, s, limit) if f(s) < limit else (s, s)
    dt = t1 - t0
    return Hit(
        key=key,
        t_lo=t0 + w[0] * dt,
        t_hi=t0 + w[1] * dt,
        t_worst=t0 + s * dt,
        value=float(d_exact),
        badness=-float(d_exact),
        positions={uav: pos(p0 + s * (p1 - p0))},
        uav=uav,
    )


def _argmin(f, iterations: int = 60) -> float:
    """Golden-section minimiser of a (convex) function on [0, 1]."""
    lo, hi = 0.0, 1.0
    for _ in range(iterations):
        a = hi - _GOLDEN * (hi - lo)
        b = lo + _GOLDEN * (hi - lo)
        if f(a) <= f(b):
            hi = b
        else:
            lo = a
    return 0.5 * (lo + hi)
