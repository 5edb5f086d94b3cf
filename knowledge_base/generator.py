"""The seeded scene generator of the paper's Table 2: the same seed gives the same scene, byte for byte."""

from __future__ import annotations

import math
import random
from collections.abc import Iterable
from dataclasses import replace

from knowledge_base.feasibility import MIN_ZONE_DISTANCE_M, feasibility_problems
from knowledge_base.geometry import Circle, region_gap, region_inside_circle
from knowledge_base.kb_model import fleet_order
from knowledge_base.scene import (
    Area,
    BoxObstacle,
    CylinderObstacle,
    GeoOrigin,
    Known,
    Obstacle,
    Scene,
    Survivor,
    UavStart,
    WallObstacle,
    WindZone,
    Zone,
)

# Table 2 (spec/scene-format.md); the generator's own choices are marked as such.
AREA_HALF_M = 1000.0
CEILING_M = 120.0
PADS = (("UAV1", (0.0, -25.0, 0.0)), ("UAV2", (0.0, 0.0, 0.0)), ("UAV3", (0.0, 25.0, 0.0)))
# With a larger fleet the 4th UAV on, in fleet order, stand here (Table 2): 15 pads in all,
# at least 20 m apart, all inside the base area (the farthest is 47.2 m from the base).
MORE_PADS = (
    (-20.0, -25.0, 0.0), (-20.0, 0.0, 0.0), (-20.0, 25.0, 0.0),
    (20.0, -25.0, 0.0), (20.0, 0.0, 0.0), (20.0, 25.0, 0.0),
    (-40.0, -25.0, 0.0), (-40.0, 0.0, 0.0), (-40.0, 25.0, 0.0),
    (40.0, -25.0, 0.0), (40.0, 0.0, 0.0), (40.0, 25.0, 0.0),
)  # fmt: skip
PAD_POSITIONS = tuple(p for _, p in PADS) + MORE_PADS
MAX_PADS = len(PAD_POSITIONS)
ZONE_RADIUS_M = 500.0
OBSTACLES = (5, 10)
LANDMARKS = (1, 3)
BOX_SIDE_M = (10.0, 40.0)
CYLINDER_RADIUS_M = (4.0, 15.0)
WALL_LENGTH_M = (20.0, 80.0)
WALL_THICKNESS_M = (1.0, 4.0)
HEIGHT_M = (10.0, 45.0)
SURVIVORS = (1, 5)
THERMAL = (0.8, 1.0)
WIND_ZONES = (0, 2)
WIND_RADIUS_M = (50.0, 100.0)
WIND_ALTITUDE_M = (20.0, 80.0)
WIND_SPEED_MPS = (10.0, 15.0)
ALERT_S = (60.0, 600.0)
ACTIVE_AFTER_ALERT_S = (30.0, 60.0)
# Our choices: obstacles keep a gap so UAVs can pass between them with clearance; nothing
# sits on the zone's edge; survivors lie clearly outside every obstacle.
OBSTACLE_GAP_M = 20.0
ZONE_EDGE_MARGIN_M = 5.0
SURVIVOR_OBSTACLE_GAP_M = 3.0
MAX_ATTEMPTS = 2000
GEO_ORIGIN = GeoOrigin(34.2590, 108.9420, 400.0)

BOX_NAMES = (
    "collapsed building",
    "school",
    "warehouse",
    "hospital wing",
    "apartment block",
    "market hall",
    "factory",
    "church",
    "parking garage",
    "office block",
)
COLOURS = ("red", "blue", "green", "grey", "white", "yellow", "black", "orange")
CYLINDER_NAMES = (
    "water tower",
    "grain silo",
    "chimney",
    "fuel tank",
    "radio mast",
    "cooling tower",
)
WALL_NAMES = ("retaining wall", "collapsed wall", "flood barrier", "perimeter wall", "sea wall")


def _u(rng: random.Random, lo_hi: tuple[float, float], digits: int = 1) -> float:
    """Uniform in the range, rounded, and kept inside the range after rounding."""
    lo, hi = lo_hi
    step = 10.0**-digits
    return round(rng.uniform(lo + step, hi - step), digits)


def _point_in_disc(
    rng: random.Random, center: tuple[float, float], radius: float
) -> tuple[float, float]:
    r = radius * math.sqrt(rng.random())
    a = rng.uniform(0.0, 2 * math.pi)
    return (round(center[0] + r * math.cos(a), 1), round(center[1] + r * math.sin(a), 1))


def _zone(rng: random.Random) -> Zone:
    limit = AREA_HALF_M - ZONE_RADIUS_M
    while True:
        c = (round(rng.uniform(-limit, limit), 1), round(rng.uniform(-limit, limit), 1))
        if math.hypot(*c) > MIN_ZONE_DISTANCE_M + 0.5:
            return Zone(c, ZONE_RADIUS_M)


def _label(rng: random.Random, kind: str, used: set[str]) -> str:
    for _ in range(50):
        if kind == "box":
            label = f"{rng.choice(BOX_NAMES)}, {rng.choice(COLOURS)} roof"
        elif kind == "cylinder":
            label = f"{rng.choice(COLOURS)} {rng.choice(CYLINDER_NAMES)}"
        else:
            label = (
                f"{rng.choice(WALL_NAMES)}, {rng.choice(('north', 'south', 'east', 'west'))} side"
            )
        if label not in used:
            return label
    return f"{kind} {len(used) + 1}"


def _candidate(rng: random.Random, oid: str, zone: Zone, label: str, known: bool) -> Obstacle:
    kind = rng.choice(("box", "cylinder", "wall"))
    height = _u(rng, HEIGHT_M)
    center = _point_in_disc(rng, zone.center, zone.radius_m - ZONE_EDGE_MARGIN_M)
    if kind == "box":
        size = (_u(rng, BOX_SIDE_M), _u(rng, BOX_SIDE_M))
        return BoxObstacle(oid, center, size, height, _u(rng, (0.0, 360.0)), label, known)
    if kind == "cylinder":
        return CylinderObstacle(oid, center, _u(rng, CYLINDER_RADIUS_M), height, label, known)
    length = rng.uniform(WALL_LENGTH_M[0] + 0.5, WALL_LENGTH_M[1] - 0.5)
    a = rng.uniform(0.0, math.pi)
    dx, dy = 0.5 * length * math.cos(a), 0.5 * length * math.sin(a)
    start = (round(center[0] - dx, 1), round(center[1] - dy, 1))
    end = (round(center[0] + dx, 1), round(center[1] + dy, 1))
    return WallObstacle(oid, start, end, _u(rng, WALL_THICKNESS_M), height, label, known)


def _obstacles(rng: random.Random, zone: Zone) -> tuple[Obstacle, ...]:
    n = rng.randint(*OBSTACLES)
    landmarks = set(rng.sample(range(n), rng.randint(LANDMARKS[0], min(LANDMARKS[1], n))))
    zone_region = Circle(zone.center, zone.radius_m)
    placed: list[Obstacle] = []
    used: set[str] = set()
    for i in range(n):
        for _ in range(MAX_ATTEMPTS):
            cand = _candidate(rng, f"obstacle-{i + 1}", zone, "", i in landmarks)
            fp = cand.footprint()
            if not region_inside_circle(fp, zone_region, ZONE_EDGE_MARGIN_M):
                continue
            if any(region_gap(fp, o.footprint()) < OBSTACLE_GAP_M for o in placed):
                continue
            label = _label(rng, cand.kind, used)
            used.add(label)
            placed.append(replace(cand, label=label))
            break
        else:
            raise RuntimeError(f"generator: could not place obstacle {i + 1}")
    return tuple(placed)


def _survivors(
    rng: random.Random, zone: Zone, obstacles: tuple[Obstacle, ...]
) -> tuple[Survivor, ...]:
    prints = [o.footprint() for o in obstacles]
    out = []
    for i in range(rng.randint(*SURVIVORS)):
        for _ in range(MAX_ATTEMPTS):
            x, y = _point_in_disc(rng, zone.center, zone.radius_m - ZONE_EDGE_MARGIN_M)
            if all(fp.distance(x, y) >= SURVIVOR_OBSTACLE_GAP_M for fp in prints):
                out.append(Survivor(f"survivor-{i + 1}", (x, y, 0.0), _u(rng, THERMAL, 2)))
                break
        else:
            raise RuntimeError(f"generator: could not place survivor {i + 1}")
    return tuple(out)


def _wind_zones(rng: random.Random, zone: Zone) -> tuple[WindZone, ...]:
    out = []
    for i in range(rng.randint(*WIND_ZONES)):
        x, y = _point_in_disc(rng, zone.center, zone.radius_m - ZONE_EDGE_MARGIN_M)
        speed = rng.uniform(WIND_SPEED_MPS[0] + 0.05, WIND_SPEED_MPS[1] - 0.05)
        heading = rng.uniform(0.0, 2 * math.pi)
        wind = (round(speed * math.cos(heading), 2), round(speed * math.sin(heading), 2), 0.0)
        alert = _u(rng, ALERT_S)
        active = round(alert + _u(rng, ACTIVE_AFTER_ALERT_S), 1)
        center = (x, y, _u(rng, WIND_ALTITUDE_M))
        out.append(WindZone(f"wind-{i + 1}", center, _u(rng, WIND_RADIUS_M), wind, alert, active))
    return tuple(out)


def pads(
    uav_ids: Iterable[str] | None = None,
) -> tuple[tuple[str, tuple[float, float, float]], ...]:
    """(id, pad position) for each UAV, in fleet order: the k-th UAV on the k-th pad of Table 2
    (the paper's UAV1-3 first, then [-20, -25], [-20, 0], ...). None: the paper's three.
    Raises ValueError for no UAVs, repeated ids or more than 15 (the pads there are)."""
    if uav_ids is None:
        return PADS
    ids = [str(u) for u in uav_ids]
    if not ids:
        raise ValueError("the fleet has no UAVs: a scene needs a pad for at least one")
    repeated = sorted({u for u in ids if ids.count(u) > 1})
    if repeated:
        raise ValueError(f"UAV ids repeat: {', '.join(repeated)}")
    if len(ids) > MAX_PADS:
        raise ValueError(
            f"the fleet has {len(ids)} UAVs; the generator lays at most {MAX_PADS} pads "
            f"(spec/scene-format.md, base station): write the scene's uavs by hand"
        )
    return tuple(zip(fleet_order(ids), PAD_POSITIONS, strict=False))


def generate_scene(seed: int, uav_ids: Iterable[str] | None = None) -> Scene:
    """A feasible random scene per Table 2, fully determined by `seed` (an integer >= 0).

    `uav_ids` (e.g. a knowledge base's fleet) get one pad each (`pads`); None, the default,
    gives the paper's UAV1-3. The site (zone, obstacles, survivors, wind) depends on the seed
    alone, so a larger fleet's scene differs from the paper's only in `uavs`."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    placed = pads(uav_ids)
    rng = random.Random(seed)
    zone = _zone(rng)
    obstacles = _obstacles(rng, zone)
    scene = Scene(
        name=f"scene-{seed:04d}",
        seed=seed,
        geo_origin=GEO_ORIGIN,
        area=Area((-AREA_HALF_M, -AREA_HALF_M), (AREA_HALF_M, AREA_HALF_M), CEILING_M),
        zone=zone,
        uavs=tuple(UavStart(uid, pos) for uid, pos in placed),
        obstacles=obstacles,
        survivors=_survivors(rng, zone, obstacles),
        wind_zones=_wind_zones(rng, zone),
        known=Known(False, False),
    )
    problems = feasibility_problems(scene, [uid for uid, _ in placed])
    if problems:  # a generator bug, never a user error
        raise RuntimeError(f"generator produced an infeasible scene for seed {seed}: {problems}")
    return scene
