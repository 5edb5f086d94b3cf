"""Resolve a parsed program against the knowledge base and the scene: names, units, roles,
payloads, regions (CRF-E101..E106, E201), then merge its constraints with the KB's rules."""

from __future__ import annotations

import difflib
import math

from dsl import ast as A
from dsl.ast import UNITS_OF_KIND
from dsl.diagnostics import Diagnostic, Related, sort_key
from dsl.formatter import fmt_quantity, fmt_region
from dsl.span import Span
from knowledge_base.geometry import Circle, Polygon
from verifier.resolution import reach
from verifier.resolution.cycles import find_cycles
from verifier.resolution.merge import merge_rules
from verifier.resolution.resolved import RAction, RCondition, Resolved, RTask

ROLE_PAYLOAD = {"inspector": "scene", "searcher": "infrared", "relay": "comms"}
AIRBORNE_ONLY = {"goto", "scan", "orbit", "station", "relay", "return", "land"}


def _did_you_mean(word: str, choices: list[str]) -> str:
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.5)
    return f"did you mean {close[0]}? " if close else ""


class _Resolver:
    def __init__(self, program: A.Program, scene, kb, airborne=frozenset()) -> None:
        self.program = program
        self.airborne_at_start = frozenset(airborne)
        self.scene = scene
        self.kb = kb
        self.diags: list[Diagnostic] = []
        self.roles: dict[str, str] = {}
        self.task_names: dict[str, A.Task] = {}

    def error(
        self,
        code: str,
        message: str,
        span: Span | None,
        hint: str | None = None,
        related: tuple[Related, ...] = (),
    ) -> None:
        self.diags.append(Diagnostic(code, message, span, related, hint))

    # -- quantities --------------------------------------------------------------------------------
    def qty(
        self,
        q: A.Quantity,
        kind: str,
        what: str,
        *,
        positive: bool = True,
        nonnegative: bool = False,
    ) -> float | None:
        if q.kind != kind:
            units = " or ".join(f"`{u}`" for u in UNITS_OF_KIND[kind])
            self.error(
                "CRF-E103",
                f"{what} must be a {kind}, got `{_q(q)}` (a {q.kind})",
                q.span,
                hint=f"use {units}",
            )
            return None
        v = q.si
        if kind == "percentage" and not 0 < q.value <= 100:
            self.error("CRF-E103", f"{what} must be between 0 % and 100 %, got {_q(q)}", q.span)
            return None
        if positive and not nonnegative and v <= 0:
            self.error("CRF-E103", f"{what} must be greater than zero, got {_q(q)}", q.span)
            return None
        if nonnegative and v < 0:
            self.error("CRF-E103", f"{what} cannot be negative, got {_q(q)}", q.span)
            return None
        return v

    # -- fleet ------------------------------------------------------------------------------------
    def fleet(self) -> None:
        fleet_ids = sorted(self.kb.fleet)
        for b in self.program.bindings:
            uav, role = b.uav.text, b.role.text
            if uav not in self.kb.fleet:
                self.error(
                    "CRF-E101",
                    f"unknown UAV `{uav}`; the fleet has {', '.join(fleet_ids)}",
                    b.uav.span,
                    hint=_did_you_mean(uav, fleet_ids).strip() or None,
                )
                continue
            if uav in self.roles:
                self.error("CRF-E101", f"`{uav}` is bound twice in the fleet block", b.uav.span)
                continue
            if role not in ROLE_PAYLOAD:
                self.error(
                    "CRF-E103",
                    f"unknown role `{role}`; roles are inspector, searcher, relay",
                    b.role.span,
                    hint=_did_you_mean(role, list(ROLE_PAYLOAD)).strip() or None,
                )
                continue
            need = ROLE_PAYLOAD[role]
            spec = self.kb.fleet[uav]
            if not spec.has(need):
                able = [u for u, s in sorted(self.kb.fleet.items()) if s.has(need)]
                self.error(
                    "CRF-E104",
                    f"`{uav}` cannot be a {role}: its payload is "
                    f"{', '.join(spec.payload)}, a {role} needs {_payload_name(need)}",
                    b.span,
                    hint=f"bind {' or '.join(able)} as {role}" if able else None,
                )
                continue
            self.roles[uav] = role

    # -- regions and points -------------------------------------------------------------------------
    def region(self, r: A.Region):
        """A geometry Region, or None (error reported, or no scene to resolve against)."""
        s = self.scene
        if isinstance(r, A.ZoneRegion):
            return s.zone_region() if s else None
        if isinstance(r, A.AreaRegion):
            return s.area_region() if s else None
        if isinstance(r, A.SectorRegion):
            if s is None:
                return None
            reg = s.sector_region(r.name.text)
            if reg is None:
                names = s.sector_names()
                self.error(
                    "CRF-E105",
                    f"unknown sector `{r.name.text}`; sectors are {', '.join(names)}",
                    r.name.span,
                    hint=_did_you_mean(r.name.text, names).strip() or None,
                )
            return reg
        if isinstance(r, A.CircleRegion):
            c = self.point(r.center)
            radius = self.qty(r.radius, "length", "a circle's radius")
            return Circle(c, radius) if c and radius else None
        if isinstance(r, A.RectRegion):
            a, b = self.point(r.corner_a), self.point(r.corner_b)
            if a is None or b is None:
                return None
            if a[0] == b[0] or a[1] == b[1]:
                self.error(
                    "CRF-E103", "a rect needs two opposite corners with different x and y", r.span
                )
                return None
            x0, x1 = sorted((a[0], b[0]))
            y0, y1 = sorted((a[1], b[1]))
            return self.polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), "rect", r.span)
        if isinstance(r, A.PolygonRegion):
            pts = [self.point(p) for p in r.vertices]
            if any(p is None for p in pts):
                return None
            return self.polygon(tuple(pts), "polygon", r.span)
        if isinstance(r, A.ObjectRegion):
            o = self.object(r.label, r.span)
            return o.footprint() if o is not None else None
        raise TypeError(r)

    def polygon(self, pts, what: str, span: Span):
        """A Polygon (its vertices ordered counter-clockwise), or CRF-E103 when it has no area
        (collinear or microscopic: a region nothing can be planned in)."""
        try:
            return Polygon(tuple(pts))
        except ValueError as exc:
            self.error("CRF-E103", f"invalid {what}: {exc}", span)
            return None

    def object(self, label: str, span: Span):
        if self.scene is None:
            return None
        o = self.scene.object_by_label(label, known_only=True)
        if o is None:
            known = [x.label for x in self.scene.known_obstacles()]
            hidden = self.scene.object_by_label(label) is not None
            why = "is not known before flight" if hidden else "does not exist"
            self.error(
                "CRF-E105",
                f'object "{label}" {why}; known objects: '
                f"{', '.join(repr(k) for k in known) or 'none'}",
                span,
                hint=_did_you_mean(label, known).strip() or None,
            )
        return o

    def point(self, p: A.Point) -> tuple[float, float] | None:
        if isinstance(p, A.Coord):
            if p.z is not None and p.z < 0:
                self.error(
                    "CRF-E103", f"a point's altitude cannot be negative, got {p.z:g}", p.span
                )
            if self.scene is not None:
                out = reach.outside_area_m(self.scene, (p.x, p.y))
                if out > reach.area_span_m(self.scene):
                    self.error(
                        "CRF-E103",
                        f"({p.x:g}, {p.y:g}) lies {out:.0f} m outside the "
                        "operating area: no flight there can be planned",
                        p.span,
                    )
                    return None
            return (p.x, p.y)
        if isinstance(p, A.BasePoint):
            return (self.scene.base[0], self.scene.base[1]) if self.scene else (0.0, 0.0)
        if isinstance(p, A.CenterOf):
            reg = self.region(p.region)
            return _center(reg) if reg is not None else None
        if isinstance(p, A.ObjectPoint):
            o = self.object(p.label, p.span)
            return _center(o.footprint()) if o is not None else None
        raise TypeError(p)

    # -- conditions --------------------------------------------------------------------------------
    def condition(self, c: A.Condition | None, owner: str) -> RCondition | None:
        if c is None:
            return None
        atoms = []
        for a in c.atoms:
            if isinstance(a, A.TimeCond):
                t = self.qty(a.at, "duration", "a time condition", nonnegative=True)
                if t is not None:
                    atoms.append(("time", t))
                continue
            name = a.task.text
            if name not in self.task_names:
                self.error(
                    "CRF-E102",
                    f"unknown task `{name}` in a condition",
                    a.task.span,
                    hint=_did_you_mean(name, list(self.task_names)).strip()
                    or f"tasks are {', '.join(self.task_names) or 'none'}",
                )
                continue
            if isinstance(a, A.DoneCond):
                atoms.append(("done", name))
            else:
                reg = self.region(a.region)
                frac = self.qty(a.percent, "percentage", "a coverage condition")
                if frac is not None:
                    atoms.append(("covered", name, reg, frac, _region_label(a.region)))
        return RCondition(tuple(atoms), c.span)

    # -- tasks and actions ---------------------------------------------------------------------------
    def tasks(self) -> tuple[RTask, ...]:
        for t in self.program.tasks:
            if t.name.text in self.task_names:
                first = self.task_names[t.name.text]
                self.error(
                    "CRF-E102",
                    f"duplicate task name `{t.name.text}`",
                    t.name.span,
                    related=(Related("first defined here", first.name.span),),
                )
            else:
                self.task_names[t.name.text] = t
        out = []
        airborne: dict[str, bool] = dict.fromkeys(self.airborne_at_start, True)
        for t in self.program.tasks:
            uav = t.uav.text
            after = self.condition(t.after, t.name.text)  # reported even if the UAV is wrong
            if uav not in self.kb.fleet:
                self.error(
                    "CRF-E101",
                    f"unknown UAV `{uav}`; the fleet has {', '.join(sorted(self.kb.fleet))}",
                    t.uav.span,
                    hint=_did_you_mean(uav, sorted(self.kb.fleet)).strip() or None,
                )
                continue
            if uav not in self.roles:
                if not any(b.uav.text == uav for b in self.program.bindings):
                    self.error(
                        "CRF-E101",
                        f"`{uav}` is not bound in the fleet block",
                        t.uav.span,
                        hint=f"add `{uav} as {self.kb.fleet[uav].role}` to `fleet {{ }}`",
                    )
                continue
            actions = []
            for a in t.actions:
                ra = self.action(a, uav)
                if ra is None:
                    continue
                self.diags += reach.altitude_problems(ra, self.scene)
                self.order(ra, uav, airborne)
                actions.append(ra)
            out.append(RTask(t.name.text, uav, self.roles[uav], after, tuple(actions), t.span))
        return tuple(out)

    def order(self, a: RAction, uav: str, airborne: dict[str, bool]) -> None:
        up = airborne.get(uav, False)
        if a.kind == "takeoff":
            if up:
                self.error(
                    "CRF-E106",
                    f"`takeoff` while {uav} is already airborne",
                    a.span,
                    hint="remove this takeoff, or land first",
                )
            airborne[uav] = True
        elif a.kind in AIRBORNE_ONLY:
            if not up:
                self.error(
                    "CRF-E106",
                    f"`{a.kind}` needs {uav} in the air, but it is on the ground",
                    a.span,
                    hint="take off first: `takeoff H`",
                )
                airborne[uav] = a.kind not in ("return", "land")
            elif a.kind in ("return", "land"):
                airborne[uav] = False

    def action(self, a: A.Action, uav: str) -> RAction | None:
        spec = self.kb.fleet[uav]
        if isinstance(a, A.Takeoff):
            return RAction(
                "takeoff", a.span, altitude_m=self.qty(a.altitude, "length", "takeoff altitude")
            )
        if isinstance(a, A.Goto):
            opts = self.options(a.options, ("altitude", "speed"), "goto")
            pt = self.point(a.target)
            z = a.target.z if isinstance(a.target, A.Coord) else None
            alt = opts.get("altitude")
            if alt is not None and z is not None:
                self.error(
                    "CRF-E103",
                    "goto gives an altitude twice: in the point and with `altitude`",
                    a.span,
                    hint="keep one of them",
                )
            speed = self.speed(opts.get("speed"), spec, a.span)
            return RAction("goto", a.span, altitude_m=alt, point=pt, point_z=z, speed_mps=speed)
        if isinstance(a, A.Scan):
            self.payload(uav, a.sensor, a.span, "scan")
            opts = self.options(a.options, ("spacing", "speed", "altitude"), "scan")
            if "altitude" in opts:
                self.error("CRF-E103", "scan gives its altitude twice", a.span)
            self.diags += reach.lane_overlap(a, opts.get("spacing"), self.kb.limits)
            altitude = self.qty(a.altitude, "length", "scan altitude")
            region = self.region(a.region)
            self.diags += reach.scan_problems(
                a.sensor, a.span, spec, region, altitude, self.kb, opts.get("spacing")
            )
            return RAction(
                "scan",
                a.span,
                altitude_m=altitude,
                region=region,
                region_label=_region_label(a.region),
                sensor=a.sensor,
                pattern=a.pattern,
                spacing_m=opts.get("spacing"),
                speed_mps=self.speed(opts.get("speed"), spec, a.span),
            )
        if isinstance(a, A.Orbit):
            opts = self.options(a.options, ("laps", "with", "speed", "altitude"), "orbit")
            if "altitude" in opts:
                self.error("CRF-E103", "orbit gives its altitude twice", a.span)
            sensor = opts.get("with")
            if sensor:
                self.payload(uav, sensor, a.span, "orbit")
            radius = self.qty(a.radius, "length", "orbit radius")
            laps = int(opts.get("laps", 1))
            self.diags += reach.orbit_problems(a, spec, radius, laps, self.scene, self.kb)
            return RAction(
                "orbit",
                a.span,
                altitude_m=self.qty(a.altitude, "length", "orbit altitude"),
                point=self.point(a.center),
                radius_m=radius,
                laps=laps,
                sensor=sensor,
                speed_mps=self.speed(opts.get("speed"), spec, a.span),
            )
        if isinstance(a, A.Station):
            return RAction(
                "station",
                a.span,
                point=self.point(a.point),
                altitude_m=self.qty(a.altitude, "length", "station altitude"),
                until=self.condition(a.until, uav),
            )
        if isinstance(a, A.Relay):
            if self.roles.get(uav) != "relay":
                relays = [u for u, r in self.roles.items() if r == "relay"]
                self.error(
                    "CRF-E104",
                    f"`relay` needs a UAV with the relay role; {uav} is a {self.roles.get(uav)}",
                    a.span,
                    hint=f"give the relay task to {relays[0]}" if relays else None,
                )
            served = []
            for n in a.served:
                if n.text not in self.roles:
                    self.error(
                        "CRF-E101",
                        f"`{n.text}` is not a UAV of this mission's fleet",
                        n.span,
                        hint=f"UAVs are {', '.join(self.roles)}",
                    )
                elif n.text == uav:
                    self.error("CRF-E103", f"{uav} cannot relay for itself", n.span)
                else:
                    served.append(n.text)
            return RAction(
                "relay",
                a.span,
                served=tuple(served),
                altitude_m=self.qty(a.altitude, "length", "relay altitude"),
                until=self.condition(a.until, uav),
            )
        if isinstance(a, A.Hold):
            if a.duration is not None:
                return RAction(
                    "hold", a.span, duration_s=self.qty(a.duration, "duration", "hold duration")
                )
            return RAction("hold", a.span, until=self.condition(a.until, uav))
        if isinstance(a, A.Return):
            return RAction("return", a.span)
        if isinstance(a, A.Land):
            return RAction("land", a.span)
        raise TypeError(a)

    def options(self, options: tuple[A.Option, ...], allowed: tuple[str, ...], what: str) -> dict:
        out: dict = {}
        kinds = {"altitude": "length", "spacing": "length", "speed": "speed"}
        for o in options:
            if o.key not in allowed:
                self.error("CRF-E103", f"`{what}` takes no `{o.key}` setting", o.span)
                continue
            if o.key in out:
                self.error("CRF-E103", f"`{o.key}` given twice", o.span)
                continue
            if o.key == "laps":
                v = float(o.value)  # type: ignore[arg-type]
                if v < 1 or not v.is_integer():
                    self.error("CRF-E103", f"laps must be a whole number >= 1, got {v:g}", o.span)
                    continue
                out["laps"] = int(v)
            elif o.key == "with":
                out["with"] = o.value
            else:
                value = self.qty(o.value, kinds[o.key], f"{what} {o.key}")  # type: ignore[arg-type]
                if value is not None:
                    out[o.key] = value
        return out

    def speed(self, v: float | None, spec, span: Span) -> float | None:
        if v is not None and v > spec.max_speed_mps:
            self.error(
                "CRF-E103",
                f"speed {v:g} m/s is above {spec.id}'s limit of {spec.max_speed_mps:g} m/s",
                span,
                hint=f"command at most {spec.cruise_speed_mps:g} m/s (tracking overshoots)",
            )
            return None
        return v

    def payload(self, uav: str, sensor: str, span: Span, what: str) -> None:
        spec = self.kb.fleet[uav]
        if spec.has(sensor):
            return
        able = [u for u, s in sorted(self.kb.fleet.items()) if s.has(sensor)]
        self.error(
            "CRF-E104",
            f"{uav} carries no {_payload_name(sensor)}"
            + (f"; {', '.join(able)} does" if able else ""),
            span,
            hint=f"give this {what} to {able[0]}" if able else None,
        )


def _payload_name(sensor: str) -> str:
    return {
        "scene": "scene (mapping) camera",
        "infrared": "infrared camera",
        "comms": "communications package",
    }.get(sensor, sensor)


def _q(q: A.Quantity) -> str:
    return fmt_quantity(q)


def _center(region) -> tuple[float, float]:
    if isinstance(region, Circle):
        return tuple(region.center)  # type: ignore[return-value]
    if hasattr(region, "center") and hasattr(region, "quadrant"):
        # A quarter disc: its centroid lies 4r/(3 pi) along each axis from the zone centre.
        cx, cy = region.center
        k = 4 * region.radius / (3 * math.pi)
        sx = 1 if "E" in region.quadrant else -1
        sy = 1 if "N" in region.quadrant else -1
        return (cx + sx * k, cy + sy * k)
    if isinstance(region, Polygon):
        return _polygon_centroid(region.vertices)
    x0, y0, x1, y1 = region.bounds()
    return ((x0 + x1) / 2, (y0 + y1) / 2)


def _polygon_centroid(pts) -> tuple[float, float]:
    a = cx = cy = 0.0
    n = len(pts)
    for i in range(n):
        x0, y0 = pts[i]
        x1, y1 = pts[(i + 1) % n]
        cross = x0 * y1 - x1 * y0
        a += cross
        cx += (x0 + x1) * cross
        cy += (y0 + y1) * cross
    if abs(a) < 1e-12:
        return (sum(p[0] for p in pts) / n, sum(p[1] for p in pts) / n)
    return (cx / (3 * a), cy / (3 * a))


def _region_label(r: A.Region) -> str:
    return fmt_region(r)


def resolve(program: A.Program, scene, kb, airborne=frozenset()) -> Resolved:
    """Names, units, roles, payloads and regions; the merged rules. Scene may be None (then
    scene names are not checked). `airborne`: UAVs in the air when the program starts (a
    continuation of a flight); every other UAV starts on its pad."""
    r = _Resolver(program, scene, kb, airborne)
    r.fleet()
    tasks = r.tasks()
    by_name = {t.name.text: t for t in program.tasks}
    for cycle in find_cycles(tasks):
        first = by_name[cycle[0]]
        related = tuple(
            Related(f"`{n}` waits here", (by_name[n].after or by_name[n]).span)
            for n in dict.fromkeys(cycle[1:])
            if n in by_name
        )
        r.error(
            "CRF-E201",
            "tasks wait on each other in a cycle: " + " -> ".join(cycle),
            (first.after.span if first.after else first.name.span),
            related=related,
            hint="break the cycle: one of these tasks must not wait for the others",
        )
    rules, rule_diags = merge_rules(program, r, scene, kb)
    diags = tuple(sorted(r.diags + rule_diags, key=sort_key))
    return Resolved(program, dict(r.roles), tasks, rules, diags)
