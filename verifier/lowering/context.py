"""What the flights of one lowering share: the known world, the rules as geometry, the growing
map of what has been mapped, and the caller's choices."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from verifier.geometry.keepout import grow, wind_disc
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

    def route(self, a, b, altitude_m: float):
        avoid = list(self.avoids) + [
            (d, 0.0)
            for d in (wind_disc(w, altitude_m, self.wind_margin_m) for w in self.winds)
            if d
        ]
        res = routing.route(a, b, altitude_m, self.solids, avoid, self.clearance_m, self.bounds)
        return res

    def unmapped_on(self, pts_xy: list, t_s: float) -> bool:
        """True when some ground under the polyline (within the tracking margin) is not mapped by
        t_s, outside the base area."""
        if self.scene.known.obstacles:
            return False
        base_r = self.limits.base_area_radius_m - self.limits.tracking_margin_m
        m = self.limits.tracking_margin_m + 1.0
        for (ax, ay), (bx, by) in zip(pts_xy, pts_xy[1:], strict=False):
            n = max(1, int(math.hypot(bx - ax, by - ay) / _SAMPLE_M))
            for k in range(n + 1):
                x, y = ax + (bx - ax) * k / n, ay + (by - ay) * k / n
                if math.hypot(x - self.scene.base[0], y - self.scene.base[1]) <= base_r:
                    continue
                for ox, oy in ((0, 0), (m, 0), (-m, 0), (0, m), (0, -m)):
                    if self.raster.mapped_time(x + ox, y + oy) > t_s:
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


def _empty_plan():
    return Plan("", "", {})
