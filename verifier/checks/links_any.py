"""CRF-E401 for rule 3 with several relays: whenever A is airborne outside the base area, some
relay of the mission is airborne and within the limit (tightened by 6 m). Exact per interval of
the merged timeline of A and every relay: where relay j is airborne (z linear) and within the
limit (distance convex) is one interval, so the violation is A's out pieces minus their union;
where no relay is airborne at all it is said as a grounded-relay finding."""

from __future__ import annotations

import itertools

import numpy as np

from dsl.diagnostics import Counterexample, Diagnostic, Related
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, merge_hits, pos
from verifier.checks.context import AIRBORNE_EPS_M, Context
from verifier.geometry.exact import (
    intersect,
    linear_violation,
    outside_disc_pieces,
    roots_at_distance,
)

MIN_WINDOW_S = 1e-9  # a violation shorter than this is a touch at a window's edge, not a finding


def out_pieces(ctx: Context, pa0, pa1) -> list[tuple[float, float]]:
    """Where A is airborne outside the base area on one interval (the base area shrunk by the
    tracking margin, so a UAV planned just inside it counts as out)."""
    up = linear_violation(pa0[2], pa1[2], "<=", AIRBORNE_EPS_M, tol=0.0)
    if up is None:
        return []
    radius = max(0.0, ctx.rules.base_area_radius_m - ctx.rules.tracking_margin_m)
    pieces = []
    for piece in outside_disc_pieces(pa0, pa1, ctx.base_xy, radius):
        w = intersect(up, piece)
        if w is not None and w[1] - w[0] > 1e-12:
            pieces.append(w)
    return pieces


def check_any(ctx: Context, i: int, rule) -> list[Diagnostic]:
    """Rule `rule` (b == ANY_RELAY) over the merged timeline of its UAV and the relays."""
    relays = [r for r in rule.any_of if r in ctx.tracks]  # one without a track never flies
    limit = rule.max_m - 2 * ctx.rules.tracking_margin_m
    t = np.unique(np.concatenate([ctx.tracks[u].t for u in [rule.a, *relays]]))
    pa = ctx.tracks[rule.a].at(t)
    pr = [ctx.tracks[r].at(t) for r in relays]
    served = np.zeros(len(t) - 1, dtype=bool)  # some relay airborne and near on the whole interval
    for p in pr:
        d = np.linalg.norm(pa - p, axis=1)
        up = np.minimum(p[:-1, 2], p[1:, 2]) > AIRBORNE_EPS_M  # z linear: up at both ends = up
        served |= up & (np.maximum(d[:-1], d[1:]) <= limit)  # convex: near at both ends = near
    a_up = np.maximum(pa[:-1, 2], pa[1:, 2]) > AIRBORNE_EPS_M
    far, grounded = [], []
    for k in np.nonzero(a_up & ~served)[0]:
        ends = [(r, p[k], p[k + 1]) for r, p in zip(relays, pr, strict=True)]
        seg = _Seg(t[k], t[k + 1], pa[k], pa[k + 1], ends)
        for w in out_pieces(ctx, pa[k], pa[k + 1]):
            for piece in _minus(w, [seg.covered(j, limit) for j in range(len(relays))]):
                for part, up in _split(piece, [seg.airborne(j) for j in range(len(relays))]):
                    if (part[1] - part[0]) * (seg.t1 - seg.t0) <= MIN_WINDOW_S:
                        continue
                    if up:
                        far.append(_far_hit((i, "far"), rule, seg, part))
                    else:
                        grounded.append(_grounded_hit((i, "ground"), rule, seg, part))
    return _far_items(far, rule, ctx, limit) + _grounded_items(grounded, rule, ctx)


class _Seg:
    """One interval of the merged timeline: A and every relay move linearly on s in [0, 1]."""

    def __init__(self, t0, t1, pa0, pa1, relays) -> None:
        self.t0, self.t1, self.pa0, self.pa1, self.relays = t0, t1, pa0, pa1, relays

    def time(self, s: float) -> float:
        return self.t0 + s * (self.t1 - self.t0)

    def a_at(self, s: float) -> np.ndarray:
        return self.pa0 + s * (self.pa1 - self.pa0)

    def relay_at(self, j: int, s: float) -> np.ndarray:
        _, p0, p1 = self.relays[j]
        return p0 + s * (p1 - p0)

    def rel(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """A minus relay j: d0 + s dd."""
        _, p0, p1 = self.relays[j]
        d0 = self.pa0 - p0
        return d0, (self.pa1 - p1) - d0

    def airborne(self, j: int) -> tuple[float, float] | None:
        """Where relay j is airborne (z > 0 up to the plans' rounding) on s in [0, 1]."""
        _, p0, p1 = self.relays[j]
        down = linear_violation(p0[2], p1[2], ">=", AIRBORNE_EPS_M, tol=0.0)  # where z < eps
        if down is None:
            return (0.0, 1.0)
        if down[0] <= 0.0 and down[1] >= 1.0:
            return None
        return (0.0, down[0]) if down[0] > 0.0 else (down[1], 1.0)

    def near(self, j: int, limit: float) -> tuple[float, float] | None:
        """Where A is within `limit` of relay j (distance convex in s: one interval)."""
        d0, dd = self.rel(j)
        if float(dd @ dd) <= 0.0:
            return (0.0, 1.0) if float(np.linalg.norm(d0)) <= limit else None
        roots = roots_at_distance(d0, dd, limit)
        return None if roots is None else intersect((0.0, 1.0), (roots[0], roots[1]))

    def covered(self, j: int, limit: float) -> tuple[float, float] | None:
        air = self.airborne(j)
        return None if air is None else intersect(self.near(j, limit), air)


def _minus(w: tuple[float, float], holes) -> list[tuple[float, float]]:
    """The closed interval w minus a union of closed intervals (None entries ignored)."""
    pieces = [w]
    for h in sorted(x for x in holes if x is not None):
        nxt = []
        for lo, hi in pieces:
            if h[1] <= lo or h[0] >= hi:
                nxt.append((lo, hi))
                continue
            if h[0] > lo:
                nxt.append((lo, h[0]))
            if h[1] < hi:
                nxt.append((h[1], hi))
        pieces = nxt
    return [p for p in pieces if p[1] > p[0]]


def _split(piece, airs) -> list[tuple[tuple[float, float], bool]]:
    """The piece cut where relays take off or land: (part, some relay airborne on it)."""
    cuts = sorted(
        {piece[0], piece[1], *(e for a in airs if a for e in a if piece[0] < e < piece[1])}
    )
    out = []
    for lo, hi in itertools.pairwise(cuts):
        mid = (lo + hi) / 2
        up = any(a is not None and a[0] <= mid <= a[1] for a in airs)
        if out and out[-1][1] == up:
            out[-1] = ((out[-1][0][0], hi), up)
        else:
            out.append(((lo, hi), up))
    return out


def _nearest(seg: _Seg, s: float) -> tuple[float, int] | None:
    """The nearest relay airborne at s: (distance, index), or None when none is."""
    best = None
    for j in range(len(seg.relays)):
        air = seg.airborne(j)
        if air is None or not air[0] <= s <= air[1]:
            continue
        d = float(np.linalg.norm(seg.a_at(s) - seg.relay_at(j, s)))
        if best is None or d < best[0]:
            best = (d, j)
    return best


def _worst(seg: _Seg, part) -> tuple[float, float, int]:
    """The instant of the part where the nearest airborne relay is farthest: between the points
    where two relays are equally near (and where one takes off or lands) the nearest is one
    relay, whose distance is convex, so its maximum is at such a point or an end: exact."""
    cands = {part[0], part[1]}
    n = len(seg.relays)
    for j in range(n):
        air = seg.airborne(j)
        cands.update(e for e in (air or ()) if part[0] < e < part[1])
    for i, j in itertools.combinations(range(n), 2):
        cands.update(s for s in _equal_distance(seg, i, j) if part[0] < s < part[1])
    best = None
    for s in sorted(cands):
        near = _nearest(seg, s)
        if near is not None and (best is None or near[0] > best[0]):
            best = (near[0], s, near[1])
    assert best is not None  # the part has an airborne relay throughout
    return best


def _equal_distance(seg: _Seg, i: int, j: int) -> list[float]:
    """The s where A is as far from relay i as from relay j (|di|^2 - |dj|^2, a quadratic)."""
    (a0, ad), (b0, bd) = seg.rel(i), seg.rel(j)
    qa, qb, qc = ad @ ad - bd @ bd, 2 * (a0 @ ad - b0 @ bd), a0 @ a0 - b0 @ b0
    if abs(qa) < 1e-12:
        return [] if abs(qb) < 1e-12 else [float(-qc / qb)]
    disc = qb * qb - 4 * qa * qc
    if disc < 0:
        return []
    sq = float(np.sqrt(disc))
    return [float((-qb - sq) / (2 * qa)), float((-qb + sq) / (2 * qa))]


def _far_hit(key, rule, seg: _Seg, part) -> Hit:
    value, s, j = _worst(seg, part)
    relay = seg.relays[j][0]
    return Hit(
        key=key,
        t_lo=seg.time(part[0]),
        t_hi=seg.time(part[1]),
        t_worst=seg.time(s),
        value=value,
        badness=value,
        positions=_positions(rule, seg, s),
        uav=rule.a,
        info={"rule_limit_m": rule.max_m, "nearest_relay": relay},
    )


def _positions(rule, seg: _Seg, s: float) -> dict:
    """The UAV and every relay at s: each could meet the rule (so a finding involves each)."""
    relays = {r: pos(seg.relay_at(j, s)) for j, (r, _, _) in enumerate(seg.relays)}
    return {rule.a: pos(seg.a_at(s)), **relays}


def _grounded_hit(key, rule, seg: _Seg, part) -> Hit:
    s = part[0]
    return Hit(
        key=key,
        t_lo=seg.time(part[0]),
        t_hi=seg.time(part[1]),
        t_worst=seg.time(s),
        value=0.0,
        badness=-seg.time(s),
        positions=_positions(rule, seg, s),
        uav=rule.a,
    )


def _far_items(hits, rule, ctx: Context, limit: float) -> list[Diagnostic]:
    tighten = 2 * ctx.rules.tracking_margin_m

    def describe(h: Hit, w) -> str:
        return (
            f"{rule.text}: the nearest airborne relay, {h.info['nearest_relay']}, is "
            f"{h.value:.1f} m away at t = {h.t_worst:.1f} s (window {w[0]:.1f}-{w[1]:.1f} s), "
            f"limit {fmt_m(rule.max_m)} ({fmt_m(limit)} planned with the {fmt_m(tighten)} "
            "tracking margin)"
        )

    hint = f"let a relay follow {rule.a} with `relay {rule.a} ...` or station one nearer its work"
    return diagnostics_from_hits(
        "CRF-E401", hits, ctx, span=rule.span, limit=limit, describe=describe, hint=hint
    )


def _grounded_items(hits, rule, ctx: Context) -> list[Diagnostic]:
    names = ", ".join(rule.any_of)
    return grounded_diagnostics(
        hits,
        ctx,
        rule.a,
        f"no relay it may depend on ({names}; {rule.text}) is airborne",
        names,
        rule.span,
        f"keep a relay airborne from before {rule.a} leaves the base area until it is back",
    )


def grounded_diagnostics(hits, ctx: Context, uav: str, why: str, grounded: str, span, hint):
    """One CRF-E401 per merged window where `uav` is out while what it depends on (`why`,
    the end of the message) is not airborne."""
    out = []
    for h, w, more in merge_hits(hits):
        msg = (
            f"{uav} is out (airborne outside the base area) at t = {h.t_worst:.1f} s "
            f"(window {w[0]:.1f}-{w[1]:.1f} s) while {why}"
        )
        if more:
            msg += f" ({more} more windows not shown)"
        rspan = ctx.tracks[uav].span_at(h.t_worst)
        related = (Related(f"{uav} is out here", rspan),) if rspan is not None else ()
        cex = Counterexample(
            t_s=h.t_worst,
            window_s=w,
            positions=h.positions,
            value=0.0,
            limit=None,
            extra={"grounded": grounded},
        )
        out.append(Diagnostic("CRF-E401", msg, span, related, hint, cex))
    return out
