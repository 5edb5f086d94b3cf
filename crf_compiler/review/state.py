"""The review session: proposals, rejections with feedback, the confirmation that binds hashes."""

from __future__ import annotations

import hashlib
import inspect
import logging
import threading
import time
from dataclasses import dataclass, field

from crf_compiler.review.audit import AuditLog
from crf_compiler.review.planner import Draft, Planner

log = logging.getLogger(__name__)


class ReviewError(Exception):
    """A request the session refuses; `status` is the HTTP status it maps to."""

    def __init__(self, status: int, message: str):
        self.status, self.message = status, message
        super().__init__(message)


def sha256_text(text: str) -> str:
    """`sha256:<hex>` of UTF-8 text."""
    return "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass
class Proposal:
    """One plan shown to the operator, with everything needed to judge and confirm it."""

    id: str
    intent: str
    feedback: tuple[str, ...]
    marks: tuple
    draft: Draft
    parent: str | None = None
    state: str = "proposed"  # proposed | rejected | confirmed
    changes: list[str] = field(default_factory=list)

    @property
    def plan(self):
        return getattr(self.draft.verification, "plan", None)

    @property
    def verdict(self) -> str:
        ver = self.draft.verification
        if ver is not None:
            return ver.verdict
        return "invalid" if self.draft.status in ("invalid", "error") else "unverified"

    @property
    def plan_hash(self) -> str | None:
        plan = self.plan
        return plan.digest() if plan is not None else None

    def hashes(self, scene, kb) -> dict[str, str | None]:
        """What a confirmation of this proposal binds: program, scene, knowledge base, plan."""
        return {
            "program": sha256_text(self.draft.program) if self.draft.program else None,
            "scene": scene.digest(),
            "kb": kb.digest(),
            "plan": self.plan_hash,
        }

    def report(self) -> dict:
        ver = self.draft.verification
        if ver is None:
            return {"verdict": self.verdict, "diagnostics": [], "stats": {}}
        return ver.to_json()

    def not_confirmable(self) -> str:
        """Why this proposal cannot be confirmed ("" when it can): the page shows it in place
        of the confirm button."""
        if self.state != "proposed":
            return f"this proposal is {self.state}"
        if self.draft.status == "clarification" or (self.draft.question and self.plan is None):
            return "the planner asks a question first: answer it in a new request"
        if self.draft.status == "error":
            return self.draft.summary or "the planner failed"
        if self.plan is None:
            return f"there is no plan to confirm (verdict {self.verdict})"
        if self.verdict == "valid":
            return ""
        diags = self.report().get("diagnostics", [])
        bad = [d for d in diags if d.get("severity") in ("error", "unknown")] or diags
        first = "; ".join(f"{d.get('code')}: {d.get('message')}" for d in bad[:2])
        more = f" (+{len(bad) - 2} more)" if len(bad) > 2 else ""
        what = {
            "invalid": "the verifier found a violation",
            "unknown": "the verifier could not prove every rule",
            "unverified": "the plan was not verified",
        }.get(self.verdict, f"the verdict is {self.verdict}")
        return f"only a valid plan can be confirmed: {what}" + (f": {first}{more}" if first else "")

    def to_json(self, scene, kb, with_plan: bool = True) -> dict:
        """The proposal as the page and the API see it."""
        plan = self.plan
        out = {
            "id": self.id,
            "parent": self.parent,
            "state": self.state,
            "status": self.draft.status,
            "verdict": self.verdict,
            "plan_hash": self.plan_hash,
            "hashes": self.hashes(scene, kb),
            "intent": self.intent,
            "feedback": list(self.feedback),
            "marks": [m.to_json() for m in self.marks],
            "summary": self.draft.summary,
            "question": self.draft.question,
            "reasoning": self.draft.reasoning,
            "program": self.draft.program,
            "report": self.report(),
            "changes": list(self.changes),
            "revisions": self.draft.revisions,
            "confirmable": self.verdict == "valid" and plan is not None,
            "not_confirmable": self.not_confirmable(),
        }
        if with_plan:
            out["plan"] = plan.to_json() if plan is not None else None
        return out


def _utc(epoch: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(epoch))


class Progress:
    """What the planner is doing now (GET /api/status): the kind of request, the stage and
    when each began. Kept under its own lock, so it is read while a proposal is planned."""

    def __init__(self, clock=time.monotonic, wall=time.time):
        self._clock, self._wall = clock, wall
        self._lock = threading.Lock()
        self._job: dict | None = None
        self._last: dict | None = None

    def begin(self, kind: str, intent: str, parent: str | None) -> None:
        now, wall = self._clock(), self._wall()
        with self._lock:
            self._job = {
                "kind": kind,
                "intent": intent[:200],
                "parent": parent,
                "stage": "starting",
                "detail": "",
                "t0": now,
                "started_at": wall,
                "stage_t0": now,
                "stages": [{"stage": "starting", "detail": "", "at_s": 0.0}],
            }

    def stage(self, stage: str, detail: str = "") -> None:
        """The planner's report: the stage it entered (a short name) and a detail."""
        now = self._clock()
        with self._lock:
            job = self._job
            if job is None:
                return
            if (job["stage"], job["detail"]) == (stage, detail):
                return
            job.update(stage=str(stage)[:60], detail=str(detail)[:200], stage_t0=now)
            if len(job["stages"]) < 200:
                job["stages"].append(
                    {"stage": job["stage"], "detail": job["detail"], "at_s": now - job["t0"]}
                )

    def end(self, pid: str | None, verdict: str) -> None:
        now = self._clock()
        with self._lock:
            job, self._job = self._job, None
            if job is not None:
                self._last = {
                    "id": pid,
                    "kind": job["kind"],
                    "verdict": verdict,
                    "elapsed_s": round(now - job["t0"], 2),
                    "finished_at": _utc(self._wall()),
                }

    def to_json(self) -> dict:
        now = self._clock()
        with self._lock:
            job, last = self._job, self._last
            planning = None
            if job is not None:
                planning = {
                    "kind": job["kind"],
                    "intent": job["intent"],
                    "parent": job["parent"],
                    "stage": job["stage"],
                    "detail": job["detail"],
                    "started_at": _utc(job["started_at"]),
                    "elapsed_s": round(now - job["t0"], 2),
                    "stage_elapsed_s": round(now - job["stage_t0"], 2),
                    "stages": [{**s, "at_s": round(s["at_s"], 2)} for s in job["stages"]],
                }
            return {"planning": planning, "last": dict(last) if last else None}


def _takes_progress(planner) -> bool:
    try:
        return "progress" in inspect.signature(planner).parameters
    except (TypeError, ValueError):
        return False


def _diff(before: str, after: str) -> list[str]:
    from crf_compiler.grounding.feedback import program_diff

    return list(program_diff(before, after))


class ReviewSession:
    """All state of one review server: the scene and KB, the proposals, the confirmation, the
    audit log and the flight. Methods raise ReviewError for requests that must change nothing."""

    def __init__(self, scene, kb, workdir, planner: Planner, *, seed: int = 0, flight_factory=None):
        self.scene, self.kb, self.workdir = scene, kb, workdir
        self.planner, self.seed = planner, seed
        self.audit = AuditLog(workdir)
        self.proposals: dict[str, Proposal] = {}
        self.confirmation: dict | None = None
        self.flight = None
        self._flight_factory = flight_factory
        self._lock = threading.RLock()
        self.progress = Progress()
        self._progress_kw = _takes_progress(planner)

    # -- proposals ------------------------------------------------------------
    def _plan(self, intent, marks, feedback) -> Draft:
        kw = {"progress": self.progress.stage} if self._progress_kw else {}
        try:
            return self.planner(intent, tuple(marks), tuple(feedback), **kw)
        except Exception as exc:  # noqa: BLE001 - a planner crash is reported, not raised
            log.exception("the planner failed")
            return Draft("error", summary=f"the planner failed: {type(exc).__name__}: {exc}")

    def _add(self, intent, marks, feedback, parent: Proposal | None) -> Proposal:
        self.progress.begin("reject" if parent else "propose", intent, parent and parent.id)
        try:
            prop = self._add_planned(intent, marks, feedback, parent)
        except BaseException:
            self.progress.end(None, "error")
            raise
        self.progress.end(prop.id, prop.verdict)
        return prop

    def _add_planned(self, intent, marks, feedback, parent: Proposal | None) -> Proposal:
        draft = self._plan(intent, marks, feedback)
        self.progress.stage("recording", "audit log")
        pid = f"p{len(self.proposals) + 1}"
        prop = Proposal(pid, intent, tuple(feedback), tuple(marks), draft, parent and parent.id)
        if parent is not None:
            prop.changes = _diff(parent.draft.program, draft.program)
        self.proposals[pid] = prop
        self.audit.append(
            "proposal",
            id=pid,
            parent=prop.parent,
            intent=intent,
            feedback=list(feedback),
            marks=[m.to_json() for m in marks],
            status=draft.status,
            verdict=prop.verdict,
            hashes=prop.hashes(self.scene, self.kb),
            diagnostics=[
                f"{d['code']}: {d['message']}" for d in prop.report().get("diagnostics", [])
            ],
        )
        return prop

    def propose(self, intent: str, marks: tuple = ()) -> Proposal:
        """Plan a new intent (a new dialogue thread); logged with its verdict and hashes."""
        if not intent.strip():
            raise ReviewError(422, "intent: must not be empty")
        with self._lock:
            return self._add(intent.strip(), marks, (), None)

    def get(self, pid: str) -> Proposal:
        prop = self.proposals.get(pid)
        if prop is None:
            raise ReviewError(404, f"no proposal {pid[:100]!r}")
        return prop

    def reject(self, pid: str, feedback: str) -> Proposal:
        """Reject a proposal with feedback; the planner re-plans with all feedback so far."""
        if not feedback.strip():
            raise ReviewError(422, "feedback: must not be empty (say what to change)")
        with self._lock:
            prop = self.get(pid)
            if prop.state != "proposed":
                raise ReviewError(409, f"proposal {pid} is already {prop.state}")
            prop.state = "rejected"
            self.audit.append(
                "rejection", id=pid, feedback=feedback.strip(), plan_hash=prop.plan_hash
            )
            return self._add(prop.intent, prop.marks, (*prop.feedback, feedback.strip()), prop)

    # -- confirmation -----------------------------------------------------------
    def confirm(self, pid: str, plan_hash: str) -> dict:
        """Confirm exactly the reviewed plan: refused (409) unless `plan_hash` is this proposal's
        plan and the verdict is valid. Binds the program, scene, KB and plan hashes; starts
        the flight."""
        with self._lock:
            prop = self.get(pid)
            if self.confirmation is not None:
                raise ReviewError(409, f"proposal {self.confirmation['id']} is already confirmed")
            if prop.state != "proposed":
                raise ReviewError(409, f"proposal {pid} is {prop.state}, it cannot be confirmed")
            if prop.plan is None or prop.verdict != "valid":
                raise ReviewError(
                    409, f"proposal {pid} is {prop.verdict}: only a valid plan can be confirmed"
                )
            if plan_hash != prop.plan_hash:
                raise ReviewError(
                    409,
                    f"plan_hash {plan_hash!r} is not the plan of proposal "
                    f"{pid} ({prop.plan_hash}): review it again",
                )
            prop.state = "confirmed"
            hashes = prop.hashes(self.scene, self.kb)
            entry = self.audit.append("confirmation", id=pid, hashes=hashes)
            # The head at confirmation, kept outside the log: cutting the log back past this
            # confirmation, or rewriting anything before it, no longer matches the record.
            head = {"entries": entry["seq"] + 1, "hash": entry["hash"]}
            self.confirmation = {
                "id": pid,
                "hashes": hashes,
                "audit_hash": entry["hash"],
                "audit_head": head,
            }
            self.audit.record_confirmation(self.confirmation)
            if self._flight_factory is not None:
                self.flight = self._flight_factory(self, prop)
                self.flight.start()
            return dict(self.confirmation)

    def check_binding(self, prop: Proposal) -> None:
        """Raise unless what is about to run is exactly what was confirmed."""
        conf = self.confirmation
        if conf is None or conf["id"] != prop.id:
            raise ReviewError(409, "no confirmation for this plan")
        now = prop.hashes(self.scene, self.kb)
        changed = [k for k, v in conf["hashes"].items() if now.get(k) != v]
        if changed:
            raise ReviewError(409, "changed since confirmation: " + ", ".join(changed))

    def snapshot(self) -> dict:
        """The session at a glance (for GET /api/session)."""
        return {
            "scene": self.scene.name,
            "proposals": [
                {"id": p.id, "state": p.state, "verdict": p.verdict, "parent": p.parent}
                for p in self.proposals.values()
            ],
            "confirmation": self.confirmation,
            "flight": self.flight.status() if self.flight is not None else None,
            "planning": self.progress.to_json()["planning"],
        }
