"""The mapped-ground raster: per 2-m cell, when it was first wholly inside a scene footprint."""

from __future__ import annotations

import logging
import math

import numpy as np

from verifier.plan import Plan

log = logging.getLogger(__name__)
CELL_M = 2.0
_HALF_DIAG = math.sqrt(0.5)  # half the diagonal of a unit cell


class MappedRaster:
    """Per cell the first time it was wholly inside a `scene` footprint (inf if never).

    The footprint of a segment is the disc of radius = altitude around the UAV; on a segment
    whose altitude changes the smaller end altitude is used (a disc inside the real one), so a
    cell is never counted mapped before it really is. Cells wholly inside the base area are
    known ground from t = 0; with `all_mapped` (a scene with every obstacle known) every
    point counts as mapped from the start."""

    def __init__(
        self,
        xmin: float,
        ymin: float,
        nx: int,
        ny: int,
        cell_m: float = CELL_M,
        all_mapped: bool = False,
    ) -> None:
        self.xmin, self.ymin, self.cell_m = float(xmin), float(ymin), float(cell_m)
        self.nx, self.ny = int(nx), int(ny)
        self.t_mapped = np.full((self.ny, self.nx), np.inf)
        self.all_mapped = all_mapped

    # --- building ---

    @classmethod
    def from_plan(
        cls,
        plan: Plan,
        scene=None,
        *,
        cell_m: float = CELL_M,
        base_radius_m: float = 50.0,
        bounds=None,
    ) -> MappedRaster:
        """The raster of everything the plan's `scene`-sensor segments map."""
        if bounds is None:
            bounds = _default_bounds(plan, scene)
        xmin, ymin, xmax, ymax = bounds
        nx = int(math.ceil((xmax - xmin) / cell_m))
        ny = int(math.ceil((ymax - ymin) / cell_m))
        known = getattr(getattr(scene, "known", None), "obstacles", False)
        raster = cls(xmin, ymin, nx, ny, cell_m, all_mapped=bool(known))
        if raster.all_mapped:
            raster.t_mapped[:] = 0.0
            return raster
        base = getattr(scene, "base", (0.0, 0.0, 0.0)) if scene is not None else (0.0, 0.0, 0.0)
        raster.add_known_disc((base[0], base[1]), base_radius_m, 0.0)
        for track in plan.uavs.values():
            wps = track.waypoints
            for k in range(len(wps) - 1):
                if wps[k].sensor == "scene":
                    raster.add_segment(wps[k].t_s, wps[k + 1].t_s, wps[k].p, wps[k + 1].p)
        return raster

    def add_known_disc(self, center, radius_m: float, t_s: float) -> None:
        """Mark every cell wholly inside the disc as mapped at t_s."""
        sl = self._window(
            center[0] - radius_m, center[1] - radius_m, center[0] + radius_m, center[1] + radius_m
        )
        if sl is None:
            return
        (i0, i1), (j0, j1) = sl
        cx0, cy0 = self._corner_grids(i0, i1, j0, j1)
        far = np.zeros_like(cx0)
        for ox in (0.0, self.cell_m):
            for oy in (0.0, self.cell_m):
                far = np.maximum(far, np.hypot(cx0 + ox - center[0], cy0 + oy - center[1]))
        block = self.t_mapped[j0:j1, i0:i1]
        np.minimum(block, np.where(far <= radius_m, t_s, np.inf), out=block)

    def add_segment(self, t0: float, t1: float, p0, p1) -> None:
        """Map the cells wholly inside the footprint somewhere along one straight segment.

        A corner is inside the disc for s in one interval (a quadratic); a cell is wholly
        inside where its four corners' intervals meet. Corners are shared by neighbouring
        cells, so the intervals are computed once on the corner grid."""
        r = min(float(p0[2]), float(p1[2]))
        if r <= 0.0:
            return
        sl = self._window(
            min(p0[0], p1[0]) - r,
            min(p0[1], p1[1]) - r,
            max(p0[0], p1[0]) + r,
            max(p0[1], p1[1]) + r,
        )
        if sl is None:
            return
        (i0, i1), (j0, j1) = sl
        xs = self.xmin + np.arange(i0, i1 + 1) * self.cell_m
        ys = self.ymin + np.arange(j0, j1 + 1) * self.cell_m
        ex = float(p0[0]) - xs[None, :]
        ey = float(p0[1]) - ys[:, None]
        dx, dy = float(p1[0] - p0[0]), float(p1[1] - p0[1])
        a = dx * dx + dy * dy
        c = ex * ex + ey * ey
        c -= r * r
        if a <= 0.0:
            lo_c = np.where(c <= 0, 0.0, 2.0)
            hi_c = np.where(c <= 0, 1.0, -1.0)
        else:
            lo_c, hi_c = _corner_roots(ex, ey, dx, dy, a, c)
        lo = np.maximum(lo_c[:-1, :-1], lo_c[1:, :-1])
        np.maximum(lo, lo_c[:-1, 1:], out=lo)
        np.maximum(lo, lo_c[1:, 1:], out=lo)
        hi = np.minimum(hi_c[:-1, :-1], hi_c[1:, :-1])
        np.minimum(hi, hi_c[:-1, 1:], out=hi)
        np.minimum(hi, hi_c[1:, 1:], out=hi)
        np.maximum(lo, 0.0, out=lo)
        np.minimum(hi, 1.0, out=hi)
        empty = lo > hi
        lo *= t1 - t0
        lo += t0
        lo[empty] = np.inf
        block = self.t_mapped[j0:j1, i0:i1]
        np.minimum(block, lo, out=block)

    # --- queries ---

    def mapped_time(self, x: float, y: float) -> float:
        """When the cell containing (x, y) was mapped (inf if never or outside the raster)."""
        if self.all_mapped:
            return 0.0
        i = int(math.floor((x - self.xmin) / self.cell_m))
        j = int(math.floor((y - self.ymin) / self.cell_m))
        if 0 <= i < self.nx and 0 <= j < self.ny:
            return float(self.t_mapped[j, i])
        return math.inf

    def mapped_times(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """mapped_time of many points at once (the same floor arithmetic, vectorised)."""
        xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
        if self.all_mapped:
            return np.zeros(xs.shape)
        fi = np.floor((xs - self.xmin) / self.cell_m)
        fj = np.floor((ys - self.ymin) / self.cell_m)
        ok = (fi >= 0) & (fi < self.nx) & (fj >= 0) & (fj < self.ny)
        out = np.full(xs.shape, np.inf)
        out[ok] = self.t_mapped[fj[ok].astype(np.intp), fi[ok].astype(np.intp)]
        return out

    def cell_centers(self, i0: int, i1: int, j0: int, j1: int) -> tuple[np.ndarray, np.ndarray]:
        """Centre coordinates of the cells [j0:j1, i0:i1]."""
        cx0, cy0 = self._corner_grids(i0, i1, j0, j1)
        return cx0 + 0.5 * self.cell_m, cy0 + 0.5 * self.cell_m

    def cells_near(self, xmin, ymin, xmax, ymax):
        """((i0, i1), (j0, j1), centres x, centres y, mapped times) of the cells meeting a box;
        the part of the box outside the raster is reported as `outside` (never mapped)."""
        inside = (
            xmin >= self.xmin
            and ymin >= self.ymin
            and xmax <= self.xmin + self.nx * self.cell_m
            and ymax <= self.ymin + self.ny * self.cell_m
        )
        sl = self._window(xmin, ymin, xmax, ymax)
        if sl is None:
            return None, not inside
        (i0, i1), (j0, j1) = sl
        cx, cy = self.cell_centers(i0, i1, j0, j1)
        return (cx, cy, self.t_mapped[j0:j1, i0:i1]), not inside

    def mapped_fraction(self, region, t_s: float = math.inf) -> float:
        """Fraction of the cells whose centre lies in `region` that are mapped by t_s."""
        xmin, ymin, xmax, ymax = region.bounds()
        got, _ = self.cells_near(xmin, ymin, xmax, ymax)
        if got is None:
            return 0.0
        cx, cy, tm = got
        inside = region.contains_array(cx, cy)
        n = int(inside.sum())
        return float(((tm <= t_s) & inside).sum()) / n if n else 0.0

    @property
    def half_diag_m(self) -> float:
        return self.cell_m * _HALF_DIAG

    # --- internals ---

    def _window(self, xmin, ymin, xmax, ymax):
        i0 = max(0, int(math.floor((xmin - self.xmin) / self.cell_m)))
        j0 = max(0, int(math.floor((ymin - self.ymin) / self.cell_m)))
        i1 = min(self.nx, int(math.floor((xmax - self.xmin) / self.cell_m)) + 1)
        j1 = min(self.ny, int(math.floor((ymax - self.ymin) / self.cell_m)) + 1)
        if i0 >= i1 or j0 >= j1:
            return None
        return (i0, i1), (j0, j1)

    def _corner_grids(self, i0, i1, j0, j1):
        xs = self.xmin + np.arange(i0, i1) * self.cell_m
        ys = self.ymin + np.arange(j0, j1) * self.cell_m
        return np.meshgrid(xs, ys)


def _corner_roots(ex, ey, dx: float, dy: float, a: float, c: np.ndarray):
    """(lo, hi) per corner: the roots in s of |corner - (p0 + s d)| = r, lo = 2 and hi = -1 where
    there are none. Fewer passes than the textbook -b -/+ sqrt(disc) over 2a, with the same
    floats: doubling, negating and commuting are exact (b = 2 (ex dx + ey dy))."""
    b = ex * (2.0 * dx) + ey * (2.0 * dy)
    disc = b * b
    disc -= (4 * a) * c
    none = ~(disc >= 0)
    sq = np.maximum(disc, 0.0, out=disc)
    np.sqrt(sq, out=sq)
    lo = b + sq  # -(-b - sq)
    lo /= -2 * a
    hi = np.subtract(sq, b, out=sq)  # -b + sq
    hi /= 2 * a
    lo[none] = 2.0
    hi[none] = -1.0
    return lo, hi


def _default_bounds(plan: Plan, scene) -> tuple[float, float, float, float]:
    """The planned positions' extent, grown by the largest footprint radius (the highest
    scene-sensor altitude) and a margin: every mapped cell and every queried cell fits."""
    xs = [w.p[0] for t in plan.uavs.values() for w in t.waypoints]
    ys = [w.p[1] for t in plan.uavs.values() for w in t.waypoints]
    if not xs:
        return (-CELL_M, -CELL_M, CELL_M, CELL_M)
    reach = max(
        (w.p[2] for t in plan.uavs.values() for w in t.waypoints if w.sensor == "scene"),
        default=0.0,
    )
    pad = reach + 10.0  # beyond the footprints, more than the tracking margin plus a cell
    base = getattr(scene, "base", (0.0, 0.0, 0.0)) if scene is not None else (0.0, 0.0, 0.0)
    xmin, xmax = min(min(xs), base[0]) - pad, max(max(xs), base[0]) + pad
    ymin, ymax = min(min(ys), base[1]) - pad, max(max(ys), base[1]) + pad
    area = getattr(scene, "area", None)
    if area is not None:
        # No cell beyond the operating area grown by the highest lawful footprint is needed (a
        # UAV there breaks the geofence, and is over unmapped ground): a plan flown 100 km out
        # (a KB's huge mapping margin, an edited plan file) keeps the raster the area's size.
        cap = area.ceiling_m + 10.0
        xmin, xmax = max(xmin, area.min[0] - cap), min(xmax, area.max[0] + cap)
        ymin, ymax = max(ymin, area.min[1] - cap), min(ymax, area.max[1] + cap)
    # align to the cell grid so that rasters of similar plans share cells
    return (
        math.floor(xmin / CELL_M) * CELL_M,
        math.floor(ymin / CELL_M) * CELL_M,
        math.ceil(xmax / CELL_M) * CELL_M,
        math.ceil(ymax / CELL_M) * CELL_M,
    )
