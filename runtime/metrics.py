"""Mission metrics as the paper defines them: coverage of the zone from the FLOWN trajectory with
the nominal footprint, survivors found, violations, replans, success."""

from __future__ import annotations

from typing import Any

import numpy as np

from runtime.raster import Raster
from runtime.scene_view import SceneView
from verifier.geometry.coverage import wind_excluded, within_array


class CoverageTracker:
    """Nominal-footprint coverage per sensor ("scene", "infrared") over the zone's bounding box."""

    def __init__(self, view: SceneView, cell_m: float, footprint_ratio: float) -> None:
        cx, cy = view.zone_center
        r = view.zone_radius_m
        self.view, self.ratio = view, footprint_ratio
        self.rasters = {
            s: Raster(cx - r, cy - r, cx + r, cy + r, cell_m) for s in ("scene", "infrared")
        }
        self.last: dict[tuple[str, str], tuple[float, float, float]] = {}

    def update(self, uav: str, sensor: str, p, t_s: float) -> None:
        """The UAV at p (x, y, altitude) with `sensor` on (or "off") at t_s."""
        for s in ("scene", "infrared"):
            key = (uav, s)
            if s != sensor and key not in self.last:
                continue
            prev = self.last.get(key, p)
            r = min(prev[2], p[2]) * self.ratio
            if r > 0:
                self.rasters[s].mark_capsule(prev, p, r, t_s, whole_cell=False)
            if s == sensor:
                self.last[key] = tuple(p)
            else:  # switched off here: the sweep up to this point counted, then stop
                del self.last[key]

    def zone_mask(self) -> np.ndarray:
        r = self.rasters["scene"]
        return r.disc_mask(
            self.view.zone_center[0], self.view.zone_center[1], self.view.zone_radius_m
        )

    def region_mask(self, region: Any) -> np.ndarray:
        """Cells of a knowledge_base.geometry region (or the zone when None)."""
        if region is None or not hasattr(region, "contains_array"):
            return self.zone_mask()
        r = self.rasters["scene"]
        xs, ys = np.meshgrid(r.xc, r.yc)
        return np.asarray(region.contains_array(xs.ravel(), ys.ravel()), dtype=bool).reshape(
            xs.shape
        )

    def excluded_masks(self, rules: Any, zones, altitudes) -> dict[str, np.ndarray]:
        """Cells the verifier excludes from cover objectives, found by the same functions, per
        reason: avoided regions grown by their margins, and the ground under the wind zones known
        by the end at the sensor's scan altitudes (`altitudes`)."""
        r = self.rasters["scene"]
        xs, ys = np.meshgrid(r.xc, r.yc)
        out = {}
        for av in getattr(rules, "avoids", ()) or ():
            out[f"avoid {av.label}"] = within_array(av.region, xs, ys, av.margin_m)
        if zones:
            margin = float(getattr(getattr(rules, "wind", None), "margin_m", 0.0) or 0.0)
            out["wind zones"] = wind_excluded(xs, ys, zones, altitudes, margin)
        return out

    def fraction(self, sensor: str, mask: np.ndarray | None = None) -> float:
        """Covered fraction of the zone (or mask) by `sensor`'s nominal footprint."""
        return self.rasters[sensor].fraction(self.zone_mask() if mask is None else mask)


def objectives(
    rules: Any, sensors_used: set[str], default_fraction: float
) -> list[tuple[str, float, Any, str]]:
    """(sensor, fraction, region, label) to meet: the cover objectives the program states (its
    rules'), and only those. A flight is never judged on an objective its program did not state
    (the unified mission's "cover zone with ... >= 95 %" included); without a program there are
    none. `sensors_used` and `default_fraction` are kept for callers and no longer used."""
    del sensors_used, default_fraction
    covers = getattr(rules, "covers", None) or ()
    return [(c.sensor, float(c.fraction), c.region, c.label) for c in covers]


def build_metrics(
    *,
    cov: CoverageTracker,
    goals,
    survivors_total: int,
    found: dict,
    violations: list,
    replans: int,
    seed: int,
    mission_time_s: float,
    returned: dict[str, bool],
    extra: dict,
    excluded: dict[str, dict[str, np.ndarray]] | None = None,
) -> dict:
    """The metrics.json document (spec/cli.md), plus the runtime's own fields. Objectives are
    measured, as the verifier checks them, over the flyable part of their region: `excluded`
    gives per sensor the cells left out, per reason (CoverageTracker.excluded_masks)."""
    goal_rows, goals_met = [], True
    for sensor, frac, region, label in goals:
        mask = cov.region_mask(region)
        cell_area = cov.rasters[sensor].cell ** 2
        excluded_m2 = {}
        for why, m in sorted(((excluded or {}).get(sensor) or {}).items()):
            excluded_m2[why] = round(float((m & mask).sum()) * cell_area, 1)
            mask = mask & ~m
        got = cov.fraction(sensor, mask)
        ok = got + 1e-9 >= frac
        goals_met &= ok
        goal_rows.append(
            {
                "objective": f"cover {label}",
                "sensor": sensor,
                "required": frac,
                "achieved": round(got, 4),
                "met": ok,
                "excluded_m2": excluded_m2,
            }
        )
    errors = [v for v in violations if v.code.startswith("CRF-E")]
    success = goals_met and not errors and all(returned.values())
    survivors = [
        {"id": sid, "found_s": round(t, 3), "by": by, "position": [round(c, 3) for c in pos]}
        for sid, (t, by, pos) in sorted(found.items(), key=lambda kv: kv[1][0])
    ]
    return {
        "success": bool(success),
        "mission_time_s": round(mission_time_s, 3),
        "mapping_coverage": round(cov.fraction("scene"), 4),
        "search_coverage": round(cov.fraction("infrared"), 4),
        "survivors_found": len(found),
        "survivors_total": survivors_total,
        "survivors": survivors,
        "violations": [v.to_json() for v in violations],
        "replans": replans,
        "seed": seed,
        "objectives": goal_rows,
        "returned": dict(sorted(returned.items())),
        **extra,
    }
