"""CRF-E203: the last landing after the deadline, or a UAV airborne longer than its usable endurance."""

from __future__ import annotations

import numpy as np

from dsl.diagnostics import Counterexample, Diagnostic, Related
from verifier.checks.common import pos
from verifier.checks.context import AIRBORNE_EPS_M, Context, TrackArrays, airborne_on
from verifier.resolution.rules import ANY_RELAY

CODES = ("CRF-E203",)


def airborne_time_s(a: TrackArrays) -> float:
    """Time with z > 0: every segment that leaves the ground counts whole (exact: z is linear)."""
    up = airborne_on(a.p[:-1, 2], a.p[1:, 2])
    return float(np.sum((a.t[1:] - a.t[:-1])[up]))


def landing_time_s(a: TrackArrays) -> float:
    """When the UAV is last back on the ground (its plan end if it never lands)."""
    up = np.nonzero(a.p[:, 2] > AIRBORNE_EPS_M)[0]
    if len(up) == 0:
        return float(a.t[0])
    last = int(up[-1])
    return float(a.t[min(last + 1, len(a.t) - 1)])


def kept_for_detours(ctx: Context) -> set[str]:
    """The UAVs the detour allowance is kept for: before flight, those with provisional legs and
    the relays linked to one (a relay's track follows their detours). In flight (now_s > 0) the
    allowance is what the detours spend: refined plans are held to the limits themselves."""
    if ctx.now_s > 0:
        return set()
    prov = {u for u, a in ctx.tracks.items() if a.has_provisional}
    out = set(prov)
    for link in ctx.rules.links:
        pairs = (
            _any_relay_pairs(ctx, link)
            if link.b == ANY_RELAY
            else ((link.a, link.b), (link.b, link.a))
        )
        for relay, other in pairs:
            if other in prov and relay in ctx.tracks and ctx.tracks[relay].track.role == "relay":
                out.add(relay)
    return out


def _any_relay_pairs(ctx: Context, link) -> list[tuple[str, str]]:
    """(relay, UAV) of an any-relay rule 3: the relays whose `relay` actions serve the UAV (their
    tracks follow its detours), else every relay of the rule (a station may be what meets it)."""
    serving = [r for r, u in ctx.rules.relay_serves if u == link.a and r in link.any_of]
    return [(r, link.a) for r in (serving or link.any_of)]


def check(ctx: Context) -> list[Diagnostic]:
    """Deadline (with the detour allowance kept where it must be) and endurance."""
    out: list[Diagnostic] = []
    rules = ctx.rules
    kept = kept_for_detours(ctx)
    for uav, a in ctx.tracks.items():
        allowance = rules.detour_allowance_s if uav in kept else 0.0
        land = landing_time_s(a)
        if rules.deadline_s is not None and land + allowance > rules.deadline_s + 1e-9:
            out.append(_deadline(ctx, uav, a, land, allowance))
        used = airborne_time_s(a)
        limit = rules.usable_endurance_s - allowance
        if used > limit + 1e-9:
            out.append(_endurance(ctx, uav, a, used, limit, allowance))
    return out


def _related(a: TrackArrays, t_s: float, message: str) -> tuple[Related, ...]:
    span = a.span_at(t_s)
    return (Related(message, span),) if span is not None else ()


def _deadline(ctx: Context, uav: str, a: TrackArrays, land: float, allowance: float) -> Diagnostic:
    deadline = ctx.rules.deadline_s
    assert deadline is not None
    extra = (
        f" plus the {allowance:.0f} s detour allowance for provisional legs" if allowance else ""
    )
    msg = (
        f"{uav} lands at t = {land:.1f} s{extra}, after the deadline of {deadline:.0f} s "
        f"(over by {land + allowance - deadline:.1f} s)"
    )
    t_last = max(a.t[0], land - 1e-6)
    cex = Counterexample(
        t_s=land,
        window_s=(deadline, land + allowance),
        positions={uav: pos(a.at(np.array([land]))[0])},
        value=land + allowance,
        limit=deadline,
    )
    return Diagnostic(
        "CRF-E203",
        msg,
        ctx.rules.deadline_span,
        _related(a, t_last, f"{uav}'s last action ends here"),
        "give more time, split the work between UAVs, or cover a smaller region",
        cex,
    )


def _endurance(ctx, uav, a, used: float, limit: float, allowance: float) -> Diagnostic:
    extra = f" ({allowance:.0f} s kept free for detours of provisional legs)" if allowance else ""
    msg = f"{uav} is airborne for {used:.1f} s, over its usable endurance of {limit:.0f} s{extra}"
    # The instant the limit runs out: walk the airborne segments.
    up = airborne_on(a.p[:-1, 2], a.p[1:, 2])
    dts = np.where(up, a.t[1:] - a.t[:-1], 0.0)
    acc = np.cumsum(dts)
    k = int(np.searchsorted(acc, limit, side="right"))
    k = min(k, len(dts) - 1)
    before = acc[k] - dts[k]
    t_out = float(a.t[k] + (limit - before))
    cex = Counterexample(
        t_s=t_out,
        window_s=(t_out, landing_time_s(a)),
        positions={uav: pos(a.at(np.array([t_out]))[0])},
        value=used,
        limit=limit,
    )
    return Diagnostic(
        "CRF-E203",
        msg,
        None,
        _related(a, t_out, f"{uav}'s endurance runs out during this action"),
        "split the work between UAVs, scan a smaller region or shorten transits",
        cex,
    )
