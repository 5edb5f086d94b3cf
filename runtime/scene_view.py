"""A flat, read-only view of a scene for the simulator: ground truth, built from `Solid`s."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


class SceneViewError(ValueError):
    """The scene lacks something the simulator needs; the message names the field."""


@dataclass(frozen=True, slots=True)
class SolidView:
    """An obstacle's solid: box (half_extents) or cylinder (radius, half_height), yaw about z."""

    obstacle_id: str
    kind: str
    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]  # cylinders: (radius, radius, half_height)
    yaw_rad: float
    known: bool

    @property
    def top_m(self) -> float:
        return self.center[2] + self.half_extents[2]

    def distance_2d(self, x: float, y: float) -> float:
        """Horizontal distance from (x, y) to the solid's footprint (0 inside)."""
        dx, dy = x - self.center[0], y - self.center[1]
        if self.kind == "cylinder":
            return max(0.0, math.hypot(dx, dy) - self.half_extents[0])
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ex = max(0.0, abs(lx) - self.half_extents[0])
        ey = max(0.0, abs(ly) - self.half_extents[1])
        return math.hypot(ex, ey)


@dataclass(frozen=True, slots=True)
class SurvivorView:
    survivor_id: str
    position: tuple[float, float, float]
    thermal: float


@dataclass(frozen=True, slots=True)
class WindView:
    zone_id: str
    center: tuple[float, float, float]
    radius_m: float
    wind_mps: tuple[float, float, float]
    alert_s: float
    active_s: float
    known_at_start: bool


@dataclass(frozen=True, slots=True)
class SceneView:
    name: str
    area_min: tuple[float, float]
    area_max: tuple[float, float]
    ceiling_m: float
    base: tuple[float, float, float]
    zone_center: tuple[float, float]
    zone_radius_m: float
    pads: dict[str, tuple[float, float, float]]
    solids: tuple[SolidView, ...]
    survivors: tuple[SurvivorView, ...]
    wind_zones: tuple[WindView, ...]
    all_ground_known: bool
    geo_origin: tuple[float, float, float] | None  # lat, lon, alt_m

    def in_area(self, x: float, y: float) -> bool:
        return (
            self.area_min[0] <= x <= self.area_max[0] and self.area_min[1] <= y <= self.area_max[1]
        )


def _get(obj: Any, name: str, default: Any = None) -> Any:
    if isinstance(obj, dict):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _vec(v: Any, n: int, what: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(c) for c in v)
    except (TypeError, ValueError) as exc:
        raise SceneViewError(f"{what}: expected {n} numbers, got {v!r}") from exc
    if len(vals) < n:
        if n == 3 and len(vals) == 2:
            return (*vals, 0.0)
        raise SceneViewError(f"{what}: expected {n} numbers, got {v!r}")
    return vals[:n]


def _solid(ob: Any, i: int, known: bool) -> SolidView:
    where = f"obstacles[{i}]"
    if not hasattr(ob, "solid"):
        raise SceneViewError(
            f"{where}: the obstacle has no solid() (a knowledge_base.scene obstacle is needed)"
        )
    s = ob.solid()
    kind = _get(s, "kind")
    center = _vec(_get(s, "center"), 3, f"{where}.solid().center")
    yaw = float(_get(s, "yaw_rad", 0.0) or 0.0)
    if kind == "box":
        he = _vec(_get(s, "half_extents"), 3, f"{where}.solid().half_extents")
    elif kind == "cylinder":
        r = float(_get(s, "radius"))
        he = (r, r, float(_get(s, "half_height")))
    else:
        raise SceneViewError(f"{where}.solid().kind: expected 'box' or 'cylinder', got {kind!r}")
    oid = str(_get(ob, "id", f"obstacle-{i + 1}"))
    return SolidView(oid, kind, center, he, yaw, known)  # type: ignore[arg-type]


def _is_known(scene: Any, ob: Any, all_known: bool) -> bool:
    if hasattr(scene, "is_known"):
        return bool(scene.is_known(ob))
    return all_known or bool(_get(ob, "known", False))


def scene_view(scene: Any) -> SceneView:
    """Build the simulator's view of `scene` (knowledge_base.scene.Scene or a look-alike)."""
    if isinstance(scene, SceneView):
        return scene
    area = _get(scene, "area")
    if area is None:
        raise SceneViewError("area: missing")
    known = _get(scene, "known")
    all_known = bool(_get(known, "obstacles", False)) if known is not None else False
    wind_known = bool(_get(known, "wind_zones", False)) if known is not None else False
    zone = _get(scene, "zone")
    base = _get(scene, "base", (0.0, 0.0, 0.0))
    if not isinstance(base, (tuple, list)):
        base = _get(base, "position", (0.0, 0.0, 0.0))
    pads = {
        str(_get(u, "id")): _vec(_get(u, "position"), 3, f"uavs[{i}].position")
        for i, u in enumerate(_get(scene, "uavs", ()) or ())
    }
    obstacles = list(_get(scene, "obstacles", ()) or ())
    solids = tuple(_solid(ob, i, _is_known(scene, ob, all_known)) for i, ob in enumerate(obstacles))
    survivors = tuple(
        SurvivorView(
            str(_get(s, "id")),
            _vec(_get(s, "position"), 3, f"survivors[{i}].position"),
            float(_get(s, "thermal")),
        )
        for i, s in enumerate(_get(scene, "survivors", ()) or ())
    )
    winds = tuple(
        _wind(w, i, wind_known) for i, w in enumerate(_get(scene, "wind_zones", ()) or ())
    )
    geo = _get(scene, "geo_origin")
    geo_t = None
    if geo is not None:
        geo_t = (
            float(_get(geo, "lat")),
            float(_get(geo, "lon")),
            float(_get(geo, "alt_m", 0.0) or 0.0),
        )
    return SceneView(
        name=str(_get(scene, "name", "scene")),
        area_min=_vec(_get(area, "min", (-1000, -1000)), 2, "area.min"),  # type: ignore[arg-type]
        area_max=_vec(_get(area, "max", (1000, 1000)), 2, "area.max"),  # type: ignore[arg-type]
        ceiling_m=float(_get(area, "ceiling_m", 120.0)),
        base=_vec(base, 3, "base.position"),  # type: ignore[arg-type]
        zone_center=_vec(_get(zone, "center"), 2, "zone.center"),  # type: ignore[arg-type]
        zone_radius_m=float(_get(zone, "radius_m")),
        pads=pads,  # type: ignore[arg-type]
        solids=solids,
        survivors=survivors,
        wind_zones=winds,
        all_ground_known=all_known,
        geo_origin=geo_t,
    )


def _wind(w: Any, i: int, wind_known: bool) -> WindView:
    return WindView(
        zone_id=str(_get(w, "id", f"wind-{i + 1}")),
        center=_vec(_get(w, "center"), 3, f"wind_zones[{i}].center"),  # type: ignore[arg-type]
        radius_m=float(_get(w, "radius_m")),
        wind_mps=_vec(_get(w, "wind_mps"), 3, f"wind_zones[{i}].wind_mps"),  # type: ignore[arg-type]
        alert_s=float(_get(w, "alert_s")),
        active_s=float(_get(w, "active_s")),
        known_at_start=wind_known,
    )
