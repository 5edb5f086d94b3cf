"""The `teams-rows` form's lead (issue 18): each searcher flies out at once and holds over the
first lane of its first cell until its mapper's first lane over that row has mapped the cell's
outer strip, then searches; the mapper's second lane is done before the searcher's third.

Lanes run east-west (the lowering's first direction); a lawnmower starts at the corner nearest
the UAV, so a searcher holding at the outer lane's end starts there and ends next to the next
row, and a mapper coming from the base starts on the row's outer lane. A mapping scan lays
n = ceil(H / spacing) lanes, centred, over its cell grown by the mapping margin (height H)."""

from __future__ import annotations

import math
import re

from crf_compiler.grounding.context import fmt_num, fmt_point
from crf_compiler.planning import teams as T
from crf_compiler.planning.cells import polygon_text

Point = tuple[float, float]
SEARCH_SPACING_M = 54.0  # the infrared lanes' spacing at 30 m (1.8 x altitude)
# Ground mapped by a lane, each side of it: the footprint's radius (the altitude) less a 2 m
# raster cell, the 3 m tracking margin and 5 m to spare.
FOOTPRINT_SLACK_M = 10.0
# The searcher's first two lanes, its turn past the second (about 14 m) and the tracking margin
# must lie in what the mapper's first lane maps: 1.5 spacings, 14 m and 3 m from the outer edge.
SECOND_LANE_REACH_M = 1.5 * SEARCH_SPACING_M + 14.0 + 3.0
# A searcher's hold altitude by its place in its team: the first 3 m over its 63 m transit,
# clear of the safe transit bound; the second 2 m over its 70 m transit and 8 m under the
# second team's 80 m relay.
HOLD_M = (66.0, 72.0)
_POINT = re.compile(r"\((-?\d+(?:\.\d+)?), (-?\d+(?:\.\d+)?)\)")
_SCAN = re.compile(
    r"^scan (.+) with scene pattern \w+ altitude (\d+(?:\.\d+)?) m(?: spacing (\d+(?:\.\d+)?) m)?"
)


def points(region: str) -> list[Point]:
    return [(float(x), float(y)) for x, y in _POINT.findall(region)]


def first_lane_reach(scan: str, lim, north: bool) -> float | None:
    """How far north (south when not `north`) the first lane of a mapping scan maps: its lane
    nearest the outer edge, plus the footprint less the slack; None for another action."""
    m = _SCAN.match(scan)
    if not m:
        return None
    alt = float(m.group(2))
    spacing = float(m.group(3)) if m.group(3) else lim.lane_spacing_m("scene", alt)
    ys = [p[1] for p in points(m.group(1))]
    lo, hi = min(ys) - lim.mapping_margin_m, max(ys) + lim.mapping_margin_m
    n = max(1, math.ceil((hi - lo - T.GROWN_SLACK_M) / spacing - 1e-9))
    offset = (hi - lo - (n - 1) * spacing) / 2.0  # lanes centred over the grown cell
    reach = alt - FOOTPRINT_SLACK_M
    return lo + offset + reach if north else hi - offset - reach


def outer_strip(region: str, north: bool, edge_y: float) -> list[Point]:
    """The part of a cell on its outer side of `edge_y` (south of it when rows go north)."""
    pts = points(region)
    return T.band(pts, "y", None, edge_y) if north else T.band(pts, "y", edge_y, None)


def chord(pts: list[Point], y: float) -> tuple[float, ...]:
    """The west and east ends of a convex polygon's chord at height y (none when it misses)."""
    xs = []
    for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1], strict=True):
        if (y0 - y) * (y1 - y) <= 0.0 and y0 != y1:
            xs.append(x0 + (x1 - x0) * (y - y0) / (y1 - y0))
    return (min(xs), max(xs)) if xs else ()


def hold_point(region: str, pad: Point, north: bool) -> Point:
    """The end nearest the pad of the cell's outer lane (its lowest when rows go north)."""
    pts = points(region)
    ys = [p[1] for p in pts]
    y = min(ys) + SEARCH_SPACING_M / 2.0 if north else max(ys) - SEARCH_SPACING_M / 2.0
    ends = [(x, y) for x in chord(pts, y)] or [(sum(p[0] for p in pts) / len(pts), y)]
    return min(ends, key=lambda q: (q[0] - pad[0]) ** 2 + (q[1] - pad[1]) ** 2)


def lead(search_block, map_block, pad: Point, altitude_m: float, lim, north: bool) -> bool:
    """Put the fly-out and hold into a searcher's first search block (after its takeoff):
    False, block unchanged, when the mapping block has no scene scan to couple to."""
    scan = next((a for a in search_block.actions if a.startswith("scan ")), None)
    reach = next(
        (r for a in map_block.actions if (r := first_lane_reach(a, lim, north)) is not None),
        None,
    )
    if scan is None or reach is None:
        return False
    region = scan.removeprefix("scan ").split(" with ")[0]
    strip = outer_strip(region, north, reach)
    ys = [p[1] for p in points(region)]
    need = SECOND_LANE_REACH_M - (reach - min(ys) if north else max(ys) - reach)
    if len(strip) >= 3 and need <= 0.0:
        cond = f"{map_block.name}.covered({polygon_text(strip)}, 100%)"
    else:  # the mapper's first lane does not map the searcher's first two: its whole row
        cond = f"{map_block.name}.done"
    at = fmt_point(tuple(round(c) for c in hold_point(region, pad, north)))
    alt = fmt_num(altitude_m)
    k = 1 if search_block.actions and search_block.actions[0].startswith("takeoff") else 0
    search_block.actions[k:k] = [f"goto {at} altitude {alt} m", f"hold until {cond}"]
    search_block.after = ""
    return True
