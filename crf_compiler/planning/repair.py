"""Checking candidate programs and the bounded repair loop (diagnostics back to the planner)."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import dsl
from dsl.diagnostics import Diagnostic

log = logging.getLogger(__name__)

VerifyFn = Callable[[str, str, Any, Any], Any]  # verifier.verify(text, filename, scene, kb)
VERDICT_RANK = {"valid": 0, "unknown": 1, "unverified": 2, "invalid": 3}


@dataclass(frozen=True)
class CheckOutcome:
    """A program checked: verdict, diagnostics, the report document, mission time if known."""

    verdict: str
    diagnostics: tuple[Diagnostic, ...]
    report_json: dict
    duration_s: float | None = None
    plan: Any = None


def default_verify() -> VerifyFn | None:
    """`verifier.verify` when the verifier is installed, else None (parse-only checks)."""
    try:  # an optional-install guard, not a cycle: the verifier imports nothing of ours
        from verifier import verify
    except ImportError:
        return None
    return verify


def make_checker(
    scene: Any, kb: Any, verify: VerifyFn | None
) -> Callable[[str, str], CheckOutcome]:
    """A function (text, filename) -> CheckOutcome: the verifier when given, else dsl.parse
    only, whose verdict is `unverified` (never `valid`)."""

    def check(text: str, filename: str) -> CheckOutcome:
        if verify is None:
            return _parse_only(text, filename)
        try:
            result = verify(text, filename, scene, kb)
        except Exception as exc:  # a verifier bug must not end the pipeline with a traceback
            log.warning("the verifier failed on %s: %s", filename, exc)
            log.debug("verifier traceback", exc_info=True)
            return _verifier_failed(exc)
        # verifier.verify returns a Verification (verdict, diagnostics, to_json, plan, report);
        # a bare Report is accepted too.
        holder = result if hasattr(result, "verdict") else result.report
        plan = getattr(result, "plan", None)
        report = getattr(result, "report", None)
        stats = getattr(report, "stats", None) or {}
        duration = stats.get("duration_s") if isinstance(stats, dict) else None
        if duration is None and plan is not None:
            duration = plan.duration_s
        return CheckOutcome(
            holder.verdict,
            tuple(holder.diagnostics),
            holder.to_json(),
            None if duration is None else float(duration),
            plan,
        )

    return check


def _verifier_failed(exc: Exception) -> CheckOutcome:
    """An internal verifier error: the verdict is `unknown` (never valid), and says why."""
    d = Diagnostic(
        "CRF-U901",
        f"the verifier failed: {type(exc).__name__}: {exc}",
        hint="an internal error of the verifier; report it with the program",
    )
    report = {"verdict": "unknown", "mission": "", "diagnostics": [d.to_json()], "stats": {}}
    return CheckOutcome("unknown", (d,), report)


def _parse_only(text: str, filename: str) -> CheckOutcome:
    result = dsl.parse(text, filename)
    diags = tuple(result.diagnostics)
    verdict = "invalid" if any(d.is_error for d in diags) else "unverified"
    mission = getattr(result.program, "name", "") if result.program is not None else ""
    report = {
        "verdict": verdict,
        "mission": mission,
        "diagnostics": [d.to_json() for d in diags],
        "stats": {},
        "note": "no verifier available: syntax checked only",
    }
    return CheckOutcome(verdict, diags, report)


def concise_diagnostics(diagnostics: tuple[Diagnostic, ...], limit: int = 8) -> list[dict]:
    """What goes back to the planner: errors (then unknowns) as code, line, message, hint."""
    ranked = sorted(
        (d for d in diagnostics if d.severity in ("error", "unknown")),
        key=lambda d: (d.severity != "error", d.span.line if d.span else 0),
    )
    out = []
    for d in ranked[:limit]:
        item = {"code": d.code, "line": d.span.line if d.span else None, "message": d.message}
        if d.hint:
            item["hint"] = d.hint
        out.append(item)
    return out


@dataclass
class Attempt:
    """One program that was checked, with where it came from."""

    round: int
    name: str
    program_text: str
    verdict: str
    diagnostics: list[dict]
    duration_s: float | None = None
    fed_back: list[dict] | None = None  # the diagnostics this round answered
    error: str | None = None
    stage: str = "initial"  # "initial" or "feedback N"

    def to_json(self) -> dict:
        out = {
            "stage": self.stage,
            "round": self.round,
            "candidate": self.name,
            "verdict": self.verdict,
            "duration_s": None if self.duration_s is None else round(self.duration_s, 3),
            "diagnostics": self.diagnostics,
            "program": self.program_text,
        }
        if self.fed_back is not None:
            out["answering"] = self.fed_back
        if self.error:
            out["error"] = self.error
        return out


@dataclass
class RepairResult:
    """The chosen attempt (None if nothing usable), every attempt, and the last PlanAttempt."""

    chosen: Attempt | None
    outcome: CheckOutcome | None
    attempts: list[Attempt] = field(default_factory=list)
    plan_attempt: Any = None
    stopped: str = ""
    last: tuple[Attempt, CheckOutcome] | None = None  # the last primary checked


def _best(scored: list[tuple[Attempt, CheckOutcome]]) -> tuple[Attempt, CheckOutcome] | None:
    """Valid candidates by mission time (then offer order); else the first unverified or
    unknown one; never an invalid one."""
    usable = [(a, o) for a, o in scored if o.verdict != "invalid"]
    if not usable:
        return None
    valid = [(i, a, o) for i, (a, o) in enumerate(usable) if o.verdict == "valid"]
    if valid:
        i, a, o = min(
            valid,
            key=lambda v: (v[2].duration_s if v[2].duration_s is not None else float("inf"), v[0]),
        )
        return a, o
    return min(usable, key=lambda ao: VERDICT_RANK[ao[1].verdict])


def repair_loop(
    plan_fn: Callable[[list[dict] | None, str | None], Any],
    check: Callable[[str, str], CheckOutcome],
    max_rounds: int = 3,
    filename: str = "mission.crf",
) -> RepairResult:
    """Plan, check every candidate, and feed the primary's diagnostics back until a candidate
    is usable or `max_rounds` repair rounds are spent (or the planner repeats itself)."""
    result = RepairResult(None, None)
    feedback: list[dict] | None = None
    previous: str | None = None
    seen: set[str] = set()
    for rnd in range(max_rounds + 1):
        pa = plan_fn(feedback, previous)
        result.plan_attempt = pa
        if pa.error or not pa.program_text.strip():
            err = pa.error or "the planner returned no program"
            result.attempts.append(
                Attempt(rnd, pa.name, pa.program_text, "invalid", [], None, feedback, err)
            )
            if feedback and feedback[0].get("message") == err:
                result.stopped = f"the planner failed twice the same way: {err}"
                break
            feedback, previous = [{"code": "no-program", "line": None, "message": err}], None
            continue
        if pa.program_text in seen:
            result.stopped = "the planner repeated a program it already proposed"
            break
        candidates = [(pa.name, pa.program_text)] + [
            (a.name, a.program_text) for a in pa.alternatives
        ]
        scored = []
        for name, text in candidates:
            seen.add(text)
            outcome = check(text, filename)
            att = Attempt(
                rnd,
                name,
                text,
                outcome.verdict,
                [d.to_json() for d in outcome.diagnostics],
                outcome.duration_s,
                feedback if name == pa.name else None,
            )
            result.attempts.append(att)
            scored.append((att, outcome))
        result.last = scored[0]
        best = _best(scored)
        if best is not None:
            result.chosen, result.outcome = best
            return result
        feedback = concise_diagnostics(scored[0][1].diagnostics)
        previous = pa.program_text
        log.info("repair round %d: %d diagnostics fed back", rnd + 1, len(feedback))
    if not result.stopped:
        result.stopped = f"no usable program after {max_rounds} repair round(s)"
    return result
