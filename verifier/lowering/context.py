"""What the flights of one lowering share: the known world, the rules as geometry, the growing
map of what has been mapped, and the caller's choices."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from verifier.geometry.keepout import grow, out_of_disc, wind_disc
from verifier.geometry.raster import MappedRaster
from verifier.plan import Plan
from verifier.resolution.resolved import Resolved
from verifier.routing import router as routing

_SAMPLE_M = 4.0  # spacing of the samples that decide whether a leg flies over unmapped ground
_COVER_CELL_M = 4.0
# Keep-outs are grown a little past the exact limit, so that the connector routes between
# their edges start and end strictly outside the limit the router certifies.
_KEEPOUT_SLACK_M = 1.0


@dataclass
class FlightContext:
    """Everything the flights share: the known world, the rules, the growing map, choices."""

    resolved: Resolved
    scene: object
    kb: object
    choices: dict
    known_t_s: float
    solids: list
    clearance_m: float  # planned centre distance from obstacle solids
    avoids: list  # (region, margin_m) incl. the tracking margin
    winds: list
    wind_margin_m: float
    bounds: tuple[float, float, float, float]
    raster: MappedRaster
    relay_served: set
    notes: list = field(default_factory=list)

    @classmethod
    def build(cls, resolved: Resolved, scene, kb, choices: dict, known_t_s: float) -> FlightContext:
        lim, rules = kb.limits, resolved.rules
        track_m = lim.tracking_margin_m
        x0, y0 = scene.area.min
        x1, y1 = scene.area.max
        if rules.geofence is not None:
            # The geofence always includes the base area (spec), so the box does too.
            gx0, gy0, gx1, gy1 = rules.geofence.bounds()
            r = lim.base_area_radius_m + track_m
            bx, by = scene.base[0], scene.base[1]
            gx0, gy0 = min(gx0, bx - r), min(gy0, by - r)
            gx1, gy1 = max(gx1, bx + r), max(gy1, by + r)
            x0, y0, x1, y1 = max(x0, gx0), max(y0, gy0), min(x1, gx1), min(y1, gy1)
        bounds = (x0 + track_m, y0 + track_m, x1 - track_m, y1 - track_m)
        raster = MappedRaster.from_plan(
            _empty_plan(),
            scene,
            bounds=(*scene.area.min, *scene.area.max),
            base_radius_m=lim.base_area_radius_m,
        )
        served = {
            u for t in resolved.tasks for a in t.actions if a.kind == "relay" for u in a.served
        }
        return cls(
            resolved=resolved,
            scene=scene,
            kb=kb,
            choices=choices,
            known_t_s=known_t_s,
            solids=[o.solid() for o in scene.known_obstacles()],
            clearance_m=rules.clearance_m + lim.airframe_radius_m + track_m,
            avoids=[(a.region, a.margin_m + track_m) for a in rules.avoids],
            winds=list(scene.known_wind_zones(known_t_s)),
            wind_margin_m=rules.wind.margin_m + track_m,
            bounds=bounds,
            raster=raster,
            relay_served=served,
        )

    @property
    def limits(self):
        return self.kb.limits

    def keepouts(self, altitude_m: float) -> list:
        """2-D regions a path at this altitude must not enter (already grown)."""
        slack = _KEEPOUT_SLACK_M
        out = [
            grow(s.footprint(), self.clearance_m + slack)
            for s in self.solids
            if s.height_m + self.clearance_m > altitude_m
        ]
        out += [grow(r, m + slack) for r, m in self.avoids]
        out += [
            d
            for d in (wind_disc(w, altitude_m, self.wind_margin_m + slack) for w in self.winds)
            if d
        ]
        return out

    def holes(self) -> list:
        """The avoided regions as keep-outs (grown): a scan lays its lanes in the cells left."""
        return [grow(r, m + _KEEPOUT_SLACK_M) for r, m in self.avoids]

    def route(self, a, b, altitude_m: float, t_s: float | None = None):
        """The router's way from a to b at altitude_m round the obstacles, the avoided regions
        and the known wind zones. With t_s (when the leg starts), from inside the disc of a zone
        not active by then: the shortest way out first (radially, certified with the zones it
        starts in not avoided: the rule holds from active_s on, and the check confirms the UAV
        is out by then), then routed from there as usual."""
        discs = [(w, wind_disc(w, altitude_m, self.wind_margin_m)) for w in self.winds]
        discs = [(w, d) for w, d in discs if d]
        avoid = list(self.avoids) + [(d, 0.0) for _w, d in discs]
        holding = [d for w, d in discs if t_s is not None and t_s < w.active_s
                   and d.segment_distance(a, a) <= 0.0]  # fmt: skip
        out = _way_out(holding, a)
        if out is None:
            return routing.route(a, b, altitude_m, self.solids, avoid, self.clearance_m,
                                 self.bounds)  # fmt: skip
        rest = [r for r in avoid if all(r[0] is not d for d in holding)]
        first = routing.route(a, out, altitude_m, self.solids, rest, self.clearance_m, self.bounds)
        if first.points is None:
            return first
        then = routing.route(out, b, altitude_m, self.solids, avoid, self.clearance_m, self.bounds)
        if then.points is None:
            return then
        return routing.RouteResult((*first.points, *then.points[1:]),
                                   f"out of a wind zone not yet active, then {then.reason}",
                                   attempts=first.attempts + then.attempts)  # fmt: skip

    def unmapped_on(self, pts_xy: list, t_s: float) -> bool:
        """True when some ground under the polyline (within the tracking margin) is not mapped by
        t_s, outside the base area: samples every _SAMPLE_M along each leg, each with four
        neighbours a margin away, looked up in the raster all at once."""
        if self.scene.known.obstacles or len(pts_xy) < 2:
            return False
        base_r = self.limits.base_area_radius_m - self.limits.tracking_margin_m
        xs, ys = polyline_samples(pts_xy, _SAMPLE_M)
        far = _outside_disc(xs, ys, self.scene.base, base_r)
        xs, ys = xs[far], ys[far]
        m = self.limits.tracking_margin_m + 1.0
        for ox, oy in ((0, 0), (m, 0), (-m, 0), (0, m), (0, -m)):
            if np.any(self.raster.mapped_times(xs + ox, ys + oy) > t_s):
                return True
        return False

    def covered_time(self, flights: dict, window, task: str, region, frac: float) -> float | None:
        """First time the task's sensor footprints cover `frac` of the flyable part of region."""
        if window is None or region is None:
            return None
        f = flights[window.uav]
        segs = [
            (a, b)
            for a, b in zip(f.waypoints, f.waypoints[1:], strict=False)
            if a.task == task and a.sensor != "off"
        ]
        xmin, ymin, xmax, ymax = region.bounds()
        xs = np.arange(xmin + _COVER_CELL_M / 2, xmax, _COVER_CELL_M)
        ys = np.arange(ymin + _COVER_CELL_M / 2, ymax, _COVER_CELL_M)
        gx, gy = (g.ravel() for g in np.meshgrid(xs, ys))
        keep = region.contains_array(gx, gy)
        for r, m in self.avoids:
            keep &= ~grow(r, m).contains_array(gx, gy)
        gx, gy = gx[keep], gy[keep]
        if len(gx) == 0:
            return None
        first = np.full(len(gx), np.inf)
        for a, b in segs:
            radius = min(a.p[2], b.p[2])
            p0 = np.array(a.p[:2])
            d = np.array(b.p[:2]) - p0
            ex, ey = gx - p0[0], gy - p0[1]
            aa = float(d @ d)
            c = ex * ex + ey * ey - radius * radius
            if aa <= 1e-12:
                s = np.where(c <= 0, 0.0, np.inf)
            else:
                bb = -2.0 * (ex * d[0] + ey * d[1])
                disc = bb * bb - 4 * aa * c
                root = (-bb - np.sqrt(np.maximum(disc, 0))) / (2 * aa)
                s = np.where((disc >= 0) & (root <= 1.0), np.clip(root, 0.0, 1.0), np.inf)
                s = np.where(c <= 0, 0.0, s)
            t = a.t_s + s * (b.t_s - a.t_s)
            np.minimum(first, t, out=first)
        need = int(math.ceil(frac * len(first) - 1e-9))
        times = np.sort(first)
        if need <= 0:
            return window.start_s
        t_need = times[need - 1]
        return None if not math.isfinite(t_need) else float(t_need)


def polyline_samples(pts_xy, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points k/n of the way along each leg, k = 0..n, n = max(1, int(length / step_m)): the
    same arithmetic (and so the same floats) as evaluating ax + (bx - ax) * k / n one by one."""
    p = np.asarray(pts_xy, dtype=float)
    a, d = p[:-1], p[1:] - p[:-1]
    q = np.hypot(d[:, 0], d[:, 1]) / step_m
    # numpy's hypot may differ from math.hypot in the last bit: near an integer, ask math.
    for i in np.flatnonzero(np.abs(q - np.round(q)) <= 1e-9 * np.maximum(q, 1.0)):
        q[i] = math.hypot(float(d[i, 0]), float(d[i, 1])) / step_m
    n = np.maximum(1, q.astype(np.int64))
    seg = np.repeat(np.arange(len(n)), n + 1)
    k = (np.arange(len(seg)) - np.repeat(np.cumsum(n + 1) - (n + 1), n + 1)).astype(float)
    nn = n[seg].astype(float)
    return a[seg, 0] + d[seg, 0] * k / nn, a[seg, 1] + d[seg, 1] * k / nn


def _outside_disc(xs: np.ndarray, ys: np.ndarray, centre, r: float) -> np.ndarray:
    """Which points are farther than r from centre, as math.hypot decides: numpy's hypot may
    differ in the last bit, so points within a micrometre of the circle are decided by it."""
    cx, cy = float(centre[0]), float(centre[1])
    d = np.hypot(xs - cx, ys - cy)
    out = d > r
    for i in np.flatnonzero(np.abs(d - r) <= 1e-6):
        out[i] = math.hypot(float(xs[i]) - cx, float(ys[i]) - cy) > r
    return out


def _way_out(holding: list, p) -> tuple[float, float] | None:
    """The nearest point _KEEPOUT_SLACK_M outside the discs holding p, straight out of one of
    them (None: p in none, or no such point outside them all)."""
    cands = sorted((out_of_disc(d, p, _KEEPOUT_SLACK_M) for d in holding),
                   key=lambda q: math.dist(q, p[:2]))  # fmt: skip
    return next((q for q in cands if all(d.segment_distance(q, q) > 0.0 for d in holding)), None)


def _empty_plan():
    return Plan("", "", {})
