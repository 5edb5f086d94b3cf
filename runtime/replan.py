"""Replanning hooks: revealed obstacles under provisional legs and wind alerts ask `refine` for a
verified plan for the rest of the mission; without one the affected UAVs are sent home safely."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

from runtime.failsafe import send_home
from runtime.gate import admit, as_verification
from runtime.params import Limits
from runtime.schedule import TrackReference
from runtime.sensors import GroundMap
from verifier.plan import Plan


@dataclass(frozen=True, slots=True)
class RefineEvent:
    """Why the runtime asks for a refined plan: "obstacles_revealed" or "wind_alert"."""

    kind: str
    t_s: float
    uavs: tuple[str, ...]
    details: dict


@dataclass(frozen=True, slots=True)
class WorldKnowledge:
    """What the runtime knows at t_s, for a refine hook to re-plan the remaining mission."""

    t_s: float
    plan: Plan
    positions: dict[str, tuple[float, float, float]]
    modes: dict[str, str]
    discovered_obstacles: dict[str, float]  # obstacle id -> t_s first seen by mapping
    alerted_wind_zones: tuple[str, ...]
    ground: GroundMap


def _knowledge(sim, t: float, S) -> WorldKnowledge:
    if not S:  # asked from a camera frame (revealed obstacles): this control step's states
        S = getattr(sim, "last_state", None) or {}
    return WorldKnowledge(
        t,
        sim.plan,
        {u: S[u][0] for u in S} if S else {},
        {u: U.mode for u, U in sim.uavs.items()},
        dict(sim.ground.discovered),
        tuple(sim.alerted),
        sim.ground,
    )


def _ask_refine(sim, ev: RefineEvent, S) -> bool:
    """Call the hook; swap in a verified refined plan from now. True if swapped."""
    if sim.refine is None:
        sim.decision(ev.t_s, "no_refine_hook", event=ev.kind, uavs=list(ev.uavs))
        return False
    res = sim.refine(ev, _knowledge(sim, ev.t_s, S))
    if res is None:
        sim.decision(ev.t_s, "refine_declined", event=ev.kind, uavs=list(ev.uavs))
        return _ask_new_program(sim, ev, S)
    if isinstance(res, tuple):
        new_plan, record = res
    else:
        new_plan, record = getattr(res, "plan", res), getattr(res, "verification", None) or res
    try:
        admit(new_plan, record, allow_invalid=False)
    except Exception as exc:  # noqa: BLE001 - any bad hook answer is refused, and reported
        sim.decision(ev.t_s, "refine_rejected", event=ev.kind, reason=str(exc))
        return False
    _swap(sim, new_plan, ev, as_verification(record).plan_digest)
    return True


@dataclass(frozen=True)
class ProgramChange:
    """A new program from the planner, lowered from the current state and verified: what the
    operator (or an auto-approve policy) is asked to confirm before it flies."""

    program_text: str
    plan: Plan
    verification: object  # runtime.gate.Verification (or anything admit() reads)
    summary: str
    refine: object = None  # the refine hook of the new program, if it has one

    @property
    def program_digest(self) -> str:
        return "sha256:" + hashlib.sha256(self.program_text.encode("utf-8")).hexdigest()


def _ask_new_program(sim, ev: RefineEvent, S) -> bool:
    """No refinement: ask the planner for a new program, have it confirmed, swap it in."""
    if sim.new_program is None:
        return False
    change = sim.new_program(ev, _knowledge(sim, ev.t_s, S))
    if change is None:
        sim.decision(ev.t_s, "no_new_program", event=ev.kind)
        return False
    sim.decision(ev.t_s, "program_proposed", event=ev.kind, summary=change.summary,
                 program=change.program_text, program_digest=change.program_digest,
                 plan_digest=change.plan.digest())  # fmt: skip
    approved, by = sim.approve(change) if sim.approve else (False, "nobody to confirm it")
    sim.decision(ev.t_s, "program_approved" if approved else "program_declined", by=by,
                 program_digest=change.program_digest)  # fmt: skip
    if not approved:
        return False
    try:
        admit(change.plan, change.verification, allow_invalid=False)
    except Exception as exc:  # noqa: BLE001 - a bad hook answer is refused, and reported
        sim.decision(ev.t_s, "program_rejected", event=ev.kind, reason=str(exc))
        return False
    sim.refine = change.refine
    _swap(sim, change.plan, ev, as_verification(change.verification).plan_digest)
    return True


def _swap(sim, new_plan: Plan, ev: RefineEvent, digest: str) -> None:
    for u, tr in new_plan.uavs.items():
        U = sim.uavs.get(u)
        if U is not None and U.mode == "plan":
            U.ref = TrackReference(tr)
            U.blocked_from_s = math.inf
    sim.plan, sim.digest = new_plan, digest
    sim.replans += 1
    sim.decision(ev.t_s, "replan", event=ev.kind, plan_digest=digest)


def check_provisional(sim, t: float, raised: tuple) -> None:
    """Do the obstacle heights just found rise into a provisional leg not yet flown (or into
    the rest of the one being flown)?"""
    known = {s.obstacle_id for s in sim.view.solids if s.known}
    if all(o in known for o in raised[4]):
        return  # obstacles known before flight: the plan was verified against them
    lim = sim.lim
    # the program's clearance when it states more than the knowledge base's default
    clear_m = max(
        lim.default_clearance_m, float(getattr(sim.monitor.rules, "clearance_m", 0.0) or 0.0)
    )
    reach = clear_m + lim.airframe_radius_m + lim.tracking_margin_m
    x0, y0, x1, y1, new_ids = (
        raised[0] - reach,
        raised[1] - reach,
        raised[2] + reach,
        raised[3] + reach,
        raised[4],
    )
    hits: dict[str, float] = {}
    for u, U in sim.uavs.items():
        ref = U.ref
        if U.mode != "plan" or not isinstance(ref, TrackReference):
            continue
        for k in range(len(ref.t) - 1):
            if not ref.provisional[k] or ref.t[k + 1] <= t:
                continue
            # a leg being flown counts from where the UAV is meant to be now: a lane is one
            # segment, and an obstacle found ahead on it was skipped
            a = ref.p[k] if ref.t[k] >= t else ref.at(t)[0]
            b = ref.p[k + 1]
            if (
                max(a[0], b[0]) < x0
                or min(a[0], b[0]) > x1
                or max(a[1], b[1]) < y0
                or min(a[1], b[1]) > y1
            ):
                continue
            top = sim.ground.max_height_near(a, b, reach)
            if top > 0 and top + reach > min(a[2], b[2]):  # the check's E301 bound
                k0 = k
                while k0 > 0 and ref.provisional[k0 - 1]:
                    k0 -= 1  # the leg starts where its run of provisional segments does
                hits[u] = min(hits.get(u, math.inf), max(t, ref.t[k0]))
                break
    fresh = {u: t0 for u, t0 in hits.items() if any((u, o) not in sim.reported for o in new_ids)}
    for u, t0 in hits.items():
        sim.reported.update((u, o) for o in new_ids)
        if u not in fresh:  # already reported for these obstacles: stay on the safe side
            sim.uavs[u].blocked_from_s = min(sim.uavs[u].blocked_from_s, t0)
            sim.event(t, "provisional_leg_blocked", uav=u, obstacles=list(new_ids), from_s=t0)
    if not fresh:
        return
    hits = fresh
    ev = RefineEvent(
        "obstacles_revealed",
        t,
        tuple(sorted(hits)),
        {"obstacles": list(new_ids), "legs_from_s": {u: round(v, 3) for u, v in hits.items()}},
    )
    sim.event(t, "provisional_leg_conflict", uavs=sorted(hits), obstacles=list(new_ids))
    if not _ask_refine(sim, ev, None):
        for u, t0 in hits.items():
            sim.uavs[u].blocked_from_s = min(sim.uavs[u].blocked_from_s, t0)


def wind_alert(sim, z, t: float, S) -> None:
    """A wind zone is announced: ask for a refined plan (unless replanning is off)."""
    sim.alerted.append(z.zone_id)
    sim.event(
        t,
        "wind_alert",
        zone=z.zone_id,
        center=list(z.center),
        radius_m=z.radius_m,
        active_s=z.active_s,
    )
    if z.known_at_start:
        return
    if not sim.replan:
        sim.decision(t, "alert_ignored", zone=z.zone_id, reason="replanning disabled (--no-replan)")
        return
    affected = tuple(
        u for u, U in sim.uavs.items() if U.mode == "plan" and _enters(U.ref, z, t, sim.lim)
    )
    ev = RefineEvent("wind_alert", t, affected, {"zone": z.zone_id})
    if not _ask_refine(sim, ev, S) and affected:
        send_home(sim, list(affected), t, S, f"wind zone {z.zone_id} ahead, no refined plan")


def _enters(ref, z, t: float, lim: Limits) -> bool:
    """Does the rest of a plan track come within the zone (radius + tracking margin) once active?"""
    if not isinstance(ref, TrackReference):
        return False
    R = z.radius_m + lim.tracking_margin_m
    for k in range(len(ref.t) - 1):
        if ref.t[k + 1] < max(t, z.active_s):
            continue
        a, b = ref.p[k], ref.p[k + 1]
        d = [b[i] - a[i] for i in range(3)]
        L2 = sum(c * c for c in d)
        s = (
            0.0
            if L2 == 0
            else max(0.0, min(1.0, -sum((a[i] - z.center[i]) * d[i] for i in range(3)) / L2))
        )
        if math.dist([a[i] + s * d[i] for i in range(3)], z.center) < R:
            return True
    return False
