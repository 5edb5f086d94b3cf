"""CRF-E302: separation between airborne UAVs, exact closed-form minimum on every merged interval."""

from __future__ import annotations

from itertools import combinations

import numpy as np

from dsl.diagnostics import Diagnostic
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import AIRBORNE_EPS_M, Context, airborne_on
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
    for (a, b), blocks in candidate_pairs(ctx, limit).items():
        hits.extend(_pair_hits(ctx, a, b, limit, blocks))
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


# Sweep-and-prune: the timeline cut into blocks, a box per UAV and block (its positions at the
# block's ends and its waypoints inside); a pair is examined only on the blocks where both are
# airborne and their boxes are within the limit. A pruned interval is farther apart than the
# limit along some axis by more than _PRUNE_SLACK_M, so the exact test could not flag it.
_BLOCKS = 256
_PRUNE_SLACK_M = 1e-6
_FEW_UAVS = 4


def block_boxes(ctx: Context, n_blocks: int = _BLOCKS):
    """(edges (B+1,), names, lo (U, B, 3), hi (U, B, 3)): every UAV's box on each time block."""
    names = list(ctx.tracks)
    t_min = min(float(a.t[0]) for a in ctx.tracks.values())
    t_max = max(float(a.t[-1]) for a in ctx.tracks.values())
    n = max(1, min(n_blocks, len(ctx.breakpoints) // 4))
    edges = np.linspace(t_min, t_max, n + 1) if t_max > t_min else np.array([t_min, t_min + 1.0])
    n = len(edges) - 1
    lo = np.empty((len(names), n, 3))
    hi = np.empty((len(names), n, 3))
    for i, u in enumerate(names):
        a = ctx.tracks[u]
        at = a.at(edges)
        lo[i] = np.minimum(at[:-1], at[1:])
        hi[i] = np.maximum(at[:-1], at[1:])
        for side in ("left", "right"):
            k = np.clip(np.searchsorted(edges, a.t, side=side) - 1, 0, n - 1)
            np.minimum.at(lo[i], k, a.p)
            np.maximum.at(hi[i], k, a.p)
    return edges, names, lo, hi


def candidate_pairs(ctx: Context, limit: float) -> dict[tuple[str, str], tuple]:
    """Pairs (a, b) in combinations order that may come within `limit` while both airborne, each
    with (block edges, candidate block mask)."""
    if len(ctx.tracks) < 2:
        return {}
    if len(ctx.tracks) <= _FEW_UAVS:  # a few pairs: their whole timelines cost less than boxes
        return {pair: None for pair in combinations(ctx.tracks, 2)}
    edges, names, lo, hi = block_boxes(ctx)
    up = hi[:, :, 2] > AIRBORNE_EPS_M  # (U, B)
    out = {}
    reach = limit + _PRUNE_SLACK_M
    for i in range(len(names) - 1):
        gap = np.maximum(lo[i + 1 :] - hi[i], lo[i] - hi[i + 1 :])  # (U-i-1, B, 3)
        near = np.all(gap <= reach, axis=2) & up[i + 1 :] & up[i]
        for j in np.nonzero(near.any(axis=1))[0]:
            out[(names[i], names[i + 1 + j])] = (edges, near[j])
    return out


def _pair_hits(ctx: Context, a: str, b: str, limit: float, blocks=None) -> list[Hit]:
    ta, tb = ctx.tracks[a], ctx.tracks[b]
    # Cheap reject: the two tracks' bounding boxes are farther apart than the limit.
    lo = np.maximum(ta.p.min(axis=0), tb.p.min(axis=0))
    hi = np.minimum(ta.p.max(axis=0), tb.p.max(axis=0))
    if np.any(lo - hi > limit):
        return []
    t = np.union1d(ta.t, tb.t)
    if len(t) < 2:
        return []
    if blocks is not None:  # only the intervals that meet a candidate block
        edges, mask = blocks
        n = len(mask)
        first = np.clip(np.searchsorted(edges, t[:-1], side="right") - 1, 0, n - 1)
        last = np.clip(np.searchsorted(edges, t[1:], side="left") - 1, 0, n - 1)
        cum = np.concatenate([[0], np.cumsum(mask)])
        sel = np.nonzero(cum[last + 1] - cum[first] > 0)[0]
    else:
        sel = np.arange(len(t) - 1)
    if len(sel) == 0:
        return []
    t0s, t1s = t[sel], t[sel + 1]
    need = np.union1d(sel, sel + 1)  # each time interpolated once
    pa, pb = ta.at(t[need]), tb.at(t[need])
    i0 = np.searchsorted(need, sel)
    pa0, pa1, pb0, pb1 = pa[i0], pa[i0 + 1], pb[i0], pb[i0 + 1]
    both = airborne_on(pa0[:, 2], pa1[:, 2]) & airborne_on(pb0[:, 2], pb1[:, 2])
    d0 = (pa0 - pb0)[both]
    dd = (pa1 - pb1)[both] - d0
    dist, s = closest_approach(d0, dd)
    bad = np.nonzero(dist < limit)[0]
    idx = np.nonzero(both)[0][bad]
    hits = []
    for j, k in zip(bad, idx, strict=True):
        t0, t1 = float(t0s[k]), float(t1s[k])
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
                    a: pos(pa0[k] + sj * (pa1[k] - pa0[k])),
                    b: pos(pb0[k] + sj * (pb1[k] - pb0[k])),
                },
                uav=blame,
            )
        )
    return hits
