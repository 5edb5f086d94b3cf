"""CRF-E301: clearance from known obstacle solids, exact (segment vs box / vertical cylinder)."""

from __future__ import annotations

from dsl.diagnostics import Diagnostic
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import Context
from verifier.geometry.exact import (
    _to_local,
    local_distance,
    local_segments,
    local_segments_distance,
    segments_near_solids,
    solid_params,
    sublevel_intervals,
)

CODES = ("CRF-E301",)
# A segment whose distance is bounded below by more than limit + this is not examined further.
_SLACK_M = 1e-6


def clearance_limit_m(rules) -> float:
    """Planned centre to obstacle: clearance + airframe radius + tracking margin."""
    return rules.clearance_m + rules.airframe_radius_m + rules.tracking_margin_m


def check(ctx: Context) -> list[Diagnostic]:
    """Every segment of every UAV against every known obstacle: distance >= limit."""
    rules = ctx.rules
    limit = clearance_limit_m(rules)
    obstacles = ctx.scene.known_obstacles() if ctx.scene is not None else ()
    arrays = ctx.plan_arrays
    if not obstacles or len(arrays.t) < 2:
        return []
    names, t, p = arrays.names, arrays.t, arrays.p
    hits: list[Hit] = []
    for ob, k, dist, s, (s_lo, s_hi) in _near_segments(arrays, obstacles, limit):
        solid = ob.solid()
        for j, kk in enumerate(k):
            hits.append(
                _hit(
                    ob,
                    solid,
                    names[arrays.owner[kk]],
                    t[kk],
                    t[kk + 1],
                    p[kk],
                    p[kk + 1],
                    dist[j],
                    s[j],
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


def _near_segments(arrays, obstacles, limit: float):
    """Per obstacle with segments below the limit: (obstacle, segment indices k into the plan's
    arrays, distances, where (s), the windows (s_lo, s_hi) below the limit). The broad phase
    (segments_near_solids) only drops segments that cannot be below the limit, so those left
    are the ones the exact distance of every segment flags, with the same floats (each is
    computed row by row, in the solid's frame as segments_solid_distance does)."""
    lo, hi = arrays.segment_bounds
    p = arrays.p
    solids = [ob.solid() for ob in obstacles]
    which, ks = segments_near_solids(p, lo, hi, solids, limit, _SLACK_M)
    for i in sorted(set(which.tolist())):
        kind, center, yaw, half = solid_params(solids[i])
        near = ks[which == i]
        lp, ld = local_segments(p[near], p[near + 1], center, yaw)
        dist, s = local_segments_distance(lp, ld, half, kind == "box")
        bad = (dist < limit).nonzero()[0]
        if len(bad) == 0:
            continue
        a, b = p[near[bad]], p[near[bad] + 1]
        window = sublevel_intervals(
            lambda u, a=a, b=b, c=center, y=yaw, h=half, box=kind == "box": local_distance(
                _to_local(a + u[:, None] * (b - a), c, y), h, box
            ),
            s[bad],
            limit,
        )
        yield obstacles[i], near[bad], dist[bad], s[bad], window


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
