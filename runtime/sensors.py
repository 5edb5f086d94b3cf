"""Sensors: the mapping camera (its footprint swept over the ground, building the runtime's own
map of mapped cells and obstacle heights) and the infrared camera (survivor detection, in MuJoCo
line of sight)."""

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
        """Raise every cell touching obstacle `oid`'s footprint to its top; its bounding box. A
        found obstacle is known in full, as the monitor and the refinement take it (heights
        from what a camera ray met under-reported a thin wall by up to 10 m)."""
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


DISCOVERY_STEP_M = 1.0  # a frame's path is sampled this finely for the obstacles on its ground


class MappingCamera:
    """The mapping camera: the footprint disc (radius = altitude x footprint ratio) swept
    between frames maps the ground, and every obstacle standing on that ground is found. Rule 2
    lets a UAV fly low over mapped ground because mapping has found what stands there; a camera
    of MuJoCo rays, 8 m apart at the mapping altitude, missed thin walls for many frames while
    their ground counted mapped, and low legs flew beside walls nobody knew of."""

    def __init__(self, ground: GroundMap, footprint_ratio: float) -> None:
        self.map, self.ratio = ground, footprint_ratio
        self.last: dict[str, tuple[float, float]] = {}
        self.raised: tuple | None = None

    def frame(self, uav: str, p, t_s: float) -> list[str]:
        """One camera frame from UAV `uav` at p: update the map, return newly found obstacle ids.
        `self.raised` is then the (xmin, ymin, xmax, ymax, obstacle ids) where known heights
        grew in this frame, or None."""
        self.raised = None
        r = p[2] * self.ratio
        prev = self.last.get(uav, (p[0], p[1]))
        self.last[uav] = (p[0], p[1])
        if r <= 0.5:
            return []
        self.map.raster.mark_capsule(prev, (p[0], p[1]), r, t_s, whole_cell=True)
        return self._record(t_s, self._standing_on(prev, (p[0], p[1]), r))

    def _standing_on(self, a, b, r: float) -> list[str]:
        """The obstacles not yet found within r of the segment ab (a superset of those on the
        cells this frame marks mapped), in the scene's order."""
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        n = max(1, math.ceil(length / DISCOVERY_STEP_M))
        samples = [
            (a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n) for k in range(n + 1)
        ]
        reach = r + 0.5 * length / n  # a sample is this near the segment's closest point
        return [
            oid
            for oid, solid in self.map.solids.items()
            if oid not in self.map.discovered
            and any(solid.distance_2d(x, y) <= reach for x, y in samples)
        ]

    def _record(self, t_s: float, seen: list[str]) -> list[str]:
        new: list[str] = []
        box = [math.inf, math.inf, -math.inf, -math.inf]
        grew: set[str] = set()
        for oid in seen:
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
