"""Merge a program's constraints with the knowledge base's rules into `Rules`; report rules
looser than the KB's (CRF-W603) and constraints that contradict each other (CRF-E204, z3)."""

from __future__ import annotations

import z3

from dsl import ast as A
from dsl.diagnostics import Diagnostic, Related
from dsl.formatter import fmt_region
from verifier.resolution.rules import (
    AltitudeBand,
    AltitudeRule,
    AvoidRule,
    CoverRule,
    LinkRule,
    Rules,
    WindRule,
)


def merge_rules(program: A.Program, res, scene, kb) -> tuple[Rules, list[Diagnostic]]:
    """`res` is the resolver (for quantities and regions, which report their own errors)."""
    lim = kb.limits
    diags: list[Diagnostic] = []
    roles = res.roles
    relays = sorted(u for u, r in roles.items() if r == "relay")
    kb_relay = relays[0] if relays else next(
        (u for u, s in sorted(kb.fleet.items()) if s.role == "relay"), None)

    links: dict[tuple[str, str], LinkRule] = {}
    for uav, role in sorted(roles.items()):
        if role in ("inspector", "searcher") and kb_relay:
            links[(uav, kb_relay)] = LinkRule(uav, kb_relay, lim.relay_link_m)
    for relay in relays:
        links[(relay, "base")] = LinkRule(relay, "base", lim.relay_base_m)
    altitudes: dict[tuple[str, str, bool], AltitudeRule] = {
        (u, ">=", True): AltitudeRule(u, ">=", lim.safe_transit_altitude_m, True)
        for u in sorted(roles)}
    bands: list[AltitudeBand] = []
    avoids: list[AvoidRule] = []
    covers: list[CoverRule] = []
    separation, separation_span = lim.collision_distance_m, None
    clearance, clearance_span = lim.default_clearance_m, None
    wind = WindRule()
    geofence, geofence_span = None, None
    deadline, deadline_span = None, None

    def looser(c, what: str, kb_value: str) -> None:
        diags.append(Diagnostic("CRF-W603", f"{what} is looser than the knowledge base's "
                                f"({kb_value}); the knowledge base's rule holds", c.span,
                                hint="drop the rule or tighten it"))

    for c in program.constraints:
        if isinstance(c, A.LinkConstraint):
            d = res.qty(c.limit, "length", "a link limit")
            a, b = c.a.text, c.b.text
            for n in (c.a,) + ((c.b,) if b != "base" else ()):
                if n.text not in roles:
                    res.error("CRF-E101", f"`{n.text}` is not a UAV of this mission's fleet", n.span,
                              hint=f"UAVs are {', '.join(roles) or 'none'}")
            if d is None:
                continue
            key = (a, b)
            old = links.get(key) or (links.get((b, a)) if b != "base" else None)
            if old is not None and old.source == "kb" and d > old.max_m:
                looser(c, f"link {a} -- {b} <= {d:g} m", f"{old.max_m:g} m")
                continue
            if old is not None:
                links.pop((old.a, old.b), None)
            links[key] = LinkRule(a, b, d, c.span, "program")
        elif isinstance(c, A.AltitudeConstraint):
            h = res.qty(c.limit, "length", "an altitude bound", nonnegative=True, positive=False)
            if c.uav.text not in roles:
                res.error("CRF-E101", f"`{c.uav.text}` is not a UAV of this mission's fleet",
                          c.uav.span, hint=f"UAVs are {', '.join(roles) or 'none'}")
                continue
            if h is None:
                continue
            key = (c.uav.text, c.op, c.over_unmapped)
            old = altitudes.get(key)
            if old is not None and old.source == "kb" and c.op == ">=" and h < old.limit_m:
                looser(c, f"altitude {c.uav.text} >= {h:g} m over unmapped",
                       f">= {old.limit_m:g} m over unmapped ground")
                continue
            if old is not None and old.source == "program":
                h = max(h, old.limit_m) if c.op == ">=" else min(h, old.limit_m)
            altitudes[key] = AltitudeRule(c.uav.text, c.op, h, c.over_unmapped, c.span, "program")
        elif isinstance(c, A.BandConstraint):
            lo = res.qty(c.low, "length", "a band's lower altitude")
            hi = res.qty(c.high, "length", "a band's upper altitude")
            if c.task.text not in res.task_names:
                res.error("CRF-E102", f"unknown task `{c.task.text}` in an altitude band",
                          c.task.span)
            if lo is not None and hi is not None:
                if lo > hi:
                    res.error("CRF-E103", f"altitude band {lo:g} m .. {hi:g} m is empty", c.span,
                              hint="write the lower altitude first")
                else:
                    bands.append(AltitudeBand(c.uav.text, lo, hi, c.task.text, c.span))
        elif isinstance(c, A.SeparationConstraint):
            d = res.qty(c.distance, "length", "separation")
            if d is not None:
                if d < lim.collision_distance_m:
                    looser(c, f"separation >= {d:g} m", f"{lim.collision_distance_m:g} m")
                else:
                    separation, separation_span = d, c.span
        elif isinstance(c, A.ClearanceConstraint):
            d = res.qty(c.distance, "length", "clearance")
            if d is not None:
                if d < lim.default_clearance_m:
                    looser(c, f"clearance >= {d:g} m", f"{lim.default_clearance_m:g} m")
                else:
                    clearance, clearance_span = max(d, clearance), c.span
        elif isinstance(c, A.AvoidConstraint):
            m = res.qty(c.margin, "length", "a margin", nonnegative=True) if c.margin else 0.0
            reg = res.region(c.region)
            if reg is not None and m is not None:
                avoids.append(AvoidRule(reg, m, fmt_region(c.region), c.span))
        elif isinstance(c, A.AvoidWindConstraint):
            m = res.qty(c.margin, "length", "a margin", nonnegative=True) if c.margin else 0.0
            if m is not None:
                wind = WindRule(max(m, wind.margin_m), c.span)
        elif isinstance(c, A.GeofenceConstraint):
            reg = res.region(c.region)
            if geofence is not None:
                res.error("CRF-E103", "only one geofence may be given", c.span,
                          related=(Related("the first geofence", geofence_span),))
            elif reg is not None:
                geofence, geofence_span = reg, c.span
        elif isinstance(c, A.DeadlineConstraint):
            t = res.qty(c.limit, "duration", "a deadline")
            if t is not None:
                if deadline is None or t < deadline:
                    deadline, deadline_span = t, c.span
        elif isinstance(c, A.CoverConstraint):
            f = res.qty(c.percent, "percentage", "a coverage objective")
            reg = res.region(c.region)
            if f is not None:
                covers.append(CoverRule(reg, c.sensor, f, fmt_region(c.region), c.span))
        else:
            raise TypeError(c)

    rules = Rules(
        links=tuple(links[k] for k in sorted(links)),
        altitudes=tuple(altitudes[k] for k in sorted(altitudes)),
        bands=tuple(bands), separation_m=separation, separation_span=separation_span,
        clearance_m=clearance, clearance_span=clearance_span, avoids=tuple(avoids), wind=wind,
        geofence=geofence, geofence_span=geofence_span,
        ceiling_m=float(scene.area.ceiling_m) if scene is not None else 120.0,
        deadline_s=deadline, deadline_span=deadline_span, covers=tuple(covers),
        usable_endurance_s=lim.usable_endurance_s, detour_allowance_s=lim.detour_allowance_s,
        tracking_margin_m=lim.tracking_margin_m, airframe_radius_m=lim.airframe_radius_m,
        base_area_radius_m=lim.base_area_radius_m,
        safe_transit_altitude_m=lim.safe_transit_altitude_m,
    )
    diags.extend(contradictions(rules, program, kb))
    return rules, diags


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
                tracked[str(p)] = (f"altitude {uav} in {band.low_m:g} .. {band.high_m:g} m",
                                   band.span)
                s.assert_and_track(z3.And(h >= band.low_m, h <= band.high_m), p)
            s.assert_and_track(h > 0, z3.Bool(f"{ctx}_positive"))
            tracked[f"{ctx}_positive"] = ("flight above the ground", None)
        if s.check() == z3.unsat:
            core = _ordered(tracked[str(c)] for c in s.unsat_core())
            spans = [sp for _, sp in core if sp is not None]
            if not spans:
                continue
            text = " and ".join(w for w, _ in core)
            out.append(Diagnostic(
                "CRF-E204", f"altitude rules for {uav} contradict each other: {text}", spans[0],
                tuple(Related(w, sp) for w, sp in core[1:] if sp is not None and sp != spans[0]),
                hint="remove or relax one of these statements"))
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
    for t in program.tasks:
        first = next((a for a in t.actions if isinstance(a, A.Takeoff)), None)
        if first is None or first.altitude.kind != "length":
            continue
        h = first.altitude.si
        need = round(h / lim.climb_rate_mps + h / lim.descent_rate_mps, 3)
        name = f"takeoff_{t.name.text}"
        s.assert_and_track(end >= need, z3.Bool(name))
        tracked[name] = (f"climbing to {h:g} m and landing takes {need:g} s", first.span)
    if s.check() != z3.unsat:
        return []
    core = _ordered(tracked[str(c)] for c in s.unsat_core())
    other = [(w, sp) for w, sp in core if w != "the deadline"]
    return [Diagnostic("CRF-E204", f"the deadline of {rules.deadline_s:g} s is shorter than any "
                       f"flight: {other[0][0] if other else ''}", rules.deadline_span,
                       tuple(Related(w, sp) for w, sp in other), hint="give more time")]


def _ordered(core) -> list:
    """Unsat-core entries in source order (z3 returns them in no fixed order), the KB's last."""
    return sorted(core, key=lambda e: (e[1] is None, (e[1].line, e[1].column) if e[1] else (0, 0),
                                       e[0]))
