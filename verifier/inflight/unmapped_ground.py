"""In-flight refinement, the ground beside a wind zone that the refined mapping tracks leave
unmapped, as keep-outs for low legs (Hazards.unmapped). A mapping scan cut by a zone goes round
the zone's disc at its altitude, but its footprint (radius = altitude) reaches far inside that
disc, so most of the ground there is mapped; what is not is rasterised from the refined mapping
tracks (the check's own raster, verifier.geometry.raster) and kept off in convex pieces, one per
connected patch of cells never mapped. Ground mapped too late for a low leg is the check's to
find (CRF-E304, then a gap disc: gaps.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from verifier.geometry.keepout import grow_points, wind_disc
from verifier.geometry.raster import CELL_M, MappedRaster
from verifier.inflight.gaps import UNMAPPED_REACH_M
from verifier.inflight.plan_parts import mapping_altitudes

_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


@dataclass(eq=False)  # numpy fields: compared by identity
class UnmappedGround:
    """The never-mapped cells beside one zone (centres) and how far from a centre a low leg
    must keep: the check's reach (tracking margin and half a cell's diagonal) plus a whole
    cell's diagonal, since the check's raster is laid on another grid."""

    xs: np.ndarray
    ys: np.ndarray
    cell_m: float
    reach_m: float
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def keepouts(self, disc, extra_m: float = 0.0) -> list:
        """Convex keep-outs round the patches of these cells that lie outside `disc` (the zone's
        keep-out at the leg's altitude, None: no disc there), grown by reach_m + extra_m."""
        key = (None if disc is None else round(disc.radius, 6), round(extra_m, 6))
        if key not in self._cache:
            self._cache[key] = self._keepouts(disc, extra_m)
        return self._cache[key]

    def _keepouts(self, disc, extra_m: float) -> list:
        xs, ys = self.xs, self.ys
        if disc is not None:  # cells so deep inside the disc that nothing outside is in reach
            deep = disc.radius - self.reach_m - self.cell_m
            d = np.hypot(xs - disc.center[0], ys - disc.center[1])
            xs, ys = xs[d >= deep], ys[d >= deep]
        out = []
        for patch in _patches(xs, ys, self.cell_m):
            out.append(grow_points(_row_ends(xs[patch], ys[patch]), self.reach_m + extra_m))
        return out


def left_unmapped(hz, plan, futures: dict, scene, rules) -> dict:
    """unmapped_beside for the zones `hz` knows, mapped by the mapping UAVs' `futures`
    (verifier.inflight.schedule.Future: the flown past, and the pieces as refined)."""
    segs = [(a.t_s, b.t_s, a.p, b.p) for f in futures.values()
            for a, b in zip(f.past, f.past[1:], strict=False) if a.sensor == "scene"]  # fmt: skip
    for p in (p for f in futures.values() for p in f.pieces if p.head.sensor == "scene"):
        ends = [(w.t_s, w.p) for w in p.wps[1:]] + [(p.old_t1, p.end_p)]
        segs += [(a.t_s, t1, a.p, p1) for a, (t1, p1) in zip(p.wps, ends, strict=True)]
    return unmapped_beside(hz.winds, segs, mapping_altitudes(plan), hz.wind_margin_m,
                           rules.tracking_margin_m, scene.base[:2], rules.base_area_radius_m,
                           bool(scene.known.obstacles))  # fmt: skip


def unmapped_beside(zones, segments, map_alts, wind_margin_m: float, tracking_m: float,
                    base_xy, base_r_m: float, all_mapped: bool) -> dict:  # fmt: skip
    """zone id -> UnmappedGround: the cells within UNMAPPED_REACH_M of each zone's largest mapping disc
    that none of the `scene` segments (t0, t1, p0, p1: flown and refined) maps, nor the base
    area's known ground."""
    out = {}
    for w in zones:
        discs = [wind_disc(w, a, wind_margin_m) for a in map_alts]
        r_map = max((d.radius for d in discs if d is not None), default=0.0)
        r_near = r_map + UNMAPPED_REACH_M
        cx, cy = w.center[0], w.center[1]
        n = int(math.ceil(2.0 * r_near / CELL_M))
        raster = MappedRaster(cx - r_near, cy - r_near, n, n)
        if not all_mapped:
            raster.add_known_disc(base_xy, base_r_m, 0.0)
            for seg in segments:
                raster.add_segment(*seg)
        xs = raster.xmin + (np.arange(n) + 0.5) * raster.cell_m
        ys = raster.ymin + (np.arange(n) + 0.5) * raster.cell_m
        gx, gy = np.meshgrid(xs, ys)
        never = np.isinf(raster.t_mapped) & (np.hypot(gx - cx, gy - cy) <= r_near)
        if all_mapped:
            never[:] = False
        reach = tracking_m + raster.half_diag_m + 2.0 * raster.half_diag_m
        out[w.id] = UnmappedGround(gx[never], gy[never], raster.cell_m, reach)
    return out


def _patches(xs: np.ndarray, ys: np.ndarray, cell_m: float) -> list[np.ndarray]:
    """Indices of the cells (centres on one grid) in each 8-connected patch."""
    if len(xs) == 0:
        return []
    i = np.rint((xs - xs.min()) / cell_m).astype(int)
    j = np.rint((ys - ys.min()) / cell_m).astype(int)
    big = len(xs)
    grid = np.full((j.max() + 3, i.max() + 3), big, dtype=int)
    grid[j + 1, i + 1] = np.arange(len(xs))
    inside = grid < big
    label = grid.copy()
    while True:  # every cell takes the least label among its neighbours, until none changes
        least = label.copy()
        for dj, di in _NEIGHBOURS:
            np.minimum(least, np.roll(np.roll(label, dj, axis=0), di, axis=1), out=least)
        least[~inside] = big
        if np.array_equal(least, label):
            break
        label = least
    lab = label[j + 1, i + 1]
    return [np.flatnonzero(lab == v) for v in np.unique(lab)]


def _row_ends(xs: np.ndarray, ys: np.ndarray) -> list[tuple[float, float]]:
    """Each row's two end cells: the patch's convex hull is theirs."""
    pts = []
    for y in np.unique(ys):
        row = xs[ys == y]
        pts += [(float(row.min()), float(y)), (float(row.max()), float(y))]
    return pts
