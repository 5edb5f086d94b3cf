"""Export a plan as QGroundControl .plan files (one per UAV: takeoff, waypoints, land, geofence),
placed on the Earth by the scene's geo_origin."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from runtime.scene_view import scene_view
from verifier.plan import Plan, UavTrack

CMD_WAYPOINT, CMD_LAND, CMD_TAKEOFF = 16, 21, 22
FRAME_GLOBAL_RELATIVE_ALT = 3
FIRMWARE_PX4, VEHICLE_MULTIROTOR = 12, 2
WGS84_A_M, WGS84_E2 = 6378137.0, 6.69437999014e-3


class ExportError(ValueError):
    """The plan or scene cannot be exported; the message says what is missing."""


def enu_to_geodetic(
    x_m: float, y_m: float, origin: tuple[float, float, float]
) -> tuple[float, float]:
    """Local east/north metres to (lat, lon) degrees around origin, with the WGS84 radii of
    curvature at the origin's latitude (accurate to centimetres over a few km)."""
    lat0 = math.radians(origin[0])
    s2 = math.sin(lat0) ** 2
    n = WGS84_A_M / math.sqrt(1 - WGS84_E2 * s2)  # prime vertical
    m = n * (1 - WGS84_E2) / (1 - WGS84_E2 * s2)  # meridian
    return origin[0] + math.degrees(y_m / m), origin[1] + math.degrees(x_m / (n * math.cos(lat0)))


def _corners(track: UavTrack, tol_m: float = 0.5) -> list[tuple[float, float, float]]:
    """Airborne waypoints where the path changes direction (ramp splits merged)."""
    pts = [w.p for w in track.waypoints]
    out: list[tuple[float, float, float]] = []
    for p in pts:
        if out and math.dist(out[-1], p) < 1e-6:
            continue
        if len(out) >= 2 and _collinear(out[-2], out[-1], p, tol_m):
            out[-1] = p
        else:
            out.append(p)
    return out


def _collinear(a, b, c, tol_m: float) -> bool:
    """b lies on the way from a to c: same direction (within ~1 deg) and within tol_m of ac."""
    ab = [b[i] - a[i] for i in range(3)]
    bc = [c[i] - b[i] for i in range(3)]
    ac = [c[i] - a[i] for i in range(3)]
    nab, nbc, nac = (math.sqrt(sum(v * v for v in x)) for x in (ab, bc, ac))
    if nab == 0 or nbc == 0:
        return True
    if sum(ab[i] * bc[i] for i in range(3)) < 0.99985 * nab * nbc:
        return False
    cross = (
        ab[1] * ac[2] - ab[2] * ac[1],
        ab[2] * ac[0] - ab[0] * ac[2],
        ab[0] * ac[1] - ab[1] * ac[0],
    )
    return math.sqrt(sum(v * v for v in cross)) / nac <= tol_m


def _item(seq: int, cmd: int, lat: float, lon: float, alt: float, p1: float = 0.0) -> dict:
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": round(alt, 3),
        "AltitudeMode": 1,
        "autoContinue": True,
        "command": cmd,
        "doJumpId": seq,
        "frame": FRAME_GLOBAL_RELATIVE_ALT,
        "params": [p1, 0, 0, None, round(lat, 8), round(lon, 8), round(alt, 3)],
        "type": "SimpleItem",
    }


def qgc_plan(track: UavTrack, view, origin, cruise_mps: float) -> dict:
    """One UAV's QGC plan document."""
    pts = _corners(track)
    air = [p for p in pts if p[2] > 0.0]
    if not air:
        raise ExportError(f"uavs.{track.uav}: the UAV never takes off; nothing to export")
    pad = pts[0]
    home = enu_to_geodetic(pad[0], pad[1], origin)
    items, seq = [], 1
    first = air[0]
    la, lo = enu_to_geodetic(first[0], first[1], origin)
    items.append(_item(seq, CMD_TAKEOFF, la, lo, first[2]))
    for p in air[1:]:
        seq += 1
        la, lo = enu_to_geodetic(p[0], p[1], origin)
        items.append(_item(seq, CMD_WAYPOINT, la, lo, p[2]))
    last = pts[-1]
    la, lo = enu_to_geodetic(last[0], last[1], origin)
    items.append(_item(seq + 1, CMD_LAND, la, lo, 0.0))
    fence = [
        list(enu_to_geodetic(x, y, origin))
        for x, y in (
            (view.area_min[0], view.area_min[1]),
            (view.area_max[0], view.area_min[1]),
            (view.area_max[0], view.area_max[1]),
            (view.area_min[0], view.area_max[1]),
        )
    ]
    base = enu_to_geodetic(view.base[0], view.base[1], origin)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE_PX4,
            "vehicleType": VEHICLE_MULTIROTOR,
            "cruiseSpeed": cruise_mps,
            "hoverSpeed": cruise_mps,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [round(home[0], 8), round(home[1], 8), origin[2]],
            "items": items,
        },
        "geoFence": {
            "version": 2,
            "circles": [],
            "polygons": [
                {
                    "inclusion": True,
                    "version": 1,
                    "polygon": [[round(a, 8), round(b, 8)] for a, b in fence],
                }
            ],
        },
        "rallyPoints": {
            "version": 2,
            "points": [[round(base[0], 8), round(base[1], 8), origin[2]]],
        },
    }


def export_qgc(plan: Plan, scene: Any, out_dir: str | Path, cruise_mps: float = 9.5) -> list[Path]:
    """Write <out_dir>/<UAV>.plan for every UAV that flies; raise ExportError without geo_origin."""
    view = scene_view(scene)
    if view.geo_origin is None:
        raise ExportError(
            f"scene {view.name!r} has no geo_origin: it cannot be placed on the Earth "
            '(add "geo_origin": {"lat": ..., "lon": ..., "alt_m": ...})'
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for uid in sorted(plan.uavs):
        if all(w.p[2] <= 0.0 for w in plan.uavs[uid].waypoints):
            continue  # stays on its pad: no mission to upload
        doc = qgc_plan(plan.uavs[uid], view, view.geo_origin, cruise_mps)
        path = out / f"{uid}.plan"
        path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
        files.append(path)
    return files
