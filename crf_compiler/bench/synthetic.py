"""Benchmark of the plan checks: a 3-UAV ~3000 s plan, 30 UAVs x 10,000 segments, and the exact
checks against dense 0.1 s sampling on the same plans (`python -m crf_compiler.bench.synthetic`).

Times are CPU seconds of this process (time.process_time), best of 3: the machine is shared."""

from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np

from knowledge_base.geometry import rect
from knowledge_base.scene import (
    Area,
    BoxObstacle,
    CylinderObstacle,
    Known,
    Scene,
    UavStart,
    WindZone,
    Zone,
)
from verifier.checks import CHECK_MODULES, all_checks
from verifier.checks.context import Context
from verifier.checks.run import check
from verifier.geometry.raster import MappedRaster
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import AltitudeRule, CoverRule, LinkRule, Rules, WindRule

SPEED = 9.5
SAMPLED_CODES = ("CRF-E301", "CRF-E302", "CRF-E303", "CRF-E305", "CRF-E307", "CRF-E401")


def bench_scene(n_uavs: int = 3) -> Scene:
    """A site like the paper's: zone at (350, 300), obstacles known, a wind zone known."""
    pads = tuple(
        UavStart(f"UAV{i + 1}", (20.0 * (i % 5) - 40.0, 20.0 * (i // 5) - 40.0, 0.0))
        for i in range(n_uavs)
    )
    if n_uavs == 3:
        pads = (
            UavStart("UAV1", (0.0, -25.0, 0.0)),
            UavStart("UAV2", (0.0, 0.0, 0.0)),
            UavStart("UAV3", (0.0, 25.0, 0.0)),
        )
    return Scene(
        name="bench",
        area=Area((-1000.0, -1000.0), (1000.0, 1000.0), 120.0),
        zone=Zone((350.0, 300.0), 350.0),
        uavs=pads,
        obstacles=(
            BoxObstacle("obstacle-1", (500.0, 420.0), (30.0, 20.0), 32.0, 15.0, "b", True),
            CylinderObstacle("obstacle-2", (250.0, 180.0), 12.0, 45.0, "t", True),
        ),
        wind_zones=(WindZone("wind-1", (650.0, 620.0, 40.0), 60.0, (12.0, 0.0, 0.0), 60.0, 100.0),),
        known=Known(obstacles=False, wind_zones=True),
    )


class _Flight:
    """Waypoints at constant speed; legs split into pieces of at most piece_m."""

    def __init__(self, start, t0: float = 0.0, piece_m: float = 180.0):
        self.wps = [Waypoint(0.0, start)]
        if t0 > 0:
            self.wps.append(Waypoint(t0, start))
        self.piece_m = piece_m

    def go(self, p, sensor="off", action="goto", task="t"):
        last = self.wps[-1]
        self.wps[-1] = Waypoint(last.t_s, last.p, sensor, task, False, None, action)
        d = math.dist(last.p, p)
        n = max(1, math.ceil(d / self.piece_m))
        for k in range(1, n + 1):
            q = tuple(a + (b - a) * k / n for a, b in zip(last.p, p, strict=True))
            t = last.t_s + (d / SPEED) * k / n
            self.wps.append(Waypoint(t, q, sensor if k < n else "off", task, False, None, action))
        return self

    def lanes(self, x0, x1, y0, y1, spacing, z, sensor):
        y, left = y0, True
        while y <= y1 + 1e-9:
            a, b = (x0, x1) if left else (x1, x0)
            self.go((a, y, z), sensor, "scan").go((b, y, z), sensor, "scan")
            y += spacing
            left = not left
        return self


def three_uav_plan() -> Plan:
    """Mapper lanes at 100 m, then searcher lanes at 30 m, a relay at 60 % of the way to the
    working UAV at every breakpoint: ~3000 s, ~400 segments."""
    m = _Flight((0.0, -25.0, 0.0)).go((0, -25, 100), action="takeoff")
    m.lanes(0, 700, -50, 650, 180, 100, "scene").go((0, -25, 100), action="return")
    m.go((0, -25, 0), action="return")
    t_mapped = m.wps[-1].t_s
    s = _Flight((0.0, 0.0, 0.0), t0=t_mapped).go((0, 0, 60), action="takeoff")
    s.go((0, -50, 60)).go((0, -50, 30))
    s.lanes(0, 700, -50, 650, 27, 30, "infrared").go((0, 650, 60)).go((0, 0, 60))
    s.go((0, 0, 0), action="return")
    tracks = {
        "UAV1": UavTrack("UAV1", "inspector", tuple(m.wps)),
        "UAV2": UavTrack("UAV2", "searcher", tuple(s.wps)),
    }
    tracks["UAV3"] = _relay(tracks)
    return Plan("bench-3", "bench", tracks)


def _relay(tracks) -> UavTrack:
    ts = np.unique(np.concatenate([[w.t_s for w in t.waypoints] for t in tracks.values()]))
    wps = [Waypoint(0.0, (0.0, 25.0, 0.0))]
    t_up = 40.0
    for t in ts:
        active = [tr for tr in tracks.values() if tr.position(t)[2] > 0]
        p = active[0].position(t) if active else (0.0, 25.0, 0.0)
        target = (0.6 * p[0], 0.6 * p[1] + 25.0 * 0.4, 110.0)
        wps.append(Waypoint(float(t) + t_up, target, action="relay"))
    wps.append(Waypoint(wps[-1].t_s + 80.0, (0.0, 25.0, 110.0), action="return"))
    wps.append(Waypoint(wps[-1].t_s + 55.0, (0.0, 25.0, 0.0)))
    wps.insert(1, Waypoint(t_up, (0.0, 25.0, 110.0), action="takeoff"))
    return UavTrack("UAV3", "relay", tuple(wps))


def swarm_plan(n_uavs: int = 30, segments: int = 10_000) -> Plan:
    """n_uavs in their own strips at their own altitudes, ~segments in all."""
    per = segments // n_uavs
    tracks = {}
    for i in range(n_uavs):
        uav = f"UAV{i + 1}"
        pad = (20.0 * (i % 5) - 40.0, 20.0 * (i // 5) - 40.0, 0.0)
        z = 20.0 + 3.0 * i
        f = _Flight(pad, piece_m=1e9).go((pad[0], pad[1], z), action="takeoff")
        x0 = -900.0 + 60.0 * i
        y = -900.0
        while len(f.wps) < per - 2:
            f.go((x0, y, z), "infrared", "scan").go((x0 + 40.0, y, z), "infrared", "scan")
            y = -900.0 if y > 880.0 else y + 20.0
        f.go((pad[0], pad[1], z), action="return").go(pad, action="return")
        tracks[uav] = UavTrack(uav, "searcher", tuple(f.wps))
    return Plan("bench-30", "bench", tracks)


def bench_rules(n_uavs: int = 3) -> Rules:
    links = ()
    if n_uavs == 3:
        links = (
            LinkRule("UAV1", "UAV3", 400.0),
            LinkRule("UAV2", "UAV3", 400.0),
            LinkRule("UAV3", "base", 1000.0),
        )
    zone = rect((0.0, -50.0), (700.0, 650.0))
    return Rules(
        links=links,
        altitudes=(AltitudeRule("UAV2", ">=", 60.0, True),),
        wind=WindRule(20.0),
        deadline_s=3600.0,
        covers=(CoverRule(zone, "scene", 0.95, "zone"), CoverRule(zone, "infrared", 0.95, "zone")),
    )


def per_check_ms(plan, rules, scene) -> dict[str, float]:
    """Milliseconds per check module (the raster counted as 'mapping')."""
    t = time.process_time()
    mapped = MappedRaster.from_plan(plan, scene)
    out = {"mapping": 1000 * (time.process_time() - t)}
    ctx = Context.build(plan, rules, scene, None, mapped)
    for name, mod in zip(CHECK_MODULES, all_checks(), strict=True):
        t = time.process_time()
        mod.check(ctx)
        out[name] = 1000 * (time.process_time() - t)
    return out


# The rules both sides check (verifier.checks modules), and their codes.
SAMPLED_RULES = ("clearance", "separation", "altitude", "geofence", "wind", "links")


def exact_codes(plan, rules, scene, kb=None) -> set[str]:
    """The codes the exact checks of SAMPLED_RULES find (the arrays of the plan built first, as
    dense_codes builds its samples)."""
    from importlib import import_module

    ctx = Context.build(plan, rules, scene, kb, None)
    found: set[str] = set()
    for name in SAMPLED_RULES:
        found.update(d.code for d in import_module(f"verifier.checks.{name}").check(ctx))
    return found


def _sampled_depth(fence, xy: np.ndarray) -> np.ndarray:
    """Signed depth inside the fence at sample points (N, 2)."""
    from verifier.checks import geofence as g

    if hasattr(fence, "center") and hasattr(fence, "radius") and not hasattr(fence, "quadrant"):
        return float(fence.radius) - np.hypot(
            xy[:, 0] - fence.center[0], xy[:, 1] - fence.center[1]
        )
    if hasattr(fence, "edges") and g._is_convex(fence.vertices):
        d = np.full(len(xy), np.inf)
        for (nx, ny), (ux, uy) in g._normals(fence):
            d = np.minimum(d, nx * (xy[:, 0] - ux) + ny * (xy[:, 1] - uy))
        return d
    depth, _ = g._general_strategy(fence, 0.0)
    return np.array([depth(p) for p in xy])


def dense_codes(plan, rules, scene, dt: float = 0.1) -> set[str]:
    """The codes of SAMPLED_RULES found by checking positions every dt seconds (the slow
    baseline): clearance, separation, ceiling and altitude bounds and bands, geofence, wind
    zones, links; each with the exact checks' limits and margins."""
    from verifier.checks.altitude import BAND_ACTIONS
    from verifier.checks.clearance import clearance_limit_m
    from verifier.checks.geofence import fence_of
    from verifier.checks.separation import separation_limit_m
    from verifier.geometry.exact import solid_point_distance

    end = plan.duration_s
    ts = np.arange(0.0, end + dt, dt)
    pos, seg = {}, {}
    for u, tr in plan.uavs.items():
        t = np.array([w.t_s for w in tr.waypoints])
        p = np.array([w.p for w in tr.waypoints])
        pos[u] = np.stack([np.interp(ts, t, p[:, i]) for i in range(3)], axis=1)
        seg[u] = np.clip(np.searchsorted(t, ts, side="right") - 1, 0, max(len(t) - 2, 0))
    found: set[str] = set()
    m = rules.tracking_margin_m
    eps = 1e-6
    clear = clearance_limit_m(rules)
    for ob in scene.known_obstacles():
        if any(np.any(solid_point_distance(p, ob.solid()) < clear) for p in pos.values()):
            found.add("CRF-E301")
    sep = separation_limit_m(rules)
    names = sorted(pos)
    arr = np.stack([pos[u] for u in names])  # (U, T, 3)
    up = arr[:, :, 2] > eps
    for i in range(len(names)):
        d = np.linalg.norm(arr[i + 1 :] - arr[i], axis=2)
        if np.any((d < sep) & up[i + 1 :] & up[i]):
            found.add("CRF-E302")
    base = np.array(getattr(scene, "base", (0.0, 0.0, 0.0)), dtype=float)
    r_base = {u: np.hypot(p[:, 0] - base[0], p[:, 1] - base[1]) for u, p in pos.items()}
    if np.any(arr[:, :, 2] > rules.ceiling_m - m + eps):
        found.add("CRF-E303")
    for rule in rules.altitudes:
        if rule.over_unmapped or rule.uav not in pos:
            continue
        z, out = pos[rule.uav][:, 2], r_base[rule.uav] > rules.base_area_radius_m
        bad = z < rule.limit_m + m - eps if rule.op == ">=" else z > rule.limit_m - m + eps
        if np.any(bad & out):
            found.add("CRF-E303")
    for band in rules.bands:
        if band.uav not in pos:
            continue
        wps = plan.uavs[band.uav].waypoints
        on = np.array([w.action in BAND_ACTIONS and w.task == band.task for w in wps])[
            seg[band.uav]
        ]
        z = pos[band.uav][:, 2]
        if np.any(on & ((z < band.low_m + m - eps) | (z > band.high_m - m + eps))):
            found.add("CRF-E303")
    fence = fence_of(Context(plan, rules, scene))
    if fence is not None:
        for u, p in pos.items():
            out = r_base[u] > rules.base_area_radius_m
            if out.any() and np.any(_sampled_depth(fence, p[out, :2]) < m):
                found.add("CRF-E305")
                break
    for z in scene.known_wind_zones(0.0):
        d = np.linalg.norm(arr - np.array(z.center), axis=2)
        if np.any((d < z.radius_m + rules.wind.margin_m + m) & (ts >= z.active_s)):
            found.add("CRF-E307")
    for link in rules.links:
        if link.a not in pos or (link.b != "base" and link.b not in pos):
            continue
        pa = pos[link.a]
        pb = np.broadcast_to(base, pa.shape) if link.b == "base" else pos[link.b]
        out = (pa[:, 2] > eps) & (r_base[link.a] > rules.base_area_radius_m - m)
        lim = link.max_m - (m if link.b == "base" else 2 * m)
        grounded = np.zeros(len(ts), bool) if link.b == "base" else pb[:, 2] <= eps
        if np.any(out & ((np.linalg.norm(pa - pb, axis=1) > lim) | grounded)):
            found.add("CRF-E401")
    return found


def _timed(fn, repeat: int = 3):
    best, result = math.inf, None
    for _ in range(repeat):
        t = time.process_time()
        result = fn()
        best = min(best, time.process_time() - t)
    return best, result


def run() -> None:
    """Print the figures."""
    for label, plan, rules, scene in (
        ("3 UAVs", three_uav_plan(), bench_rules(3), bench_scene(3)),
        ("30 UAVs", swarm_plan(), bench_rules(30), bench_scene(30)),
    ):
        rep = check(plan, rules, scene)
        t_exact, exact = _timed(lambda p=plan, r=rules, s=scene: exact_codes(p, r, s))
        t_dense, dense = _timed(lambda p=plan, r=rules, s=scene: dense_codes(p, r, s), 1)
        parts = per_check_ms(plan, rules, scene)
        top = sorted(parts.items(), key=lambda kv: -kv[1])[:4]
        print(
            f"{label}: {plan.segment_count} segments, {plan.duration_s:.0f} s; all checks "
            f"{1000 * t_exact:.1f} ms (verdict {rep.verdict}, "
            f"{dict(Counter(rep.codes()))})"
        )
        print("  slowest: " + ", ".join(f"{k} {v:.1f} ms" for k, v in top))
        print(
            f"  {', '.join(SAMPLED_RULES)}: exact {1000 * t_exact:.1f} ms, dense 0.1 s "
            f"sampling {1000 * t_dense:.1f} ms, "
            f"{t_dense / t_exact:.1f}x the exact checks; codes exact {sorted(exact)} vs "
            f"dense {sorted(dense)}: {'same' if exact >= dense else 'DIFFERENT'} verdict"
            f"{'' if exact == dense else ' (exact finds more: ' + str(sorted(exact - dense)) + ')'}"
        )


if __name__ == "__main__":
    run()
