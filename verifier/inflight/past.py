"""In-flight refinement, what is already flown: a refined plan is proved from now on, so a
violation whose only window ended before now (the flown past, or the planned past of a UAV the
failsafes took off its plan) cannot be undone by the refinement and does not decline it. The
check merges a key's windows and names one: a diagnostic with more windows, or without a
window (coverage, the deadline), still counts."""

from __future__ import annotations

from verifier.report import Report

PAST_EPS_S = 1e-6


def is_past(diagnostic, t_now: float) -> bool:
    """An error whose one violation window ended by t_now."""
    cex = diagnostic.counterexample
    if cex is None or cex.window_s is None or (cex.extra or {}).get("more_windows"):
        return False
    return cex.window_s[1] <= t_now + PAST_EPS_S


def future_report(report: Report, t_now: float) -> tuple[Report, list[str]]:
    """The report without the errors that lie wholly in the past, and those errors' messages."""
    past = [d for d in report.diagnostics if d.is_error and is_past(d, t_now)]
    if not past:
        return report, []
    kept = [d for d in report.diagnostics if not (d.is_error and is_past(d, t_now))]
    out = Report.make(kept, report.stats, report.mission, report.provisional, report.coverage)
    return out, [f"{d.code} {d.message}" for d in past]
