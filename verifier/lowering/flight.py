"""One UAV's flight as it is lowered: actions -> flyable, time-stamped waypoints. Each action kind
has one method (the table `_ACTIONS`); what an action needs of other UAVs or tasks it asks its
FlightScheduler (verifier.lowering.scheduling)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

from dsl.diagnostics import Counterexample, Diagnostic
from knowledge_base.geometry import rect
from verifier.geometry.keepout import Intersection, clip_to_box, grow
from verifier.geometry.raster import CELL_M
from verifier.lowering import patterns
from verifier.lowering.context import FlightContext
from verifier.lowering.kinematics import FlightLimits, time_polyline
from verifier.lowering.margins import inside_margins
from verifier.lowering.scheduling import FlightScheduler
from verifier.plan import UavTrack, Waypoint
from verifier.relay.request import FINE_KNOT_S, RelayRequest
from verifier.relay.synthesis import synthesise_track
from verifier.resolution.resolved import RAction, RTask

JOIN_DWELL_S = 1.0  # at rest between two paths that would join moving (the KB's dv over 1 s)


def flight_limits(ctx: FlightContext, uav: str | None = None) -> FlightLimits:
    """The timing's limits for `uav` (its own speeds where the fleet gives them; None: the
    knowledge base's for any UAV)."""
    spec = ctx.kb.fleet.get(uav) if uav is not None else None
    lim = ctx.limits
    return FlightLimits(
        cruise_mps=min(
            lim.cruise_speed_mps, spec.cruise_speed_mps if spec else lim.cruise_speed_mps
        ),
        max_horizontal_mps=spec.max_speed_mps if spec else lim.max_speed_mps,
        climb_mps=lim.climb_rate_mps,
        descent_mps=lim.descent_rate_mps,
        accel_mps2=lim.accel_mps2,
        dv_max_mps=lim.accel_mps2 * 1.0,
    )


class Flight:
    """The waypoints of one UAV, built action by action."""

    def __init__(self, uav: str, role: str, pad, ctx: FlightContext) -> None:
        self.uav, self.role, self.ctx = uav, role, ctx
        self.pad = (float(pad[0]), float(pad[1]), 0.0)
        self.waypoints: list[Waypoint] = [Waypoint(0.0, self.pad, "off", None, action="wait")]
        self.flimits = flight_limits(ctx, uav)

    # -- state -----------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.waypoints[-1].t_s

    @property
    def pos(self) -> tuple[float, float, float]:
        return self.waypoints[-1].p

    def landed_s(self) -> float:
        return landed_s(self.waypoints)

    def track(self) -> UavTrack:
        return UavTrack(self.uav, self.role, tuple(self.waypoints))

    # -- building blocks ---------------------------------------------------------------------------
    def _append(self, timed: list, sensor: str, action: str, task: RTask | None, span) -> None:
        """Append timed points [(t, p), ...] whose first point is the current position."""
        if len(timed) < 2:
            return
        name = task.name if task else None
        safe = self.ctx.limits.safe_transit_altitude_m
        all_known = bool(self.ctx.scene.known.obstacles)
        base = self.ctx.scene.base

        def provisional(p, q) -> bool:
            if all_known or min(p[2], q[2]) >= safe or max(p[2], q[2]) <= 0:
                return False
            r = self.ctx.limits.base_area_radius_m
            return not (
                math.hypot(p[0] - base[0], p[1] - base[1]) <= r
                and math.hypot(q[0] - base[0], q[1] - base[1]) <= r
            )

        t0 = self.t
        first_p = self.pos
        pts = [(t0, first_p)] + [(float(t), tuple(float(c) for c in p)) for t, p in timed[1:]]
        if self._join_step(pts) > self.flimits.dv_max_mps + 1e-9:
            # Each path is timed from rest to rest; where the last one ends still moving and
            # the next starts moving, the UAV comes to rest for JOIN_DWELL_S in between.
            pts = [pts[0], (round(t0 + JOIN_DWELL_S, 3), first_p)] + [
                (round(t + JOIN_DWELL_S, 3), p) for t, p in pts[1:]
            ]
        head = self.waypoints.pop()
        self.waypoints.append(
            Waypoint(head.t_s, head.p, sensor, name, provisional(head.p, pts[1][1]), span, action)
        )
        for k in range(1, len(pts)):
            t, p = pts[k]
            nxt = pts[k + 1][1] if k + 1 < len(pts) else p
            self.waypoints.append(Waypoint(t, p, sensor, name, provisional(p, nxt), span, action))
        if sensor == "scene":
            for a, b in zip(pts, pts[1:], strict=False):
                self.ctx.raster.add_segment(a[0], b[0], a[1], b[1])

    def _velocity_in(self) -> tuple[float, float, float]:
        """The velocity of the last segment flown (zero before the first)."""
        wps = self.waypoints
        if len(wps) < 2 or wps[-1].t_s - wps[-2].t_s <= 0:
            return (0.0, 0.0, 0.0)
        dt = wps[-1].t_s - wps[-2].t_s
        return tuple((b - a) / dt for a, b in zip(wps[-2].p, wps[-1].p, strict=True))

    def _join_step(self, pts: list) -> float:
        """The velocity step from the last segment flown to the first of `pts`."""
        (ta, pa), (tb, pb) = pts[0], pts[1]
        vin = self._velocity_in()
        if tb - ta <= 0:
            return 0.0
        return math.dist(vin, tuple((q - p) / (tb - ta) for p, q in zip(pa, pb, strict=True)))

    def settle(self, action: str, task: RTask | None, span) -> None:
        """Come to rest where the UAV is, if the last segment still moves (before a track timed
        from rest at a fixed time, the relay's)."""
        if math.hypot(*self._velocity_in()) > 1e-9:
            self.hover_until(self.t + JOIN_DWELL_S, action, task, span)

    def _timed(self, points3d: list, speed: float | None = None) -> list:
        return time_polyline(points3d, t0_s=self.t, limits=self.flimits, speed_mps=speed)

    def hover_until(
        self, t_s: float, action: str = "wait", task: RTask | None = None, span=None
    ) -> None:
        if t_s > self.t + 1e-6:
            self._append([(self.t, self.pos), (round(t_s, 3), self.pos)], "off", action, task, span)

    def vertical_to(self, z_m: float, action: str, task, span) -> None:
        x, y, z = self.pos
        if abs(z - z_m) < 1e-6:
            return
        self._append(self._timed([(x, y, z), (x, y, z_m)]), "off", action, task, span)

    def fly_to(self, goal_xy, goal_z: float, speed, action: str, task, span) -> list[Diagnostic]:
        """Fly to goal_xy, arriving at goal_z: climb first (to the safe transit altitude where the
        way would otherwise be low over unmapped ground), route around obstacles and avoided
        regions, descend at the goal."""
        ctx = self.ctx
        x, y, z = self.pos
        goal_xy = (float(goal_xy[0]), float(goal_xy[1]))
        # Transit over unmapped ground flies the tracking margin above the safe altitude, so
        # that the flown UAV (within the margin of its plan) stays at or above it.
        lim = ctx.limits
        safe = min(
            lim.safe_transit_altitude_m + lim.tracking_margin_m,
            ctx.resolved.rules.ceiling_m - lim.tracking_margin_m,
        )
        h = max(z, goal_z)
        if h < safe and ctx.unmapped_on([(x, y), goal_xy], self.t):
            h = safe
        diags: list[Diagnostic] = []
        if math.hypot(goal_xy[0] - x, goal_xy[1] - y) < 1e-3:
            route_pts = [(x, y), goal_xy]
        else:
            res = ctx.route((x, y), goal_xy, h, self.t)
            if res.points is None and h < safe:
                h = safe
                res = ctx.route((x, y), goal_xy, h, self.t)
            if res.points is not None and h < safe and ctx.unmapped_on(list(res.points), self.t):
                h = safe
                res = ctx.route((x, y), goal_xy, h, self.t)
            if res.points is None:
                diags.append(
                    Diagnostic(
                        "CRF-E308",
                        f"no route for {self.uav} from ({x:.0f}, {y:.0f}) to "
                        f"({goal_xy[0]:.0f}, {goal_xy[1]:.0f}) at {h:g} m: {res.reason}",
                        span,
                        hint="relax an avoided region, or fly higher over the obstacles",
                    )
                )
                route_pts = [(x, y), goal_xy]
            else:
                route_pts = list(res.points)
        pts3 = [(x, y, z)]
        if h > z + 1e-6:
            pts3.append((x, y, h))
        pts3 += [(px, py, h) for px, py in route_pts[1:]]
        if goal_z < h - 1e-6:
            pts3.append((goal_xy[0], goal_xy[1], goal_z))
        self._append(self._timed(pts3, speed), "off", action, task, span)
        return diags

    # -- actions -----------------------------------------------------------------------------------
    def fly(self, a: RAction, task: RTask, sched: FlightScheduler) -> list[Diagnostic]:
        """Lower one action of `task`; its diagnostics (errors: the action was not flown)."""
        handler = _ACTIONS.get(a.kind)
        if handler is None:
            raise ValueError(f"no lowering for the action kind {a.kind!r}")
        a = inside_margins(a, task, self.uav, self.ctx.resolved.rules, self.ctx.notes)
        return handler(self, a, task, sched) or []

    def _do_takeoff(self, a: RAction, task: RTask, sched: FlightScheduler):
        if a.altitude_m is not None:
            self.vertical_to(a.altitude_m, "takeoff", task, a.span)

    def _do_land(self, a: RAction, task: RTask, sched: FlightScheduler):
        self.vertical_to(0.0, "land", task, a.span)

    def _do_return(self, a: RAction, task: RTask, sched: FlightScheduler):
        diags = self.fly_to(self.pad[:2], self.pos[2], None, "return", task, a.span)
        self.vertical_to(0.0, "land", task, a.span)
        return diags

    def _do_goto(self, a: RAction, task: RTask, sched: FlightScheduler):
        if a.point is None:
            return []
        z = (
            a.altitude_m
            if a.altitude_m is not None
            else (a.point_z if a.point_z is not None else self.pos[2])
        )
        return self.fly_to(a.point, z, a.speed_mps, "goto", task, a.span)

    def _do_hold(self, a: RAction, task: RTask, sched: FlightScheduler):
        if a.duration_s is not None:
            self.hover_until(self.t + a.duration_s, "hold", task, a.span)
            return []
        t, diags = self._until(a, sched, "hold", self.t)
        if t is not None:
            self.hover_until(t, "hold", task, a.span)
        return diags

    def _until(self, a: RAction, sched: FlightScheduler, what: str, default_s: float):
        """When an action that lasts `until` a condition ends (default_s without one); None and
        CRF-E202 when the condition never holds."""
        if a.until is None:
            return default_s, []
        t = sched.condition_time(a.until)
        if t is None:
            return None, [
                Diagnostic(
                    "CRF-E202",
                    f"`{what} until` waits for a condition that never holds",
                    a.until.span,
                )
            ]
        return t, []

    def _do_station(self, a: RAction, task: RTask, sched: FlightScheduler):
        if a.point is None or a.altitude_m is None:
            return []
        diags = self.fly_to(a.point, a.altitude_m, None, "transit", task, a.span)
        t, never = self._until(a, sched, "station", sched.others_end_s(self.uav))
        if t is None:
            return diags + never
        self.hover_until(t, "station", task, a.span)
        return diags

    def _do_orbit(self, a: RAction, task: RTask, sched: FlightScheduler):
        if a.point is None or a.radius_m is None or a.altitude_m is None:
            return []
        ring = patterns.orbit_path(a.point, a.radius_m, a.laps, entry_from_xy=self.pos[:2])
        diags = self.fly_to(ring[0], a.altitude_m, None, "transit", task, a.span)
        pts3 = [(px, py, a.altitude_m) for px, py in ring]
        self._append(self._timed(pts3, a.speed_mps), a.sensor or "off", "orbit", task, a.span)
        return diags

    def _do_scan(self, a: RAction, task: RTask, sched: FlightScheduler):
        ctx = self.ctx
        if a.region is None or a.altitude_m is None:
            return []
        region = a.region
        if a.sensor == "scene":  # a mapping scan maps its region grown by the mapping margin,
            # the margin as far as the geofence: no UAV may fly beyond it, and a lane laid over
            # the margin there could not be clipped (avoid-northwest seed 22, CRF-E305). The
            # region itself is never cut: a region beyond the fence is the program's to fix.
            x0, y0, x1, y1 = region.bounds()
            b0, b1, b2, b3 = ctx.bounds
            keep = (min(b0, x0), min(b1, y0), max(b2, x1), max(b3, y1))
            region = clip_to_box(grow(region, ctx.limits.mapping_margin_m), keep)
        footprint = ctx.limits.footprint_radius_m(a.sensor, a.altitude_m)
        spacing = a.spacing_m
        if spacing is None:
            spacing = ctx.limits.lane_spacing_m(a.sensor, a.altitude_m)
        fence = rect(ctx.bounds[:2], ctx.bounds[2:])
        if a.altitude_m < ctx.limits.safe_transit_altitude_m and not ctx.scene.known.obstacles:
            # A low scan keeps its lane ends and turns over the ground a mapping scan of the
            # same region maps (its margin, less the tracking margin and a raster cell's
            # diagonal rounded up to the metre: 3 m for 2 m cells).
            lim = ctx.limits
            cell = math.ceil(math.hypot(CELL_M, CELL_M))
            fence = Intersection(
                fence, grow(a.region, lim.mapping_margin_m - lim.tracking_margin_m - cell)
            )
        try:
            cands = patterns.scan_paths(
                region,
                a.pattern,
                a.altitude_m,
                spacing,
                footprint,
                start_xy=self.pos[:2],
                geofence=fence,
                holes=ctx.holes(),
                core=a.region,
            )
        except patterns.PatternError as exc:
            return [Diagnostic("CRF-E103", f"cannot lay out this scan: {exc}", a.span)]
        keepouts = ctx.keepouts(a.altitude_m)

        def connector(p, q):
            return ctx.route(p, q, a.altitude_m).points

        cand = None
        for index in self._candidate_order(cands, task, a):
            routed = cands[index]
            if keepouts:
                try:
                    routed = patterns.avoid_keepouts(routed, keepouts, connector)
                except patterns.PatternError:  # starts or ends inside a keep-out: next one
                    routed = None
            if routed is not None:
                cand = routed
                break
        if cand is None:
            return [
                Diagnostic(
                    "CRF-E308",
                    f"no way to lay out the {a.pattern} scan of {a.region_label} around "
                    "the obstacles and avoided regions",
                    a.span,
                    hint="scan a smaller region or fly higher",
                )
            ]
        ctx.notes.append(
            f"{task.name}: {a.pattern} scan of {a.region_label} at "
            f"{a.altitude_m:g} m: {cand.label}, spacing {cand.spacing_m:.1f} m, "
            f"{cand.length_m / 1000:.2f} km"
        )
        diags = self.fly_to(cand.start_xy, a.altitude_m, None, "transit", task, a.span)
        pts3 = [(px, py, a.altitude_m) for px, py in cand.points]
        self._append(self._timed(pts3, a.speed_mps), a.sensor, "scan", task, a.span)
        return diags

    def _candidate_order(self, cands: list, task: RTask, a: RAction) -> list[int]:
        """The order in which scan candidates are tried: an explicit choice first; then, for a
        low scan, only candidates over ground mapped by now (others would break rule 2); among
        them the pattern module's order, or for a UAV a relay serves, when this is the UAV's last
        scan (no later scan of it in the program), the scan ending nearest the base first (the
        relay's last leg is short); an earlier scan keeps the pattern module's order, so a
        program that scans cells one after another gets their lanes as laid out (issue 15)."""
        key = (task.name, next(i for i, b in enumerate(task.actions) if b.span == a.span))
        order = list(range(len(cands)))
        if key in self.ctx.choices:
            first = min(self.ctx.choices[key], len(cands) - 1)
            return [first] + [i for i in order if i != first]
        group = {i: 0 for i in order}
        if a.altitude_m < self.ctx.limits.safe_transit_altitude_m:
            group = {i: int(self.ctx.unmapped_on(list(cands[i].points), self.t)) for i in order}
        bx, by = self.ctx.scene.base[0], self.ctx.scene.base[1]
        served = self.uav in self.ctx.relay_served and not self._scans_later(task, a)

        def key(i: int) -> tuple:
            e = cands[i].end_xy
            near = round(math.hypot(e[0] - bx, e[1] - by) / 10.0) if served else 0
            return (group[i], near, i)

        order.sort(key=key)
        return order

    def _scans_later(self, task: RTask, a: RAction) -> bool:
        """Whether this UAV has a scan after action `a` of `task` (in it or a later task)."""
        tasks = self.ctx.resolved.tasks
        i = next(k for k, b in enumerate(task.actions) if b.span == a.span)
        later = list(task.actions[i + 1 :])
        later += [b for t in tasks[tasks.index(task) + 1 :] if t.uav == self.uav for b in t.actions]
        return any(b.kind == "scan" for b in later)

    def relay_request(self, a: RAction, served: Sequence[tuple[str, UavTrack]], end_s: float,
                      start_velocity_mps: Sequence[float] = (0.0, 0.0)) -> RelayRequest:  # fmt: skip
        """What this flight's relay action `a` asks of verifier.relay, from where it is now until
        end_s: the rules' link limits (else the knowledge base's), the lowering's margins and
        the world known to its context. The lowering and in-flight refinement both ask this."""
        ctx, lim = self.ctx, self.ctx.limits
        rules = ctx.resolved.rules
        links = {}
        for u in a.served:  # its pairwise links, and rule 3 met by any relay (this one too)
            given = [r.max_m for r in rules.links if {r.a, r.b} == {u, self.uav}]
            given += [r.max_m for r in rules.links if r.a == u and self.uav in r.any_of]
            links[u] = min(given) if given else lim.relay_link_m
        base_lim = [r.max_m for r in rules.links if r.a == self.uav and r.b == "base"]
        return RelayRequest(
            served=tuple(served),
            link_limits_m=links,
            base_xyz=ctx.scene.base,
            base_limit_m=min(base_lim) if base_lim else lim.relay_base_m,
            altitude_m=a.altitude_m,
            start=(self.t, self.pos),
            end_t_s=end_s,
            max_speed_mps=self.flimits.cruise_mps,
            accel_limit_mps=self.flimits.dv_max_mps,
            geofence=ctx.bounds,
            margin_uav_m=2 * lim.tracking_margin_m,
            margin_base_m=lim.tracking_margin_m,
            avoid=tuple(ctx.avoids),
            wind_zones=tuple(ctx.winds),
            wind_margin_m=ctx.wind_margin_m,
            ceiling_m=rules.ceiling_m,
            base_area_m=lim.base_area_radius_m,
            start_velocity_mps=tuple(start_velocity_mps),
        )

    def _do_relay(self, a: RAction, task: RTask, sched: FlightScheduler):
        ctx = self.ctx
        if a.altitude_m is None:
            return []
        self.vertical_to(a.altitude_m, "transit", task, a.span)
        self.settle("transit", task, a.span)
        end, never = self._until(a, sched, "relay", sched.served_end_s(a.served))
        if end is None:
            return never
        if end <= self.t + 1e-6:
            return []
        served = [(u, sched.track(u)) for u in a.served]
        req = self.relay_request(a, served, end)
        res = synthesise_track(req)
        if res.status != "ok" and "proof" not in res.stats:
            # no proof whatever the dynamics: a follower at finer knots may still turn in time
            finer = synthesise_track(replace(req, knot_period_s=FINE_KNOT_S, method="follow"))
            res = finer if finer.status == "ok" else res
        if res.status == "ok":
            self._append(list(res.waypoints), "off", "relay", task, a.span)
            ctx.notes.append(
                f"{task.name}: relay track for {', '.join(a.served)} at "
                f"{a.altitude_m:g} m, smallest link slack {res.margin_m:.1f} m"
            )
            return []
        self.hover_until(end, "relay", task, a.span)
        if res.status == "unknown":
            return [
                Diagnostic("CRF-U901", f"relay synthesis did not finish: {res.message}", a.span)
            ]
        w = res.window_s
        return [
            Diagnostic(
                "CRF-E402",
                f"no relay track keeps {', '.join(a.served)} and the base in range"
                + (f" between t = {w[0]:.1f} s and {w[1]:.1f} s" if w else "")
                + f": {res.message}",
                a.span,
                counterexample=Counterexample(t_s=w[0] if w else None, window_s=w),
                hint="keep the served UAVs closer together, or give them separate relays",
            )
        ]


def landed_s(waypoints: Sequence[Waypoint]) -> float:
    """Time of the final landing (the last time it came down), or its last time if it never
    lands."""
    wps = waypoints
    for k in range(len(wps) - 1, 0, -1):
        if wps[k].p[2] <= 0.0 < wps[k - 1].p[2]:
            return wps[k].t_s
    return wps[-1].t_s if wps[-1].p[2] > 0 else 0.0


_Handler = Callable[[Flight, RAction, RTask, FlightScheduler], "list[Diagnostic] | None"]
# action kind -> how a Flight lowers it (every kind the resolver makes)
_ACTIONS: dict[str, _Handler] = {
    "takeoff": Flight._do_takeoff,
    "land": Flight._do_land,
    "return": Flight._do_return,
    "goto": Flight._do_goto,
    "hold": Flight._do_hold,
    "station": Flight._do_station,
    "orbit": Flight._do_orbit,
    "scan": Flight._do_scan,
    "relay": Flight._do_relay,
}
