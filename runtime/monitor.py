"""The online monitor: the mission rules checked on the TRUE simulated state."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from runtime.monitor_rules import program_checks
from runtime.params import Limits
from runtime.proximity import SolidGrid, close_pairs
from runtime.scene_view import SceneView
from runtime.sensors import GroundMap
from runtime.world import World


@dataclass(slots=True)
class Violation:
    """A rule broken from t_s (to end_s, when it cleared) by a UAV."""

    code: str
    t_s: float
    uav: str
    message: str
    end_s: float | None = None
    worst: float | None = None

    def to_json(self) -> dict:
        out = {
            "code": self.code,
            "t_s": round(self.t_s, 3),
            "uav": self.uav,
            "message": self.message,
        }
        if self.end_s is not None:
            out["end_s"] = round(self.end_s, 3)
        return out


def _solid_distance(s, p) -> float:
    """Distance from the point p (x, y, altitude) to an obstacle standing on the ground: its
    footprint distance and the height above its top, combined (exact for a vertical prism)."""
    above = max(0.0, p[2] - s.top_m)
    return math.hypot(s.distance_2d(p[0], p[1]), above)


@dataclass(frozen=True, slots=True)
class _Link:
    a: str
    b: str  # a UAV id, "base", or "@relay" (any airborne relay)
    max_m: float
    any_of: tuple[str, ...] = ()  # b == "@relay": the relays that may meet it (empty: every relay)


@dataclass(slots=True)
class Monitor:
    """Checks each tick; one Violation per episode of a (code, uav, what) condition."""

    view: SceneView
    limits: Limits
    roles: dict[str, str]
    ground: GroundMap
    rules: Any = None
    violations: list[Violation] = field(default_factory=list)
    open: dict[tuple[str, str, str], Violation] = field(default_factory=dict)
    link_ok: dict[str, bool] = field(default_factory=dict)
    links: list[_Link] = field(default_factory=list)
    geofence: Any = None
    ceiling_m: float = 120.0
    contact_open: set = field(default_factory=set)
    # the broad phase of the pairwise rules (runtime.proximity.all_pairs: the brute force)
    pairs: Callable = close_pairs
    grid: Any = None  # SolidGrid of the obstacles for clearance, built at the first tick

    def __post_init__(self) -> None:
        self.links = self._links()
        self.geofence = getattr(self.rules, "geofence", None)
        self.ceiling_m = min(self.view.ceiling_m, float(getattr(self.rules, "ceiling_m", math.inf)))

    def _links(self) -> list[_Link]:
        rules = getattr(self.rules, "links", None)
        if rules:
            return [_Link(r.a, r.b, float(r.max_m), tuple(getattr(r, "any_of", ()))) for r in rules]
        out = [
            _Link(u, "@relay", self.limits.relay_link_m)
            for u, r in sorted(self.roles.items())
            if r in ("inspector", "searcher")
        ]
        out += [
            _Link(u, "base", self.limits.relay_base_m)
            for u, r in sorted(self.roles.items())
            if r == "relay"
        ]
        return out

    def _flag(
        self, key: tuple[str, str, str], active: bool, t_s: float, msg: str, value: float = 0.0
    ) -> None:
        cur = self.open.get(key)
        if active and cur is None:
            v = Violation(key[0], t_s, key[1], msg, worst=value)
            self.open[key] = v
            self.violations.append(v)
        elif not active and cur is not None:
            cur.end_s = t_s
            del self.open[key]

    def outside_base(self, p) -> bool:
        b = self.view.base
        return math.hypot(p[0] - b[0], p[1] - b[1]) > self.limits.base_area_radius_m

    def tick(
        self,
        t_s: float,
        pos: dict[str, tuple[float, float, float]],
        airborne: dict[str, bool],
        winds_active: list,
        segs: dict | None = None,
    ) -> None:
        """Check every state rule at t_s (positions: x, y, altitude); `segs[u]` is the
        (task, action) u is flying, for the program's altitude bands."""
        lim = self.limits
        ids = sorted(pos)
        transit = lim.safe_transit_altitude_m
        for u in ids:
            p, up = pos[u], airborne[u]
            high = p[2] > self.ceiling_m  # messages are written only for a new episode
            msg = f"{u} at {p[2]:.1f} m above the ceiling {self.ceiling_m:g} m" if high else ""
            self._flag(("CRF-E303", u, "ceiling"), high, t_s, msg, p[2])
            inside = (
                self.geofence.contains(p[0], p[1])
                if self.geofence is not None
                else self.view.in_area(p[0], p[1])
            )
            msg = "" if inside else f"{u} left the geofence at ({p[0]:.1f}, {p[1]:.1f})"
            self._flag(("CRF-E305", u, "fence"), not inside, t_s, msg)
            low = (
                up
                and p[2] < transit
                and self.outside_base(p)
                and not self.ground.is_mapped(p[0], p[1], t_s)
            )
            msg = (
                f"{u} at {p[2]:.1f} m over unmapped ground at ({p[0]:.1f}, {p[1]:.1f}), "
                f"below {transit:g} m"
                if low
                else ""
            )
            self._flag(("CRF-E304", u, "unmapped"), low, t_s, msg)
            for z in winds_active:
                c = z.center
                d = math.dist((p[0], p[1], p[2]), c)
                self._flag(
                    ("CRF-E307", u, z.zone_id),
                    d < z.radius_m,
                    t_s,
                    f"{u} inside active wind zone {z.zone_id} ({d:.1f} m from its centre)",
                )
        limit = max(lim.collision_distance_m, 2 * lim.airframe_radius_m)
        for a, b in self.near_pairs(pos, airborne, limit, ""):
            d = math.dist(pos[a], pos[b])
            close = airborne[a] and airborne[b] and d < limit
            self._flag(("CRF-E302", a, b), close, t_s, f"{a} and {b} {d:.2f} m apart", d)
        self._check_clearance(t_s, pos, airborne)
        self._check_links(t_s, pos, airborne)
        program_checks(self, t_s, pos, airborne, segs or {})

    def near_pairs(self, pos, airborne, reach: float, tag: str) -> list[tuple[str, str]]:
        """The UAV pairs a pairwise rule must look at: the airborne ones the broad phase finds
        within `reach`, and those with an episode open (keys (E302, a, tag + b)) to close it."""
        up = [u for u in pos if airborne[u]]
        found = set(self.pairs(pos, up, reach))
        for code, a, what in self.open:
            if code == "CRF-E302" and what.startswith(tag) and what[len(tag) :] in pos:
                found.add((a, what[len(tag) :]))
        return sorted(found)

    def _check_clearance(self, t_s, pos, airborne) -> None:
        """Rule 1 (CRF-E301) on the true state: no airborne UAV nearer a known obstacle than the
        clearance from its airframe's edge. Known: before flight, or once mapping has seen it.
        Contacts alone would pass a UAV that skims an obstacle without touching it."""
        clearance = float(getattr(self.rules, "clearance_m", self.limits.default_clearance_m))
        limit = clearance + self.limits.airframe_radius_m
        seen = self.ground.discovered
        solids = self.view.solids
        if self.grid is None:
            self.grid = SolidGrid(solids, limit)
        # broad phase: the (solid, UAV) pairs in the same grid cell, and the open episodes
        cands = {(k, u) for u, p in pos.items() for k in self.grid.near(p[0], p[1])}
        index = {s.obstacle_id: k for k, s in enumerate(solids)} if self.open else {}
        for code, u, what in self.open:
            if code == "CRF-E301" and what.startswith("clearance:") and u in pos:
                cands.add((index[what[len("clearance:") :]], u))
        for k, u in sorted(cands):
            s, p = solids[k], pos[u]
            known = s.known or seen.get(s.obstacle_id, math.inf) <= t_s
            reach = math.hypot(s.half_extents[0], s.half_extents[1])  # a disc round the footprint
            key = ("CRF-E301", u, f"clearance:{s.obstacle_id}")
            far = math.hypot(p[0] - s.center[0], p[1] - s.center[1]) - reach
            if far >= limit and key not in self.open:  # cannot be near it
                continue
            d = _solid_distance(s, p)
            self._flag(
                key,
                known and airborne[u] and d < limit,
                t_s,
                f"{u} {d:.1f} m from obstacle {s.obstacle_id}, clearance {clearance:g} m "
                f"from the airframe ({limit:g} m from its centre)",
                d,
            )

    def _check_links(self, t_s, pos, airborne) -> None:
        relays = [u for u, r in self.roles.items() if r == "relay" and u in pos]
        ok = dict.fromkeys(pos, True)
        for ln in self.links:
            if ln.a not in pos or not airborne[ln.a]:
                self._flag(("CRF-E401", ln.a, ln.b), False, t_s, "")
                continue
            pa = pos[ln.a]
            if ln.b == "base":
                d = math.dist(pa, self.view.base)
                bad = d > ln.max_m
                what = "the base"
            else:
                if not self.outside_base(pa):
                    self._flag(("CRF-E401", ln.a, ln.b), False, t_s, "")
                    continue
                cands = (ln.any_of or relays) if ln.b == "@relay" else [ln.b]
                ds = [math.dist(pa, pos[c]) for c in cands if c in pos and airborne[c]]
                d = min(ds) if ds else math.inf
                bad = d > ln.max_m
                what = "a relay" if ln.b == "@relay" else ln.b
            if bad:
                ok[ln.a] = False
            msg = f"link {ln.a} -- {what} is {d:.1f} m, limit {ln.max_m:g} m"
            if ln.b == "@relay" and d == math.inf:
                msg = f"{ln.a} is out while no relay ({', '.join(ln.any_of or relays)}) is airborne"
            self._flag(("CRF-E401", ln.a, ln.b), bad, t_s, msg, d)
        self.link_ok = ok

    def contacts(self, t_s: float, world: World, uav_of_geom: dict[int, str]) -> None:
        """Collisions from MuJoCo contacts: UAV with an obstacle (E301) or with a UAV (E302)."""
        d = world.data
        hit: set[tuple[str, str, str]] = set()
        if d.ncon:
            pairs = d.contact.geom[: d.ncon]
            for g1, g2 in np.asarray(pairs).tolist():
                u1, u2 = uav_of_geom.get(g1), uav_of_geom.get(g2)
                if u1 and u2:
                    hit.add(("CRF-E302", min(u1, u2), "contact:" + max(u1, u2)))
                elif u1 or u2:
                    other = g2 if u1 else g1
                    oid = world.obstacle_geoms.get(other)
                    if oid is not None:
                        hit.add(("CRF-E301", u1 or u2, oid))
        for key in hit:
            self._flag(key, True, t_s, f"{key[1]} collided with {key[2].removeprefix('contact:')}")
        for key in self.contact_open - hit:
            self._flag(key, False, t_s, "")
        self.contact_open = hit

    def endurance(self, t_s: float, uav: str, flown_s: float) -> None:
        """Rule 7: flight time within the usable endurance."""
        lim = self.limits.usable_endurance_s
        over = flown_s > lim
        msg = f"{uav} has flown {flown_s:.0f} s, usable endurance {lim:.0f} s" if over else ""
        self._flag(("CRF-E203", uav, "endurance"), over, t_s, msg, flown_s)

    def close(self, t_s: float) -> None:
        """End the mission: close open episodes."""
        for v in self.open.values():
            v.end_s = t_s
        self.open.clear()
