"""Refining a confirmed plan during flight, inside what was confirmed: legs re-routed around the
obstacles mapping revealed and around announced wind zones, the rest re-timed, the relay track
re-synthesised, and the whole plan re-checked (`now_s` = the current time) before it may fly.

make_refiner(program, file, scene, kb) -> refine(event, knowledge), the runtime's hook:
1. the world as known now: discovered obstacles marked known, wind zones alerted by now;
2. the flown past kept exactly (the segment in progress split at t_now);
3. the future cut into pieces (verifier.inflight.path); conflicting runs re-routed
   (verifier.inflight.reroute) and re-timed (verifier.inflight.retime), hovers a hazard now
   covers moved out of it (verifier.inflight.hover_move), later pieces shifted and waiting
   tasks of other UAVs delayed (verifier.inflight.schedule);
4. the relay track re-synthesised for the remaining window from the lowering's own request
   (verifier.inflight.relay_track: Flight.relay_request, its later actions asked of an
   InFlightScheduler, out of the columns where other UAVs cross its altitude), then
   verifier.checks.run.check.
It returns (plan, RefineRecord) when the refined plan is valid, else None with the reason logged.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import replace

from dsl import parse
from dsl.diagnostics import has_errors
from verifier.checks.run import check
from verifier.inflight.gaps import Gaps
from verifier.inflight.gaps import widen as widen_gaps
from verifier.inflight.hover_move import arrive_outside, move_hover
from verifier.inflight.in_step import RelayGapError, hold_in_step, insert_holds, separation_pairs
from verifier.inflight.past import future_report
from verifier.inflight.path import (
    Hazards,
    Piece,
    RefineError,
    conflicts,
    move_start,
    piece_conflicts,
    pieces_of,
    split_at,
    velocity_at,
)
from verifier.inflight.plan_parts import (
    mapping_altitudes,
    mapping_uavs,
    relay_end,
    scene_as_known,
    task_windows,
)
from verifier.inflight.record import RefineRecord
from verifier.inflight.relay_track import flight_for, relay_from, relaying
from verifier.inflight.reroute import (
    Router,
    ends_blocked,
    repair_joined,
    repair_points,
    unless_collapsed,
)
from verifier.inflight.retime import retime, retime_local
from verifier.inflight.schedule import Future, Scheduler
from verifier.inflight.unmapped_ground import left_unmapped
from verifier.inflight.waits import covered_on, restore_zero_waits
from verifier.lowering.context import FlightContext
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.resolve import resolve

log = logging.getLogger(__name__)
REFINE_ROUNDS = 10  # refinements tried: low legs off a zone's unmapped gaps, or UAVs held in step
RELAY_LEADS_S = (60.0, 180.0)  # a relay track is re-made this long before what it serves changes


def make_refiner(program_text: str, filename: str, scene, kb, *, wind_alerts: bool = True):
    """The runtime's refine hook for this program over this scene (parsed and resolved once).
    With wind_alerts=False (a run that ignores alerts: `--no-replan`) refinements know only the
    wind zones known before flight. Raises ValueError naming the file when the program does not
    parse or resolve."""
    parsed = parse(program_text, filename)
    if parsed.program is None:
        raise ValueError(f"{filename}: the program does not parse; it cannot be refined")
    resolved = resolve(parsed.program, scene, kb)
    if has_errors(resolved.diagnostics):
        raise ValueError(f"{filename}: the program does not resolve; it cannot be refined")
    if not wind_alerts and not scene.known.wind_zones:
        scene = replace(scene, wind_zones=())
    state = _Refiner(resolved, scene, kb)

    def refine(event, knowledge):
        """A verified refinement (plan, RefineRecord) for the rest of the mission, or None."""
        return state.refine(event, knowledge)

    refine.records = state.records  # type: ignore[attr-defined]
    return refine


class _Refiner:
    def __init__(self, resolved, scene, kb) -> None:
        self.resolved, self.scene, self.kb = resolved, scene, kb
        self.records: list[RefineRecord] = []
        self.placed: dict = {}  # uav -> the motion pieces the last refined plan placed (in_step)
        # uav -> (its relay task, the task's relay actions in order: one may hand over to the
        # next at another altitude, `relay ... until X` then `relay ...`)
        self.relays = {
            t.uav: (t, tuple(a for a in t.actions if a.kind == "relay"))
            for t in resolved.tasks
            if any(a.kind == "relay" for a in t.actions)
        }

    def refine(self, event, knowledge):
        t_start = time.perf_counter()
        t_now = float(knowledge.t_s)
        # Waits re-opened (verifier.inflight.waits) only when the refinement as lowered fails:
        # they change when waiting UAVs go on, which as a rule keeps teams in step but can
        # also break a relay track that the plain shift kept. Ways round new obstacles flown
        # at speed (fast_way) first; as cut when neither proves (the relay solver can dead-end
        # on the one and not the other: seed 6 at 770 s)
        made = None
        for fast in (True, False):
            for waits in (False, True):
                made = self._attempt(event, knowledge, t_now, waits, fast)
                if made is not None:
                    break
            if made is not None:
                break
        if made is None:
            return None
        plan, changes, report, past, check_ms = made
        timings = {"refine": 1000 * (time.perf_counter() - t_start) - check_ms, "check": check_ms}
        if past:  # flown already: logged, not undone
            log.warning("refine at t=%.1f s (%s): violations before now kept: %s", t_now,
                        event.kind, "; ".join(past))  # fmt: skip
            changes = [*changes, *(f"before t={t_now:.1f} s, not undone: {m}" for m in past)]
        record = RefineRecord("valid", plan.digest(), knowledge.plan.digest(), event.kind, t_now,
                              tuple(changes), timings, self.resolved.rules, report, plan)  # fmt: skip
        self.records.append(record)
        log.info("refined plan %s at t=%.1f s (%s): %s", record.plan_digest, t_now, event.kind,
                 "; ".join(changes))  # fmt: skip
        return plan, record

    def _attempt(self, event, knowledge, t_now: float, waits: bool, fast: bool = True):
        """(plan, changes, report, past, check_ms) for a refined plan proved valid from now,
        else None with the reason logged; `waits`: zero-length waits re-opened; `fast`: ways
        round new obstacles flown at speed (verifier.inflight.fast_way)."""
        gaps = Gaps()  # ground left unmapped that low legs keep from
        holds: dict[str, dict[float, float]] = {}  # uav -> {old start of a leg: seconds held}
        check_ms, report = 0.0, None
        how = ("with waits re-opened" if waits else "as lowered") + (
            "" if fast else ", ways as cut"
        )
        level = logging.WARNING if waits else logging.INFO  # as lowered: the waits come next
        for _round in range(REFINE_ROUNDS):
            try:
                plan, changes, scene_now = self._refined_plan(event, knowledge, t_now, gaps,
                                                              holds, waits, fast)  # fmt: skip
            except RelayGapError as exc:  # the UAVs the relay serves drifted apart: hold
                if hold_in_step(exc.served, exc.window_s[0], self.placed, holds, t_now):
                    continue
                log.log(level, "refine at t=%.1f s (%s, %s) declined: %s", t_now, event.kind,
                        how, exc)  # fmt: skip
                return None
            except RefineError as exc:
                log.log(level, "refine at t=%.1f s (%s, %s) declined: %s", t_now, event.kind,
                        how, exc)  # fmt: skip
                return None
            t_check = time.perf_counter()
            report = check(plan, self.resolved.rules, scene_now, self.kb, now_s=t_now)
            report, past = future_report(report, t_now)
            check_ms += 1000 * (time.perf_counter() - t_check)
            if report.verdict == "valid" or not (
                self._widen(report, knowledge, gaps) or self._in_step(report, holds, t_now)
            ):
                break
        if report is None:
            log.log(level, "refine at t=%.1f s (%s, %s) declined: no relay track after %d "
                    "rounds of holds", t_now, event.kind, how, REFINE_ROUNDS)  # fmt: skip
            return None
        if report.verdict != "valid":
            errs = [f"{d.code} {d.message}" for d in report.diagnostics if d.is_error][:3]
            log.log(level, "refine at t=%.1f s (%s, %s): the refined plan is %s: %s "
                    "(changes: %s)", t_now, event.kind, how, report.verdict,
                    "; ".join(errs) or "unknown", "; ".join(changes))  # fmt: skip
            return None
        return plan, changes, report, past, check_ms

    def _widen(self, report, knowledge, gaps: Gaps) -> bool:
        """Low legs over ground a mapping scan round a wind zone left unmapped (gaps.widen)."""
        zones = [w for w in self.scene.wind_zones
                 if w.id in knowledge.alerted_wind_zones or self.scene.known.wind_zones]  # fmt: skip
        margin = self.resolved.rules.wind.margin_m + self.kb.limits.tracking_margin_m
        return widen_gaps(report, zones, mapping_altitudes(knowledge.plan), margin,
                          self.kb.limits.tracking_margin_m, gaps)  # fmt: skip

    def _in_step(self, report, holds: dict, t_now: float) -> bool:
        """Two refined UAVs too close (CRF-E302): the one less delayed there holds (in_step)."""
        for pair, t_s in separation_pairs(report, self.placed):
            if hold_in_step(pair, t_s, self.placed, holds, t_now):
                return True
        return False

    # -- building the refined plan ----------------------------------------------------------------
    def _refined_plan(self, event, knowledge, t_now: float, gaps: Gaps | None = None,
                      holds: dict | None = None, waits: bool = True, fast: bool = True):  # fmt: skip
        plan = knowledge.plan
        discovered = dict(knowledge.discovered_obstacles)
        scene_now = scene_as_known(self.scene, discovered)
        ctx = FlightContext.build(self.resolved, scene_now, self.kb, {}, t_now)
        hz = replace(self._hazards(ctx, scene_now, discovered, knowledge),
                     unmapped_m=dict(gaps.ring_m) if gaps else {},
                     gaps=gaps.frozen_discs() if gaps else {})  # fmt: skip
        router = Router(ctx, hz, fast)
        changes: list[str] = []
        futures = {}
        special = {u for u, (t, _acts) in self.relays.items() if u in plan.uavs
                   and relay_end(plan.uavs[u], t.name) > t_now}  # fmt: skip
        maps = mapping_uavs(plan)  # refined first: the ground they leave unmapped is kept off
        for uav, track in sorted(plan.uavs.items(), key=lambda kv: kv[0] not in maps):
            if uav in special:
                continue
            if uav not in maps and router.hz.unmapped is None:
                left = left_unmapped(hz, plan, futures, self.scene, self.resolved.rules)
                router = replace(router, hz=replace(hz, unmapped=left))
            futures[uav] = self._future(ctx, router, uav, track, t_now, changes)
            if waits:
                restore_zero_waits(futures[uav].pieces, self.resolved.tasks, uav, t_now)
            held = insert_holds(futures[uav].pieces, (holds or {}).get(uav, {}), t_now)
            changes += [f"{uav} {h}" for h in held]
        futures = {u: futures[u] for u in plan.uavs if u in futures}
        scheduler = Scheduler(
            self.resolved, plan, t_now, futures, covered_on(ctx) if waits else None
        )
        tracks = scheduler.run()
        self.placed = scheduler.placed
        for uav in sorted(special):
            served = {u for a in self.relays[uav][1] for u in a.served}
            keep = min([diverge_s(plan.uavs[u], tracks[u], t_now) for u in served if u in tracks]
                       + [self._own_conflict_s(router.hz, plan.uavs[uav], t_now)])  # fmt: skip
            if keep < math.inf:
                # the other relays as they fly now (re-made already, else as planned): kept apart
                others = {u: list(plan.uavs[u].waypoints) for u in special if u != uav}
                tracks[uav], t0 = self._relay(ctx, uav, plan.uavs[uav], t_now, keep, tracks,
                                              {**others, **tracks})  # fmt: skip
                changes.append(f"{uav}: relay track re-synthesised from t={t0:.1f} s")
            else:
                tracks[uav] = list(plan.uavs[uav].waypoints)
        for uav in sorted(futures):
            dt = tracks[uav][-1].t_s - plan.uavs[uav].waypoints[-1].t_s
            if abs(dt) > 5e-4:
                changes.append(f"{uav}: ends {dt:+.1f} s later")
        what = (
            ", ".join(sorted(discovered))
            if event.kind != "wind_alert"
            else str(event.details.get("zone", ""))
        )
        note = f"refined at t={t_now:.1f} s ({event.kind}: {what}): " + (
            "; ".join(changes) or "re-verified, no change"
        )
        new = Plan(
            plan.mission,
            plan.scene,
            {u: UavTrack(u, plan.uavs[u].role, tuple(tracks[u])) for u in plan.uavs},
            task_windows(plan, tracks),
            {**plan.hashes, "refined_from": plan.digest()},
            (*plan.notes, note),
        )
        return new, changes or ["re-verified, no change"], scene_now

    def _hazards(self, ctx, scene_now, discovered, knowledge) -> Hazards:
        before = {o.id for o in self.scene.known_obstacles()}
        new = [o for o in scene_now.obstacles if o.id in discovered and o.id not in before]
        cell = float(getattr(getattr(knowledge.ground, "raster", None), "cell", 0.0) or 0.0)
        # the runtime finds conflicts on its map's cells: keep that far more from footprints
        extra = 2.0 * cell * math.sqrt(0.5) + 0.2
        alts = mapping_altitudes(knowledge.plan)
        return Hazards(
            [(o.id, o.solid(), o.footprint()) for o in new],
            list(ctx.winds),
            ctx.clearance_m,
            ctx.clearance_m + extra,
            ctx.wind_margin_m,
            ctx.limits.safe_transit_altitude_m + ctx.limits.tracking_margin_m,
            alts,
        )

    def _future(self, ctx, router, uav, track, t_now: float, changes: list) -> Future:
        past, future, v0 = split_at(track, t_now)
        pieces = pieces_of(future)
        flight = flight_for(ctx, self.scene, uav, track.role)
        speeds = {a.span: a.speed_mps for t in self.resolved.tasks for a in t.actions}
        i = 0
        while i < len(pieces):
            piece = pieces[i]
            if piece.hover:
                bad = conflicts(router.hz, piece.end_p, piece.end_p, piece.old_t1)
                if not bad:
                    i += 1
                    continue
                try:  # taken to the nearest clear point, what follows from there
                    pieces[i : i + 1] = move_hover(router, piece, bad, flight.flimits,
                                                   speeds.get(piece.head.span))  # fmt: skip
                except RefineError as exc:
                    if not self._arrive_outside(router, pieces, i, bad, flight, speeds, v0):
                        raise RefineError(f"{uav} hovers in conflict with {', '.join(bad)}: "
                                          f"{exc}") from None  # fmt: skip
                    changes.append(
                        f"{uav} {pieces[i - 1].head.action} from "
                        f"t={pieces[i - 1].old_t0:.1f} s: {pieces[i - 1].notes[-1]}"
                    )
                    i -= 1  # the leg there is checked again (re-routed where it conflicts)
                    continue
                changes.append(f"{uav} {piece.head.action} from t={piece.old_t0:.1f} s: "
                               f"{pieces[i].notes[-1]}")  # fmt: skip
                _carry(pieces, i + 2, piece.end_p, pieces[i + 1].end_p, flight, speeds)
                i += 2
                continue
            if not piece_conflicts(router.hz, piece):
                i += 1
                continue
            j = i  # a leg ending inside a keep-out is re-routed with the legs after it
            while ends_blocked(router.hz, pieces[j]) and j + 1 < len(pieces) \
                    and not pieces[j + 1].hover:  # fmt: skip
                j += 1
            notes = [list(p.notes) for p in pieces[i : j + 1]]
            for below in (False, True):  # as cut; else come down outside the lower keep-outs
                try:
                    parts = repair_joined(router, pieces[i : j + 1], below) if j > i else \
                        [unless_collapsed(piece, repair_points(router, piece, below))]  # fmt: skip
                    break
                except RefineError as exc:
                    for p, n in zip(pieces[i : j + 1], notes, strict=True):
                        p.notes[:] = n
                    if below:
                        raise RefineError(f"{uav} at t={piece.old_t0:.1f} s: {exc}") from None
            start0 = piece.head.p
            new = []
            for k, part in enumerate(parts, start=i):
                old = pieces[k]
                if part is None:  # a transit the way round replaced, or work wholly in a keep-out
                    why = "replaced by the way round" if old.head.action == "transit" else \
                        "left out, inside the keep-out"  # fmt: skip
                    changes.append(f"{uav} {old.head.action} from t={old.old_t0:.1f} s: "
                                   f"{why} ({old.notes[0]})")  # fmt: skip
                    continue
                new.append(retime_local(old, *part, v0 if k == 0 else 0.0, flight.flimits,
                                        speeds.get(old.head.span)))  # fmt: skip
                dt = new[-1].duration_s - old.duration_s
                changes.append(f"{uav} {old.head.action or 'leg'} from t={old.old_t0:.1f} s: "
                               f"{'; '.join(old.notes)} ({dt:+.1f} s)")  # fmt: skip
            end0 = pieces[j].end_p
            pieces[i : j + 1] = new
            i += len(new)
            end_now = new[-1].end_p if new else start0  # no leg left: what follows starts here
            if math.dist(end_now, end0) > 1e-6:
                _carry(pieces, i, end0, end_now, flight, speeds)
                changes.append(f"{uav}: what followed t={(new[-1] if new else piece).old_t1:.1f} s starts "
                               "where the "
                               "re-routed leg now ends")  # fmt: skip
        return Future(uav, past, pieces, track.waypoints[-1])

    @staticmethod
    def _arrive_outside(router, pieces: list, i: int, bad: list[str], flight, speeds: dict,
                        v0: float) -> bool:  # fmt: skip
        """The hover pieces[i] cannot be left in time: the motion piece before it ends at the
        nearest clear point instead, the hover and what follows from there (hover_move's
        arrive_outside). False when no motion piece leads to it or no clear point is found."""
        before, piece = (pieces[i - 1], pieces[i]) if i else (None, None)
        if before is None or before.hover or math.dist(before.end_p, piece.end_p) > 1e-9:
            return False
        try:
            pieces[i - 1 : i + 1] = arrive_outside(router, before, piece, bad, flight.flimits,
                                                   speeds.get(before.head.span),
                                                   v0 if i == 1 else 0.0)  # fmt: skip
        except RefineError:
            return False
        _carry(pieces, i + 1, piece.end_p, pieces[i].end_p, flight, speeds)
        return True

    def _own_conflict_s(self, hz: Hazards, track: UavTrack, t_now: float) -> float:
        """When the track's first motion piece that now conflicts starts (inf: none does)."""
        _past, future, _v = split_at(track, t_now)
        bad = [p.old_t0 for p in pieces_of(future) if not p.hover and piece_conflicts(hz, p)]
        return min(bad, default=math.inf)

    def _relay(self, ctx, uav: str, track: UavTrack, t_now: float, keep_s: float,
               tracks: dict, others: dict | None = None) -> tuple[list, float]:  # fmt: skip
        """The relay's track re-made for the refined `tracks`, and when the new part starts: its
        old track is kept up to a little before `keep_s` (until then what it serves is
        unchanged, so a short window is asked of the solver), else re-made from now."""
        task, acts = self.relays[uav]
        later = [t for t in self.resolved.tasks if t.uav == uav]
        if later.index(task) != len(later) - 1:
            raise RefineError(f"{uav} has tasks after `{task.name}`; its relay cannot be re-made")
        wps = list(track.waypoints)
        k0 = next(k for k, w in enumerate(wps[:-1]) if w.action == "relay" and w.task == task.name)
        starts = [keep_s - lead for lead in RELAY_LEADS_S if keep_s - lead > t_now]
        error = None
        for t0 in [*starts, t_now]:
            if t0 <= wps[k0].t_s:
                past, v_xy = wps[: k0 + 1], (0.0, 0.0)
            else:
                past, _f, _s = split_at(track, t0)
                v_xy = velocity_at(track, t0)[:2]
            try:
                action = acts[0] if t0 <= wps[k0].t_s else relaying(uav, acts, past[-1])
                return relay_from(ctx, self.scene, track, past, v_xy, task, action, tracks,
                                  others), t0  # fmt: skip
            except RefineError as exc:
                error = exc
                log.info("relay %s re-made from t=%.1f s: %s", uav, t0, exc)
        raise error


def _carry(pieces: list, i: int, old, end, flight, speeds: dict) -> None:
    """The pieces from i on, which began where a re-routed leg used to end (`old`), begin where
    it ends now: hovers there move, and the next motion piece (with a climb or descent there)
    starts from `end`, timed again; the caller's loop then checks them like any other piece."""
    while i < len(pieces) and pieces[i].hover and math.dist(pieces[i].end_p, old) < 1e-9:
        p = pieces[i]
        pieces[i] = Piece([replace(w, p=end) for w in p.wps], end, p.old_t1, True, True, p.notes)
        i += 1
    if i < len(pieces) and not pieces[i].hover:
        p = pieces[i]
        pts = move_start([w.p for w in p.wps] + [p.end_p], old, end[:2])
        p.notes.append("starts where the leg before it now ends")
        pieces[i] = retime(p, pts, list(p.wps), p.old_t0, 0.0, flight.flimits,
                           speeds.get(p.head.span))  # fmt: skip


def diverge_s(old: UavTrack, new: list[Waypoint], t_now: float) -> float:
    """Until when the refined track `new` flies exactly as `old` from t_now (inf: throughout)."""
    a = split_at(old, t_now)[1]
    b = split_at(UavTrack(old.uav, old.role, tuple(new)), t_now)[1]
    for k, (u, w) in enumerate(zip(a, b, strict=False)):
        if abs(u.t_s - w.t_s) > 1e-6 or math.dist(u.p, w.p) > 1e-6:
            if k and a[k - 1].p == u.p == w.p:  # a hover that ends at another time
                return min(u.t_s, w.t_s)
            return a[k - 1].t_s if k else t_now
    return math.inf if len(a) == len(b) else a[min(len(a), len(b)) - 1].t_s


__all__ = ["Piece", "RefineError", "RefineRecord", "make_refiner", "scene_as_known"]
