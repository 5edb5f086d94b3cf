"""Altitudes planned inside the tracking margin of the bounds they keep: the flown UAV may be up
to the margin from its plan, so a stated altitude at a bound is planned that far inside it."""

from __future__ import annotations

import dataclasses
import math

from verifier.resolution.resolved import RAction, RTask
from verifier.resolution.rules import Rules


def inside_margins(a: RAction, task: RTask, uav: str, rules: Rules, notes: list[str]) -> RAction:
    """An action's altitude within the tracking margin of a bound it keeps (the ceiling, the
    UAV's altitude bounds, its task's band for a scan or orbit) is planned the margin inside
    it: the flown UAV may be that far from its plan. An altitude outside a bound is left as
    stated (the check reports it), and so is one where the bounds leave no room."""
    h = a.altitude_m
    if h is None:
        return a
    m = rules.tracking_margin_m
    lo, hi = -math.inf, rules.ceiling_m
    for r in rules.altitudes:
        if r.uav == uav and not r.over_unmapped:
            lo, hi = (max(lo, r.limit_m), hi) if r.op == ">=" else (lo, min(hi, r.limit_m))
    if a.kind in ("scan", "orbit"):
        for b in rules.bands:
            if b.uav == uav and b.task == task.name:
                lo, hi = max(lo, b.low_m), min(hi, b.high_m)
    if not lo <= h <= hi or lo + m > hi - m:
        return a
    planned = min(max(h, lo + m), hi - m)
    if planned == h:
        return a
    notes.append(
        f"{task.name}: {a.kind} at {planned:g} m, not {h:g} m: the "
        f"tracking margin ({m:g} m) inside the altitude bounds"
    )
    return dataclasses.replace(a, altitude_m=planned)
