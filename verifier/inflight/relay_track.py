"""In-flight refinement, a relay's track made again from its state in flight: synthesised
(verifier.relay.synthesis, the lowering's own request) for the tracks it serves as refined, out
of the columns where other UAVs cross its altitude, then the task's actions after `relay`.
Used by the refiner (verifier.inflight.refine) and by continuations."""

from __future__ import annotations

import math
from dataclasses import replace

from dsl.diagnostics import has_errors
from verifier.inflight.in_step import RelayGapError
from verifier.inflight.known import InFlightScheduler
from verifier.inflight.path import RefineError
from verifier.inflight.relay_columns import crossing_columns
from verifier.lowering.flight import Flight, landed_s
from verifier.lowering.margins import inside_margins
from verifier.plan import UavTrack, Waypoint
from verifier.relay.request import FINE_KNOT_S, RelayRequest
from verifier.relay.synthesis import RelayResult, synthesise_track

# knot periods tried, in order, for a relay track re-made in flight
RELAY_KNOTS_S = (FINE_KNOT_S, 5.0)


def relay_from(ctx, scene, track: UavTrack, past: list, v_xy, task, action, tracks: dict,
               others: dict | None = None) -> list:  # fmt: skip
    """The relay's waypoints: `past`, then a track synthesised from there (velocity v_xy) that
    serves the UAVs in `tracks` until they land, then the task's actions after `relay`; it keeps
    out of the columns where a UAV of `others` (default: `tracks`) crosses its altitude."""
    flight = flight_for(ctx, scene, track.uav, track.role, past)
    rest = task.actions[task.actions.index(action) + 1 :]
    # as lowered: an altitude at a bound is planned the tracking margin inside it
    action = inside_margins(action, task, track.uav, ctx.resolved.rules, [])
    served = [(u, UavTrack(u, "", tuple(tracks[u]))) for u in action.served if u in tracks]
    end = max((landed_s(tr.waypoints) for _u, tr in served), default=flight.t)
    # `covered` conditions answered as the lowering does, on the refined tracks
    sched = InFlightScheduler(tracks, [u.id for u in scene.uavs], ctx)
    if action.until is not None:  # it hands over to the task's next action then
        end = sched.condition_time(action.until)
    if end > flight.t + 1e-6:
        req = flight.relay_request(action, served, end, v_xy)
        cols = crossing_columns(tracks if others is None else others, track.uav,
                                action.altitude_m, flight.t, end, ctx.resolved.rules)  # fmt: skip
        here = flight.pos[:2]  # a column over where the relay is now cannot be kept out of
        cols = [(c, m) for c, m in cols if math.dist(c.center, here) > c.radius + m]
        res = _synthesise(replace(req, avoid=(*req.avoid, *cols)))
        if res.status != "ok":
            msg = f"{track.uav}: no relay track from t={flight.t:.1f} s: {res.message}"
            where = res.window_s or [res.stats.get("follow_failed_s")] * 2
            if where[0] is not None:  # the served UAVs may be held in step there, then again
                raise RelayGapError(msg, track.uav, tuple(u for u, _ in served), where)
            raise RefineError(msg)
        flight._append(list(res.waypoints), "off", "relay", task, action.span)
    for a in rest:
        diags = flight.fly(a, task, sched)
        if has_errors(diags):
            raise RefineError(f"{track.uav}: {diags[0].message}")
    return flight.waypoints


def relaying(uav: str, acts: tuple, here: Waypoint):
    """The relay action the waypoint `here` flies (a relay re-made from there restarts it at its
    altitude); RefineError between two of them (on its way to the next one's altitude)."""
    if len(acts) == 1:
        return acts[0]
    at = (here.span.line, here.span.column) if here.span is not None else None
    for a in acts:  # by position: the plan may have been lowered under another file name
        if here.action == "relay" and a.span is not None and (a.span.line, a.span.column) == at:
            return a
    raise RefineError(f"{uav} is on its way between relay actions at t={here.t_s:.1f} s")


def flight_for(ctx, scene, uav: str, role: str, waypoints=None) -> Flight:
    """A Flight of the lowering for `uav`, from its pad or carrying on from `waypoints`."""
    pad = scene.uav_start(uav).position
    f = Flight(uav, role, pad, ctx)
    if waypoints is not None:
        f.waypoints = list(waypoints)
    return f


def _synthesise(request: RelayRequest) -> RelayResult:
    """The lowering's relay request (same limits and margins) from the relay's state now, with
    a finer knot period first (its fast follower candidate succeeds more often in flight)."""
    res = None
    for knot_s in RELAY_KNOTS_S:
        try:
            res = synthesise_track(replace(request, knot_period_s=knot_s))
        except ValueError as exc:  # the relay is not where its program puts it: decline
            raise RefineError(f"relay track: {exc}") from None
        if res.status == "ok":
            break
    return res
