"""In-flight refinement, ground a cut mapping scan left unmapped beside a wind zone: a low leg
over it is CRF-E304, which names one cell. The cell's neighbourhood is kept clear of low legs
first (a gap disc), so that searchers still fly the rest of the zone's edge; a zone that keeps
showing gaps after GAP_DISCS of them has its whole ring round the zone widened instead, as far
as the cell (Hazards.unmapped_m), which always covers what the cells found."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from verifier.geometry.keepout import wind_disc
from verifier.inflight.path import UNMAPPED_M

UNMAPPED_REACH_M = 60.0  # a gap farther than this past a zone's mapping disc is not its doing
UNMAPPED_CELL_M = 5.0  # two raster cell diagonals (the check's conservative cells), and slack
GAP_DISCS = 3  # gap discs per zone before its whole ring is widened instead
GAP_SPARE_M = 12.0  # a gap disc reaches this far past a cell's own margin (gaps span cells)
GAP_CHAIN_M = 25.0  # a cell this near a zone's gap disc is the same gap, however far out


@dataclass
class Gaps:
    """What low legs keep from, per zone id: the ring past its mapping disc, and gap discs."""

    ring_m: dict[str, float] = field(default_factory=dict)  # default UNMAPPED_M
    discs: dict[str, list] = field(default_factory=dict)  # [((x, y), radius)]

    def frozen_discs(self) -> dict[str, tuple]:
        return {z: tuple(d) for z, d in self.discs.items()}


def _cells(report) -> list[tuple[float, float]]:
    out = []
    for d in report.diagnostics:
        cell = (d.counterexample.extra or {}).get("cell") if d.counterexample else None
        if d.code == "CRF-E304" and cell is not None:
            out.append((float(cell[0]), float(cell[1])))
    return out


def widen(report, zones, map_alts, wind_margin_m: float, tracking_m: float, gaps: Gaps) -> bool:
    """For each CRF-E304 cell within reach of a zone's mapping disc: a gap disc round the cell,
    or (the zone had GAP_DISCS already) its ring widened to the cell. True if anything grew."""
    grew = False
    cell_m = tracking_m + UNMAPPED_CELL_M
    for cell in _cells(report):
        for w in zones:
            discs = [wind_disc(w, a, wind_margin_m) for a in map_alts]
            r_map = max((c.radius for c in discs if c is not None), default=0.0)
            past = math.dist(cell, w.center[:2]) - r_map
            if r_map == 0.0 or (past > UNMAPPED_REACH_M
                                and not _beside(cell, gaps.discs.get(w.id, ()))):  # fmt: skip
                continue  # not the gap this zone left
            mine = gaps.discs.setdefault(w.id, [])
            if len(mine) < GAP_DISCS:
                mine.append((cell, cell_m + GAP_SPARE_M))
                grew = True
                continue
            need = past + cell_m
            if need > gaps.ring_m.get(w.id, UNMAPPED_M) + 1e-6:
                gaps.ring_m[w.id], grew = need, True
    return grew


def _beside(cell, discs) -> bool:
    """Does the cell lie within GAP_CHAIN_M of one of the zone's gap discs? A strip the
    zone's cut rows left unmapped can reach farther out than the zone's own reach; the detours
    round its gap discs then meet it cell by cell, farther out each time."""
    return any(math.dist(cell, c) - r <= GAP_CHAIN_M for c, r in discs)
