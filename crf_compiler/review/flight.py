"""The confirmed flight: runtime.simulate in a background thread, refinements verified and
logged, abort and pause; the page plays the trace back with live metrics."""

from __future__ import annotations

import logging
import threading
from typing import Any

log = logging.getLogger(__name__)
MAX_STATES = 1500  # state samples sent to the page (evenly thinned)


def _thin(states: list[dict], limit: int = MAX_STATES) -> list[dict]:
    if len(states) <= limit:
        return states
    step = len(states) / limit
    keep = [states[int(k * step)] for k in range(limit)]
    return keep + ([states[-1]] if keep[-1] is not states[-1] else [])


class FlightRunner:
    """Flies a confirmed proposal. The simulation runs ahead of the page, which plays its trace
    back; `abort(t_s)` flies it again (same seed, identical up to t_s) with every UAV sent home
    at t_s, `pause(t_s)`/`resume` hold the playback clock. Every step is in the audit log."""

    def __init__(self, session, proposal, simulate=None):
        self.session, self.proposal = session, proposal
        self._simulate = simulate
        self.state = "starting"  # starting | simulating | done | failed
        self.error = ""
        self.result: dict | None = None
        self.refinements: list[dict] = []
        self._refiner = None  # built on the first event, for the confirmed program
        self.abort_s: float | None = None
        self.paused_at: float | None = None
        self.generation = 0
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    # -- control ----------------------------------------------------------------
    def start(self) -> None:
        """Start (or restart after an abort) the simulation thread."""
        self.session.check_binding(self.proposal)
        with self._lock:
            self.generation += 1
            self.state, self.result, self.refinements = "simulating", None, []
            gen = self.generation
        self.session.audit.append(
            "flight_start",
            id=self.proposal.id,
            plan_hash=self.proposal.plan_hash,
            seed=self.session.seed,
            abort_s=self.abort_s,
        )
        self._thread = threading.Thread(target=self._run, args=(gen,), daemon=True)
        self._thread.start()

    def join(self, timeout_s: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout_s)

    def abort(self, t_s: float) -> None:
        """Every UAV home from t_s (the playback time the operator pressed abort)."""
        from crf_compiler.review.state import ReviewError

        if self.abort_s is not None:
            raise ReviewError(409, f"the flight was already aborted at t = {self.abort_s:g} s")
        if self.state == "simulating":
            raise ReviewError(409, "the flight is still being simulated; abort once it plays")
        self.join()
        self.abort_s = max(0.0, float(t_s))
        self.session.audit.append("abort", id=self.proposal.id, t_s=self.abort_s)
        self.start()

    def pause(self, t_s: float) -> None:
        self.paused_at = max(0.0, float(t_s))
        self.session.audit.append("pause", id=self.proposal.id, t_s=self.paused_at)

    def resume(self) -> None:
        from crf_compiler.review.state import ReviewError

        if self.paused_at is None:
            raise ReviewError(409, "the flight is not paused")
        self.session.audit.append("resume", id=self.proposal.id, t_s=self.paused_at)
        self.paused_at = None

    # -- the simulation -----------------------------------------------------------
    def _run(self, gen: int) -> None:
        try:
            result = self._fly()
        except Exception as exc:  # noqa: BLE001 - shown to the operator, and logged
            log.exception("the flight simulation failed")
            with self._lock:
                if gen == self.generation:
                    self.state, self.error = "failed", f"{type(exc).__name__}: {exc}"
            self.session.audit.append("flight_failed", id=self.proposal.id, error=str(exc))
            return
        with self._lock:
            if gen != self.generation:
                return
            self.result, self.state = result, "done"
        m = result["metrics"]
        self.session.audit.append(
            "flight_end",
            id=self.proposal.id,
            success=m.get("success"),
            mission_time_s=m.get("mission_time_s"),
            replans=m.get("replans"),
            violations=len(m.get("violations", [])),
        )

    def _fly(self) -> dict:
        from runtime import Verification

        simulate = self._simulate
        if simulate is None:
            from runtime import simulate
        prop = self.proposal
        ver = prop.draft.verification
        record = Verification(prop.verdict, prop.plan_hash, getattr(ver, "rules", None))
        res = simulate(
            prop.plan,
            self.session.scene,
            self.session.kb,
            seed=self.session.seed,
            replan=True,
            refine=self._refine,
            verification=record,
            abort_s=self.abort_s,
        )
        trace = res.trace_events
        states = [e for e in trace if e.get("kind") == "state"]
        rest = [e for e in trace if e.get("kind") not in ("state", "header")]
        others = [e for e in rest if e.get("type") != "map_update"] + _map_updates(rest)
        others.sort(key=lambda e: e.get("t_s", 0.0))
        return {"metrics": res.metrics, "states": _thin(states), "events": others}

    def _refine(self, event, knowledge) -> Any:
        """The runtime's hook: refine the confirmed program with what is known at the event
        (provisional legs re-routed, announced wind zones avoided, the flown past kept); swapped
        in only when it verifies valid, and logged either way."""
        prop = self.proposal
        entry = {
            "id": prop.id,
            "event": event.kind,
            "uavs": list(event.uavs),
            "program_hash": self.session.confirmation["hashes"]["program"],
        }
        if self._refiner is None:
            from verifier.inflight.refine import make_refiner

            self._refiner = make_refiner(
                prop.draft.program, "mission.crf", self.session.scene, self.session.kb
            )
        out = self._refiner(event, knowledge)
        if out is None:
            entry.update(
                outcome="rejected",
                verdict="invalid",
                reason="no refined plan keeps every rule; the runtime holds or returns "
                "the affected UAVs",
            )
            self._log_refinement(event.t_s, entry)
            return None
        plan, record = out
        entry.update(
            outcome="swapped in",
            verdict=record.verdict,
            plan_hash=record.plan_digest,
            parent_hash=record.parent_digest,
            changes=list(record.changes)[:10],
        )
        self._log_refinement(event.t_s, entry)
        return plan, record

    def _log_refinement(self, t_s: float, entry: dict) -> None:
        audit = self.session.audit.append("refinement", t_s=t_s, **entry)
        self.refinements.append({**entry, "t_s": round(t_s, 3), "audit_hash": audit["hash"]})

    def status(self, full: bool = False) -> dict:
        """The flight for the page; `full` adds the trace (states thinned, events)."""
        out = {
            "id": self.proposal.id,
            "state": self.state,
            "error": self.error,
            "generation": self.generation,
            "abort_s": self.abort_s,
            "paused_at": self.paused_at,
            "refinements": list(self.refinements),
            "metrics": self.result["metrics"] if self.result else None,
        }
        if full and self.result:
            out["states"], out["events"] = self.result["states"], self.result["events"]
        return out


def _map_updates(events: list[dict]) -> list[dict]:
    """Keep one map_update per second (the page needs the mapped-cell count, not every frame)."""
    seen, out = set(), []
    for e in events:
        if e.get("type") == "map_update":
            key = int(e.get("t_s", 0.0))
            if key not in seen:
                seen.add(key)
                out.append(e)
    return out
