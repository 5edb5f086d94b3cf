"""Speed: real-time factor of a 30-minute, 3-UAV mission with sensors, wind and the monitor."""

from __future__ import annotations

import time

import pytest

from runtime import simulate
from tests.support.runtime_plans import plan_of, scene, track, verified


def lanes(cx, cy, half_w, spacing, n):
    pts = []
    for k in range(n):
        y = cy - half_w + k * spacing
        xs = (cx - half_w, cx + half_w) if k % 2 == 0 else (cx + half_w, cx - half_w)
        pts += [(xs[0], y), (xs[1], y)]
    return pts


OBSTACLES = [
    {
        "id": "o1",
        "kind": "box",
        "center": [650, 0],
        "size_m": [20, 10],
        "height_m": 30,
        "yaw_deg": 20,
    },
    {"id": "o2", "kind": "cylinder", "center": [700, 100], "radius_m": 6, "height_m": 40},
    {
        "id": "o3",
        "kind": "wall",
        "start": [600, -100],
        "end": [650, -60],
        "thickness_m": 2,
        "height_m": 15,
    },
]
WIND = {
    "id": "w1",
    "center": [700, 235, 20],
    "radius_m": 10,
    "wind_mps": [12, 0, 0],
    "alert_s": 100,
    "active_s": 140,
}


def thirty_minute_plan():
    """Three UAVs flying lanes over the zone together (so links hold) for ~30 min."""
    pts = lanes(700, 0, 200, 40, 11)
    pts = pts + pts[::-1] + pts
    return plan_of(
        track("UAV1", "inspector", (0, -25), 100.0, pts, sensor="scene"),
        track("UAV2", "searcher", (0, 0), 70.0, pts, sensor="infrared"),
        track("UAV3", "relay", (0, 25), 110.0, pts),
    )


@pytest.mark.slow
def test_realtime_factor_30_min_three_uavs():
    """Prints the real-time factor on wall and CPU time; asserts >= 150x on this process's CPU
    time, which is what the wall time is on an unloaded core (a shared machine slows the wall)."""
    sc = scene(
        obstacles=OBSTACLES,
        survivors=[{"id": "s1", "position": [750, 0, 0], "thermal": 0.9}],
        wind_zones=[WIND],
    )
    plan = thirty_minute_plan()
    record = verified(plan)
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate(plan, sc, None, verification=record)
    wall_s, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    sim_s = res.trace_events[-1]["t_s"]
    print(
        f"\nsimulated {sim_s:.0f} s: {wall_s:.2f} s wall ({sim_s / wall_s:.0f}x real time), "
        f"{cpu_s:.2f} s CPU ({sim_s / cpu_s:.0f}x) - 3 UAVs, sensors, wind, monitor"
    )
    assert sim_s >= 1800.0
    assert res.metrics["failsafes"] == 0 and res.metrics["survivors_found"] == 1
    assert res.metrics["success"]
    assert sim_s / cpu_s >= 150.0
