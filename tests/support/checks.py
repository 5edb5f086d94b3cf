"""Hand-built scene, rules and a valid 3-UAV plan for the checks' tests (no lowering involved)."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

from dsl.span import Span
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
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import (
    AltitudeBand,
    AltitudeRule,
    CoverRule,
    LinkRule,
    Rules,
    WindRule,
)

CRUISE = 9.5
CLIMB, DESCENT = 3.0, 2.0
SEARCH_RECT = rect((300.0, 200.0), (500.0, 400.0))


def span(line: int) -> Span:
    return Span(line, 3, line, 40, "m.crf")


def make_scene(known_obstacles: bool = False) -> Scene:
    return Scene(
        name="scene-test",
        area=Area((-1000.0, -1000.0), (1000.0, 1000.0), 120.0),
        zone=Zone((480.0, 430.0), 500.0),
        uavs=(
            UavStart("UAV1", (0.0, -25.0, 0.0)),
            UavStart("UAV2", (0.0, 0.0, 0.0)),
            UavStart("UAV3", (0.0, 25.0, 0.0)),
        ),
        obstacles=(
            BoxObstacle(
                "obstacle-1", (610.0, 380.0), (30.0, 20.0), 32.0, 15.0, "collapsed building", True
            ),
            CylinderObstacle("obstacle-2", (420.0, 520.0), 12.0, 45.0, "water tower", True),
            BoxObstacle("obstacle-3", (450.0, 300.0), (10.0, 10.0), 20.0, 0.0, "hidden shed"),
        ),
        wind_zones=(
            WindZone("wind-1", (700.0, 600.0, 40.0), 80.0, (12.0, -3.0, 0.0), 95.0, 130.0),
        ),
        known=Known(obstacles=known_obstacles, wind_zones=True),
    )


def make_kb():
    """Just the fleet's duty bands (what W601 reads)."""
    spec = SimpleNamespace
    return SimpleNamespace(
        fleet={
            "UAV1": spec(id="UAV1", role="inspector", duty_band_m=(50.0, 100.0)),
            "UAV2": spec(id="UAV2", role="searcher", duty_band_m=(10.0, 30.0)),
            "UAV3": spec(id="UAV3", role="relay", duty_band_m=(30.0, 120.0)),
        }
    )


def make_rules(**changes) -> Rules:
    rules = Rules(
        links=(
            LinkRule("UAV1", "UAV3", 400.0, span(2), "program"),
            LinkRule("UAV2", "UAV3", 400.0, span(3), "program"),
            LinkRule("UAV3", "base", 1000.0, span(4), "program"),
        ),
        altitudes=(AltitudeRule("UAV2", ">=", 60.0, True, span(5), "program"),),
        bands=(AltitudeBand("UAV2", 20.0, 40.0, "search", span(6)),),
        clearance_m=10.0,
        clearance_span=span(7),
        wind=WindRule(20.0, span(8)),
        deadline_s=900.0,
        deadline_span=span(9),
        covers=(
            CoverRule(SEARCH_RECT, "scene", 0.95, "the search area", span(10)),
            CoverRule(SEARCH_RECT, "infrared", 0.95, "the search area", span(11)),
        ),
    )
    return replace(rules, **changes)


class TrackBuilder:
    """Waypoints with times from the KB's speeds: cruise horizontally, climb 3, descend 2 m/s."""

    def __init__(self, uav: str, role: str, start: tuple[float, float, float], t0: float = 0.0):
        self.uav, self.role = uav, role
        self.wps: list[Waypoint] = [Waypoint(0.0, start, span=span(20))]
        if t0 > 0:
            self.wps.append(Waypoint(t0, start, span=span(20)))

    def to(
        self,
        p,
        *,
        action: str,
        line: int,
        sensor: str = "off",
        task: str | None = None,
        hold_s: float = 0.0,
    ) -> TrackBuilder:
        last = self.wps[-1]
        # The segment that starts at `last` gets this leg's attributes.
        self.wps[-1] = replace(last, sensor=sensor, task=task, action=action, span=span(line))
        dz = p[2] - last.p[2]
        horiz = math.hypot(p[0] - last.p[0], p[1] - last.p[1])
        vert = abs(dz) / (CLIMB if dz > 0 else DESCENT) if dz else 0.0
        dt = max(horiz / CRUISE, vert) + hold_s
        self.wps.append(
            Waypoint(last.t_s + dt, tuple(float(c) for c in p), span=span(line), task=task)
        )
        return self

    def hold_until(self, t_s: float, *, action: str, line: int, task=None) -> TrackBuilder:
        last = self.wps[-1]
        self.wps[-1] = replace(last, action=action, span=span(line), task=task)
        self.wps.append(Waypoint(max(t_s, last.t_s), last.p, span=span(line), task=task))
        return self

    def build(self) -> UavTrack:
        return UavTrack(self.uav, self.role, tuple(self.wps))


def make_plan() -> Plan:
    """A valid 3-UAV mission: UAV3 stations as relay, UAV1 maps at 100 m, UAV2 then searches
    at 30 m over the mapped ground, all return to their pads."""
    relay = TrackBuilder("UAV3", "relay", (0.0, 25.0, 0.0))
    relay.to((0, 25, 110), action="takeoff", line=30, task="relaying")
    relay.to((200, 300, 110), action="goto", line=31, task="relaying")
    relay.hold_until(480.0, action="station", line=32, task="relaying")
    relay.to((0, 25, 110), action="return", line=33, task="relaying")
    relay.to((0, 25, 0), action="return", line=33, task="relaying")

    mapper = TrackBuilder("UAV1", "inspector", (0.0, -25.0, 0.0), t0=80.0)
    mapper.to((0, -25, 100), action="takeoff", line=40, task="mapping")
    mapper.to((270, 230, 100), action="goto", line=41, task="mapping")
    mapper.to((530, 230, 100), action="scan", line=42, sensor="scene", task="mapping")
    mapper.to((530, 370, 100), action="scan", line=42, sensor="scene", task="mapping")
    mapper.to((270, 370, 100), action="scan", line=42, sensor="scene", task="mapping")
    mapper.to((0, -25, 100), action="return", line=43, task="mapping")
    mapper.to((0, -25, 0), action="return", line=43, task="mapping")

    searcher = TrackBuilder("UAV2", "searcher", (0.0, 0.0, 0.0), t0=240.0)
    searcher.to((0, 0, 60), action="takeoff", line=50, task="search")
    searcher.to((300, 220, 60), action="goto", line=51, task="search")
    searcher.to((300, 220, 30), action="goto", line=51, task="search")
    lanes = [(500, 220), (500, 270), (300, 270), (300, 320), (500, 320), (500, 370), (300, 370)]
    for x, y in lanes:
        searcher.to((x, y, 30), action="scan", line=52, sensor="infrared", task="search")
    searcher.to((300, 370, 60), action="return", line=53, task="search")
    searcher.to((0, 0, 60), action="return", line=53, task="search")
    searcher.to((0, 0, 0), action="return", line=53, task="search")

    tracks = {t.uav: t for t in (relay.build(), mapper.build(), searcher.build())}
    return Plan("unit-test", "scene-test", tracks)


def with_track(plan: Plan, track: UavTrack) -> Plan:
    return replace(plan, uavs={**plan.uavs, track.uav: track})


def move_waypoint(plan: Plan, uav: str, k: int, p) -> Plan:
    wps = list(plan.uavs[uav].waypoints)
    wps[k] = replace(wps[k], p=tuple(float(c) for c in p))
    return with_track(plan, replace(plan.uavs[uav], waypoints=tuple(wps)))


def shift_time(plan: Plan, uav: str, dt: float) -> Plan:
    """Delay every waypoint of `uav` after the first by dt (waiting longer on its pad)."""
    wps = plan.uavs[uav].waypoints
    out = [wps[0]] + [replace(w, t_s=w.t_s + dt) for w in wps[1:]]
    return with_track(plan, replace(plan.uavs[uav], waypoints=tuple(out)))
