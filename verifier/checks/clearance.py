"""CRF-E301: clearance from known obstacle solids, exact (segment vs box / vertical cylinder)."""

from __future__ import annotations

import numpy as np

from dsl.diagnostics import Diagnostic
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import Context
from verifier.geometry.exact import (
    _to_local,
    local_distance,
    segments_near_box,
    segments_solid_distance,
    solid_aabb,
    solid_params,
    sublevel_intervals,
)

CODES = ("CRF-E301",)
# A segment farther than limit + this from the solid's grown box is not examined further.
_SLACK_M = 1e-6


def clearance_limit_m(rules) -> float:
    """Planned centre to obstacle: clearance + airframe radius + tracking margin."""
    return rules.clearance_m + rules.airframe_radius_m + rules.tracking_margin_m


def all_segments(ctx: Context):
    """Every UAV's segments stacked: (uav index array, names, t0, t1, p0, p1)."""
    names = list(ctx.tracks)
    parts = [ctx.segments(u) for u in names]
    idx = np.concatenate([np.full(len(p[0]), i) for i, p in enumerate(parts)]) if parts else []
    cat = [np.concatenate([p[j] for p in parts]) for j in range(4)] if parts else [np.zeros(0)] * 4
    return np.asarray(idx, dtype=int), names, *cat


def check(ctx: Context) -> list[Diagnostic]:
    """Every segment of every UAV against every known obstacle: distance >= limit."""
    rules = ctx.rules
    limit = clearance_limit_m(rules)
    obstacles = ctx.scene.known_obstacles() if ctx.scene is not None else ()
    idx, names, t0, t1, p0, p1 = all_segments(ctx)
    if len(t0) == 0:
        return []
    seg_lo, seg_hi = np.minimum(p0, p1), np.maximum(p0, p1)
    hits: list[Hit] = []
    solids = [ob.solid() for ob in obstacles]
    if not solids:
        return []
    # Every segment's box against every obstacle's grown box at once (segments x obstacles),
    # one axis at a time: numpy's reduction over a length-3 axis costs more than the compares.
    boxes = np.array([solid_aabb(solid, limit) for solid in solids])
    overlap = np.ones((len(p0), len(solids)), dtype=bool)
    for d in range(3):
        overlap &= seg_hi[:, d, None] >= boxes[None, :, 0, d]
        overlap &= seg_lo[:, d, None] <= boxes[None, :, 1, d]
    for m in np.nonzero(overlap.any(axis=0))[0]:
        ob, solid = obstacles[m], solids[m]
        near = np.nonzero(overlap[:, m])[0]
        _kind, center, yaw, half = solid_params(solid)
        near = near[
            segments_near_box(
                p0[near], p1[near], center, yaw, half, limit + _SLACK_M, _kind == "cylinder"
            )
        ]
        if len(near) == 0:
            continue
        dist, s = segments_solid_distance(p0[near], p1[near], solid)
        bad = np.nonzero(dist < limit)[0]
        if len(bad) == 0:
            continue
        k = near[bad]
        a, b = p0[k], p1[k]
        s_lo, s_hi = sublevel_intervals(
            lambda u, a=a, b=b, c=center, y=yaw, h=half, box=_kind == "box": local_distance(
                _to_local(a + u[:, None] * (b - a), c, y), h, box
            ),
            s[bad],
            limit,
        )
        for j, kk in enumerate(k):
            hits.append(
                _hit(
                    ob,
                    solid,
                    names[idx[kk]],
                    t0[kk],
                    t1[kk],
                    p0[kk],
                    p1[kk],
                    dist[bad[j]],
                    s[bad[j]],
                    (s_lo[j], s_hi[j]),
                )
            )
    span = rules.clearance_span

    def describe(h: Hit, w) -> str:
        return (
            f"{h.uav} comes within {h.value:.1f} m of {h.info['obstacle']} at "
            f"t = {h.t_worst:.1f} s (window {w[0]:.1f}-{w[1]:.1f} s), limit {fmt_m(limit)} "
            f"({fmt_m(rules.clearance_m)} clearance + {fmt_m(rules.airframe_radius_m)} "
            f"airframe + {fmt_m(rules.tracking_margin_m)} tracking margin)"
        )

    def hint(h: Hit) -> str:
        top = h.info["top_m"]
        return (
            f"fly above {top + limit:.0f} m over {h.info['obstacle']} or route around it "
            f"(its top is at {top:.0f} m)"
        )

    return diagnostics_from_hits(
        "CRF-E301", hits, ctx, span=span, limit=limit, describe=describe, hint=hint
    )


def _hit(ob, solid, uav, t0, t1, p0, p1, dist, s, window) -> Hit:
    lo, hi = window
    dt = t1 - t0
    label = f"{ob.id}" + (f' ("{ob.label}")' if getattr(ob, "label", None) else "")
    return Hit(
        key=(uav, ob.id),
        t_lo=float(t0 + lo * dt),
        t_hi=float(t0 + hi * dt),
        t_worst=float(t0 + s * dt),
        value=float(dist),
        badness=-float(dist),
        positions={uav: pos(p0 + s * (p1 - p0))},
        uav=uav,
        info={
            "obstacle": label,
            "obstacle_id": ob.id,
            "top_m": float(solid.center[2] + solid_params(solid)[3][2]),
        },
    )
