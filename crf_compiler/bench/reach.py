"""Which survivors no plan can find once the wind zones are active (a referee for the survivors
figure, from the scene and the knowledge base only, never from a plan).

A survivor is *shadowed* when, at every altitude of the searcher's duty band, every point from
which the infrared footprint (radius per the KB's sensor) would hold it lies inside a wind zone
grown by the KB's tracking margin (the distance the verifier keeps from a fixed thing) and by
the margin the program states (`avoid wind_zones margin 20 m`). Such a survivor can be found
only before its zone is active, by a plan made before the zone was known: by luck, not by
planning. A survivor colder than the detection threshold is never found. With no program
margin (0) what the referee calls shadowed is shadowed for every program.

Exact for one zone at a time (the footprint's point farthest from each zone's centre is tried,
and for one sphere reach is best at a band end, both tried); where zones overlap a point grid
stands in, which may miss a sliver under SAMPLE_M wide (calling the survivor shadowed). Line of
sight past obstacles is not modelled (a survivor a wall hides may be called in reach). Written
apart from the verifier's keep-outs on purpose: a referee, not a second use of the same code.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

ALTITUDE_STEP_M = 0.5  # duty-band altitudes tried
SAMPLE_M = 1.0  # spacing of the footprint points tried (rings and arcs)


def shadowed(scene: Any, kb: Any, margin_m: float = 0.0) -> list[str]:
    """Ids of the survivors no searcher in its duty band can see from outside the wind zones
    grown by the tracking margin and margin_m (or too cold to be detected), in scene order."""
    lim = kb.limits
    bands = [s.duty_band_m for s in kb.fleet.values() if s.role == "searcher"]
    if not bands or "infrared" not in lim.sensors:  # nothing can find them
        return [s.id for s in scene.survivors]
    low, high = min(b[0] for b in bands), max(b[1] for b in bands)
    altitudes = np.arange(low, high + 1e-9, ALTITUDE_STEP_M)
    out = []
    for sv in scene.survivors:
        cold = sv.thermal < lim.detection_threshold
        if cold or not any(
            _seen_from(sv.position, h, scene.wind_zones, lim, margin_m) for h in altitudes
        ):
            out.append(sv.id)
    return out


def _seen_from(survivor, h: float, zones, lim, margin_m: float) -> bool:
    """True when some point within the footprint radius of the survivor, at altitude h, lies
    outside every grown wind zone."""
    reach = lim.sensors["infrared"].footprint_radius_m(h)
    xs, ys = _disc_points(survivor[0], survivor[1], reach)
    for z in zones:  # the footprint's point farthest from each zone's centre
        away = math.atan2(survivor[1] - z.center[1], survivor[0] - z.center[0])
        xs = np.append(xs, survivor[0] + reach * math.cos(away))
        ys = np.append(ys, survivor[1] + reach * math.sin(away))
    outside = np.ones(xs.shape, dtype=bool)
    for z in zones:
        grown = z.radius_m + lim.tracking_margin_m + margin_m
        dz = h - z.center[2]
        if abs(dz) >= grown:
            continue
        r = math.sqrt(grown * grown - dz * dz)
        outside &= np.hypot(xs - z.center[0], ys - z.center[1]) > r
    return bool(outside.any())


def _disc_points(x: float, y: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Points on rings SAMPLE_M apart out to the radius (its edge included), SAMPLE_M apart
    along each ring."""
    rings = np.append(np.arange(0.0, radius, SAMPLE_M), radius)
    xs, ys = [], []
    for r in rings:
        n = max(1, math.ceil(2 * math.pi * r / SAMPLE_M))
        a = np.arange(n) * (2 * math.pi / n)
        xs.append(x + r * np.cos(a))
        ys.append(y + r * np.sin(a))
    return np.concatenate(xs), np.concatenate(ys)
