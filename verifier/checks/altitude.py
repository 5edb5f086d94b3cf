"""CRF-E303: altitude bounds outside the base area, altitude bands during a task's scans and orbits,
and the ceiling (z is linear on every segment, so each check is exact). Every bound is tightened
by the tracking margin (the knowledge base's): a flown UAV may be that far from its plan, so a
plan at the ceiling flies above it."""

from __future__ import annotations

import numpy as np

from dsl.diagnostics import Diagnostic
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import Context
from verifier.geometry.exact import intersect, linear_violation, outside_disc_pieces

CODES = ("CRF-E303",)
BAND_ACTIONS = ("scan", "orbit")


def check(ctx: Context) -> list[Diagnostic]:
    """Bounds, bands and the ceiling."""
    out: list[Diagnostic] = []
    for i, rule in enumerate(ctx.rules.altitudes):
        if not rule.over_unmapped and rule.uav in ctx.tracks:
            out.extend(_bound(ctx, i, rule))
    for i, band in enumerate(ctx.rules.bands):
        if band.uav in ctx.tracks:
            out.extend(_band(ctx, i, band))
    out.extend(_ceiling(ctx))
    return out


def _segment_hit(key, uav, t0, t1, p0, p1, window, op: str) -> Hit:
    s_lo, s_hi = window
    # z is linear: the worst point of the window is one of its ends.
    z_lo = p0[2] + s_lo * (p1[2] - p0[2])
    z_hi = p0[2] + s_hi * (p1[2] - p0[2])
    worse_hi = (z_hi > z_lo) if op == "<=" else (z_hi < z_lo)
    s = s_hi if worse_hi else s_lo
    z = z_hi if worse_hi else z_lo
    dt = t1 - t0
    return Hit(
        key=key,
        t_lo=t0 + s_lo * dt,
        t_hi=t0 + s_hi * dt,
        t_worst=t0 + s * dt,
        value=float(z),
        badness=float(z) if op == "<=" else -float(z),
        positions={uav: pos(p0 + s * (p1 - p0))},
        uav=uav,
    )


def may_violate(z0: np.ndarray, z1: np.ndarray, op: str, limit: float, tol: float = 1e-6):
    """Segments where `linear_violation(z0, z1, op, limit, tol)` is not None, all at once (the
    same comparisons, so exactly the same segments)."""
    if op == ">=":
        lim = -limit + tol
        return ~((-z0 <= lim) & (-z1 <= lim))
    if op == "<=":
        lim = limit + tol
        return ~((z0 <= lim) & (z1 <= lim))
    raise ValueError(f"altitude operator: expected '>=' or '<=', got {op!r}")


def tightened(op: str, limit_m: float, margin_m: float) -> float:
    """A bound `op limit_m` tightened by the tracking margin."""
    return limit_m + margin_m if op == ">=" else limit_m - margin_m


def _bound(ctx: Context, i: int, rule) -> list[Diagnostic]:
    t0s, t1s, p0s, p1s = ctx.segments(rule.uav)
    radius = ctx.rules.base_area_radius_m
    margin = ctx.rules.tracking_margin_m
    planned = tightened(rule.op, rule.limit_m, margin)
    hits = []
    for k in np.nonzero(may_violate(p0s[:, 2], p1s[:, 2], rule.op, planned))[0]:
        t0, t1, p0, p1 = t0s[k], t1s[k], p0s[k], p1s[k]
        win = linear_violation(p0[2], p1[2], rule.op, planned)
        if win is None:
            continue
        for piece in outside_disc_pieces(p0, p1, ctx.base_xy, radius):
            w = intersect(win, piece)
            if w is not None and w[1] > w[0]:
                hits.append(_segment_hit(("bound", i), rule.uav, t0, t1, p0, p1, w, rule.op))
    word = "below" if rule.op == ">=" else "above"

    def describe(h: Hit, w) -> str:
        return (
            f"{rule.uav} flies at {h.value:.1f} m at t = {h.t_worst:.1f} s "
            f"(window {w[0]:.1f}-{w[1]:.1f} s), {word} its bound {rule.op} "
            f"{fmt_m(rule.limit_m)} outside the base area ({rule.op} {fmt_m(planned)} planned "
            f"with the {fmt_m(margin)} tracking margin)"
        )

    return diagnostics_from_hits(
        "CRF-E303",
        hits,
        ctx,
        span=rule.span,
        limit=planned,
        describe=describe,
        hint=f"keep {rule.uav} {rule.op} {fmt_m(planned)} "
        "outside the base area (change the action's altitude)",
    )


def _band(ctx: Context, i: int, band) -> list[Diagnostic]:
    a = ctx.tracks[band.uav]
    wps = a.track.waypoints
    margin = ctx.rules.tracking_margin_m
    lo, hi = band.low_m + margin, band.high_m - margin
    hits = []
    for k in range(len(wps) - 1):
        w = wps[k]
        if w.action not in BAND_ACTIONS or w.task != band.task:
            continue
        t0, t1, p0, p1 = a.t[k], a.t[k + 1], a.p[k], a.p[k + 1]
        for op, lim in ((">=", lo), ("<=", hi)):
            win = linear_violation(p0[2], p1[2], op, lim)
            if win is not None:
                h = _segment_hit(("band", i, op), band.uav, t0, t1, p0, p1, win, op)
                h.info["bound"] = lim
                hits.append(h)

    def describe(h: Hit, w) -> str:
        return (
            f"{band.uav} flies at {h.value:.1f} m at t = {h.t_worst:.1f} s "
            f"(window {w[0]:.1f}-{w[1]:.1f} s) during {band.task}'s scans and orbits, "
            f"outside its band {fmt_m(band.low_m)} .. {fmt_m(band.high_m)} "
            f"({fmt_m(lo)} .. {fmt_m(hi)} planned with the {fmt_m(margin)} tracking margin)"
        )

    return diagnostics_from_hits(
        "CRF-E303",
        hits,
        ctx,
        span=band.span,
        limit=None,
        describe=describe,
        hint=f"give {band.task}'s scans and orbits an altitude within {fmt_m(lo)} .. {fmt_m(hi)}"
        if lo <= hi
        else f"widen the band to at least {fmt_m(2 * margin)} (twice the tracking margin)",
    )


def _ceiling(ctx: Context) -> list[Diagnostic]:
    ceiling = ctx.rules.ceiling_m
    margin = ctx.rules.tracking_margin_m
    planned = ceiling - margin
    hits = []
    arrays = ctx.plan_arrays  # every UAV's segments in one pass, in UAV then segment order
    z, t, p = arrays.columns[2], arrays.t, arrays.p
    for k in (may_violate(z[:-1], z[1:], "<=", planned) & arrays.real).nonzero()[0]:
        uav = arrays.names[arrays.owner[k]]
        win = linear_violation(p[k][2], p[k + 1][2], "<=", planned)
        if win is not None:
            hits.append(
                _segment_hit(("ceiling", uav), uav, t[k], t[k + 1], p[k], p[k + 1], win, "<=")
            )

    def describe(h: Hit, w) -> str:
        return (
            f"{h.uav} flies at {h.value:.1f} m at t = {h.t_worst:.1f} s "
            f"(window {w[0]:.1f}-{w[1]:.1f} s), above the ceiling of {fmt_m(ceiling)} less "
            f"the {fmt_m(margin)} tracking margin ({fmt_m(planned)})"
        )

    return diagnostics_from_hits(
        "CRF-E303",
        hits,
        ctx,
        span=None,
        limit=planned,
        describe=describe,
        hint=f"fly at most {fmt_m(planned)} high",
    )
