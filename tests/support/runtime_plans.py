"""Hand-built flyable plans and tiny inline scenes for the runtime tests."""

from __future__ import annotations

import math

from knowledge_base.scene_io import scene_from_dict
from runtime.gate import Verification
from verifier.plan import Plan, UavTrack, Waypoint

DT_S = 0.25


class _Builder:
    def __init__(self, pad, acc=2.0):
        self.wps: list[Waypoint] = []
        self.t = 0.0
        self.acc = acc
        self.cur = (float(pad[0]), float(pad[1]), 0.0)
        self.add(self.cur, "off")

    def add(self, p, sensor, provisional=False):
        self.wps.append(
            Waypoint(
                round(self.t, 3), tuple(round(c, 3) for c in p), sensor, provisional=provisional
            )
        )

    def move(self, q, v_mps, sensor, provisional=False):
        """Straight move to q with accel/decel ramps split into DT_S segments."""
        a = self.cur
        D = math.dist(a, q)
        if D == 0:
            return
        u = [(q[i] - a[i]) / D for i in range(3)]
        s = sp = 0.0
        while s < D - 1e-9:
            sp = min(v_mps, sp + self.acc * DT_S)
            rem = D - s
            if rem < sp * sp / (2 * self.acc):
                sp = max(0.3, math.sqrt(2 * self.acc * rem))
            s = min(D, s + sp * DT_S)
            self.t += DT_S
            self.add(tuple(a[i] + s * u[i] for i in range(3)), sensor, provisional)
        self.cur = tuple(q)

    def wait(self, dt_s, sensor="off"):
        self.t += dt_s
        self.add(self.cur, sensor)


def track(uid, role, pad, alt_m, points, sensor="off", v_mps=9.5, hover_s=0.0, provisional_legs=()):
    """Take off to alt_m, fly to each (x, y) at v_mps with `sensor` on, come home, land.
    Legs whose index is in provisional_legs are marked provisional."""
    b = _Builder(pad)
    b.move((pad[0], pad[1], alt_m), 3.0, "off")
    if hover_s:
        b.wait(hover_s)
    for k, q in enumerate(points):
        b.move((q[0], q[1], alt_m), v_mps, sensor, k in provisional_legs)
    b.move((pad[0], pad[1], alt_m), v_mps, "off")
    b.move((pad[0], pad[1], 0.0), 2.0, "off")
    # the builder's last waypoint ends the track; its sensor field is ignored
    return UavTrack(uid, role, tuple(b.wps))


def plan_of(*tracks, mission="test"):
    return Plan(mission, "test-scene", {t.uav: t for t in tracks})


def verified(plan):
    """A verification record for exactly this plan (what verifier.verify would give)."""
    return Verification("valid", plan.digest())


def scene(obstacles=(), survivors=(), wind_zones=(), zone_center=(700, 0), zone_r=250, **extra):
    d = {
        "format": "crf-scene/1",
        "name": "test-scene",
        "seed": 1,
        "geo_origin": {"lat": 34.259, "lon": 108.942, "alt_m": 400.0},
        "area": {"min": [-1000, -1000], "max": [1000, 1000], "ceiling_m": 120},
        "base": {"position": [0, 0, 0]},
        "zone": {"center": list(zone_center), "radius_m": zone_r},
        "uavs": [
            {"id": "UAV1", "position": [0, -25, 0]},
            {"id": "UAV2", "position": [0, 0, 0]},
            {"id": "UAV3", "position": [0, 25, 0]},
        ],
        "obstacles": list(obstacles),
        "survivors": list(survivors),
        "wind_zones": list(wind_zones),
        "known": {"obstacles": False, "wind_zones": False},
    }
    d.update(extra)
    d = {k: v for k, v in d.items() if v is not None}
    return scene_from_dict(d)
