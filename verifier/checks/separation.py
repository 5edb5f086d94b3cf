"""CRF-E302: separation between airborne UAVs, exact closed-form minimum on every merged interval."""

from __future__ import annotations

from itertools import combinations

import numpy as np

from dsl.diagnostics import Diagnostic
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import Context, airborne_on
from verifier.geometry.exact import closest_approach, roots_at_distance

CODES = ("CRF-E302",)


def separation_limit_m(rules) -> float:
    """The larger of the stated separation and the collision distance, plus 2 x tracking margin."""
    collision = 2.0 * rules.airframe_radius_m
    return max(rules.separation_m, collision) + 2.0 * rules.tracking_margin_m


def check(ctx: Context) -> list[Diagnostic]:
    """Every pair of UAVs, on every interval where both are airborne."""
    rules = ctx.rules
    limit = separation_limit_m(rules)
    hits: list[Hit] = []
    for a, b in combinations(ctx.tracks, 2):
        hits.extend(_pair_hits(ctx, a, b, limit))
    stated = max(rules.separation_m, 2.0 * rules.airframe_radius_m)

    def describe(h: Hit, w) -> str:
        a, b = h.key
        return (
            f"{a} and {b} are {h.value:.1f} m apart at t = {h.t_worst:.1f} s "
            f"(window {w[0]:.1f}-{w[1]:.1f} s), limit {fmt_m(limit)} "
            f"({fmt_m(stated)} separation with the {fmt_m(2 * rules.tracking_margin_m)} "
            f"tracking margin)"
        )

    return diagnostics_from_hits(
        "CRF-E302",
        hits,
        ctx,
        span=rules.separation_span,
        limit=limit,
        describe=describe,
        hint="separate them in altitude or in time (start one task after the other)",
    )


def _pair_hits(ctx: Context, a: str, b: str, limit: float) -> list[Hit]:
    ta, tb = ctx.tracks[a], ctx.tracks[b]
    # Cheap reject: the two tracks' bounding boxes are farther apart than the limit.
    lo = np.maximum(ta.p.min(axis=0), tb.p.min(axis=0))
    hi = np.minimum(ta.p.max(axis=0), tb.p.max(axis=0))
    if np.any(lo - hi > limit):
        return []
    t, pa, pb = ctx.pair_timeline(a, b)
    if len(t) < 2:
        return []
    both = airborne_on(pa[:-1, 2], pa[1:, 2]) & airborne_on(pb[:-1, 2], pb[1:, 2])
    d0 = (pa[:-1] - pb[:-1])[both]
    dd = (pa[1:] - pb[1:])[both] - d0
    dist, s = closest_approach(d0, dd)
    bad = np.nonzero(dist < limit)[0]
    idx = np.nonzero(both)[0][bad]
    hits = []
    for j, k in zip(bad, idx, strict=True):
        t0, t1 = float(t[k]), float(t[k + 1])
        roots = roots_at_distance(d0[j], dd[j], limit)
        s_lo, s_hi = (0.0, 1.0) if roots is None else (max(0.0, roots[0]), min(1.0, roots[1]))
        sj = float(s[j])
        tw = t0 + sj * (t1 - t0)
        blame = b if ctx.tracks[b].waypoint_at(tw).action in ("relay", "station") else a
        hits.append(
            Hit(
                key=(a, b),
                t_lo=t0 + s_lo * (t1 - t0),
                t_hi=t0 + s_hi * (t1 - t0),
                t_worst=tw,
                value=float(dist[j]),
                badness=-float(dist[j]),
                positions={
                    a: pos(pa[k] + sj * (pa[k + 1] - pa[k])),
                    b: pos(pb[k] + sj * (pb[k + 1] - pb[k])),
                },
                uav=blame,
            )
        )
    return hits
