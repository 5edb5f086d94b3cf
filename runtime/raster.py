"""A 2-D raster of first-covered times, marked by discs swept along straight moves (capsules)."""

from __future__ import annotations

import math

import numpy as np


class Raster:
    """Cells of `cell_m` over [xmin, xmax] x [ymin, ymax]; `first_s[j, i]` is when cell (i, j)
    was first covered (inf: never)."""

    def __init__(self, xmin: float, ymin: float, xmax: float, ymax: float, cell_m: float) -> None:
        if cell_m <= 0:
            raise ValueError(f"cell_m: must be positive, got {cell_m}")
        self.x0, self.y0, self.cell = float(xmin), float(ymin), float(cell_m)
        self.nx = max(1, math.ceil((xmax - xmin) / cell_m))
        self.ny = max(1, math.ceil((ymax - ymin) / cell_m))
        self.first_s = np.full((self.ny, self.nx), np.inf)
        self.xc = self.x0 + (np.arange(self.nx) + 0.5) * cell_m
        self.yc = self.y0 + (np.arange(self.ny) + 0.5) * cell_m
        self.covered_cells = 0

    def index(self, x: float, y: float) -> tuple[int, int] | None:
        """(i, j) of the cell holding (x, y), None outside."""
        i = int((x - self.x0) // self.cell)
        j = int((y - self.y0) // self.cell)
        if 0 <= i < self.nx and 0 <= j < self.ny:
            return i, j
        return None

    def covered_at(self, x: float, y: float) -> float:
        """When the cell under (x, y) was first covered (inf if never or outside)."""
        ij = self.index(x, y)
        return math.inf if ij is None else float(self.first_s[ij[1], ij[0]])

    def mark_capsule(self, a, b, radius_m: float, t_s: float, whole_cell: bool) -> int:
        """Mark cells within radius_m of the 2-D segment ab. With whole_cell only cells that lie
        wholly inside (conservative, for 'mapped'); else cells whose centre is inside.
        Returns how many cells were covered for the first time."""
        r = radius_m - (self.cell * math.sqrt(0.5) if whole_cell else 0.0)
        if r <= 0:
            return 0
        i0 = max(0, int((min(a[0], b[0]) - r - self.x0) // self.cell))
        i1 = min(self.nx, int((max(a[0], b[0]) + r - self.x0) // self.cell) + 1)
        j0 = max(0, int((min(a[1], b[1]) - r - self.y0) // self.cell))
        j1 = min(self.ny, int((max(a[1], b[1]) + r - self.y0) // self.cell) + 1)
        if i0 >= i1 or j0 >= j1:
            return 0
        xs = self.xc[i0:i1][None, :]
        ys = self.yc[j0:j1][:, None]
        dx, dy = b[0] - a[0], b[1] - a[1]
        L2 = dx * dx + dy * dy
        if L2 > 0:
            s = np.clip(((xs - a[0]) * dx + (ys - a[1]) * dy) / L2, 0.0, 1.0)
        else:
            s = 0.0
        d2 = (xs - a[0] - s * dx) ** 2 + (ys - a[1] - s * dy) ** 2
        block = self.first_s[j0:j1, i0:i1]
        hit = (d2 <= r * r) & (block > t_s)
        fresh = int(np.count_nonzero(hit & np.isinf(block)))
        block[hit] = t_s
        self.covered_cells += fresh
        return fresh

    def disc_mask(self, cx: float, cy: float, radius_m: float) -> np.ndarray:
        """Cells whose centre lies in the disc."""
        return ((self.xc[None, :] - cx) ** 2 + (self.yc[:, None] - cy) ** 2) <= radius_m * radius_m

    def fraction(self, mask: np.ndarray) -> float:
        """Covered fraction of the cells in mask."""
        n = int(mask.sum())
        return float(np.isfinite(self.first_s[mask]).sum()) / n if n else 0.0
