"""CRF-E204: constraints that cannot all hold (altitude rules, a deadline shorter than any
flight), found as unsat cores of tracked z3 assertions."""

from __future__ import annotations

import z3

from dsl import ast as A
from dsl.diagnostics import Diagnostic, Related
from verifier.resolution.rules import Rules


def contradictions(rules: Rules, program: A.Program, kb) -> list[Diagnostic]:
    """CRF-E204: constraints that cannot all hold, found as unsat cores of tracked assertions."""
    out: list[Diagnostic] = []
    uavs = sorted({r.uav for r in rules.altitudes} | {b.uav for b in rules.bands})
    for uav in uavs:
        s = z3.Solver()
        tracked: dict[str, tuple[str, object]] = {}
        general = [r for r in rules.altitudes if r.uav == uav and not r.over_unmapped]
        contexts = [("cruise", None)] + [(f"band:{b.task}", b) for b in rules.bands if b.uav == uav]
        for ctx, band in contexts:
            h = z3.Real(f"alt_{uav}_{ctx}")
            for i, r in enumerate(general):
                p = z3.Bool(f"{ctx}_rule{i}")
                tracked[str(p)] = (f"altitude {uav} {r.op} {r.limit_m:g} m", r.span)
                s.assert_and_track(h >= r.limit_m if r.op == ">=" else h <= r.limit_m, p)
            p = z3.Bool(f"{ctx}_ceiling")
            tracked[str(p)] = (f"the ceiling of {rules.ceiling_m:g} m", None)
            s.assert_and_track(h <= rules.ceiling_m, p)
            if band is not None:
                p = z3.Bool(f"{ctx}_band")
                tracked[str(p)] = (
                    f"altitude {uav} in {band.low_m:g} .. {band.high_m:g} m",
                    band.span,
                )
                s.assert_and_track(z3.And(h >= band.low_m, h <= band.high_m), p)
            s.assert_and_track(h > 0, z3.Bool(f"{ctx}_positive"))
            tracked[f"{ctx}_positive"] = ("flight above the ground", None)
        if s.check() == z3.unsat:
            core = _ordered(tracked[str(c)] for c in s.unsat_core())
            spans = [sp for _, sp in core if sp is not None]
            if not spans:
                continue
            text = " and ".join(w for w, _ in core)
            out.append(
                Diagnostic(
                    "CRF-E204",
                    f"altitude rules for {uav} contradict each other: {text}",
                    spans[0],
                    tuple(
                        Related(w, sp) for w, sp in core[1:] if sp is not None and sp != spans[0]
                    ),
                    hint="remove or relax one of these statements",
                )
            )
    out.extend(_deadline_contradiction(rules, program, kb))
    return out


def _deadline_contradiction(rules: Rules, program: A.Program, kb) -> list[Diagnostic]:
    """A deadline shorter than the climb and descent of any UAV's first take-off."""
    if rules.deadline_s is None:
        return []
    lim = kb.limits
    s = z3.Solver()
    end = z3.Real("mission_end")
    s.assert_and_track(end <= rules.deadline_s, z3.Bool("deadline"))
    tracked = {"deadline": ("the deadline", rules.deadline_span)}
    for i, t in enumerate(program.tasks):
        first = next((a for a in t.actions if isinstance(a, A.Takeoff)), None)
        if first is None or first.altitude.kind != "length":
            continue
        h = first.altitude.si
        need = round(h / lim.climb_rate_mps + h / lim.descent_rate_mps, 3)
        name = f"takeoff_{i}"  # by position: a duplicate task name is CRF-E102, not a z3 error
        s.assert_and_track(end >= need, z3.Bool(name))
        tracked[name] = (f"climbing to {h:g} m and landing takes {need:g} s", first.span)
    if s.check() != z3.unsat:
        return []
    core = _ordered(tracked[str(c)] for c in s.unsat_core())
    other = [(w, sp) for w, sp in core if w != "the deadline"]
    return [
        Diagnostic(
            "CRF-E204",
            f"the deadline of {rules.deadline_s:g} s is shorter than any "
            f"flight: {other[0][0] if other else ''}",
            rules.deadline_span,
            tuple(Related(w, sp) for w, sp in other),
            hint="give more time",
        )
    ]


def _ordered(core) -> list:
    """Unsat-core entries in source order (z3 returns them in no fixed order), the KB's last."""
    return sorted(
        core, key=lambda e: (e[1] is None, (e[1].line, e[1].column) if e[1] else (0, 0), e[0])
    )
