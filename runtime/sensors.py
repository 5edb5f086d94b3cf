"""Sensors: the mapping camera (mj_multiRay over the footprint disc, building the runtime's own
map of mapped cells and obstacle heights) and the infrared camera (survivor detection)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from runtime.raster import Raster
from runtime.scene_view import SceneView
from runtime.world import GROUP_WORLD, World


class GroundMap:
    """What the runtime has learnt of the ground: mapped cells (conservative), the obstacles seen,
    and the heights of those not known before flight: a seen obstacle's whole footprint at its
    top, as the monitor and the refinement take it (known in full once seen)."""

    def __init__(self, view: SceneView, cell_m: float, base_radius_m: float) -> None:
        self.raster = Raster(
            view.area_min[0], view.area_min[1], view.area_max[0], view.area_max[1], cell_m
        )
        self.height_m = np.zeros_like(self.raster.first_s, dtype=np.float32)
        self.all_known = view.all_ground_known
        self.base = view.base
        self.base_r = base_radius_m
        self.discovered: dict[str, float] = {}  # obstacle id -> first seen t_s
        self.known_before = frozenset(s.obstacle_id for s in view.solids if s.known)
        self.solids = {s.obstacle_id: s for s in view.solids}

    def reveal(self, oid: str) -> tuple[float, float, float, float]:
        """Raise every cell touching obstacle `oid`'s footprint to its top; its bounding box.
        The rays' own hit heights under-report thin solids (oblique rays from 100 m meet a
        1.6 m wall's sides, up to 10 m below its top): never smaller than what was seen."""
        s, r = self.solids[oid], self.raster
        reach = math.hypot(s.half_extents[0], s.half_extents[1])
        box = (s.center[0] - reach, s.center[1] - reach, s.center[0] + reach, s.center[1] + reach)
        i0, i1 = (
            max(0, int((box[0] - r.x0) // r.cell)),
            min(r.nx, int((box[2] - r.x0) // r.cell) + 1),
        )
        j0, j1 = (
            max(0, int((box[1] - r.y0) // r.cell)),
            min(r.ny, int((box[3] - r.y0) // r.cell) + 1),
        )
        half_diag = r.cell * math.sqrt(
            0.5
        )  # a cell touches the footprint if its centre is this near
        for j in range(j0, j1):
            for i in range(i0, i1):
                if s.distance_2d(float(r.xc[i]), float(r.yc[j])) <= half_diag:
                    self.height_m[j, i] = max(float(self.height_m[j, i]), s.top_m)
        return box

    def is_mapped(self, x: float, y: float, t_s: float) -> bool:
        """Known ground at (x, y) by t_s: base area, all-known scenes, or covered by mapping."""
        if self.all_known or math.hypot(x - self.base[0], y - self.base[1]) <= self.base_r:
            return True
        return self.raster.covered_at(x, y) <= t_s

    def max_height_near(self, a, b, radius_m: float) -> float:
        """Highest obstacle height found within radius_m of the 2-D segment ab."""
        r = self.raster
        i0 = max(0, int((min(a[0], b[0]) - radius_m - r.x0) // r.cell))
        i1 = min(r.nx, int((max(a[0], b[0]) + radius_m - r.x0) // r.cell) + 1)
        j0 = max(0, int((min(a[1], b[1]) - radius_m - r.y0) // r.cell))
        j1 = min(r.ny, int((max(a[1], b[1]) + radius_m - r.y0) // r.cell) + 1)
        if i0 >= i1 or j0 >= j1:
            return 0.0
        h = self.height_m[j0:j1, i0:i1]
        jj, ii = np.nonzero(h > 0)
        if len(ii) == 0:
            return 0.0
        xs, ys = r.xc[i0 + ii], r.yc[j0 + jj]
        dx, dy = b[0] - a[0], b[1] - a[1]
        L2 = dx * dx + dy * dy
        s = np.clip(((xs - a[0]) * dx + (ys - a[1]) * dy) / L2, 0, 1) if L2 > 0 else 0.0
        d = np.hypot(xs - a[0] - s * dx, ys - a[1] - s * dy)
        near = d <= radius_m + r.cell * math.sqrt(0.5)
        return float(h[jj[near], ii[near]].max()) if near.any() else 0.0


class MappingCamera:
    """Downward rays over the footprint disc (radius = altitude x footprint ratio)."""

    def __init__(
        self,
        world: World,
        ground: GroundMap,
        rays_per_side: int,
        footprint_ratio: float,
        rng: np.random.Generator,
    ) -> None:
        self.w, self.map, self.ratio, self.rng = world, ground, footprint_ratio, rng
        u = (np.arange(rays_per_side) + 0.5) / rays_per_side * 2 - 1
        gx, gy = np.meshgrid(u, u)
        keep = gx**2 + gy**2 <= 1.0
        self.unit = np.stack([gx[keep], gy[keep]], axis=1)
        self.jitter = 1.0 / rays_per_side
        self.n = len(self.unit)
        self.vec = np.zeros(3 * self.n)
        self.geomid = np.zeros(self.n, dtype=np.int32)
        self.dist = np.zeros(self.n)
        self.group = np.array([1 if g == GROUP_WORLD else 0 for g in range(6)], dtype=np.uint8)
        self.last: dict[str, tuple[float, float]] = {}
        self.raised: tuple | None = None

    def frame(self, uav: str, p, t_s: float) -> list[str]:
        """One camera frame from UAV `uav` at p: update the map, return newly found obstacle ids.
        `self.raised` is then the (xmin, ymin, xmax, ymax, obstacle ids) where known heights
        grew in this frame, or None."""
        self.raised = None
        alt = p[2]
        r = alt * self.ratio
        prev = self.last.get(uav, (p[0], p[1]))
        self.last[uav] = (p[0], p[1])
        if r <= 0.5:
            return []
        self.map.raster.mark_capsule(prev, (p[0], p[1]), r, t_s, whole_cell=True)
        pts = (self.unit + self.rng.uniform(-self.jitter, self.jitter, self.unit.shape)) * r
        d = np.empty((self.n, 3))
        d[:, 0], d[:, 1], d[:, 2] = pts[:, 0], pts[:, 1], -alt
        d /= np.linalg.norm(d, axis=1)[:, None]
        self.vec[:] = d.ravel()
        w = self.w
        pnt = np.array([p[0], p[1], p[2] + w.rest_height_m])
        mujoco.mj_multiRay(
            w.model,
            w.data,
            pnt,
            self.vec,
            self.group,
            1,
            -1,
            self.geomid,
            self.dist,
            None,
            self.n,
            10.0 * alt + 10.0,
        )
        return self._record(t_s)

    def _record(self, t_s: float) -> list[str]:
        hits = np.nonzero(self.geomid >= 0)[0]
        new: list[str] = []
        obst = self.w.obstacle_geoms
        box = [math.inf, math.inf, -math.inf, -math.inf]
        grew: set[str] = set()
        for k in hits:
            gid = int(self.geomid[k])
            if gid not in obst:
                continue
            oid = obst[gid]
            if oid in self.map.discovered:
                continue
            self.map.discovered[oid] = t_s
            new.append(oid)
            if oid in self.map.known_before:
                continue  # the plan was verified against its exact shape: not news for legs
            b = self.map.reveal(oid)
            box = [min(box[0], b[0]), min(box[1], b[1]), max(box[2], b[2]), max(box[3], b[3])]
            grew.add(oid)
        if grew:
            self.raised = (*box, tuple(sorted(grew)))
        return new


class InfraredCamera:
    """Detects a survivor inside the footprint disc with thermal >= threshold, in line of sight."""

    def __init__(
        self, world: World, view: SceneView, threshold: float, footprint_ratio: float
    ) -> None:
        self.w, self.thr, self.ratio = world, threshold, footprint_ratio
        self.survivors = [s for s in view.survivors]
        self.found: dict[str, tuple[float, str, tuple[float, float, float]]] = {}
        self.group = np.array([1 if g == GROUP_WORLD else 0 for g in range(6)], dtype=np.uint8)
        self._gid = np.zeros(1, dtype=np.int32)

    def look(self, uav: str, p, t_s: float) -> list[str]:
        """One infrared frame: ids of survivors detected for the first time."""
        r = p[2] * self.ratio
        new = []
        for s in self.survivors:
            if s.survivor_id in self.found or s.thermal < self.thr:
                continue
            dx, dy = s.position[0] - p[0], s.position[1] - p[1]
            if dx * dx + dy * dy > r * r or not self._visible(p, s.position):
                continue
            self.found[s.survivor_id] = (t_s, uav, s.position)
            new.append(s.survivor_id)
        return new

    def _visible(self, p, q) -> bool:
        w = self.w
        a = np.array([p[0], p[1], p[2] + w.rest_height_m])
        v = np.array([q[0] - a[0], q[1] - a[1], q[2] + 0.05 - a[2]])
        L = float(np.linalg.norm(v))
        dist = mujoco.mj_ray(w.model, w.data, a, v / L, self.group, 1, -1, self._gid)
        return dist < 0 or dist >= L - 0.5 or int(self._gid[0]) == w.ground_geom
