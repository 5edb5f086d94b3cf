"""The whole plan is flyable (the mission language's definition), across action and task
boundaries: no segment faster than the limits (horizontal, climb, descent), and the velocities
of consecutive segments differ by at most the KB acceleration over one second, from rest at the
first waypoint to rest at the last.

The lowering times every action's path flyably and joins them flyably, so a finding here is a
defect of the compiler, not of the program: it is CRF-U901 (the verdict is unknown, never
valid), naming the UAV, the time and the two actions on either side of the step. Written from
the definition alone (it does not reuse the lowering's timing code)."""

from __future__ import annotations

import numpy as np

from dsl.diagnostics import Counterexample, Diagnostic, Related
from verifier.checks.common import pos
from verifier.checks.context import Context

CODES = ("CRF-U901",)
TOL_MPS = 1e-3  # plans are rounded to 1 mm / 1 ms; the lowering's guarantee holds after rounding
MAX_PER_UAV = 3


def limits_of(ctx: Context, uav: str) -> dict[str, float]:
    """The flyable bounds of one UAV: its own speed limit where the KB's fleet has it."""
    r = ctx.rules
    speed = r.max_speed_mps
    if ctx.kb is not None and uav in getattr(ctx.kb, "fleet", {}):
        speed = float(getattr(ctx.kb.fleet[uav], "max_speed_mps", speed))
    return {
        "horizontal speed": speed,
        "climb": r.climb_rate_mps,
        "descent": r.descent_rate_mps,
        "velocity step": r.dv_max_mps,
    }


def check(ctx: Context) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for uav, a in ctx.tracks.items():
        out.extend(_uav(ctx, uav, a)[:MAX_PER_UAV])
    return out


def _uav(ctx: Context, uav: str, a) -> list[Diagnostic]:
    lim = limits_of(ctx, uav)
    wps = a.track.waypoints
    t, p = a.t, a.p
    if len(t) < 2:
        return []
    dt = np.diff(t)
    dp = np.diff(p, axis=0)
    moving = np.linalg.norm(dp, axis=1) > 1e-9
    timed = dt > 0
    out: list[Diagnostic] = []
    for k in np.flatnonzero(moving & ~timed):
        out.append(
            _diag(ctx, uav, k, float(t[k]), "a jump (a move in no time)", 0.0, 0.0, "segment", p[k])
        )
    vel = np.zeros_like(dp)
    vel[timed] = dp[timed] / dt[timed][:, None]
    horizontal = np.hypot(vel[:, 0], vel[:, 1])
    for name, values in (
        ("horizontal speed", horizontal),
        ("climb", vel[:, 2]),
        ("descent", -vel[:, 2]),
    ):
        for k in np.flatnonzero(values > lim[name] + TOL_MPS):
            out.append(
                _diag(ctx, uav, k, float(t[k]), name, float(values[k]), lim[name], "segment", p[k])
            )
    # Velocity steps: at rest before the first segment and after the last; a segment of no
    # duration (a repeated waypoint) is skipped, its neighbours compared directly.
    seq = [(np.zeros(3), 0)] + [(vel[k], k) for k in np.flatnonzero(timed)]
    seq.append((np.zeros(3), len(t) - 1))
    for (va, ka), (vb, kb) in zip(seq[:-1], seq[1:], strict=True):
        joint = kb if kb < len(t) - 1 else len(t) - 1
        step = float(np.linalg.norm(vb - va))
        if step > lim["velocity step"] + TOL_MPS:
            before = wps[ka] if ka < len(wps) else None
            after = wps[joint] if joint < len(wps) - 1 else None
            out.append(
                _diag(
                    ctx,
                    uav,
                    joint,
                    float(t[joint]),
                    "velocity step",
                    step,
                    lim["velocity step"],
                    "joint",
                    p[joint],
                    before,
                    after,
                )
            )
    out.sort(key=lambda d: d.counterexample.t_s)
    return out


def _what(w) -> str:
    if w is None:
        return "rest"
    task = f" of task {w.task}" if w.task else ""
    return f"`{w.action or 'flying'}`{task}"


def _diag(ctx, uav, k, t_s, name, value, limit, where, p, before=None, after=None) -> Diagnostic:
    a = ctx.tracks[uav]
    unit = "" if name.startswith("a jump") else f" of {value:.2f} m/s, limit {limit:g} m/s"
    if where == "joint":
        at = f"between {_what(before)} and {_what(after)}"
    else:
        at = f"on its segment from waypoint {k} ({_what(a.track.waypoints[k])})"
    msg = (
        f"compiler defect: {uav}'s plan is not flyable at t = {t_s:.1f} s: {name}{unit} "
        f"{at}; the plan cannot be flown as timed"
    )
    span = a.span_at(t_s)
    related = (Related(f"{uav} flies this action here", span),) if span is not None else ()
    cex = Counterexample(
        t_s=t_s,
        window_s=None,
        positions={uav: pos(p)},
        value=value,
        limit=limit,
        extra={"kind": name, "waypoint": int(k)},
    )
    return Diagnostic(
        "CRF-U901",
        msg,
        None,
        related,
        "this is a defect of the compiler, not of the program; please report it",
        cex,
    )
