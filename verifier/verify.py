"""`verify`: the compiler's phases in order, from mission text to a checked plan.

dsl.parse      text -> Program                       (CRF-E001, E002)
resolve        Program + scene + KB -> Resolved       (CRF-E1xx, E201, E204, W603)
lower          Resolved -> Plan                       (CRF-E202, E308, E402)
check          Plan + Rules -> Report                 (CRF-E203, E205, E3xx, E4xx, E5xx, W6xx)
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

from dsl import ast as A
from dsl import parse
from dsl.diagnostics import Diagnostic, has_errors, sort_key
from dsl.span import Span
from verifier.checks.run import check
from verifier.lowering.lower import lower
from verifier.plan import Plan
from verifier.resolution.resolve import resolve
from verifier.resolution.rules import Rules


@dataclass
class Verification:
    """Everything the phases produced. `verdict`: valid | invalid | unknown | unverified."""

    verdict: str
    mission: str
    diagnostics: tuple[Diagnostic, ...]
    program: A.Program | None = None
    rules: Rules | None = None
    plan: Plan | None = None
    report: object = None  # verifier.report.Report when the plan was checked
    timings_ms: dict = field(default_factory=dict)

    @property
    def errors(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if d.is_error)

    def stats(self) -> dict:
        """The check's stats and the phases' timings (to_json's "stats", without the plan
        digest and diagnostics to_json also builds)."""
        stats = dict(getattr(self.report, "stats", {}) or {})
        stats.update({f"{k}_ms": round(v, 1) for k, v in self.timings_ms.items()})
        return stats

    def to_json(self) -> dict:
        out = {
            "verdict": self.verdict,
            "mission": self.mission,
            "diagnostics": [d.to_json() for d in self.diagnostics],
            "stats": self.stats(),
        }
        if self.plan is not None:
            out["plan_hash"] = self.plan.digest()
        if self.report is not None:
            rep = self.report.to_json()
            for key in ("provisional", "coverage"):
                if key in rep:
                    out[key] = rep[key]
        return out


def _verdict(diags, checked: bool) -> str:
    if has_errors(diags):
        return "invalid"
    if any(d.code == "CRF-U901" for d in diags):
        return "unknown"
    return "valid" if checked else "unverified"


def verify(
    text: str, filename: str, scene, kb, *, known_t_s: float = 0.0, choices: dict | None = None
) -> Verification:
    """Parse, resolve, lower and check a mission. Without a scene: syntax and what the KB alone
    can tell, verdict `unverified` (or `invalid`)."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    parsed = parse(text, filename)
    timings["parse"] = (time.perf_counter() - t0) * 1000
    if parsed.program is None:
        return Verification("invalid", "", parsed.diagnostics, timings_ms=timings)
    program = parsed.program
    t0 = time.perf_counter()
    resolved = resolve(program, scene, kb)
    timings["resolve"] = (time.perf_counter() - t0) * 1000
    diags = list(resolved.diagnostics)
    if scene is None or has_errors(diags):
        return Verification(
            _verdict(diags, False),
            program.name,
            tuple(sorted(diags, key=sort_key)),
            program,
            resolved.rules,
            timings_ms=timings,
        )
    t0 = time.perf_counter()
    lowered = lower(resolved, scene, kb, choices=choices, known_t_s=known_t_s, program_text=text)
    timings["lower"] = (time.perf_counter() - t0) * 1000
    diags += lowered.diagnostics
    plan = lowered.plan
    report = None
    if plan is not None:
        t0 = time.perf_counter()
        report = check(plan, resolved.rules, scene, kb, now_s=known_t_s, flyable=True)
        timings["check"] = (time.perf_counter() - t0) * 1000
        found = without_missing_tracks(list(report.diagnostics), plan, lowered.diagnostics)
        diags += found + _provisional_notes(report)
    diags = _dedupe([_placed(d, program) for d in diags])
    return Verification(
        _verdict(diags, plan is not None),
        program.name,
        tuple(sorted(diags, key=sort_key)),
        program,
        resolved.rules,
        plan,
        report,
        timings,
    )


def missing_tracks(plan: Plan, lowering_diags) -> dict[str, tuple[float, object]]:
    """The relays whose track could not be made (CRF-E402 or CRF-U901 at their `relay` action):
    uav -> (the time the relay action starts, its span). The plan holds a placeholder there
    (the relay hovering), which is no track the program asked for."""
    failed = {
        d.span for d in lowering_diags if d.code in ("CRF-E402", "CRF-U901") and d.span is not None
    }
    out: dict[str, tuple[float, object]] = {}
    for uav in sorted(plan.uavs):
        for w in plan.uavs[uav].waypoints:
            if w.action == "relay" and w.span in failed:
                out.setdefault(uav, (w.t_s, w.span))
                break
    return out


def without_missing_tracks(found: list[Diagnostic], plan: Plan, lowering_diags) -> list[Diagnostic]:
    """What depends on a relay track that does not exist is not a finding: a check's diagnostic
    that involves such a relay at or after its relay action started (its position in the
    counterexample, or the relay action as its place) is dropped; the relay action's own
    CRF-E402 / CRF-U901 says that no track was found."""
    missing = missing_tracks(plan, lowering_diags)
    if not missing:
        return found

    def depends(d: Diagnostic) -> bool:
        spans = {d.span, *(r.span for r in d.related)}
        cex = d.counterexample
        for uav, (t0, span) in missing.items():
            if span in spans:
                return True
            if cex is not None and uav in (cex.positions or {}):
                t = cex.t_s if cex.t_s is not None else (cex.window_s or (t0, t0))[1]
                if t >= t0 - 1e-6:
                    return True
        return False

    return [d for d in found if not depends(d)]


def _provisional_notes(report) -> list[Diagnostic]:
    """One CRF-W602 per action whose low legs will be re-routed once mapping has revealed the
    ground below them."""
    by_span: dict = {}
    for leg in report.provisional:
        by_span.setdefault((leg.uav, leg.span), []).append(leg)
    out = []
    for (uav, span), legs in sorted(by_span.items(), key=lambda kv: (kv[0][0], kv[1][0].start_s)):
        start, end = legs[0].start_s, legs[-1].end_s
        out.append(
            Diagnostic(
                "CRF-W602",
                f"{uav} flies {len(legs)} low leg(s) between t = {start:.0f} s and "
                f"{end:.0f} s over ground mapped by then; they are re-routed around the obstacles "
                "mapping reveals and re-verified before they are flown",
                span,
            )
        )
    return out


def _placed(d: Diagnostic, program: A.Program) -> Diagnostic:
    """A diagnostic of a knowledge-base rule has no statement of its own: it is placed at the
    action that broke it (its first related span), so every diagnostic points into the program;
    one about the whole plan (a check that could not finish) at the `mission` keyword."""
    if d.span is not None:
        return d
    if not d.related:
        s = program.span
        return dataclasses.replace(d, span=Span(s.line, s.column, s.line, s.column + 7, s.file))
    first, rest = d.related[0], d.related[1:]
    return dataclasses.replace(d, span=first.span, related=rest)


def _dedupe(diags: list[Diagnostic]) -> list[Diagnostic]:
    seen, out = set(), []
    for d in diags:
        key = (d.code, d.message, d.span)
        if key not in seen:
            seen.add(key)
            out.append(d)
    return out
