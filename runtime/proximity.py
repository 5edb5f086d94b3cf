"""Broad phases for the monitor's pairwise rules at N UAVs: sort-and-sweep over positions for
UAV pairs, a uniform grid over obstacle footprints for clearance. Each returns a superset of the
pairs that can be within reach, in a fixed order, so the exact tests see what all pairs would."""

from __future__ import annotations

import math
from collections.abc import Sequence


def close_pairs(pos: dict, ids: Sequence[str], reach: float) -> list[tuple[str, str]]:
    """The pairs (a, b), a < b, of `ids` whose positions are within `reach` on every axis,
    sorted: the sweep runs along x over the positions sorted by x, and stops at the first
    UAV farther than reach along it."""
    order = sorted(ids, key=lambda u: pos[u][0])
    out = []
    for i, a in enumerate(order):
        pa = pos[a]
        for b in order[i + 1 :]:
            pb = pos[b]
            if pb[0] - pa[0] > reach:
                break
            if abs(pb[1] - pa[1]) <= reach and abs(pb[2] - pa[2]) <= reach:
                out.append((a, b) if a < b else (b, a))
    out.sort()
    return out


def all_pairs(pos: dict, ids: Sequence[str], reach: float) -> list[tuple[str, str]]:
    """Every pair (a, b), a < b, of `ids`, sorted: the brute force the sweep must agree with."""
    del pos, reach
    s = sorted(ids)
    return [(a, b) for i, a in enumerate(s) for b in s[i + 1 :]]


class SolidGrid:
    """Obstacles binned on a grid of `cell_m` squares: each solid in every cell its footprint
    disc grown by `reach` overlaps (as a square), so a point nearer than `reach` to a solid's
    disc finds it in its own cell."""

    def __init__(self, solids: Sequence, reach: float, cell_m: float = 50.0) -> None:
        self.cell = cell_m
        self.cells: dict[tuple[int, int], list[int]] = {}
        for k, s in enumerate(solids):
            r = math.hypot(s.half_extents[0], s.half_extents[1]) + reach
            x0, x1 = self._ix(s.center[0] - r), self._ix(s.center[0] + r)
            y0, y1 = self._ix(s.center[1] - r), self._ix(s.center[1] + r)
            for i in range(x0, x1 + 1):
                for j in range(y0, y1 + 1):
                    self.cells.setdefault((i, j), []).append(k)

    def _ix(self, v: float) -> int:
        return math.floor(v / self.cell)

    def near(self, x: float, y: float) -> list[int]:
        """Indices (ascending) of the solids whose grown disc may contain (x, y)."""
        return self.cells.get((self._ix(x), self._ix(y)), [])
