"""The scene as the review page draws it: only what is known before flight."""

from __future__ import annotations

from typing import Any


def _sectors(scene) -> list[dict]:
    out = []
    for name in scene.sector_names():
        region = scene.sector_region(name)
        if region is None:
            continue
        pts = [[round(x, 2), round(y, 2)] for x, y in region.boundary()]
        quadrant = getattr(region, "quadrant", "")
        label = f"{name} ({quadrant})" if quadrant and quadrant != name else name
        out.append({"name": name, "label": label, "boundary": pts})
    return out


def _obstacle(o) -> dict[str, Any]:
    d = {
        "id": o.id,
        "kind": o.kind,
        "label": o.label,
        "footprint": [[round(x, 2), round(y, 2)] for x, y in o.footprint().boundary()],
    }
    d["height_m"] = round(float(o.height_m), 2)
    return d


def scene_for_map(scene, kb=None) -> dict:
    """Area, zone and its sectors, base, pads, known obstacles (footprint polygons) and wind
    zones known at the start. Hidden obstacles (not even how many), later alerts and survivors
    are never sent."""
    d = scene.to_dict()
    return {
        "name": scene.name,
        "area": d["area"],
        "base": d["base"],
        "zone": {"center": d["zone"]["center"], "radius_m": d["zone"]["radius_m"]},
        "sectors": _sectors(scene),
        "uavs": d["uavs"],
        "obstacles": [_obstacle(o) for o in scene.known_obstacles()],
        "wind_zones": [
            {"id": w.id, "center": list(w.center), "radius_m": w.radius_m}
            for w in scene.known_wind_zones(0.0)
        ],
        "limits": _limits(kb),
    }


def _limits(kb) -> dict:
    """The numbers the page draws with: link ranges and sensor footprint ratios."""
    lim = getattr(kb, "limits", None)
    if lim is None:
        return {}
    return {
        "relay_link_m": lim.relay_link_m,
        "relay_base_m": lim.relay_base_m,
        "footprint_ratio": {k: s.footprint_ratio for k, s in lim.sensors.items()},
        "roles": {u: str(getattr(spec, "role", "")) for u, spec in kb.fleet.items()},
    }
