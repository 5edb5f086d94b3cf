"""Lowering: a resolved program -> a timed Plan. Tasks are scheduled by their conditions, earliest
possible start first; each action becomes flyable, time-stamped waypoints of its UAV's Flight
(verifier.lowering.flight: routes on the corner graph or OMPL, scans from the pattern module,
relay tracks from verifier.relay). The lowerer is the flights' FlightScheduler
(verifier.lowering.scheduling): it answers when conditions hold and when UAVs land. Every choice
is made in a fixed order, so the plan is deterministic."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from dsl.diagnostics import Diagnostic, Related
from verifier.lowering.context import FlightContext
from verifier.lowering.flight import Flight
from verifier.lowering.kinematics import KinematicsError
from verifier.plan import Plan, TaskWindow, UavTrack, sha256_text
from verifier.resolution.resolved import RCondition, Resolved, RTask

log = logging.getLogger(__name__)


@dataclass
class LowerResult:
    plan: Plan | None
    diagnostics: tuple[Diagnostic, ...] = ()
    notes: tuple[str, ...] = ()


@dataclass
class _Schedule:
    """What is known so far: the windows of the tasks lowered."""

    windows: dict[str, TaskWindow] = field(default_factory=dict)


class _Lowerer:
    """Schedules the tasks and lowers each on its UAV's Flight; the flights' FlightScheduler."""

    def __init__(
        self,
        resolved: Resolved,
        scene,
        kb,
        *,
        choices: dict | None = None,
        known_t_s: float = 0.0,
        program_text: str = "",
    ) -> None:
        self.r = resolved
        self.scene = scene
        self.kb = kb
        self.program_text = program_text
        self.ctx = FlightContext.build(resolved, scene, kb, choices or {}, known_t_s)
        self.sched = _Schedule()
        self.flights: dict[str, Flight] = {}
        self.diags: list[Diagnostic] = []
        self.blocked: set[str] = set()  # UAVs with a task that can never start

    # -- scheduling ----------------------------------------------------------------------------
    def run(self) -> LowerResult:
        uav_ids = [u.id for u in self.scene.uavs]
        for uav in uav_ids:
            pad = self.scene.uav_start(uav).position
            role = self.r.roles.get(uav, self.kb.fleet[uav].role if uav in self.kb.fleet else "")
            self.flights[uav] = Flight(uav, role, pad, self.ctx)
        pending = [t for t in self.r.tasks if t.uav in self.flights]
        for t in self.r.tasks:
            if t.uav not in self.flights:
                self.diags.append(
                    Diagnostic("CRF-E101", f"{t.uav} has no pad in scene {self.scene.name}", t.span)
                )
        order = {id(t): i for i, t in enumerate(self.r.tasks)}
        while pending:
            # A UAV's tasks run in program order: only the first pending task of each UAV can be
            # ready (so a long chain of tasks costs O(n) per step, not O(n^2)).
            heads = list({t.uav: t for t in reversed(pending)}.values())
            pend_names = {t.name for t in pending}
            ready = [t for t in heads if self._ready(t, pending, pend_names)]
            if not ready:
                self._deadlock(pending)
                break
            # Earliest possible start first; ties in program order.
            task = min(ready, key=lambda t: (self._start_time(t), order[id(t)]))
            self._lower_task(task)
            pending.remove(task)
        return self._finish()

    def _refs(self, cond: RCondition | None) -> list[str]:
        if cond is None:
            return []
        return [a[1] for a in cond.atoms if a[0] in ("done", "covered")]

    def _ready(self, task: RTask, pending: list[RTask], pend_names: set[str]) -> bool:
        """Whether the first pending task of its UAV waits on no pending task."""
        refs = self._refs(task.after)
        for a in task.actions:
            refs += self._refs(a.until)
            if a.until is None and a.kind == "relay":
                refs += [t.name for t in pending if t.uav in a.served]
            if a.until is None and a.kind == "station":
                refs += [t.name for t in pending if t.uav != task.uav]
        return not (set(refs) - {task.name}) & pend_names

    def _start_time(self, task: RTask) -> float:
        f = self.flights[task.uav]
        t = f.t
        cond_t = self.condition_time(task.after)
        return max(t, cond_t if cond_t is not None else math.inf)

    def condition_time(self, cond: RCondition | None) -> float | None:
        """When a condition first holds (None: never)."""
        if cond is None:
            return 0.0
        t = 0.0
        for atom in cond.atoms:
            if atom[0] == "time":
                t = max(t, atom[1])
            elif atom[0] == "done":
                w = self.sched.windows.get(atom[1])
                if w is None:
                    return None
                t = max(t, w.end_s)
            else:
                _, task, region, frac, label = atom
                ct = self.ctx.covered_time(
                    self.flights, self.sched.windows.get(task), task, region, frac
                )
                if ct is None:
                    return None
                t = max(t, ct)
        return t

    def _lower_task(self, task: RTask) -> None:
        f = self.flights[task.uav]
        if task.uav in self.blocked:
            return  # an earlier task of this UAV never starts, so neither does this one
        start = self.condition_time(task.after)
        if start is None:
            self.diags.append(
                Diagnostic(
                    "CRF-E202",
                    f"task `{task.name}` waits for a condition that never holds, so "
                    f"{task.uav} never starts it (nor its later tasks)",
                    task.after.span if task.after else task.span,
                    hint="a coverage its task never reaches, or a task that never finishes",
                )
            )
            self.blocked.add(task.uav)
            return
        t0 = max(f.t, start)
        f.hover_until(t0)
        for action in task.actions:
            try:
                self.diags.extend(f.fly(action, task, self))
            except KinematicsError as exc:  # the timing could not finish: unknown, never valid
                self.diags.append(
                    Diagnostic(
                        "CRF-U901",
                        f"{task.uav}'s `{action.kind}` could not be timed within the "
                        f"flight limits ({exc}); this task and {task.uav}'s later ones are not lowered",
                        action.span,
                        hint="try another pattern, spacing or altitude for this action",
                    )
                )
                self.blocked.add(task.uav)
                break
        self.sched.windows[task.name] = TaskWindow(task.name, task.uav, t0, f.t, task.span)

    # -- what the flights ask (FlightScheduler) --------------------------------------------------
    def served_end_s(self, served: tuple[str, ...]) -> float:
        """When the last of these UAVs has landed (for `relay` without `until`)."""
        return max((self.flights[u].landed_s() for u in served if u in self.flights), default=0.0)

    def others_end_s(self, uav: str) -> float:
        """When the last other UAV has landed (for `station` without `until`)."""
        return max((f.landed_s() for u, f in self.flights.items() if u != uav), default=0.0)

    def track(self, uav: str) -> UavTrack:
        """The track of `uav` as lowered so far."""
        return self.flights[uav].track()

    def _deadlock(self, pending: list[RTask]) -> None:
        names = [t.name for t in pending]
        first = pending[0]
        self.diags.append(
            Diagnostic(
                "CRF-E201",
                "tasks wait on each other and can never start: " + ", ".join(names),
                first.after.span if first.after else first.span,
                tuple(Related(f"`{t.name}` waits here", (t.after or t).span) for t in pending[1:]),
                hint="a relay or station without `until` waits for the UAVs it serves to land",
            )
        )

    def _finish(self) -> LowerResult:
        tracks = {u: UavTrack(u, f.role, tuple(f.waypoints)) for u, f in self.flights.items()}
        hashes = {"scene": self.scene.digest(), "kb": self.kb.digest()}
        if self.program_text:
            hashes["program"] = sha256_text(self.program_text)
        plan = Plan(
            self.r.program.name,
            self.scene.name,
            tracks,
            dict(self.sched.windows),
            hashes,
            tuple(self.ctx.notes),
        )
        return LowerResult(plan, tuple(self.diags), tuple(self.ctx.notes))


def lower(
    resolved: Resolved,
    scene,
    kb,
    *,
    choices: dict | None = None,
    known_t_s: float = 0.0,
    program_text: str = "",
) -> LowerResult:
    """Compile a resolved program to a Plan. `known_t_s`: the time up to which alerts are known
    (wind zones announced by then are avoided). `choices`: candidate indices per scan, for the
    caller's search over alternatives."""
    return _Lowerer(
        resolved, scene, kb, choices=choices, known_t_s=known_t_s, program_text=program_text
    ).run()
