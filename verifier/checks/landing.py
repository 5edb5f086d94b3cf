"""CRF-E205: a UAV that does not end the mission landed at its pad (rule 7)."""

from __future__ import annotations

import math

from dsl.diagnostics import Counterexample, Diagnostic, Related
from verifier.checks.common import pos
from verifier.checks.context import AIRBORNE_EPS_M, Context

CODES = ("CRF-E205",)
PAD_TOLERANCE_M = 0.5  # the plan must end within this of the pad's centre


def pad_of(ctx: Context, uav: str) -> tuple[float, float, float]:
    """The UAV's pad from the scene (its first planned position when the scene has none)."""
    start = ctx.scene.uav_start(uav) if hasattr(ctx.scene, "uav_start") else None
    if start is not None:
        return pos(start.position)
    return pos(ctx.tracks[uav].p[0])


def check(ctx: Context) -> list[Diagnostic]:
    """Every UAV's last waypoint is on the ground, on its pad."""
    out = []
    for uav, a in ctx.tracks.items():
        end = pos(a.p[-1])
        pad = pad_of(ctx, uav)
        off = math.hypot(end[0] - pad[0], end[1] - pad[1])
        airborne = end[2] > AIRBORNE_EPS_M
        if not airborne and off <= PAD_TOLERANCE_M:
            continue
        if airborne:
            msg = (
                f"{uav} ends the mission in the air at ({end[0]:.1f}, {end[1]:.1f}, "
                f"{end[2]:.1f}) at t = {a.t[-1]:.1f} s, not landed at its pad"
            )
            value = end[2]
        else:
            msg = (
                f"{uav} lands {off:.1f} m from its pad at ({pad[0]:.1f}, {pad[1]:.1f}), "
                f"at t = {a.t[-1]:.1f} s"
            )
            value = off
        span = a.span_at(float(a.t[-1]))
        related = (Related(f"{uav}'s last action", span),) if span is not None else ()
        cex = Counterexample(
            t_s=float(a.t[-1]),
            positions={uav: end},
            value=value,
            limit=0.0 if airborne else PAD_TOLERANCE_M,
        )
        out.append(
            Diagnostic("CRF-E205", msg, None, related, f"end {uav}'s last task with `return`", cex)
        )
    return out
