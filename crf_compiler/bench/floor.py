"""The physical floor of a map-and-search mission and the plan's timing figures (issue 15).

`floor_s` is computed from the scene and the knowledge base only, never from a plan: the
searcher's lanes over the zone (a disc) at the knowledge base's spacing for its scan altitude,
each lane the chord of the disc at its offset (no footprint extension, no turns), flown at
cruise speed; plus the transit from the base to the zone's nearest point and back at cruise
speed; plus the climb to the safe transit altitude and the landing from it. No plan can be
faster: the searcher must fly every lane, and it cannot start before it gets there. With k
searchers in the fleet the lanes are shared among them at best (length / k each), and each
still flies the transit and the climb.
"""

from __future__ import annotations

import math
from typing import Any

SEARCH_ALTITUDE_M = 30.0  # the search tactic's default altitude (the searcher's duty band top)


def floor_s(scene: Any, kb: Any, search_altitude_m: float = SEARCH_ALTITUDE_M) -> float:
    """Lanes / (cruise x searchers) + transit + climb and landing, over the zone."""
    lim = kb.limits
    searchers = max(1, sum(1 for spec in kb.fleet.values() if spec.role == "searcher"))
    radius = scene.zone.radius_m
    spacing = lim.lane_spacing_m("infrared", search_altitude_m)
    n = max(1, math.ceil(2.0 * radius / spacing))
    lanes = 0.0
    for i in range(n):
        y = -radius + spacing * (i + 0.5) + (2.0 * radius - n * spacing) / 2.0
        lanes += 2.0 * math.sqrt(max(0.0, radius * radius - y * y))
    cx, cy = scene.zone.center
    bx, by = scene.base[0], scene.base[1]
    transit = 2.0 * max(0.0, math.hypot(cx - bx, cy - by) - radius)
    h = lim.safe_transit_altitude_m
    vertical = h / lim.climb_rate_mps + h / lim.descent_rate_mps
    return (lanes / searchers + transit) / lim.cruise_speed_mps + vertical


def _role_track(plan: Any, role: str) -> Any:
    return next((t for t in plan.uavs.values() if t.role == role), None)


def plan_figures(plan: Any, kb: Any) -> dict:
    """From a plan: the searcher's first lane and its wait before it (the time not spent
    climbing and flying straight from its pad to that lane), and the relay's airborne time
    against its usable endurance (less the detour allowance)."""
    lim = kb.limits
    out: dict = {
        "search_first_lane_s": None,
        "searcher_wait_s": None,
        "mapping_first_lane_s": None,
        "relay_airborne_s": None,
        "relay_endurance_frac": None,
    }
    searcher = _role_track(plan, "searcher")
    if searcher is not None:
        first = next((w for w in searcher.waypoints if w.sensor == "infrared"), None)
        if first is not None:
            pad = searcher.waypoints[0].p
            reach = math.hypot(first.p[0] - pad[0], first.p[1] - pad[1]) / lim.cruise_speed_mps
            climb = lim.safe_transit_altitude_m / lim.climb_rate_mps
            out["search_first_lane_s"] = round(first.t_s, 1)
            out["searcher_wait_s"] = round(max(0.0, first.t_s - reach - climb), 1)
    mapper = _role_track(plan, "inspector")
    if mapper is not None:
        first = next((w for w in mapper.waypoints if w.sensor == "scene"), None)
        if first is not None:
            out["mapping_first_lane_s"] = round(first.t_s, 1)
    relay = _role_track(plan, "relay")
    if relay is not None:
        airborne = [w.t_s for w in relay.waypoints if w.p[2] > 1e-6]
        if airborne:
            wps = relay.waypoints
            up = next(i for i, w in enumerate(wps) if w.p[2] > 1e-6)
            t_up = wps[up - 1].t_s if up > 0 else wps[0].t_s
            t_down = next((w.t_s for w in wps[up:] if w.p[2] <= 1e-6), wps[-1].t_s)
            usable = lim.usable_endurance_s - lim.detour_allowance_s
            out["relay_airborne_s"] = round(t_down - t_up, 1)
            out["relay_endurance_frac"] = round((t_down - t_up) / usable, 4)
    return out


def survivor_times(metrics: dict) -> dict:
    """Time to the first and to the last survivor found (None when none was)."""
    times = [s["found_s"] for s in metrics.get("survivors") or () if s.get("found_s") is not None]
    return {
        "first_survivor_s": round(min(times), 1) if times else None,
        "last_survivor_s": round(max(times), 1) if times else None,
    }
