"""The typed scene model (crf-scene/1): frozen dataclasses, knowledge queries, stable JSON."""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

from knowledge_base.geometry import Circle, Polygon, QuarterDisc, Region, Solid, oriented_rect, rect

FORMAT = "crf-scene/1"
DEFAULT_SECTORS = {"A": "NE", "B": "NW", "C": "SW", "D": "SE"}
Point2 = tuple[float, float]
Point3 = tuple[float, float, float]


class SceneError(Exception):
    """A scene file with problems; each problem names the field and the reason."""

    def __init__(self, problems: list[str], file: str = "<scene>") -> None:
        self.problems = list(problems)
        self.file = file
        super().__init__("\n".join(f"{file}: {p}" for p in self.problems))


@dataclass(frozen=True, slots=True)
class GeoOrigin:
    lat: float
    lon: float
    alt_m: float


@dataclass(frozen=True, slots=True)
class Area:
    """The operating area (default geofence) and the ceiling."""

    min: Point2
    max: Point2
    ceiling_m: float


@dataclass(frozen=True, slots=True)
class Zone:
    """The disaster zone: a disc, with names for its four quadrants."""

    center: Point2
    radius_m: float
    sectors: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_SECTORS))

    def __hash__(self) -> int:
        return hash((self.center, self.radius_m, tuple(sorted(self.sectors.items()))))


@dataclass(frozen=True, slots=True)
class UavStart:
    id: str
    position: Point3


@dataclass(frozen=True, slots=True)
class BoxObstacle:
    """A box on the ground; `size_m` along its own x and y, turned by `yaw_deg` (CCW from east)."""

    id: str
    center: Point2
    size_m: Point2
    height_m: float
    yaw_deg: float = 0.0
    label: str | None = None
    known: bool = False
    kind: str = field(default="box", init=False)

    def footprint(self) -> Polygon:
        """The box's ground rectangle."""
        return oriented_rect(
            self.center, self.size_m[0] / 2, self.size_m[1] / 2, math.radians(self.yaw_deg)
        )

    def solid(self) -> Solid:
        """The box's volume, from z = 0 to height_m."""
        h = self.height_m / 2
        return Solid(
            "box",
            (self.center[0], self.center[1], h),
            half_extents=(self.size_m[0] / 2, self.size_m[1] / 2, h),
            yaw_rad=math.radians(self.yaw_deg),
        )


@dataclass(frozen=True, slots=True)
class CylinderObstacle:
    """An upright cylinder on the ground."""

    id: str
    center: Point2
    radius_m: float
    height_m: float
    label: str | None = None
    known: bool = False
    kind: str = field(default="cylinder", init=False)

    def footprint(self) -> Circle:
        """The cylinder's ground disc."""
        return Circle(self.center, self.radius_m)

    def solid(self) -> Solid:
        """The cylinder's volume, from z = 0 to height_m."""
        h = self.height_m / 2
        return Solid(
            "cylinder", (self.center[0], self.center[1], h), radius=self.radius_m, half_height=h
        )


@dataclass(frozen=True, slots=True)
class WallObstacle:
    """A wall: a box from `start` to `end` (no end caps beyond them), `thickness_m` wide."""

    id: str
    start: Point2
    end: Point2
    thickness_m: float
    height_m: float
    label: str | None = None
    known: bool = False
    kind: str = field(default="wall", init=False)

    @property
    def length_m(self) -> float:
        """Distance between the end points."""
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    @property
    def yaw_rad(self) -> float:
        """Direction from start to end, CCW from east."""
        return math.atan2(self.end[1] - self.start[1], self.end[0] - self.start[0])

    @property
    def center(self) -> Point2:
        """Midpoint of the wall."""
        return ((self.start[0] + self.end[0]) / 2, (self.start[1] + self.end[1]) / 2)

    def footprint(self) -> Polygon:
        """The wall's ground rectangle."""
        return oriented_rect(self.center, self.length_m / 2, self.thickness_m / 2, self.yaw_rad)

    def solid(self) -> Solid:
        """The wall's volume, a box from z = 0 to height_m."""
        h = self.height_m / 2
        cx, cy = self.center
        return Solid(
            "box",
            (cx, cy, h),
            half_extents=(self.length_m / 2, self.thickness_m / 2, h),
            yaw_rad=self.yaw_rad,
        )


Obstacle = BoxObstacle | CylinderObstacle | WallObstacle


@dataclass(frozen=True, slots=True)
class Survivor:
    id: str
    position: Point3
    thermal: float


@dataclass(frozen=True, slots=True)
class WindZone:
    """A spherical wind hazard, announced at alert_s and dangerous from active_s on."""

    id: str
    center: Point3
    radius_m: float
    wind_mps: Point3
    alert_s: float
    active_s: float


@dataclass(frozen=True, slots=True)
class Known:
    """What is known before flight besides landmarks and the zone."""

    obstacles: bool = False
    wind_zones: bool = False


@dataclass(frozen=True, slots=True)
class Scene:
    """A disaster site: everything the planner, the verifier and the simulator agree on."""

    name: str
    area: Area
    zone: Zone
    uavs: tuple[UavStart, ...]
    obstacles: tuple[Obstacle, ...] = ()
    survivors: tuple[Survivor, ...] = ()
    wind_zones: tuple[WindZone, ...] = ()
    known: Known = Known()
    base: Point3 = (0.0, 0.0, 0.0)
    seed: int | None = None
    geo_origin: GeoOrigin | None = None
    format: str = FORMAT

    def __hash__(self) -> int:
        return hash(self.digest())

    # --- knowledge ---

    def is_known(self, obstacle: Obstacle) -> bool:
        """True when the planner may see this obstacle before flight."""
        return obstacle.known or self.known.obstacles

    def known_obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles known before flight (landmarks, or all with known.obstacles)."""
        return tuple(o for o in self.obstacles if self.is_known(o))

    def known_wind_zones(self, t_s: float) -> tuple[WindZone, ...]:
        """Wind zones the planner may see at time t_s (all if known.wind_zones, else alerted)."""
        if self.known.wind_zones:
            return self.wind_zones
        return tuple(w for w in self.wind_zones if w.alert_s <= t_s)

    def object_by_label(self, label: str, known_only: bool = False) -> Obstacle | None:
        """The obstacle with this label (None if there is none, or it is hidden and known_only)."""
        for o in self.obstacles:
            if o.label == label and (not known_only or self.is_known(o)):
                return o
        return None

    def uav_start(self, uav_id: str) -> UavStart | None:
        """The pad of a UAV, or None."""
        return next((u for u in self.uavs if u.id == uav_id), None)

    # --- regions ---

    def sector_names(self) -> list[str]:
        """Every name `sector_region` accepts: the scene's names, then the compass quadrants."""
        return [*self.zone.sectors, "NE", "NW", "SW", "SE"]

    def sector_region(self, name: str) -> QuarterDisc | None:
        """The zone quadrant for a scene sector name (A-D) or compass name; None if unknown."""
        quadrant = self.zone.sectors.get(name, name)
        if quadrant not in ("NE", "NW", "SW", "SE"):
            return None
        return QuarterDisc(self.zone.center, self.zone.radius_m, quadrant)

    def sector_label(self, quadrant: str) -> str:
        """The scene's name of a compass quadrant (e.g. "B" for "NW"), or the quadrant itself."""
        return next((n for n, q in self.zone.sectors.items() if q == quadrant), quadrant)

    def area_region(self) -> Polygon:
        """The operating area as a rectangle."""
        return rect(self.area.min, self.area.max)

    def zone_region(self) -> Circle:
        """The disaster zone disc."""
        return Circle(self.zone.center, self.zone.radius_m)

    def base_area_region(self, radius_m: float = 50.0) -> Circle:
        """The base area (known ground around the base; the KB gives the radius)."""
        return Circle((self.base[0], self.base[1]), radius_m)

    def footprints(self, known_only: bool = False) -> list[tuple[Obstacle, Region]]:
        """(obstacle, footprint) pairs."""
        obs = self.known_obstacles() if known_only else self.obstacles
        return [(o, o.footprint()) for o in obs]

    # --- serialisation ---

    def to_dict(self) -> dict[str, Any]:
        """The crf-scene/1 document as plain data, in the spec's key order, rounded to 1 mm."""
        return _scene_dict(self)

    def digest(self) -> str:
        """`sha256:` of the stable JSON form."""
        return "sha256:" + hashlib.sha256(scene_to_json(self).encode("utf-8")).hexdigest()


def _num(x: float) -> float | int:
    v = round(float(x), 3)
    if v == 0:
        return 0
    return int(v) if v.is_integer() and abs(v) < 1e15 else v


def _vec(p: tuple[float, ...]) -> list[float | int]:
    return [_num(c) for c in p]


def _obstacle_dict(o: Obstacle) -> dict[str, Any]:
    out: dict[str, Any] = {"id": o.id, "kind": o.kind}
    if isinstance(o, BoxObstacle):
        out |= {"center": _vec(o.center), "size_m": _vec(o.size_m), "height_m": _num(o.height_m)}
        out["yaw_deg"] = _num(o.yaw_deg)
    elif isinstance(o, CylinderObstacle):
        out |= {
            "center": _vec(o.center),
            "radius_m": _num(o.radius_m),
            "height_m": _num(o.height_m),
        }
    else:
        out |= {"start": _vec(o.start), "end": _vec(o.end), "thickness_m": _num(o.thickness_m)}
        out["height_m"] = _num(o.height_m)
    if o.label is not None:
        out["label"] = o.label
    if o.known:
        out["known"] = True
    return out


def _scene_dict(s: Scene) -> dict[str, Any]:
    out: dict[str, Any] = {"format": s.format, "name": s.name}
    if s.seed is not None:
        out["seed"] = s.seed
    if s.geo_origin is not None:
        g = s.geo_origin
        out["geo_origin"] = {"lat": round(g.lat, 7), "lon": round(g.lon, 7), "alt_m": _num(g.alt_m)}
    out["area"] = {
        "min": _vec(s.area.min),
        "max": _vec(s.area.max),
        "ceiling_m": _num(s.area.ceiling_m),
    }
    out["base"] = {"position": _vec(s.base)}
    out["zone"] = {
        "center": _vec(s.zone.center),
        "radius_m": _num(s.zone.radius_m),
        "sectors": dict(s.zone.sectors),
    }
    out["uavs"] = [{"id": u.id, "position": _vec(u.position)} for u in s.uavs]
    out["obstacles"] = [_obstacle_dict(o) for o in s.obstacles]
    out["survivors"] = [
        {"id": v.id, "position": _vec(v.position), "thermal": _num(v.thermal)} for v in s.survivors
    ]
    out["wind_zones"] = [
        {
            "id": w.id,
            "center": _vec(w.center),
            "radius_m": _num(w.radius_m),
            "wind_mps": _vec(w.wind_mps),
            "alert_s": _num(w.alert_s),
            "active_s": _num(w.active_s),
        }
        for w in s.wind_zones
    ]
    out["known"] = {"obstacles": s.known.obstacles, "wind_zones": s.known.wind_zones}
    return out


_INLINE_LIST = re.compile(r"\[([-0-9.eE,\s]*)\]")
_SPLIT = re.compile(r"\s*,\s*")


def scene_to_json(scene: Scene) -> str:
    """The scene as stable JSON text (same scene, same bytes), ending in a newline."""
    text = json.dumps(scene.to_dict(), indent=2, ensure_ascii=False)
    return (
        _INLINE_LIST.sub(lambda m: "[" + ", ".join(_SPLIT.split(m.group(1).strip())) + "]", text)
        + "\n"
    )
