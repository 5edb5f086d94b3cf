"""The spec's feasibility rules for a scene (shared by the loader, the generator and tests)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable

from knowledge_base.geometry import region_gap, region_inside_circle
from knowledge_base.kb_model import fleet_order
from knowledge_base.scene import Scene

MIN_ZONE_DISTANCE_M = 600.0
BASE_AREA_RADIUS_M = 50.0
MIN_PAD_SPACING_M = 20.0


def feasibility_problems(scene: Scene, fleet_ids: Iterable[str] | None = None) -> list[str]:
    """Every way the scene breaks the spec's rules, each naming the field; [] if feasible."""
    problems: list[str] = []
    problems += _zone_problems(scene)
    problems += _uav_problems(scene, fleet_ids)
    problems += _obstacle_problems(scene)
    problems += _survivor_problems(scene)
    problems += _wind_problems(scene)
    return problems


def _fmt(x: float) -> str:
    return f"{x:.1f}".rstrip("0").rstrip(".")


def _duplicates(items: list[str | None], field: str, kind: str) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for i, value in enumerate(items):
        if value is None:
            continue
        if value in seen:
            out.append(f"{kind}[{i}].{field}: {value!r} repeats {kind}[{seen[value]}].{field}")
        else:
            seen[value] = i
    return out


def _zone_problems(scene: Scene) -> list[str]:
    z, a = scene.zone, scene.area
    out = []
    d = math.hypot(z.center[0] - scene.base[0], z.center[1] - scene.base[1])
    if d <= MIN_ZONE_DISTANCE_M:
        out.append(f"zone: centre {_fmt(d)} m from base, must be > {_fmt(MIN_ZONE_DISTANCE_M)} m")
    cx, cy, r = z.center[0], z.center[1], z.radius_m
    if cx - r < a.min[0] or cy - r < a.min[1] or cx + r > a.max[0] or cy + r > a.max[1]:
        out.append(
            f"zone: the disc (centre [{_fmt(cx)}, {_fmt(cy)}], radius {_fmt(r)} m) "
            f"must lie wholly inside the area [{_fmt(a.min[0])}, {_fmt(a.min[1])}] .. "
            f"[{_fmt(a.max[0])}, {_fmt(a.max[1])}]"
        )
    return out


def _uav_problems(scene: Scene, fleet_ids: Iterable[str] | None) -> list[str]:
    out = _duplicates([u.id for u in scene.uavs], "id", "uavs")
    fleet = fleet_order(fleet_ids) if fleet_ids is not None else None
    for i, u in enumerate(scene.uavs):
        if fleet is not None and u.id not in fleet:
            out.append(f"uavs[{i}].id: {u.id!r} is not a fleet UAV (fleet: {', '.join(fleet)})")
        d = math.hypot(u.position[0] - scene.base[0], u.position[1] - scene.base[1])
        if d > BASE_AREA_RADIUS_M:
            out.append(
                f"uavs[{i}].position: {_fmt(d)} m from base, must be within the base area "
                f"({_fmt(BASE_AREA_RADIUS_M)} m)"
            )
        if u.position[2] != 0:
            out.append(
                f"uavs[{i}].position: a UAV starts on its pad (z = 0), got z = {_fmt(u.position[2])}"
            )
    for (i, u), (j, v) in itertools.combinations(enumerate(scene.uavs), 2):
        d = math.hypot(u.position[0] - v.position[0], u.position[1] - v.position[1])
        if d < MIN_PAD_SPACING_M:
            out.append(
                f"uavs[{j}].position: {_fmt(d)} m from uavs[{i}] ({u.id}), pads must be at least "
                f"{_fmt(MIN_PAD_SPACING_M)} m apart"
            )
    return out


def _obstacle_problems(scene: Scene) -> list[str]:
    obs = scene.obstacles
    out = _duplicates([o.id for o in obs], "id", "obstacles")
    out += _duplicates([o.label for o in obs], "label", "obstacles")
    zone = scene.zone_region()
    prints = [o.footprint() for o in obs]
    for i, (o, fp) in enumerate(zip(obs, prints, strict=True)):
        if not region_inside_circle(fp, zone):
            out.append(f"obstacles[{i}]: {o.id} is not wholly inside the zone")
        if o.height_m > scene.area.ceiling_m:
            out.append(
                f"obstacles[{i}].height_m: {_fmt(o.height_m)} m is above the ceiling "
                f"({_fmt(scene.area.ceiling_m)} m)"
            )
    for (i, a), (j, b) in itertools.combinations(enumerate(prints), 2):
        if region_gap(a, b) <= 0.0:
            out.append(f"obstacles[{j}]: {obs[j].id} overlaps obstacles[{i}] ({obs[i].id})")
    return out


def _survivor_problems(scene: Scene) -> list[str]:
    out = _duplicates([s.id for s in scene.survivors], "id", "survivors")
    zone = scene.zone_region()
    prints = [(o, o.footprint()) for o in scene.obstacles]
    for i, s in enumerate(scene.survivors):
        x, y = s.position[0], s.position[1]
        if not zone.contains(x, y):
            out.append(f"survivors[{i}].position: {s.id} is outside the zone")
        for o, fp in prints:
            if fp.contains(x, y):
                out.append(f"survivors[{i}].position: {s.id} is inside {o.id}")
    return out


def _wind_problems(scene: Scene) -> list[str]:
    out = _duplicates([w.id for w in scene.wind_zones], "id", "wind_zones")
    zone = scene.zone_region()
    for i, w in enumerate(scene.wind_zones):
        if not zone.contains(w.center[0], w.center[1]):
            out.append(f"wind_zones[{i}].center: {w.id} has its centre outside the zone")
    return out
