"""Lowering a new program from the current state of a flight (the planner's answer when the
confirmed program cannot be refined around what became known): the flown past is kept exactly,
moving UAVs brake to rest, then each UAV flies its tasks of the new program from where it is.

Only what can start now may be asked of a continuation: tasks without conditions, and actions
that need no other task's time (`return`, `land`, `goto`, `hold` for a time or until a mission
time, `relay` until its UAVs land; `station` until the others land only when every other UAV is
continued before it: UAVs in name order, relays last; `hold until T.done` or
`T.covered(REGION, P%)` of a task continued before it). Its flights ask an InFlightScheduler
(verifier.inflight.known), which names what it cannot answer. The result is checked like any
plan (`now_s` = the current time), and must still be confirmed (or auto-approved) before it
flies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from dsl import parse
from dsl.diagnostics import has_errors
from verifier.checks.run import check
from verifier.inflight.known import InFlightScheduler
from verifier.inflight.path import RefineError, split_at, velocity_at
from verifier.inflight.plan_parts import scene_as_known, task_windows
from verifier.inflight.relay_track import flight_for, relay_from
from verifier.lowering.context import FlightContext
from verifier.plan import AIRBORNE_M, Plan, UavTrack, Waypoint
from verifier.resolution.resolve import resolve

BRAKE_STEP_S = 1.0  # braking is flown in steps this long ...
BRAKE_DV_MPS = 2.0  # ... losing this much speed each (the flyable rule's velocity change)


class ContinuationError(ValueError):
    """The program cannot be flown from this state: the reason, in words."""


@dataclass(frozen=True)
class Continuation:
    plan: Plan
    report: object  # verifier.report.Report
    rules: object  # verifier.resolution.rules.Rules


def lower_continuation(program_text: str, filename: str, scene, kb, knowledge) -> Continuation:
    """The plan of `program_text` from the state in `knowledge` (runtime.WorldKnowledge), and
    its report. Raises ContinuationError naming what cannot be flown from here."""
    parsed = parse(program_text, filename)
    if parsed.program is None:
        raise ContinuationError(f"{filename}: the program does not parse")
    t_now = float(knowledge.t_s)
    scene_now = scene_as_known(scene, dict(knowledge.discovered_obstacles))
    up = {u for u, p in knowledge.positions.items() if p[2] > AIRBORNE_M}
    if not knowledge.positions:  # no states given: read it off the plan
        up = {u for u, tr in knowledge.plan.uavs.items() if split_at(tr, t_now)[0][-1].p[2] > 0}
    resolved = resolve(parsed.program, scene_now, kb, airborne=up)
    if has_errors(resolved.diagnostics):
        first = next(d for d in resolved.diagnostics if d.is_error)
        raise ContinuationError(f"{filename}: {first.code} {first.message}")
    for task in resolved.tasks:
        if task.after is not None:
            raise ContinuationError(f"task `{task.name}` waits on a condition; a continuation "
                                    "starts every task now")  # fmt: skip
    ctx = FlightContext.build(resolved, scene_now, kb, {}, t_now)
    old = knowledge.plan
    tracks: dict[str, list[Waypoint]] = {}
    relays = [t for t in resolved.tasks if any(a.kind == "relay" for a in t.actions)]
    try:
        for uav in sorted(old.uavs):
            tasks = [t for t in resolved.tasks if t.uav == uav]
            if any(t in relays for t in tasks):
                continue
            tracks[uav] = _fly_tasks(ctx, scene_now, old.uavs[uav], tasks, t_now, tracks)
        for task in relays:
            tracks[task.uav] = _relay(ctx, scene_now, old.uavs[task.uav], task, t_now, tracks)
    except RefineError as exc:
        raise ContinuationError(str(exc)) from None
    plan = Plan(
        resolved.program.name,
        old.scene,
        {u: UavTrack(u, old.uavs[u].role, tuple(tracks[u])) for u in old.uavs},
        task_windows(old, tracks),
        {**old.hashes, "continues": old.digest()},
        (*old.notes, f"continued at t={t_now:.1f} s by {filename}"),
    )
    report = check(plan, resolved.rules, scene_now, kb, now_s=t_now)
    return Continuation(plan, report, resolved.rules)


def _fly_tasks(ctx, scene, track: UavTrack, tasks, t_now: float, tracks: dict) -> list[Waypoint]:
    """The UAV's tasks flown from its state now; `tracks`: the others' continued so far."""
    past, _future, _v = split_at(track, t_now)
    if not tasks:
        if past[-1].p[2] > 1e-6:
            raise RefineError(f"{track.uav} is airborne and the program gives it nothing to do")
        return past  # on its pad: it stays there
    flight = flight_for(ctx, scene, track.uav, track.role, past + _brake(track, t_now, past[-1]))
    sched = InFlightScheduler(tracks, [u.id for u in scene.uavs], ctx)
    for task in tasks:
        for a in task.actions:
            diags = flight.fly(a, task, sched)
            if has_errors(diags):
                raise RefineError(f"{track.uav}: {diags[0].message}")
    return flight.waypoints


def _brake(track: UavTrack, t_now: float, here: Waypoint) -> list[Waypoint]:
    """Waypoints that bring the UAV from its velocity at t_now to rest, straight ahead, losing
    BRAKE_DV_MPS per BRAKE_STEP_S (flyable: consecutive segments differ by at most that)."""
    v = velocity_at(track, t_now)
    speed = math.sqrt(sum(c * c for c in v))
    unit = [c / speed for c in v] if speed > 0 else [0.0, 0.0, 0.0]
    out, p, t = [], here.p, here.t_s
    while speed > BRAKE_DV_MPS + 1e-9:
        speed -= BRAKE_DV_MPS
        p = tuple(round(p[i] + unit[i] * speed * BRAKE_STEP_S, 3) for i in range(3))
        t = round(t + BRAKE_STEP_S, 3)
        out.append(replace(here, t_s=t, p=p, action="brake"))
    return out


def _relay(ctx, scene, track: UavTrack, task, t_now: float, tracks: dict) -> list[Waypoint]:
    """The relay's track from its state now, serving the others' continued tracks."""
    k = next(i for i, a in enumerate(task.actions) if a.kind == "relay")
    action = task.actions[k]
    if k:
        raise RefineError(f"`{task.name}`: a continuation's relay must relay first")
    past, _f, _s = split_at(track, t_now)
    return relay_from(ctx, scene, track, past, velocity_at(track, t_now)[:2], task, action, tracks)
