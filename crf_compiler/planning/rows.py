"""Rows of a zone for the coordinated map-and-search form `coordinated-rows` (issue 15).

The zone is cut into rows across its whole width, stacked in y, each two search lanes high, so
that one mapping lane maps a row and its margin. Rows run from the side away from the base to
the side of the base: the searcher ends its work next to the base instead of flying home from
the far side (both UAVs fly out once; the searcher's first row is mapped while it flies there).
The two UAVs keep in step: the mapper maps row k + 1 alongside the searcher's first lane of row
k, flies back along the row with its second lane, and waits at the row's far end for the
searcher to finish row k, so the two stay one row apart and a single relay keeps both; the
searcher waits once, near its first lane, for the first row's mapping. Every row's lanes run
along x (the lowering's first lane direction) and start at the far end from the base.
"""

from __future__ import annotations

import math
import re
from typing import Any

from crf_compiler.grounding.context import fmt_num, fmt_point
from crf_compiler.planning.cells import Point, clip, polygon_text
from crf_compiler.planning.teams import disc_polygon
from crf_compiler.planning.tree import RowStep

LANES_PER_ROW = 2  # one mapping lane (180 m of footprint, less 2 x 30 m margin) maps two
ROW_SLACK_M = 3.0  # rows a little under two spacings: the pattern lays ceil(height / spacing)
END_INSET_M = 25.0  # the mapper waits and the searcher holds this far inside the zone's edge
HOLD_ABOVE_TRANSIT_M = 10.0  # the searcher's wait over unmapped ground keeps clear of the bound
ARC_VERTICES = 72
# Where the searcher's first lane of a row ends, a small box it covers as it gets there: the
# mapper flies back once half of it is covered. A place, not a share of the row: a share is
# reached early when an announced wind zone leaves less of the row to cover or a detour makes
# the lane longer (seed 14 at 1,326 s: the mapper went back while the searcher was 800 m away).
MARK_LENGTH_M = 50.0
MARK_HALF_WIDTH_M = 15.0
MARK_INSET_M = 5.0
MARK_COVERED_PCT = 50


def row_edges(center: Point, radius_m: float, base_xy: Point, height_m: float) -> list[float]:
    """The rows' edges in y, from the zone's edge away from the base to the one nearest it:
    rows `height_m` high, the last one what remains (more than half a row's lanes)."""
    cy, r = center[1], radius_m
    step = 1.0 if base_xy[1] > cy else -1.0  # towards the base
    edges = [cy - step * r]
    while (cy + step * r - edges[-1]) * step > height_m * (1.0 + 0.5 / LANES_PER_ROW):
        edges.append(edges[-1] + step * height_m)
    edges.append(cy + step * r)
    return edges


def row_polygons(center: Point, radius_m: float, edges: list[float]) -> list[list[Point]]:
    """The zone between consecutive edges, as polygons covering the disc."""
    cy, r = center[1], radius_m
    disc = disc_polygon(center, radius_m, ARC_VERTICES)
    out = []
    for a, b in zip(edges, edges[1:], strict=False):
        lo, hi = min(a, b), max(a, b)
        p = disc
        if lo > cy - r + 1e-6:
            p = clip(p, 0.0, -1.0, -lo)
        if hi < cy + r - 1e-6:
            p = clip(p, 0.0, 1.0, hi)
        out.append(p)
    return out


def far_end(center: Point, radius_m: float, base_xy: Point, y: float) -> Point:
    """The end of the zone's chord at `y` away from the base in x, END_INSET_M inside."""
    cx, cy = center
    half = math.sqrt(max(0.0, radius_m * radius_m - (y - cy) ** 2))
    away = 1.0 if base_xy[0] <= cx else -1.0
    return (round(cx + away * max(0.0, half - END_INSET_M)), round(y))


def lawnmower_altitude(kb: Any, duty: str) -> float | None:
    """The altitude parameter of the knowledge base's lawnmower tactic for `duty`."""
    for tactic in kb.tactics:
        if tactic.duty == duty and "pattern lawnmower" in tactic.template:
            for p in tactic.parameters:
                m = (
                    re.match(r"\s*(\d+(?:\.\d+)?)", str(p.default))
                    if p.name == "altitude"
                    else None
                )
                if m:
                    return float(m.group(1))
    return None


def lane_end_mark(edges: list[float], k: int, spacing_m: float, zone: Any, base_xy: Point):
    """The box at the base-side end of row k's first lane (the lane next to row k - 1, the
    lanes centred in the row as the lawnmower lays them), inside the zone."""
    cx, cy = zone.center
    r = zone.radius_m
    a, b = edges[k], edges[k + 1]
    lanes = max(1, math.ceil(abs(b - a) / spacing_m))
    y = a + (b - a) * 0.5 / lanes
    half = math.sqrt(max(0.0, r * r - (y - cy) ** 2))
    toward = -1.0 if base_xy[0] <= cx else 1.0  # the base's side in x
    outer = cx + toward * max(0.0, half - MARK_INSET_M)
    inner = outer - toward * min(MARK_LENGTH_M, max(half, 1.0))
    lo, hi = y - MARK_HALF_WIDTH_M, y + MARK_HALF_WIDTH_M
    x0, x1 = min(outer, inner), max(outer, inner)
    return [(x0, lo), (x1, lo), (x1, hi), (x0, hi)]


def coordinated_rows(scene: Any, kb: Any) -> tuple[RowStep, ...]:
    """The rows in the order flown, each with what the mapper does after mapping it and what
    the searcher does before searching it (see the module doc); () when the zone has fewer
    than three rows or the knowledge base has no lawnmower mapping and search tactics."""
    lim = kb.limits
    map_alt_m, search_alt_m = lawnmower_altitude(kb, "mapping"), lawnmower_altitude(kb, "search")
    if map_alt_m is None or search_alt_m is None:
        return ()
    spacing = lim.lane_spacing_m("infrared", search_alt_m)
    z, base = scene.zone, scene.base[:2]
    edges = row_edges(z.center, z.radius_m, base, LANES_PER_ROW * spacing - ROW_SLACK_M)
    polys = [polygon_text(p) for p in row_polygons(z.center, z.radius_m, edges)]
    n = len(polys)
    if n < 3:
        return ()
    at = f"altitude {fmt_num(map_alt_m)} m"
    steps = []
    for k in range(n):
        if k == 0:
            then: tuple[str, ...] = ()
        else:  # wait at the row's near end for the searcher's first lane of row k - 1 to get
            # there, then fly back with it
            mark = polygon_text(lane_end_mark(edges, k - 1, spacing, z, base))
            wait = f"hold until searching_{k}.covered({mark}, {MARK_COVERED_PCT}%)"
            if k + 1 < n:  # back along the row with the searcher, to where row k + 2 starts
                goal = far_end(z.center, z.radius_m, base, edges[k + 1])
            else:  # the last row mapped: wait over its middle while the searcher finishes
                goal = (round(z.center[0]), round((edges[k] + edges[k + 1]) / 2.0))
            then = (wait, f"goto {fmt_point(goal)} {at}")
        lead: tuple[str, ...] = ()
        if k == 0:
            first_lane = edges[0] + math.copysign(spacing / 2.0, edges[1] - edges[0])
            hold = far_end(z.center, z.radius_m, base, first_lane)
            hold_alt = lim.safe_transit_altitude_m + HOLD_ABOVE_TRANSIT_M
            lead = (
                f"goto {fmt_point(hold)} altitude {fmt_num(hold_alt)} m",
                "hold until mapping_1.done",
            )
        steps.append(RowStep(polys[k], then, lead))
    return tuple(steps)
