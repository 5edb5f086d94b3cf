"""Export a verified plan as QGroundControl .plan files, one per UAV, placed on the Earth by the
scene's geo_origin: the plan's timing as delay, hold and speed items, known hazards as exclusion
fences, and a warning (WARNINGS.txt) for what a per-vehicle mission cannot carry.

Timing model, which the round-trip test reads back: every vehicle's mission starts at plan time
0 on its pad. NAV_DELAY waits on the ground, NAV_LOITER_TIME holds in the air, each for its
param1 seconds; a navigation item is flown in a straight line and takes
max(horizontal / ground speed, vertical / climb or descent speed), with the speeds last set by
DO_CHANGE_SPEED (speed types 1, 2 and 3)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from runtime.params import Limits, limits_from_kb
from runtime.qgc_fence import fences
from runtime.qgc_gate import ExportError, check_flyable, check_proof, plan_file
from runtime.qgc_legs import AXIS_M, Leg, max_deviation_m, timed_legs
from runtime.scene_view import scene_view
from verifier.plan import Plan, UavTrack

__all__ = ["ExportError", "ExportResult", "enu_to_geodetic", "export_qgc", "qgc_plan"]

CMD_WAYPOINT, CMD_LOITER_TIME, CMD_LAND, CMD_TAKEOFF = 16, 19, 21, 22
CMD_DELAY, CMD_CHANGE_SPEED = 93, 178
SPEED_GROUND, SPEED_CLIMB, SPEED_DESCENT = 1, 2, 3  # MAV_SPEED_TYPE
FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 2, 3
# ArduPilot implements every item written here: a delay before take-off, climb and descent
# speed types. PX4 ignores speed types 2 and 3 (WARNINGS.txt says so).
FIRMWARE_ARDUPILOT, VEHICLE_MULTIROTOR = 3, 2
WGS84_A_M, WGS84_E2 = 6378137.0, 6.69437999014e-3
EXPORT_TOL_M = 1.0  # legs stay within this of the plan: a third of the 3 m tracking margin
PLACEMENT_TOL_M = 1.0  # the flat frame's placement on the Earth: another third
MANY_ITEMS = 700  # about what an autopilot with a small mission store holds
WARNINGS_FILE = "WARNINGS.txt"


@dataclass
class ExportResult:
    """The files written (the .plan files, then WARNINGS.txt) and the warnings, one per line."""

    files: list[Path] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def enu_to_geodetic(
    x_m: float, y_m: float, origin: tuple[float, float, float]
) -> tuple[float, float]:
    """Local east/north metres to (lat, lon) degrees around origin, with the WGS84 radii of
    curvature at the origin's latitude (off by placement_error_m: a decimetre over a 2 km area
    at mid latitudes; export refuses more than PLACEMENT_TOL_M); longitudes in [-180, 180)."""
    lat0 = math.radians(origin[0])
    s2 = math.sin(lat0) ** 2
    n = WGS84_A_M / math.sqrt(1 - WGS84_E2 * s2)  # prime vertical
    m = n * (1 - WGS84_E2) / (1 - WGS84_E2 * s2)  # meridian
    lon = origin[1] + math.degrees(x_m / (n * math.cos(lat0)))
    return origin[0] + math.degrees(y_m / m), (lon + 180.0) % 360.0 - 180.0


def _ecef(lat_deg: float, lon_deg: float) -> tuple[float, float, float]:
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = WGS84_A_M / math.sqrt(1 - WGS84_E2 * math.sin(lat) ** 2)
    return (
        n * math.cos(lat) * math.cos(lon),
        n * math.cos(lat) * math.sin(lon),
        n * (1 - WGS84_E2) * math.sin(lat),
    )


def placement_error_m(x_m: float, y_m: float, origin: tuple[float, float, float]) -> float:
    """How far enu_to_geodetic puts (x, y) from where it is on the exact local east/north plane
    of the origin (m): 0.1 m at 1.4 km at latitude 34, 1 m at 80, 10 m at 89, unbounded at a
    pole, where east is not defined."""
    lat, lon = enu_to_geodetic(x_m, y_m, origin)
    p, o = _ecef(lat, lon), _ecef(origin[0], origin[1])
    d = [p[k] - o[k] for k in range(3)]
    la, lo = math.radians(origin[0]), math.radians(origin[1])
    east = -math.sin(lo) * d[0] + math.cos(lo) * d[1]
    north = (
        -math.sin(la) * math.cos(lo) * d[0]
        - math.sin(la) * math.sin(lo) * d[1]
        + math.cos(la) * d[2]
    )
    return math.hypot(east - x_m, north - y_m)


def _nav(cmd: int, lat: float, lon: float, alt: float, p1: float = 0.0) -> dict:
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": round(alt, 3),
        "AltitudeMode": 1,
        "autoContinue": True,
        "command": cmd,
        "frame": FRAME_GLOBAL_RELATIVE_ALT,
        "params": [p1, 0, 0, None, round(lat, 8), round(lon, 8), round(alt, 3)],
        "type": "SimpleItem",
    }


def _do(cmd: int, params: list[float]) -> dict:
    return {
        "autoContinue": True,
        "command": cmd,
        "frame": FRAME_MISSION,
        "params": params,
        "type": "SimpleItem",
    }


class _Items:
    """Mission items for one UAV's legs, with speed changes only where the speed changes."""

    def __init__(self, origin) -> None:
        self.origin = origin
        self.items: list[dict] = []
        self.speed: dict[int, float] = {}

    def geo(self, p) -> tuple[float, float]:
        return enu_to_geodetic(p[0], p[1], self.origin)

    def set_speed(self, kind: int, v_mps: float) -> None:
        v = round(v_mps, 4)
        if self.speed.get(kind) != v:
            self.speed[kind] = v
            self.items.append(_do(CMD_CHANGE_SPEED, [kind, v, -1, 0, 0, 0, 0]))

    def leg(self, leg: Leg) -> None:
        dt = leg.duration_s
        if leg.is_hold:
            if leg.a[2] <= 0.0:  # on the pad: wait for the plan's take-off time
                self.items.append(_do(CMD_DELAY, [round(dt, 3), -1, -1, -1, 0, 0, 0]))
            else:
                la, lo = self.geo(leg.a)
                self.items.append(_nav(CMD_LOITER_TIME, la, lo, leg.a[2], round(dt, 3)))
            return
        if leg.horizontal_m >= AXIS_M:
            self.set_speed(SPEED_GROUND, leg.horizontal_m / dt)
        if abs(leg.vertical_m) >= AXIS_M:
            kind = SPEED_CLIMB if leg.vertical_m > 0 else SPEED_DESCENT
            self.set_speed(kind, abs(leg.vertical_m) / dt)
        la, lo = self.geo(leg.b)
        if leg.a[2] <= 0.0:
            cmd = CMD_TAKEOFF
        elif leg.b[2] <= 0.0:
            cmd = CMD_LAND
        else:
            cmd = CMD_WAYPOINT
        self.items.append(_nav(cmd, la, lo, max(leg.b[2], 0.0)))


def _flight_legs(track: UavTrack, tol_m: float) -> list[Leg]:
    """The legs from mission start to touch-down; one flight only (a mission ends at its land)."""
    legs = timed_legs(track, tol_m)
    while legs and legs[-1].is_hold and legs[-1].a[2] <= 0.0:
        legs.pop()  # resting on the pad after landing: nothing to fly
    landed = [k for k, g in enumerate(legs) if g.b[2] <= 0.0 and not g.is_hold]
    if landed and landed[0] != len(legs) - 1:
        t = legs[landed[0]].t1_s
        raise ExportError(
            f"uavs.{track.uav}: lands at {t:.1f} s and flies again; an autopilot mission ends "
            "at its landing, so this plan needs one mission per flight"
        )
    if not landed:
        raise ExportError(f"uavs.{track.uav}: does not land at the end of its track")
    return legs


def qgc_plan(track: UavTrack, view, limits: Limits, tol_m: float = EXPORT_TOL_M) -> dict:
    """One UAV's QGC plan document (view: the scene's SceneView with a geo_origin)."""
    origin = view.geo_origin
    legs = _flight_legs(track, tol_m)
    worst = max_deviation_m(track, legs)
    if worst > tol_m + 1e-6:  # the simplification's own promise, kept honest
        raise ExportError(f"uavs.{track.uav}: the exported legs are {worst:.2f} m off the plan")
    items = _Items(origin)
    for leg in legs:
        items.leg(leg)
    for n, it in enumerate(items.items, 1):
        it["doJumpId"] = n
    pad = track.waypoints[0].p
    home = enu_to_geodetic(pad[0], pad[1], origin)
    base = enu_to_geodetic(view.base[0], view.base[1], origin)
    polygons, circles = fences(view, [track], origin, limits.airframe_radius_m)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE_ARDUPILOT,
            "vehicleType": VEHICLE_MULTIROTOR,
            "cruiseSpeed": limits.cruise_speed_mps,
            "hoverSpeed": limits.cruise_speed_mps,
            "globalPlanAltitudeMode": 1,
            # home is above sea level (the pad on the origin's ground); items are relative
            "plannedHomePosition": [round(home[0], 8), round(home[1], 8), origin[2] + pad[2]],
            "items": items.items,
        },
        "geoFence": {"version": 2, "circles": circles, "polygons": polygons},
        # QGC uploads rally points relative to home: the base at the safe transit altitude
        "rallyPoints": {
            "version": 2,
            "points": [[round(base[0], 8), round(base[1], 8), limits.safe_transit_altitude_m]],
        },
    }


def export_qgc(
    plan: Plan,
    scene: Any,
    out_dir: str | Path,
    record: Any,
    kb: Any = None,
    *,
    file_hash: str | None = None,
) -> ExportResult:
    """Write <out_dir>/<UAV>.plan for every UAV that flies, and WARNINGS.txt. Nothing is
    written unless `record` (a ProofRecord or runtime Verification) proves this plan valid on
    this scene and KB; ExportError says why not, in one line."""
    from runtime.qgc_warnings import warnings_for

    view = scene_view(scene)
    if view.geo_origin is None:
        raise ExportError(
            f"scene {view.name!r} has no geo_origin: it cannot be placed on the Earth "
            '(add "geo_origin": {"lat": ..., "lon": ..., "alt_m": ...})'
        )
    _check_placement(view)
    limits = limits_from_kb(kb)
    check_proof(plan, record, _digest(scene, "scene"), _digest(kb, "kb") if kb else None, file_hash)
    check_flyable(plan, limits.max_speed_mps)
    out = Path(out_dir)
    docs: dict[str, dict] = {}
    for uid in sorted(plan.uavs):
        if all(w.p[2] <= 0.0 for w in plan.uavs[uid].waypoints):
            continue  # stays on its pad: no mission to upload
        docs[uid] = qgc_plan(plan.uavs[uid], view, limits)
    texts = {}
    for uid, doc in docs.items():  # all documents are built and strict before any is written
        try:
            texts[uid] = json.dumps(doc, indent=2, allow_nan=False) + "\n"
        except ValueError:
            raise ExportError(f"uavs.{uid}: a value is not a finite number") from None
    result = ExportResult(warnings=warnings_for(plan, view, docs, limits, out))
    try:
        out.mkdir(parents=True, exist_ok=True)
        paths = {uid: plan_file(out, uid) for uid in texts}
        for uid, text in texts.items():
            paths[uid].write_text(text, encoding="utf-8")
            result.files.append(paths[uid])
        note = out.resolve() / WARNINGS_FILE
        note.write_text("\n".join(result.warnings) + "\n", encoding="utf-8")
        result.files.append(note)
    except OSError as exc:
        raise ExportError(f"{out}: cannot write: {exc.strerror or exc}") from None
    return result


def _check_placement(view) -> None:
    """The flat frame must sit on the Earth within PLACEMENT_TOL_M over the whole operating area
    (the inclusion fence's corners are the farthest points written): not so near a pole."""
    lo, hi = view.area_min, view.area_max
    corners = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    worst = max(placement_error_m(x, y, view.geo_origin) for x, y in corners)
    if not worst <= PLACEMENT_TOL_M:  # NaN too
        raise ExportError(
            f"geo_origin.lat {view.geo_origin[0]:g}: this near a pole the scene's flat frame is "
            f"{worst:.3g} m off the Earth at the area's corners (at most {PLACEMENT_TOL_M:g} m "
            "is exported)"
        )


def _digest(obj: Any, what: str) -> str:
    digest = getattr(obj, "digest", None)
    if not callable(digest):
        raise ExportError(f"the {what} has no digest: give a loaded {what}, not a view of it")
    return digest()
