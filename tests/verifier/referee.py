"""An independent referee of compiled plans: every constraint a program states (and the
knowledge base's link, ceiling and collision rules), checked by dense sampling of the plan's
waypoints in time.

Written from the specs alone (mission-language.md, knowledge-base.md), separately from
`verifier/checks/` and `verifier/resolution/`, which it never imports: it reads the program's
syntax tree and the scene itself, so a merge or a check that drops a rule disagrees with it.
Sampling can miss a violation between samples, never invent one (up to the small tolerance
`TOL_M`), so a finding here on a plan the verifier called valid is a soundness bug.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dsl import ast as A

DT_S = 0.25  # sampling step (plus every waypoint time)
TOL_M = 1e-3  # plans are rounded to 1 mm
EPS_Z = 1e-6


@dataclass(frozen=True)
class Finding:
    rule: str  # the constraint as the program reads (or "kb: ...")
    t_s: float
    value: float
    limit: float

    def __str__(self) -> str:
        return f"{self.rule}: {self.value:.3f} against {self.limit:.3f} at t = {self.t_s:.2f} s"


class _Tracks:
    def __init__(self, plan) -> None:
        self.t: dict[str, np.ndarray] = {}
        self.p: dict[str, np.ndarray] = {}
        self.wps = {}
        for uav, tr in plan.uavs.items():
            self.t[uav] = np.array([w.t_s for w in tr.waypoints], dtype=float)
            self.p[uav] = np.array([w.p for w in tr.waypoints], dtype=float).reshape(-1, 3)
            self.wps[uav] = tr.waypoints
        end = max((float(t[-1]) for t in self.t.values()), default=0.0)
        grid = np.arange(0.0, end + DT_S, DT_S)
        self.times = np.unique(np.concatenate([grid, *self.t.values()]))

    def at(self, uav: str, times: np.ndarray) -> np.ndarray:
        t, p = self.t[uav], self.p[uav]
        return np.stack([np.interp(times, t, p[:, i]) for i in range(3)], axis=1)

    def action_at(self, uav: str, times: np.ndarray) -> list:
        """The waypoint starting the segment flown at each time."""
        t = self.t[uav]
        k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, max(len(t) - 2, 0))
        return [self.wps[uav][int(i)] for i in k]


def _q(q: A.Quantity) -> float:
    return float(q.si)


def _point(pt, scene) -> tuple[float, float]:
    if isinstance(pt, A.Coord):
        return (float(pt.x), float(pt.y))
    if isinstance(pt, A.BasePoint):
        return (float(scene.base[0]), float(scene.base[1]))
    if isinstance(pt, A.CenterOf):
        b = _region(pt.region, scene).bounds()
        return ((b[0] + b[2]) / 2, (b[1] + b[3]) / 2)
    ob = scene.object_by_label(pt.label)
    b = ob.footprint().bounds()
    return ((b[0] + b[2]) / 2, (b[1] + b[3]) / 2)


def _region(r, scene):
    from knowledge_base.geometry import Circle, Polygon, rect

    if isinstance(r, A.ZoneRegion):
        return scene.zone_region()
    if isinstance(r, A.AreaRegion):
        return scene.area_region()
    if isinstance(r, A.SectorRegion):
        return scene.sector_region(r.name.text)
    if isinstance(r, A.CircleRegion):
        return Circle(_point(r.center, scene), _q(r.radius))
    if isinstance(r, A.RectRegion):
        return rect(_point(r.corner_a, scene), _point(r.corner_b, scene))
    if isinstance(r, A.PolygonRegion):
        return Polygon([_point(v, scene) for v in r.vertices])
    return scene.object_by_label(r.label).footprint()


def _ring_distance(ring, x: float, y: float) -> float:
    best = math.inf
    for (ax, ay), (bx, by) in zip(ring[:-1], ring[1:], strict=True):
        dx, dy = bx - ax, by - ay
        n2 = dx * dx + dy * dy
        s = 0.0 if n2 == 0 else max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / n2))
        best = min(best, math.hypot(x - ax - s * dx, y - ay - s * dy))
    return best


def _solid_distance(solid, p: np.ndarray) -> np.ndarray:
    """Distance from points (N, 3) to an obstacle solid (0 inside)."""
    cx, cy, cz = solid.center
    q = p - np.array([cx, cy, cz])
    if solid.kind == "cylinder":
        radial = np.maximum(np.hypot(q[:, 0], q[:, 1]) - solid.radius, 0.0)
        vertical = np.maximum(np.abs(q[:, 2]) - solid.half_height, 0.0)
        return np.hypot(radial, vertical)
    c, s = math.cos(-solid.yaw_rad), math.sin(-solid.yaw_rad)
    lx = c * q[:, 0] - s * q[:, 1]
    ly = s * q[:, 0] + c * q[:, 1]
    hx, hy, hz = solid.half_extents
    d = np.stack([np.abs(lx) - hx, np.abs(ly) - hy, np.abs(q[:, 2]) - hz], axis=1)
    return np.linalg.norm(np.maximum(d, 0.0), axis=1)


def referee(program: A.Program, plan, scene, kb) -> list[Finding]:
    """Every violation found by sampling, for every program constraint and the KB's links,
    ceiling and collision distance (with the KB's tracking margins)."""
    lim = kb.limits
    m = lim.tracking_margin_m
    tr = _Tracks(plan)
    T = tr.times
    base = np.array([float(scene.base[0]), float(scene.base[1]), float(scene.base[2])])
    roles = {b.uav.text: b.role.text for b in program.bindings}
    pos = {u: tr.at(u, T) for u in plan.uavs}
    up = {u: pos[u][:, 2] > EPS_Z for u in plan.uavs}
    out: list[Finding] = []

    def flag(rule: str, bad: np.ndarray, value: np.ndarray, limit: float) -> None:
        idx = np.flatnonzero(bad)
        if len(idx):
            k = int(idx[np.argmax(np.abs(value[idx] - limit))])
            out.append(Finding(rule, float(T[k]), float(value[k]), float(limit)))

    def horiz_from_base(u: str) -> np.ndarray:
        return np.hypot(pos[u][:, 0] - base[0], pos[u][:, 1] - base[1])

    def link(a: str, b: str, d: float, rule: str) -> None:
        if a not in pos or (b != "base" and b not in pos):
            return
        out_a = up[a] & (horiz_from_base(a) > lim.base_area_radius_m)
        if b == "base":
            dist = np.linalg.norm(pos[a] - base, axis=1)
            flag(rule, out_a & (dist > d - m + TOL_M), dist, d - m)
            return
        dist = np.linalg.norm(pos[a] - pos[b], axis=1)
        flag(rule, out_a & (dist > d - 2 * m + TOL_M), dist, d - 2 * m)
        flag(rule + " (depended-on UAV on the ground)", out_a & ~up[b], np.zeros(len(T)), 0.0)

    # The knowledge base's rules 3 (any airborne relay of the fleet block within the link) and 4
    # (every relay), the ceiling, collisions.
    relays = sorted(u for u, r in roles.items() if r == "relay")
    for u, r in sorted(roles.items()):
        if r in ("inspector", "searcher") and relays:
            near = np.full(len(T), np.inf)  # the nearest airborne relay; inf: none is up
            for x in relays:
                if x in pos:
                    d = np.linalg.norm(pos[u] - pos[x], axis=1)
                    near = np.minimum(near, np.where(up[x], d, np.inf))
            out_u = up[u] & (horiz_from_base(u) > lim.base_area_radius_m)
            limit = lim.relay_link_m - 2 * m
            value = np.where(np.isfinite(near), near, 0.0)  # none up: said as 0 against the limit
            flag(f"kb: rule 3 for {u}", out_u & (near > limit + TOL_M), value, limit)
    for r in relays:
        link(r, "base", lim.relay_base_m, f"kb: rule 4 for {r}")
    ceiling = float(scene.area.ceiling_m) - m
    for u in pos:
        flag(f"kb: ceiling for {u}", pos[u][:, 2] > ceiling + TOL_M, pos[u][:, 2], ceiling)
    separation = 2 * lim.airframe_radius_m
    clearance = lim.default_clearance_m
    for c in program.constraints:
        if isinstance(c, A.SeparationConstraint):
            separation = max(separation, _q(c.distance))
        if isinstance(c, A.ClearanceConstraint):
            clearance = max(clearance, _q(c.distance))
    uavs = sorted(pos)
    for i, a in enumerate(uavs):
        for b in uavs[i + 1 :]:
            dist = np.linalg.norm(pos[a] - pos[b], axis=1)
            limit = separation + 2 * m
            flag(f"separation {a} {b}", up[a] & up[b] & (dist < limit - TOL_M), dist, limit)
    for ob in scene.known_obstacles():
        solid = ob.solid()
        limit = clearance + lim.airframe_radius_m + m
        for u in uavs:
            dist = _solid_distance(solid, pos[u])
            flag(f"clearance {u} {ob.id}", up[u] & (dist < limit - TOL_M), dist, limit)

    for c in program.constraints:
        text = type(c).__name__
        if isinstance(c, A.LinkConstraint):
            link(c.a.text, c.b.text, _q(c.limit), f"link {c.a.text} -- {c.b.text}")
        elif isinstance(c, A.AltitudeConstraint) and not c.over_unmapped and c.uav.text in pos:
            u, h = c.uav.text, _q(c.limit)
            outside = horiz_from_base(u) > lim.base_area_radius_m
            z = pos[u][:, 2]
            if c.op == ">=":
                flag(f"altitude {u} >= {h:g}", outside & (z < h + m - TOL_M), z, h + m)
            else:
                flag(f"altitude {u} <= {h:g}", outside & (z > h - m + TOL_M), z, h - m)
        elif isinstance(c, A.BandConstraint) and c.uav.text in pos:
            u, lo, hi = c.uav.text, _q(c.low) + m, _q(c.high) - m
            w = tr.action_at(u, T)
            during = np.array([x.task == c.task.text and x.action in ("scan", "orbit") for x in w])
            z = pos[u][:, 2]
            flag(f"band {u} {c.task.text}", during & ((z < lo - TOL_M) | (z > hi + TOL_M)), z, lo)
        elif isinstance(c, A.GeofenceConstraint):
            reg = _region(c.region, scene)
            ring = [tuple(v[:2]) for v in reg.boundary()]
            for u in uavs:
                outside = horiz_from_base(u) > lim.base_area_radius_m
                depth = np.array(
                    [
                        _ring_distance(ring, x, y) * (1 if reg.contains(x, y) else -1)
                        for x, y in pos[u][:, :2]
                    ]
                )
                flag(f"geofence {u}", outside & (depth < m - TOL_M), depth, m)
        elif isinstance(c, A.AvoidConstraint):
            reg = _region(c.region, scene)
            margin = _q(c.margin) if c.margin else 0.0
            for u in uavs:
                d = np.array([reg.distance(x, y) for x, y in pos[u][:, :2]])
                flag(f"avoid {u}", up[u] & (d < margin + m - TOL_M), d, margin + m)
        elif isinstance(c, A.AvoidWindConstraint):
            margin = _q(c.margin) if c.margin else 0.0
            for z in scene.known_wind_zones(0.0):
                active = T >= z.active_s
                for u in uavs:
                    d = np.linalg.norm(pos[u] - np.array(z.center), axis=1)
                    limit = z.radius_m + margin + m
                    flag(f"wind {u} {z.id}", active & (d < limit - TOL_M), d, limit)
        elif isinstance(c, A.DeadlineConstraint):
            t_max = _q(c.limit)
            for u in uavs:
                flag(f"deadline {u}", up[u] & (T > t_max + 1e-6), T, t_max)
        elif isinstance(c, (A.CoverConstraint, A.ClearanceConstraint, A.SeparationConstraint)):
            pass  # objectives: the cover check's own tests; the other two done above
        elif isinstance(c, A.AltitudeConstraint):
            pass  # rule 2 (over unmapped) needs the mapping raster: the unmapped check's tests
        else:
            raise TypeError(text)
    return out
