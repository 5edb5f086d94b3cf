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
    pairs = candidate_pairs(ctx, limit)
    if len(ctx.tracks) <= _FEW_UAVS:  # every pair, all in one numpy pass
        hits = few_pairs_hits(ctx, list(pairs), limit)
    else:
        hits = [h for (a, b), bl in pairs.items() for h in _pair_hits(ctx, a, b, limit, bl)]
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
    d0, dd, dist, s, bad, idx = _closest(pa0, pa1, pb0, pb1, limit)
    ends = (pa0, pa1, pb0, pb1)
    return [
        _hit(ctx, (a, b), t0s[k], t1s[k], [e[k] for e in ends], d0[j], dd[j], dist[j], s[j], limit)
        for j, k in zip(bad, idx, strict=True)
    ]


def few_pairs_hits(ctx: Context, pairs: list, limit: float) -> list[Hit]:
    """`_pair_hits` of every pair over its whole timeline, all pairs in one numpy pass: each
    pair's times are the merged breakpoints it owns, its positions the UAVs' positions there
    (interpolated once per UAV), so intervals, floats and hits are the same, in pair order.
    Only the pair intervals that meet a block of breakpoints where the two boxes come within
    the limit are examined (distance only: airborne is tested on the whole interval after)."""
    names = list(ctx.tracks)
    if len(pairs) == 0 or len(ctx.breakpoints) < 2:
        return []
    rows = ctx.all_position_rows()  # (U, 3, N)
    ia = np.array([names.index(a) for a, _ in pairs])
    ib = np.array([names.index(b) for _, b in pairs])
    near = near_blocks(rows, ia, ib, limit + _PRUNE_SLACK_M)  # (pairs, blocks)
    if not _near_blocks_approach(rows, ia, ib, near, limit + _PRUNE_SLACK_M):
        return []
    owner, i0, i1 = block_pair_intervals(ctx.members[ia] | ctx.members[ib], near)
    if len(owner) == 0:
        return []
    at = rows.transpose(0, 2, 1)  # (U, N, 3), a view
    ua, ub = ia[owner], ib[owner]
    pa0, pa1, pb0, pb1 = at[ua, i0], at[ua, i1], at[ub, i0], at[ub, i1]
    d0, dd, dist, s, bad, idx = _closest(pa0, pa1, pb0, pb1, limit)
    t, ends = ctx.breakpoints, (pa0, pa1, pb0, pb1)
    return [
        _hit(ctx, pairs[owner[k]], t[i0[k]], t[i1[k]], [e[k] for e in ends], d0[j], dd[j],
             dist[j], s[j], limit)
        for j, k in zip(bad, idx, strict=True)
    ]  # fmt: skip


def _near_blocks_approach(rows: np.ndarray, ia, ib, near: np.ndarray, reach: float) -> bool:
    """Whether the two UAVs of a pair come within `reach` on some merged interval of its near
    blocks (airborne or not). A pair interval's closest approach is the least of its merged
    intervals' (both UAVs move linearly across them; their positions there are interpolated,
    exact to rounding far below _PRUNE_SLACK_M), and lies in a near block (there the two
    boxes are within the limit); so when this is False no pair interval is below the limit,
    and the pair intervals are not built (the usual case of a plan that keeps separation)."""
    q, b = near.nonzero()
    if len(q) == 0:
        return False
    n = rows.shape[2]
    m = (b[:, None] * _FEW_BLOCK + np.arange(_FEW_BLOCK)).ravel()
    pair = q.repeat(_FEW_BLOCK)
    inside = m < n - 1
    m, pair = m[inside], pair[inside]
    at = rows.transpose(0, 2, 1)  # (U, N, 3)
    ua, ub = ia[pair], ib[pair]
    d0 = at[ua, m] - at[ub, m]
    dist, _ = closest_approach(d0, at[ua, m + 1] - at[ub, m + 1] - d0)
    return bool(np.logical_or.reduce(dist <= reach))


def _closest(pa0, pa1, pb0, pb1, limit: float):
    """On intervals where both UAVs are airborne, their closest approach (relative start d0,
    relative motion dd, distance, parameter s); `bad` indexes those below the limit, `idx`
    the same intervals among all given."""
    both = airborne_on(pa0[:, 2], pa1[:, 2]) & airborne_on(pb0[:, 2], pb1[:, 2])
    d0 = (pa0 - pb0)[both]
    dd = (pa1 - pb1)[both] - d0
    dist, s = closest_approach(d0, dd)
    bad = (dist < limit).nonzero()[0]
    return d0, dd, dist, s, bad, both.nonzero()[0][bad]


def block_pair_intervals(member: np.ndarray, near: np.ndarray):
    """(owner, i0, i1): the intervals of each pair's own timeline (its member breakpoints,
    (P, N)) that contain a merged interval of a near block (near (P, B), blocks of _FEW_BLOCK
    merged intervals), in pair then time order. The members of all pairs in one sorted array
    (pair k's shifted by k N); a block's merged intervals m0..m1 lie in the consecutive pair
    intervals from the last member at or before m0 (or the pair's first, if none) to the last
    at or before m1 (less one where no member of the pair follows it)."""
    n = member.shape[1]
    flat = member.ravel().nonzero()[0]  # k n + breakpoint index, pair-major
    q, b = near.nonzero()
    empty = np.zeros(0, dtype=np.intp)
    if len(q) == 0 or len(flat) < 2:
        return empty, empty, empty
    base = q * n
    m0 = b * _FEW_BLOCK
    m1 = np.minimum(m0 + _FEW_BLOCK, n - 1) - 1
    j0 = flat.searchsorted(base + m0, side="right") - 1
    j0 += (j0 < 0) | (flat[np.maximum(j0, 0)] < base)  # none of the pair's at or before m0
    j1 = flat.searchsorted(base + m1, side="right") - 1
    nxt = np.minimum(j1 + 1, len(flat) - 1)
    j1 -= (j1 + 1 >= len(flat)) | (flat[nxt] >= base + n)  # no member of the pair after j1
    runs = j1 - j0 + 1
    ok = runs > 0
    if not np.logical_or.reduce(ok):
        return empty, empty, empty
    j0, runs = j0[ok], runs[ok]
    # every j of the runs j0..j1, each once: the runs follow one another in pair and time
    # order, and neighbouring blocks of a pair may share one j, so the js never go back
    first = (j0 - runs.cumsum() + runs).repeat(runs)
    js = first + np.arange(len(first))
    js = js[np.concatenate(([True], js[1:] != js[:-1]))]
    owner = flat[js] // n
    return owner, flat[js] - owner * n, flat[js + 1] - owner * n


_FEW_BLOCK = 32  # merged breakpoints per block of the few-UAV broad phase


def near_blocks(rows: np.ndarray, ia, ib, reach: float) -> np.ndarray:
    """(pairs, blocks of _FEW_BLOCK merged intervals): whether the boxes of UAVs ia[k] and ib[k]
    on the block (rows (U, 3, N): their positions at the block's breakpoints, and the next
    block's first, as each moves linearly between breakpoints) are within `reach` along
    every axis."""
    n = rows.shape[2]
    starts = np.arange(0, n - 1, _FEW_BLOCK)
    closing = rows[:, :, np.minimum(starts + _FEW_BLOCK, n - 1)]  # the next block's first point
    lo = np.minimum(np.minimum.reduceat(rows, starts, axis=2), closing)  # (U, 3, B)
    hi = np.maximum(np.maximum.reduceat(rows, starts, axis=2), closing)
    gap = np.maximum(lo[ib] - hi[ia], lo[ia] - hi[ib])  # (pairs, 3, B)
    return np.logical_and.reduce(gap <= reach, axis=1)


def _hit(ctx: Context, key, t0, t1, ends, d0, dd, dist, s, limit: float) -> Hit:
    """One flagged interval: its window (the roots at the limit), worst instant and blame."""
    a, b = key
    pa0, pa1, pb0, pb1 = ends
    t0, t1 = float(t0), float(t1)
    roots = roots_at_distance(d0, dd, limit)
    s_lo, s_hi = (0.0, 1.0) if roots is None else (max(0.0, roots[0]), min(1.0, roots[1]))
    sj = float(s)
    tw = t0 + sj * (t1 - t0)
    blame = b if ctx.tracks[b].waypoint_at(tw).action in ("relay", "station") else a
    return Hit(
        key=(a, b),
        t_lo=t0 + s_lo * (t1 - t0),
        t_hi=t0 + s_hi * (t1 - t0),
        t_worst=tw,
        value=float(dist),
        badness=-float(dist),
        positions={a: pos(pa0 + sj * (pa1 - pa0)), b: pos(pb0 + sj * (pb1 - pb0))},
        uav=blame,
    )
