"""Validating parsed crf-scene/1 JSON into a Scene, with a problem naming every bad field."""

from __future__ import annotations

from typing import Any

from knowledge_base._fields import Reader, join, show
from knowledge_base.feasibility import feasibility_problems
from knowledge_base.scene import (
    DEFAULT_SECTORS,
    FORMAT,
    Area,
    BoxObstacle,
    CylinderObstacle,
    GeoOrigin,
    Known,
    Obstacle,
    Scene,
    SceneError,
    Survivor,
    UavStart,
    WallObstacle,
    WindZone,
    Zone,
)

TOP_KEYS = ("format", "name", "area", "zone", "uavs")
TOP_OPTIONAL = ("seed", "geo_origin", "base", "obstacles", "survivors", "wind_zones", "known")
COMMON_OBSTACLE = ("id", "kind", "height_m")
# Entries per list: the feasibility checks compare every pair of obstacles (and every survivor
# with every obstacle), so 1,000 keeps a check under about a second; real sites have dozens.
MAX_ENTRIES = 1000
OBSTACLE_KEYS = {
    "box": (("center", "size_m"), ("yaw_deg",)),
    "cylinder": (("radius_m", "center"), ()),
    "wall": (("start", "end", "thickness_m"), ()),
}


def parse_scene(data: Any, file: str = "<scene>", fleet_ids: Any = None) -> Scene:
    """Validate parsed JSON and build the Scene; raises SceneError with all problems found."""
    r = Reader()
    d = r.obj(data, "", TOP_KEYS, TOP_OPTIONAL)
    if d is None:
        raise SceneError(r.problems, file)
    fmt = r.string(d, "format", "")
    if fmt is not None and fmt != FORMAT:
        r.problem("format", f"expected {show(FORMAT)}, got {show(fmt)}")
    name = r.string(d, "name", "")
    seed = r.integer(d, "seed", "", default=None)
    geo = _geo(r, d)
    area = _area(r, d.get("area"))
    base = _base(r, d)
    zone = _zone(r, d.get("zone"))
    uavs = tuple(
        _uav(r, u, join("uavs", i)) for i, u in enumerate(r.items(d, "uavs", "", MAX_ENTRIES))
    )
    obstacles = tuple(
        _obstacle(r, o, join("obstacles", i))
        for i, o in enumerate(r.items(d, "obstacles", "", MAX_ENTRIES))
    )
    survivors = tuple(
        _survivor(r, s, join("survivors", i))
        for i, s in enumerate(r.items(d, "survivors", "", MAX_ENTRIES))
    )
    winds = tuple(
        _wind(r, w, join("wind_zones", i))
        for i, w in enumerate(r.items(d, "wind_zones", "", MAX_ENTRIES))
    )
    known = _known(r, d)
    if r.problems:
        raise SceneError(r.problems, file)
    scene = Scene(
        name=name,
        area=area,
        zone=zone,
        uavs=uavs,
        obstacles=obstacles,
        survivors=survivors,
        wind_zones=winds,
        known=known,
        base=base,
        seed=seed,
        geo_origin=geo,
    )
    problems = feasibility_problems(scene, fleet_ids)
    if problems:
        raise SceneError(problems, file)
    return scene


def _geo(r: Reader, d: dict) -> GeoOrigin | None:
    if "geo_origin" not in d:
        return None
    g = r.obj(d["geo_origin"], "geo_origin", ("lat", "lon"), ("alt_m",))
    if g is None:
        return None
    lat, lon = r.number(g, "lat", "geo_origin"), r.number(g, "lon", "geo_origin")
    alt = r.number(g, "alt_m", "geo_origin", default=0.0)
    if lat is not None and not -90 <= lat <= 90:
        r.problem("geo_origin.lat", f"must be in [-90, 90], got {show(lat)}")
    if lon is not None and not -180 <= lon <= 180:
        r.problem("geo_origin.lon", f"must be in [-180, 180], got {show(lon)}")
    return GeoOrigin(lat, lon, alt) if None not in (lat, lon, alt) else None


def _area(r: Reader, value: Any) -> Area | None:
    a = r.obj(value, "area", ("min", "max", "ceiling_m"))
    if a is None:
        return None
    lo, hi = r.vector(a, "min", "area", (2,)), r.vector(a, "max", "area", (2,))
    ceiling = r.number(a, "ceiling_m", "area")
    if lo and hi and not (lo[0] < hi[0] and lo[1] < hi[1]):
        r.problem("area", f"min {show(list(lo))} must be below max {show(list(hi))} in x and y")
    if ceiling is not None and ceiling <= 0:
        r.problem("area.ceiling_m", f"must be > 0, got {show(ceiling)}")
    return Area(lo, hi, ceiling) if None not in (lo, hi, ceiling) else None


def _base(r: Reader, d: dict) -> tuple[float, float, float]:
    if "base" not in d:
        return (0.0, 0.0, 0.0)
    b = r.obj(d["base"], "base", ("position",))
    pos = r.vector(b, "position", "base", (2, 3)) if b else None
    if pos is None:
        return (0.0, 0.0, 0.0)
    pos3 = (pos[0], pos[1], pos[2] if len(pos) == 3 else 0.0)
    if any(abs(c) > 1e-9 for c in pos3):
        r.problem("base.position", f"must be [0, 0, 0] (the frame's origin), got {show(list(pos))}")
    return pos3


def _zone(r: Reader, value: Any) -> Zone | None:
    z = r.obj(value, "zone", ("center", "radius_m"), ("sectors",))
    if z is None:
        return None
    center = r.vector(z, "center", "zone", (2,))
    radius = r.number(z, "radius_m", "zone")
    if radius is not None and radius <= 0:
        r.problem("zone.radius_m", f"must be > 0, got {show(radius)}")
    sectors = dict(DEFAULT_SECTORS)
    if "sectors" in z:
        sectors = _sectors(r, z["sectors"])
    return Zone(center, radius, sectors) if None not in (center, radius) else None


def _sectors(r: Reader, value: Any) -> dict[str, str]:
    if not isinstance(value, dict):
        r.problem("zone.sectors", f"expected an object of name: quadrant, got {show(value)}")
        return dict(DEFAULT_SECTORS)
    quadrants = ("NE", "NW", "SW", "SE")
    for name, quadrant in value.items():
        if not str(name).isidentifier() or name in quadrants:
            r.problem(
                join("zone.sectors", str(name)),
                "a sector name must be an identifier other than NE/NW/SW/SE",
            )
        if quadrant not in quadrants:
            r.problem(
                join("zone.sectors", str(name)),
                f"expected one of NE, NW, SW, SE, got {show(quadrant)}",
            )
    used = sorted(q for q in value.values() if q in quadrants)
    if len(value) != 4 or used != sorted(quadrants):
        r.problem(
            "zone.sectors", f"must name each of NE, NW, SW, SE exactly once, got {show(value)}"
        )
    return dict(value)


def _uav(r: Reader, value: Any, path: str) -> UavStart | None:
    u = r.obj(value, path, ("id", "position"))
    if u is None:
        return None
    uid, pos = r.string(u, "id", path), r.vector(u, "position", path, (2, 3))
    if uid is None or pos is None:
        return None
    return UavStart(uid, (pos[0], pos[1], pos[2] if len(pos) == 3 else 0.0))


def _obstacle(r: Reader, value: Any, path: str) -> Obstacle | None:
    if not isinstance(value, dict):
        r.problem(path, f"expected an object, got {show(value)}")
        return None
    kind = value.get("kind")
    if not isinstance(kind, str) or kind not in OBSTACLE_KEYS:  # a list is unhashable
        r.problem(join(path, "kind"), f"expected one of box, cylinder, wall, got {show(kind)}")
        return None
    required, optional = OBSTACLE_KEYS[kind]
    o = r.obj(value, path, COMMON_OBSTACLE + required, optional + ("label", "known"))
    oid, height = r.string(o, "id", path), r.number(o, "height_m", path)
    label = r.string(o, "label", path, default=None)
    known = r.boolean(o, "known", path, default=False)
    _positive(r, path, "height_m", height)
    if kind == "box":
        center, size = r.vector(o, "center", path, (2,)), r.vector(o, "size_m", path, (2,))
        yaw = r.number(o, "yaw_deg", path, default=0.0)
        if size and min(size) <= 0:
            r.problem(join(path, "size_m"), f"sides must be > 0, got {show(list(size))}")
        fields = (oid, center, size, height, yaw, known)
        return (
            BoxObstacle(oid, center, size, height, yaw, label, known)
            if None not in fields
            else None
        )
    if kind == "cylinder":
        center, radius = r.vector(o, "center", path, (2,)), r.number(o, "radius_m", path)
        _positive(r, path, "radius_m", radius)
        fields = (oid, center, radius, height, known)
        return (
            CylinderObstacle(oid, center, radius, height, label, known)
            if None not in fields
            else None
        )
    start, end = r.vector(o, "start", path, (2,)), r.vector(o, "end", path, (2,))
    thickness = r.number(o, "thickness_m", path)
    _positive(r, path, "thickness_m", thickness)
    if start and end and start == end:
        r.problem(path, "a wall's start and end must differ")
    fields = (oid, start, end, thickness, height, known)
    return (
        WallObstacle(oid, start, end, thickness, height, label, known)
        if None not in fields
        else None
    )


def _positive(r: Reader, path: str, key: str, value: float | None) -> None:
    if value is not None and value <= 0:
        r.problem(join(path, key), f"must be > 0, got {show(value)}")


def _survivor(r: Reader, value: Any, path: str) -> Survivor | None:
    s = r.obj(value, path, ("id", "position", "thermal"))
    if s is None:
        return None
    sid, pos = r.string(s, "id", path), r.vector(s, "position", path, (2, 3))
    thermal = r.number(s, "thermal", path)
    if thermal is not None and not 0.8 <= thermal <= 1.0:
        r.problem(join(path, "thermal"), f"must be in [0.8, 1.0], got {show(thermal)}")
    if pos is not None and len(pos) == 3 and pos[2] != 0:
        r.problem(
            join(path, "position"), f"a survivor is on the ground (z = 0), got z = {show(pos[2])}"
        )
    if None in (sid, pos, thermal):
        return None
    return Survivor(sid, (pos[0], pos[1], 0.0), thermal)


def _wind(r: Reader, value: Any, path: str) -> WindZone | None:
    w = r.obj(value, path, ("id", "center", "radius_m", "wind_mps", "alert_s", "active_s"))
    if w is None:
        return None
    wid, center = r.string(w, "id", path), r.vector(w, "center", path, (3,))
    radius, wind = r.number(w, "radius_m", path), r.vector(w, "wind_mps", path, (3,))
    alert, active = r.number(w, "alert_s", path), r.number(w, "active_s", path)
    _positive(r, path, "radius_m", radius)
    if alert is not None and alert < 0:
        r.problem(join(path, "alert_s"), f"must be >= 0, got {show(alert)}")
    if alert is not None and active is not None and active < alert:
        r.problem(join(path, "active_s"), f"must be >= alert_s ({show(alert)}), got {show(active)}")
    fields = (wid, center, radius, wind, alert, active)
    return WindZone(wid, center, radius, wind, alert, active) if None not in fields else None


def _known(r: Reader, d: dict) -> Known:
    if "known" not in d:
        return Known()
    k = r.obj(d["known"], "known", (), ("obstacles", "wind_zones"))
    if k is None:
        return Known()
    obstacles = r.boolean(k, "obstacles", "known", default=False)
    winds = r.boolean(k, "wind_zones", "known", default=False)
    return Known(bool(obstacles), bool(winds))
