"""CRF-W601: a scan or orbit flown outside its role's duty band (the knowledge base's fleet)."""

from __future__ import annotations

from dsl.diagnostics import Diagnostic
from verifier.checks.altitude import BAND_ACTIONS, _segment_hit
from verifier.checks.common import diagnostics_from_hits, fmt_m
from verifier.checks.context import Context
from verifier.geometry.exact import linear_violation

CODES = ("CRF-W601",)


def duty_band(ctx: Context, uav: str) -> tuple[float, float] | None:
    """The duty band of the UAV's role (by the plan's role, else by the UAV's fleet entry)."""
    fleet = getattr(ctx.kb, "fleet", None) if ctx.kb is not None else None
    if not fleet:
        return None
    role = ctx.plan.uavs[uav].role
    spec = next((s for s in fleet.values() if role and s.role == role), None) or fleet.get(uav)
    return tuple(spec.duty_band_m) if spec is not None else None  # type: ignore[return-value]


def check(ctx: Context) -> list[Diagnostic]:
    """Every scan and orbit segment's altitude against its role's band (a warning)."""
    out: list[Diagnostic] = []
    for uav, a in ctx.tracks.items():
        band = duty_band(ctx, uav)
        if band is None:
            continue
        hits = []
        wps = a.track.waypoints
        for k in range(len(wps) - 1):
            if wps[k].action not in BAND_ACTIONS:
                continue
            for op, lim in ((">=", band[0]), ("<=", band[1])):
                win = linear_violation(a.p[k][2], a.p[k + 1][2], op, lim)
                if win is not None:
                    hits.append(
                        _segment_hit((uav,), uav, a.t[k], a.t[k + 1], a.p[k], a.p[k + 1], win, op)
                    )
        role = ctx.plan.uavs[uav].role or "its role"

        def describe(h, w, uav=uav, band=band, role=role) -> str:
            return (
                f"{uav} ({role}) scans or orbits at {h.value:.1f} m at t = {h.t_worst:.1f} s, "
                f"outside its duty band {fmt_m(band[0])} .. {fmt_m(band[1])}"
            )

        out.extend(
            diagnostics_from_hits(
                "CRF-W601",
                hits,
                ctx,
                span=None,
                limit=None,
                describe=describe,
                hint=f"fly {uav}'s scans and orbits at {fmt_m(band[0])} .. {fmt_m(band[1])}",
            )
        )
    return out
