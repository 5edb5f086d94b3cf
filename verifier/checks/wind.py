"""CRF-E307: no UAV inside a known wind zone (sphere grown by the rule's margin and the tracking
margin) from its active_s on: exact closest approach and entry/exit window per segment."""

from __future__ import annotations

import numpy as np

from dsl.diagnostics import Diagnostic
from verifier.checks.common import Hit, diagnostics_from_hits, fmt_m, pos
from verifier.checks.context import Context
from verifier.geometry.exact import closest_approach, roots_at_distance

CODES = ("CRF-E307",)


def known_zones(ctx: Context):
    """The wind zones the planner may see at ctx.now_s (0: before flight)."""
    if ctx.scene is None or not hasattr(ctx.scene, "known_wind_zones"):
        return ()
    return ctx.scene.known_wind_zones(getattr(ctx, "now_s", 0.0))


def check(ctx: Context) -> list[Diagnostic]:
    """Every UAV's timeline after each zone's active_s."""
    rules = ctx.rules
    extra = rules.wind.margin_m + rules.tracking_margin_m
    hits = []
    zones = known_zones(ctx)
    for zone in zones:
        limit = zone.radius_m + extra
        c = np.asarray(zone.center, dtype=float)
        for uav in ctx.tracks:
            hits.extend(_uav_hits(ctx, uav, zone, c, limit))
    out = []
    for zone in zones:
        limit = zone.radius_m + extra
        zh = [h for h in hits if h.key[1] == zone.id]

        def describe(h: Hit, w, zone=zone, limit=limit) -> str:
            return (
                f"{h.uav} is {h.value:.1f} m from the centre of wind zone {zone.id} at "
                f"t = {h.t_worst:.1f} s (window {w[0]:.1f}-{w[1]:.1f} s, active from "
                f"{zone.active_s:.0f} s), limit {fmt_m(limit)} ({fmt_m(zone.radius_m)} "
                f"radius + {fmt_m(rules.wind.margin_m)} margin + "
                f"{fmt_m(rules.tracking_margin_m)} tracking margin)"
            )

        out.extend(
            diagnostics_from_hits(
                "CRF-E307",
                zh,
                ctx,
                span=rules.wind.span,
                limit=limit,
                describe=describe,
                hint="add `avoid wind_zones margin 20 m` or finish that part before the zone is "
                "active",
            )
        )
    return out


def _uav_hits(ctx: Context, uav: str, zone, c: np.ndarray, limit: float) -> list[Hit]:
    t0s, t1s, p0s, p1s = ctx.segments(uav)
    act = float(zone.active_s)
    live = t1s > act
    if not live.any():
        return []
    t0, t1, p0, p1 = t0s[live], t1s[live], p0s[live], p1s[live]
    dt = t1 - t0
    with np.errstate(divide="ignore", invalid="ignore"):
        s_start = np.where(dt > 0, np.clip((act - t0) / dt, 0.0, 1.0), 0.0)
    q0 = p0 + s_start[:, None] * (p1 - p0)  # the part of the segment after active_s
    d0, dd = q0 - c, p1 - q0
    dist, u = closest_approach(d0, dd)
    hits = []
    for j in np.nonzero(dist < limit)[0]:
        roots = roots_at_distance(d0[j], dd[j], limit)
        u_lo, u_hi = (0.0, 1.0) if roots is None else (max(0.0, roots[0]), min(1.0, roots[1]))
        ts = t0[j] + s_start[j] * dt[j]
        span_t = t1[j] - ts
        hits.append(
            Hit(
                key=(uav, zone.id),
                t_lo=float(ts + u_lo * span_t),
                t_hi=float(ts + u_hi * span_t),
                t_worst=float(ts + u[j] * span_t),
                value=float(dist[j]),
                badness=-float(dist[j]),
                positions={uav: pos(q0[j] + u[j] * dd[j])},
                uav=uav,
            )
        )
    return hits
