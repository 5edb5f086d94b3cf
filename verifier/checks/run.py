"""The `check` phase: every rule and objective of a compiled plan, as one Report."""

from __future__ import annotations

import logging
import math
import time
from importlib import import_module

from dsl.diagnostics import Diagnostic
from verifier.checks import CHECK_MODULES, FLYABLE_MODULE, all_checks
from verifier.checks.common import CheckIncomplete
from verifier.checks.context import Context
from verifier.geometry.raster import MappedRaster
from verifier.plan import Plan
from verifier.report import ProvisionalLeg, Report
from verifier.resolution.rules import Rules

log = logging.getLogger(__name__)


def check(
    plan: Plan,
    rules: Rules,
    scene,
    kb=None,
    *,
    mapped: MappedRaster | None = None,
    now_s: float = 0.0,
    flyable: bool = False,
) -> Report:
    """Check `plan` against `rules`, the scene (what is known of it at now_s) and the KB.

    Runs the checks of `verifier.checks` in order (deadline and endurance, landing, clearance,
    separation, altitude, rule 2, geofence, avoided regions, wind zones, links, coverage, duty
    bands), and with `flyable` the whole plan's flyability (verifier.checks.flyable: a compiled
    plan that is not flyable is a compiler defect, CRF-U901). Verdict: any error -> invalid;
    else any CRF-U901 -> unknown; else valid.
    Raises ValueError naming the UAV and waypoint when the plan itself is malformed."""
    start = time.perf_counter()
    validate_plan(plan)
    if mapped is None:
        mapped = MappedRaster.from_plan(plan, scene, base_radius_m=rules.base_area_radius_m)
    ctx = Context.build(plan, rules, scene, kb, mapped, now_s)
    diagnostics: list[Diagnostic] = []
    for name, module in zip(CHECK_MODULES, all_checks(), strict=True):
        diagnostics.extend(_run(name, module, ctx))
    if flyable:
        module = import_module(f"verifier.checks.{FLYABLE_MODULE}")
        diagnostics.extend(_run(FLYABLE_MODULE, module, ctx))
    stats = {
        "uavs": len(plan.uavs),
        "segments": plan.segment_count,
        "duration_s": round(plan.duration_s, 3),
        "check_ms": round(1000.0 * (time.perf_counter() - start), 1),
    }
    return Report.make(diagnostics, stats, plan.mission, provisional_legs(plan), ctx.coverage)


def _run(name: str, module, ctx: Context) -> list[Diagnostic]:
    """One check; a check that cannot finish (or fails) makes the verdict unknown, never valid."""
    try:
        return list(module.check(ctx))
    except CheckIncomplete as exc:
        return [
            Diagnostic(
                "CRF-U901",
                f"the {name} check did not finish: {exc}",
                hint="simplify the plan, or raise the bound",
            )
        ]
    except Exception as exc:  # a bug must not turn into "valid"
        log.exception("check %s failed", name)
        return [
            Diagnostic(
                "CRF-U901",
                f"the {name} check failed: {type(exc).__name__}: {exc}",
                hint="this is an internal error of the verifier; please report it",
            )
        ]


def validate_plan(plan: Plan) -> None:
    """Raise ValueError naming the first malformed UAV track (no waypoints, times that go back,
    coordinates that are not finite numbers)."""
    for uav in sorted(plan.uavs):
        wps = plan.uavs[uav].waypoints
        if not wps:
            raise ValueError(f"plan: {uav} has no waypoints")
        prev = -math.inf
        for k, w in enumerate(wps):
            values = (w.t_s, *w.p)
            if len(w.p) != 3 or not all(
                isinstance(v, (int, float)) and math.isfinite(v) for v in values
            ):
                raise ValueError(
                    f"plan: {uav} waypoint {k}: t_s and p must be finite numbers, "
                    f"got t_s={w.t_s!r}, p={w.p!r}"
                )
            if w.t_s < prev:
                raise ValueError(
                    f"plan: {uav} waypoint {k}: t_s {w.t_s} is before the previous "
                    f"waypoint's {prev}"
                )
            if w.p[2] < -1e-6:
                raise ValueError(f"plan: {uav} waypoint {k}: altitude {w.p[2]} m is below ground")
            prev = w.t_s


def provisional_legs(plan: Plan) -> list[ProvisionalLeg]:
    """Runs of consecutive provisional segments, per UAV."""
    out = []
    for uav in sorted(plan.uavs):
        wps = plan.uavs[uav].waypoints
        k = 0
        while k < len(wps) - 1:
            if not wps[k].provisional:
                k += 1
                continue
            j = k
            while j < len(wps) - 1 and wps[j].provisional:
                j += 1
            out.append(ProvisionalLeg(uav, wps[k].t_s, wps[j].t_s, wps[k].span))
            k = j
    return out
