"""Merge a program's constraints with the knowledge base's rules into `Rules`; report rules
looser than the KB's (CRF-W603) and constraints that contradict each other (CRF-E204, z3)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dsl import ast as A
from dsl.diagnostics import Diagnostic, Related
from dsl.formatter import fmt_region
from dsl.span import Span
from verifier.resolution import relay_links
from verifier.resolution.contradictions import contradictions
from verifier.resolution.rules import (
    ANY_RELAY,
    AltitudeBand,
    AltitudeRule,
    AvoidRule,
    CoverRule,
    LinkRule,
    Rules,
    WindRule,
)


@dataclass
class _Stated:
    """One statement of a rule: its identity, its bound and where it comes from."""

    key: tuple
    bound: Any  # a number, or (low, high) for a band
    text: str  # how it reads, for messages
    span: Span | None  # None: the knowledge base's rule
    payload: Any = None  # what the rule needs besides its bound (a region)

    @property
    def source(self) -> str:
        return "kb" if self.span is None else "program"


def _implies(op: str, a, b) -> bool:
    """Statement bound `a` implies bound `b` (a is at least as strict) for a rule kind `op`:
    ">=" (a lower bound), "<=" (an upper bound), "in" (an interval)."""
    if op == ">=":
        return a >= b
    if op == "<=":
        return a <= b
    return a[0] >= b[0] and a[1] <= b[1]


class _Strictest:
    """The one merge rule of every rule kind: per rule identity, every statement that another
    statement implies is dropped (the knowledge base's statement included: it is never removed,
    only tightened); a dropped program statement strictly looser than the one kept is CRF-W603
    at its own line. Equal statements keep the program's (so findings point at its line),
    then the earliest. The result does not depend on the order of the statements."""

    def __init__(self) -> None:
        self.stated: dict[tuple, list[_Stated]] = {}
        self.ops: dict[tuple, str] = {}

    def add(self, op: str, st: _Stated) -> None:
        self.ops[st.key] = op
        self.stated.setdefault(st.key, []).append(st)

    def kept(self, key: tuple) -> list[_Stated]:
        return self._resolve(key)[0]

    def keys(self, kind: str) -> list[tuple]:
        return sorted((k for k in self.stated if k[0] == kind), key=repr)

    def _resolve(self, key: tuple) -> tuple[list[_Stated], list[tuple[_Stated, _Stated]]]:
        op = self.ops[key]
        items = sorted(self.stated[key], key=_preference)
        kept: list[_Stated] = []
        dropped: list[tuple[_Stated, _Stated]] = []  # (looser, the stricter that implies it)
        for i, s in enumerate(items):
            by = next(
                (
                    o
                    for j, o in enumerate(items)
                    if j != i
                    and _implies(op, o.bound, s.bound)
                    and (not _implies(op, s.bound, o.bound) or j < i)
                ),
                None,
            )
            if by is None:
                kept.append(s)
            else:
                dropped.append((s, by))
        return kept, dropped

    def warnings(self) -> list[Diagnostic]:
        out = []
        for key in sorted(self.stated, key=repr):
            op = self.ops[key]
            kept, dropped = self._resolve(key)
            for s, by in dropped:
                if s.span is None or _implies(op, s.bound, by.bound):
                    continue  # the KB's rule tightened, or a restatement of an equal bound
                stricter = next((k for k in kept if _implies(op, k.bound, s.bound)), by)
                if stricter.span is None:
                    msg = (
                        f"{s.text} is looser than the knowledge base's ({stricter.text}); "
                        "the knowledge base's rule holds"
                    )
                    related: tuple[Related, ...] = ()
                else:
                    msg = (
                        f"{s.text} is looser than `{stricter.text}` (line "
                        f"{stricter.span.line}); the stricter rule holds"
                    )
                    related = (Related("the stricter rule", stricter.span),)
                out.append(
                    Diagnostic("CRF-W603", msg, s.span, related, hint="drop the rule or tighten it")
                )
        return out


def _preference(s: _Stated) -> tuple:
    """Among equal statements: the program's first, then in source order."""
    if s.span is None:
        return (1, 0, 0)
    return (0, s.span.line, s.span.column)


def merge_rules(program: A.Program, res, scene, kb) -> tuple[Rules, list[Diagnostic]]:
    """`res` is the resolver (for quantities and regions, which report their own errors).
    The knowledge base's rules are stated first; the program's can only add or tighten them."""
    m = _Strictest()
    _kb_statements(m, res.roles, kb)
    geofence, geofence_span = _program_statements(m, program, res)
    diags = list(m.warnings())
    rules = _rules_of(m, geofence, geofence_span, scene, kb.limits)
    rules, looser = relay_links.settle(rules, program)
    diags.extend(looser)
    diags.extend(contradictions(rules, program, kb))
    return rules, diags


def _link(m, a: str, b: str, d: float, span) -> None:
    m.add("<=", _Stated(("link", a, b), d, f"link {a} -- {b} <= {d:g} m", span))


def _altitude(m, uav: str, op: str, h: float, over: bool, span) -> None:
    text = f"altitude {uav} {op} {h:g} m" + (" over unmapped" if over else "")
    m.add(op, _Stated(("altitude", uav, op, over), h, text, span))


def _kb_statements(m, roles: dict, kb) -> None:
    """The knowledge base's rules, as statements without a span."""
    lim = kb.limits
    relays = sorted(u for u, r in roles.items() if r == "relay")
    kb_relay = (
        relays[0]
        if relays
        else next((u for u, s in sorted(kb.fleet.items()) if s.role == "relay"), None)
    )
    for uav, role in sorted(roles.items()):
        if role not in ("inspector", "searcher") or not kb_relay:
            continue
        if len(relays) > 1:  # rule 3 is met by any of them (relay_links)
            text = relay_links.any_relay_text(uav, tuple(relays), lim.relay_link_m)
            key = ("link", uav, ANY_RELAY)
            m.add("<=", _Stated(key, lim.relay_link_m, text, None, tuple(relays)))
        else:
            _link(m, uav, kb_relay, lim.relay_link_m, None)
    for relay in relays:
        _link(m, relay, "base", lim.relay_base_m, None)
    for u in sorted(roles):
        _altitude(m, u, ">=", lim.safe_transit_altitude_m, True, None)
    m.add(
        ">=",
        _Stated(
            ("separation",),
            lim.collision_distance_m,
            f"separation >= {lim.collision_distance_m:g} m",
            None,
        ),
    )
    m.add(
        ">=",
        _Stated(
            ("clearance",),
            lim.default_clearance_m,
            f"clearance >= {lim.default_clearance_m:g} m",
            None,
        ),
    )
    m.add(">=", _Stated(("wind",), 0.0, "avoid wind_zones", None))


def _program_statements(m, program: A.Program, res):  # long: one branch per constraint kind
    """The program's constraints as statements; returns the geofence (one at most) and its span."""
    roles = res.roles
    geofence, geofence_span = None, None
    for c in program.constraints:
        if isinstance(c, A.LinkConstraint):
            d = res.qty(c.limit, "length", "a link limit")
            a, b = c.a.text, c.b.text
            for n in (c.a,) + ((c.b,) if b != "base" else ()):
                if n.text not in roles:
                    res.error(
                        "CRF-E101",
                        f"`{n.text}` is not a UAV of this mission's fleet",
                        n.span,
                        hint=f"UAVs are {', '.join(roles) or 'none'}",
                    )
            if d is not None:
                _link(m, a, b, d, c.span)  # one-way: A -- B and B -- A are different rules
        elif isinstance(c, A.AltitudeConstraint):
            h = res.qty(c.limit, "length", "an altitude bound", nonnegative=True, positive=False)
            if c.uav.text not in roles:
                res.error(
                    "CRF-E101",
                    f"`{c.uav.text}` is not a UAV of this mission's fleet",
                    c.uav.span,
                    hint=f"UAVs are {', '.join(roles) or 'none'}",
                )
                continue
            if h is not None:
                _altitude(m, c.uav.text, c.op, h, c.over_unmapped, c.span)
        elif isinstance(c, A.BandConstraint):
            lo = res.qty(c.low, "length", "a band's lower altitude")
            hi = res.qty(c.high, "length", "a band's upper altitude")
            if c.task.text not in res.task_names:
                res.error(
                    "CRF-E102", f"unknown task `{c.task.text}` in an altitude band", c.task.span
                )
            if lo is not None and hi is not None:
                if lo > hi:
                    res.error(
                        "CRF-E103",
                        f"altitude band {lo:g} m .. {hi:g} m is empty",
                        c.span,
                        hint="write the lower altitude first",
                    )
                else:
                    m.add(
                        "in",
                        _Stated(
                            ("band", c.uav.text, c.task.text),
                            (lo, hi),
                            f"altitude {c.uav.text} in {lo:g} m .. {hi:g} m during {c.task.text}",
                            c.span,
                        ),
                    )
        elif isinstance(c, A.SeparationConstraint):
            d = res.qty(c.distance, "length", "separation")
            if d is not None:
                m.add(">=", _Stated(("separation",), d, f"separation >= {d:g} m", c.span))
        elif isinstance(c, A.ClearanceConstraint):
            d = res.qty(c.distance, "length", "clearance")
            if d is not None:
                m.add(">=", _Stated(("clearance",), d, f"clearance >= {d:g} m", c.span))
        elif isinstance(c, A.AvoidConstraint):
            mg = res.qty(c.margin, "length", "a margin", nonnegative=True) if c.margin else 0.0
            reg = res.region(c.region)
            if reg is not None and mg is not None:
                label = fmt_region(c.region)
                m.add(
                    ">=",
                    _Stated(("avoid", label), mg, f"avoid {label} margin {mg:g} m", c.span, reg),
                )
        elif isinstance(c, A.AvoidWindConstraint):
            mg = res.qty(c.margin, "length", "a margin", nonnegative=True) if c.margin else 0.0
            if mg is not None:
                m.add(">=", _Stated(("wind",), mg, f"avoid wind_zones margin {mg:g} m", c.span))
        elif isinstance(c, A.GeofenceConstraint):
            reg = res.region(c.region)
            if geofence is not None:
                res.error(
                    "CRF-E103",
                    "only one geofence may be given",
                    c.span,
                    related=(Related("the first geofence", geofence_span),),
                )
            elif reg is not None:
                geofence, geofence_span = reg, c.span
        elif isinstance(c, A.DeadlineConstraint):
            t = res.qty(c.limit, "duration", "a deadline")
            if t is not None:
                m.add("<=", _Stated(("deadline",), t, f"deadline {t:g} s", c.span))
        elif isinstance(c, A.CoverConstraint):
            f = res.qty(c.percent, "percentage", "a coverage objective")
            reg = res.region(c.region)
            if f is not None:
                label = fmt_region(c.region)
                m.add(
                    ">=",
                    _Stated(
                        ("cover", label, c.sensor),
                        f,
                        f"cover {label} with {c.sensor} >= {100 * f:g}%",
                        c.span,
                        reg,
                    ),
                )
        else:
            raise TypeError(c)
    return geofence, geofence_span


def _rules_of(m, geofence, geofence_span, scene, lim) -> Rules:
    """The strictest statement of each rule, as numbers and regions."""

    def one(key: tuple) -> _Stated | None:
        kept = m.kept(key) if key in m.stated else []
        return kept[0] if kept else None

    links = [
        LinkRule(k[1], k[2], s.bound, s.span, s.source, s.payload or ())
        for k in m.keys("link")
        for s in m.kept(k)
    ]
    altitudes = [
        AltitudeRule(k[1], k[2], s.bound, k[3], s.span, s.source)
        for k in m.keys("altitude")
        for s in m.kept(k)
    ]
    bands = [
        AltitudeBand(k[1], s.bound[0], s.bound[1], k[2], s.span)
        for k in m.keys("band")
        for s in m.kept(k)
    ]
    avoids = [
        AvoidRule(s.payload, s.bound, k[1], s.span) for k in m.keys("avoid") for s in m.kept(k)
    ]
    covers = [
        CoverRule(s.payload, k[2], s.bound, k[1], s.span)
        for k in m.keys("cover")
        for s in m.kept(k)
    ]
    sep, clear, wind, deadline = (
        one((k,)) for k in ("separation", "clearance", "wind", "deadline")
    )
    return Rules(
        links=tuple(sorted(links, key=lambda r: (r.a, r.b))),
        altitudes=tuple(sorted(altitudes, key=lambda r: (r.uav, r.op, r.over_unmapped))),
        bands=tuple(sorted(bands, key=_by_span)),
        separation_m=sep.bound,
        separation_span=sep.span,
        clearance_m=clear.bound,
        clearance_span=clear.span,
        avoids=tuple(sorted(avoids, key=_by_span)),
        wind=WindRule(wind.bound, wind.span),
        geofence=geofence,
        geofence_span=geofence_span,
        ceiling_m=float(scene.area.ceiling_m) if scene is not None else 120.0,
        deadline_s=deadline.bound if deadline else None,
        deadline_span=deadline.span if deadline else None,
        covers=tuple(sorted(covers, key=_by_span)),
        usable_endurance_s=lim.usable_endurance_s,
        detour_allowance_s=lim.detour_allowance_s,
        tracking_margin_m=lim.tracking_margin_m,
        airframe_radius_m=lim.airframe_radius_m,
        base_area_radius_m=lim.base_area_radius_m,
        safe_transit_altitude_m=lim.safe_transit_altitude_m,
        max_speed_mps=lim.max_speed_mps,
        climb_rate_mps=lim.climb_rate_mps,
        descent_rate_mps=lim.descent_rate_mps,
        dv_max_mps=lim.accel_mps2 * 1.0,
    )


def _by_span(r) -> tuple:
    return (0, 0) if r.span is None else (r.span.line, r.span.column)
