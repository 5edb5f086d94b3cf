"""CRF-E401: link rules. Whenever A is airborne outside the base area, B is airborne and within
the limit (tightened by 6 m UAV-UAV, 3 m UAV-base). Distance is a convex quadratic per merged
interval, so its maximum is at an end: exact; windows come from solving the quadratic. Rule 3
with several relays (B is any relay) is links_any's."""

from __future__ import annotations

import numpy as np

from dsl.diagnostics import Diagnostic
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import AIRBORNE_EPS_M, Context
from verifier.checks.links_any import check_any, grounded_diagnostics, out_pieces
from verifier.geometry.exact import intersect, linear_violation, roots_at_distance
from verifier.resolution.rules import ANY_RELAY

CODES = ("CRF-E401",)


def check(ctx: Context) -> list[Diagnostic]:
    """Every link rule over the merged timeline of its two UAVs."""
    out: list[Diagnostic] = []
    hits = rule_hits(ctx)
    for i, rule in enumerate(ctx.rules.links):
        if rule.b == ANY_RELAY and rule.a in ctx.tracks:
            out.extend(check_any(ctx, i, rule))
        elif i in hits:
            out.extend(_diagnostics(ctx, rule, *hits[i]))
    return out


def _plain_rules(ctx: Context) -> list:
    """(index, rule) of the rules between a UAV and the base or one other UAV, both flying."""
    return [
        (i, r)
        for i, r in enumerate(ctx.rules.links)
        if r.b != ANY_RELAY and r.a in ctx.tracks and (r.b == "base" or r.b in ctx.tracks)
    ]


def rule_hits(ctx: Context) -> dict[int, tuple[list[Hit], list[Hit]]]:
    """Rule index -> (far hits, grounded hits) of every plain rule."""
    return {i: _rule_hits(ctx, i, rule) for i, rule in _plain_rules(ctx)}


def _rule_hits(ctx: Context, i: int, rule) -> tuple[list[Hit], list[Hit]]:
    """The rule's timeline (a pair's merged times, for the base A's own), its intervals flagged
    at once; only those where A may be out of the base area are walked one by one."""
    base = rule.b == "base"
    limit = rule.max_m - ctx.rules.tracking_margin_m * (1 if base else 2)
    t, pa, pb = _rule_rows(ctx, rule)  # (M,), (3, M), (3, M)
    # Distance is convex on each interval: below the limit at both ends means below it on
    # every piece; with B airborne at both ends (z linear) B is airborne throughout.
    sq = pa - pb
    sq *= sq
    d = np.sqrt(sq[0] + sq[1] + sq[2])  # np.linalg.norm of the rows, the same sum in order
    may_far = np.maximum(d[:-1], d[1:]) > limit
    zb = pb[2]
    flagged = may_far if base else may_far | (np.minimum(zb[:-1], zb[1:]) <= AIRBORNE_EPS_M)
    a_up = np.maximum(pa[2, :-1], pa[2, 1:]) > AIRBORNE_EPS_M
    ks = (flagged & a_up).nonzero()[0]
    if len(ks) == 0:  # the usual case: nothing to walk
        return [], []
    ks = ks[~_inside_base(ctx, pa[:, ks], pa[:, ks + 1])]
    far, grounded = [], []
    for k in ks:
        seg = (t[k], t[k + 1], pa[:, k], pa[:, k + 1], pb[:, k], pb[:, k + 1])
        for w in out_pieces(ctx, pa[:, k], pa[:, k + 1]):
            far.extend(_far_hits((i, "far"), rule, seg, w, limit))
            if not base:
                g = _grounded_hit((i, "ground"), rule, seg, w)
                if g is not None:
                    grounded.append(g)
    return far, grounded


def _rule_rows(ctx: Context, rule) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, A's positions, B's) on the rule's timeline, positions as rows (3, M): the base's
    (broadcast), A's own times for a base rule, else the pair's (Context.pair_timeline)."""
    if rule.b == "base":
        t = ctx.tracks[rule.a].t
        pa = ctx.position_rows(rule.a)[
            :, ctx.breakpoint_index(rule.a)
        ]  # = at(t), interpolated once
        return t, pa, np.broadcast_to(ctx.base_xyz[:, None], pa.shape)
    ta, tb = ctx.tracks[rule.a], ctx.tracks[rule.b]
    if ctx.own_pair_union(rule.a, rule.b):
        t, pa, pb = ctx.pair_timeline(rule.a, rule.b)
        return t, pa.T, pb.T
    m = ctx.pair_mask(rule.a, rule.b)
    return ctx.breakpoints[m], ctx.position_rows(ta.uav)[:, m], ctx.position_rows(tb.uav)[:, m]


_INSIDE_M = 1e-3  # both ends this far inside the base area: no out piece, by far more than rounding


def _inside_base(ctx: Context, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Intervals (their ends as rows (3, K)) wholly inside the shrunk base area (a disc is convex), where out_pieces finds
    nothing: the root below 0 is at least _INSIDE_M / (2 r) away."""
    radius = max(0.0, ctx.rules.base_area_radius_m - ctx.rules.tracking_margin_m) - _INSIDE_M
    if radius <= 0.0:
        return np.zeros(len(p0), dtype=bool)
    c = ctx.base_xy
    d0 = np.hypot(p0[0] - c[0], p0[1] - c[1])
    d1 = np.hypot(p1[0] - c[0], p1[1] - c[1])
    return (d0 <= radius) & (d1 <= radius)


def _diagnostics(ctx: Context, rule, far: list[Hit], grounded: list[Hit]) -> list[Diagnostic]:
    base = rule.b == "base"
    tighten = ctx.rules.tracking_margin_m * (1 if base else 2)
    limit = rule.max_m - tighten
    b_name = "the base" if base else rule.b

    def describe(h: Hit, w) -> str:
        return (
            f"link {rule.a} -- {b_name} is {h.value:.1f} m at t = {h.t_worst:.1f} s "
            f"(window {w[0]:.1f}-{w[1]:.1f} s), limit {fmt_m(rule.max_m)} "
            f"({fmt_m(limit)} planned with the {fmt_m(tighten)} tracking margin)"
        )

    hint = (
        f"keep {rule.a} within {fmt_m(limit)} of the base"
        if base
        else f"let {rule.b} follow with `relay {rule.a} ...` or station it nearer {rule.a}'s work"
    )
    out = diagnostics_from_hits(
        "CRF-E401", far, ctx, span=rule.span, limit=limit, describe=describe, hint=hint
    )
    for item in _grounded_items(grounded, rule, ctx, span=rule.span):
        out.append(item)
    return out


def _far_hits(key, rule, seg, w, limit) -> list[Hit]:
    t0, t1, pa0, pa1, pb0, pb1 = seg
    d0 = (pa0 - pb0) + w[0] * ((pa1 - pb1) - (pa0 - pb0))
    d1 = (pa0 - pb0) + w[1] * ((pa1 - pb1) - (pa0 - pb0))
    n0, n1 = float(np.linalg.norm(d0)), float(np.linalg.norm(d1))
    if max(n0, n1) <= limit:
        return []
    roots = roots_at_distance(d0, d1 - d0, limit)  # distance <= limit between the roots
    if roots is None:
        parts = [(0.0, 1.0)]
    else:
        parts = [(0.0, min(1.0, roots[0])), (max(0.0, roots[1]), 1.0)]
    hits = []
    dt = t1 - t0
    for u_lo, u_hi in parts:
        if u_hi < u_lo:
            continue
        ends = [
            (u_lo, float(np.linalg.norm(d0 + u_lo * (d1 - d0)))),
            (u_hi, float(np.linalg.norm(d0 + u_hi * (d1 - d0)))),
        ]
        u, val = max(ends, key=lambda e: e[1])
        if val <= limit:
            continue
        s = lambda uu: w[0] + uu * (w[1] - w[0])  # noqa: E731
        sw = s(u)
        hits.append(
            Hit(
                key=key,
                t_lo=t0 + s(u_lo) * dt,
                t_hi=t0 + s(u_hi) * dt,
                t_worst=t0 + sw * dt,
                value=val,
                badness=val,
                positions={
                    rule.a: pos(pa0 + sw * (pa1 - pa0)),
                    **({} if rule.b == "base" else {rule.b: pos(pb0 + sw * (pb1 - pb0))}),
                },
                uav=rule.a,
                info={"rule_limit_m": rule.max_m},
            )
        )
    return hits


def _grounded_hit(key, rule, seg, w) -> Hit | None:
    """B on the ground (z = 0) for a part of positive length of A's out piece w."""
    t0, t1, pa0, pa1, pb0, pb1 = seg
    g = linear_violation(pb0[2], pb1[2], ">=", AIRBORNE_EPS_M, tol=0.0)  # where z_b < eps
    both = intersect(g, w) if g is not None else None
    if both is None or both[1] - both[0] <= 1e-9:
        return None
    dt = t1 - t0
    s = both[0]
    return Hit(
        key=key,
        t_lo=t0 + both[0] * dt,
        t_hi=t0 + both[1] * dt,
        t_worst=t0 + s * dt,
        value=0.0,
        badness=-(t0 + s * dt),
        positions={rule.a: pos(pa0 + s * (pa1 - pa0)), rule.b: pos(pb0 + s * (pb1 - pb0))},
        uav=rule.a,
    )


def _grounded_items(hits, rule, ctx, span) -> list[Diagnostic]:
    return grounded_diagnostics(
        hits,
        ctx,
        rule.a,
        f"{rule.b}, which it depends on (link {rule.a} -- {rule.b}), is on the ground",
        rule.b,
        span,
        f"take {rule.b} off before {rule.a} leaves the base area and land it after {rule.a} "
        "is back",
    )
