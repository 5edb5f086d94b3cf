"""Rows of a zone for the coordinated map-and-search form `coordinated-rows` (issue 15).

The zone is cut into rows across its whole width, stacked in y, two search lanes high (the
fewest lanes that cover the zone, so with an odd count the last row is a single lane), so that
one mapping lane maps a row and its margin. Rows run from the side away from the base to the
side of the base: the searcher ends its work next to the base instead of flying home from
the far side. Both UAVs fly out to row 1's far end; the mapper maps row 1 on its way back
towards the base and row 2 on its way out again, and the searcher follows it along row 1 as
soon as the start of its first lane is mapped. From then on the two keep in step: the mapper
maps row k + 1 alongside the searcher's first lane of row k, flies back along the row with
its second lane, and waits at the row's far end for the searcher to finish row k, so the two
stay one row apart and a single relay keeps both. Every row's lanes run along x (the
lowering's first lane direction). After its last row the mapper goes home mapping the
searcher's way home (a strip to the base), so that the searcher flies home low; the relay
then lands with the searcher (`relay_tail`), or, in the escort variant, the mapper waits over
the last row and the relay serves both until they have landed.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from typing import Any

from crf_compiler.grounding.context import fmt_num, fmt_point
from crf_compiler.planning.cells import Point, clip, polygon_text
from crf_compiler.planning.teams import disc_polygon
from crf_compiler.planning.tree import COORDINATED_RELEASE_PCT, RowStep

LANES_PER_ROW = 2  # one mapping lane (180 m of footprint, less 2 x 30 m margin) maps two
# Lanes at least this much under the spacing, so that whole-metre vertices keep a row's lane
# count: the pattern lays ceil(height / spacing)
LANE_SLACK_M = 1.0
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
# The searcher begins row 1 behind the mapper, once this much of the box at the start of its
# first lane (this long) is mapped
START_BOX_LENGTH_M = 40.0
START_COVERED_PCT = 90
END_CAP_M = 100.0  # a single-lane last row: its last scan (`end_cap`)
# The relay's landing with the searcher (`relay_tail`): the searcher's lanes and turns reach
# this far past its row; the searcher has begun its last lane once it has covered this share
# of it (past its other lanes); a margin on the searcher's way home (the relay lands a little
# after it rather than before).
LANE_OVERSHOOT_M = 40.0
LAST_LANE_BEGUN_PCT = 5
FAR_COVERED_PCT = 90
MIN_PIECE_M2 = 2000.0
HOME_MARGIN_S = 5.0
RELAY_ABOVE_TRANSIT_M = 20.0  # coordinated-rows: the relay's height (tactics._lower_relay)
WAY_HALF_WIDTH_M = 15.0  # the searcher's way home, mapped 30 m wider each side (the margin)


def row_height(radius_m: float, spacing_m: float) -> float:
    """Rows' height: the zone's height in the fewest lanes a spacing apart (less the slack),
    two lanes a row, so that with an odd count the last row is a single lane (issue 15: rows
    of two full spacings left a last row a few metres over one spacing, two lanes)."""
    lanes = math.ceil(2.0 * radius_m / (spacing_m - LANE_SLACK_M))
    return LANES_PER_ROW * 2.0 * radius_m / lanes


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


def _layout(scene: Any, kb: Any):
    """(row edges, row polygons, search lane spacing, mapping and search altitudes), or None
    without the knowledge base's lawnmower mapping and search tactics."""
    map_alt_m, search_alt_m = lawnmower_altitude(kb, "mapping"), lawnmower_altitude(kb, "search")
    if map_alt_m is None or search_alt_m is None:
        return None
    spacing = kb.limits.lane_spacing_m("infrared", search_alt_m)
    z, base = scene.zone, scene.base[:2]
    edges = row_edges(z.center, z.radius_m, base, row_height(z.radius_m, spacing))
    return edges, row_polygons(z.center, z.radius_m, edges), spacing, map_alt_m, search_alt_m


def end_cap(row: list[Point], edges: list[float], spacing_m: float, zone_x: float, base_xy):
    """A single-lane last row as two regions, the rest and its END_CAP_M nearest the base in x:
    the lowering lays a UAV's last scan (served by a relay) ending nearest the base, and for a
    whole single-lane row that is often many short lanes across it, ending at a corner, not
    one lane (seed 5: 118 s instead of about 50); the rest, not the last scan, keeps the
    pattern's order (one lane along x, from the end nearest the searcher). None for a row of
    more lanes, whose lanes end at the far side."""
    if math.ceil(abs(edges[-1] - edges[-2]) / spacing_m - 1e-9) > 1:
        return None
    return capped(row, zone_x, base_xy)


def capped(
    row: list[Point], zone_x: float, base_xy: Point, far: bool = False
) -> list[list[Point]] | None:
    """A row as two regions, the rest and its END_CAP_M nearest the base in x (`far`: away
    from it), or None when a piece would be empty."""
    u = -1.0 if (base_xy[0] <= zone_x) != far else 1.0  # towards the cap in x
    near = max(u * p[0] for p in row)
    cut = near - END_CAP_M
    rest, cap = clip(row, u, 0.0, cut), clip(row, -u, 0.0, -cut)
    if len(rest) < 3 or len(cap) < 3:
        return None
    return [rest, cap]


def lane_start(zone: Any, base_xy: Point, y: float, half_band_m: float, footprint_m: float):
    """Where a lane at `y` starts at the zone's far end from the base: as far out as its
    footprint must reach to cover the zone's edge across its band (as the lawnmower lays it)."""
    cx, cy = zone.center
    out = 0.0
    for i in range(21):
        dy = -half_band_m + 2.0 * half_band_m * i / 20.0
        half = math.sqrt(max(0.0, zone.radius_m**2 - (y + dy - cy) ** 2))
        out = max(out, half - math.sqrt(max(0.0, footprint_m**2 - dy * dy)))
    away = 1.0 if base_xy[0] <= cx else -1.0
    return (round(cx + away * out), round(y))


def start_box(hold: Point, zone_x: float, base_xy: Point) -> list[Point]:
    """The start of the searcher's first lane: START_BOX_LENGTH_M from `hold` towards the base
    in x, MARK_HALF_WIDTH_M each side of it."""
    toward = -1.0 if base_xy[0] <= zone_x else 1.0
    x0, x1 = sorted((hold[0], hold[0] + toward * START_BOX_LENGTH_M))
    lo, hi = hold[1] - MARK_HALF_WIDTH_M, hold[1] + MARK_HALF_WIDTH_M
    return [(x0, lo), (x1, lo), (x1, hi), (x0, hi)]


def last_lane_y(edges: list[float], spacing_m: float) -> float:
    """The y of the last row's lane nearest the base (the lanes centred in the row)."""
    a, b = edges[-2], edges[-1]
    return b - (b - a) * 0.5 / max(1, math.ceil(abs(b - a) / spacing_m))


def way_home(edges: list[float], spacing_m: float, zone: Any, base_xy: Point) -> list[Point]:
    """A strip from the base-side end of the last row's last lane (the lane nearest the base,
    where the searcher's last scan ends) to the base, WAY_HALF_WIDTH_M each side."""
    cx, cy = zone.center
    y = last_lane_y(edges, spacing_m)
    half = math.sqrt(max(0.0, zone.radius_m**2 - (y - cy) ** 2))
    start = (cx + (-1.0 if base_xy[0] <= cx else 1.0) * half, y)
    dx, dy = base_xy[0] - start[0], base_xy[1] - start[1]
    n = math.hypot(dx, dy) or 1.0
    ox, oy = -dy / n * WAY_HALF_WIDTH_M, dx / n * WAY_HALF_WIDTH_M
    return [
        (start[0] + ox, start[1] + oy),
        (base_xy[0] + ox, base_xy[1] + oy),
        (base_xy[0] - ox, base_xy[1] - oy),
        (start[0] - ox, start[1] - oy),
    ]


def coordinated_rows(
    scene: Any, kb: Any, relay_leaves: str = "", part: tuple[int, int] | None = None
) -> tuple[RowStep, ...]:
    """The rows in the order flown, each with what the mapper does after mapping it and what
    the searcher does before searching it (see the module doc); () when the zone has fewer
    than three rows or the knowledge base has no lawnmower mapping and search tactics.
    `relay_leaves` "" (escort): after the last row the mapper waits over it until the searcher
    has nearly covered it, and the relay serves both until they have landed; else the mapper
    goes home
    once the searcher's first lane of the row before is done, mapping the searcher's way home
    (over unmapped ground it would climb to the transit altitude and land from there), and
    `relay_tail` lands the relay with the searcher (`relay_leaves`: when it heads home).
    `part` (first, end): only rows first..end - 1 (0-based, in the order flown), for one team
    of a fleet (planning.tiers), its tasks numbered from 1: its first row is flown out to as
    row 1 is; a part short of the zone's last row ends with the mapper waiting over its last
    row's middle until the searcher has nearly covered that row's last scan, then home (it
    does not map the searcher's way home: the ground beyond is another team's), and the relay
    serving both until they have landed."""
    escort = not relay_leaves
    layout = _layout(scene, kb)
    if layout is None:
        return ()
    edges, points, spacing, map_alt_m, search_alt_m = layout
    lim, z, base = kb.limits, scene.zone, scene.base[:2]
    search_fp_m = search_alt_m * math.tan(lim.sensors["infrared"].field_of_view_rad / 2.0)
    polys = [polygon_text(p) for p in points]
    n = len(polys)
    first, end = part or (0, n)
    if n < 3 or end - first < 3 or not 0 <= first < end <= n:
        return ()
    at = f"altitude {fmt_num(map_alt_m)} m"
    steps = []
    for k in range(first, end):
        j = k - first  # the row's place in the part: its tasks are mapping_{j + 1}, ...
        if j <= 1:  # rows 1 and 2 mapped in one go, out along row 1 and back along row 2
            then: tuple[str, ...] = ()
        else:  # wait at the row's near end for the searcher's first lane of row k - 1 to get
            # there, then fly back with it
            mark = polygon_text(lane_end_mark(edges, k - 1, spacing, z, base))
            then = (f"hold until searching_{j}.covered({mark}, {MARK_COVERED_PCT}%)",)
            if k + 1 < end:  # back along the row with the searcher, to where row k + 2 starts
                goal = far_end(z.center, z.radius_m, base, edges[k + 1])
                then += (f"goto {fmt_point(goal)} {at}",)
            elif escort or end < n:  # the last row mapped: wait over its middle while the
                # searcher ends (a part short of the zone's last row: the mapper does not map
                # the searcher's way home, another team maps that ground)
                goal = (round(z.center[0]), round((edges[k] + edges[k + 1]) / 2.0))
                then += (f"goto {fmt_point(goal)} {at}",)
            else:  # home over the searcher's way home, mapping it: it flies home low
                way = polygon_text(way_home(edges, spacing, z, scene.base[:2]))
                then += (f"scan {way} with scene pattern lawnmower {at}",)
        lead: tuple[str, ...] = ()
        mapper_lead: tuple[str, ...] = ()
        if j == 0:  # both fly out to row 1's far end; the searcher follows the mapper's lane
            first_lane = edges[k] + (edges[k + 1] - edges[k]) * 0.5 / LANES_PER_ROW
            hold = lane_start(z, base, first_lane, spacing / 2.0, search_fp_m)
            hold_alt = lim.safe_transit_altitude_m + HOLD_ABOVE_TRANSIT_M
            start = polygon_text(start_box(hold, z.center[0], base))
            lead = (
                f"goto {fmt_point(hold)} altitude {fmt_num(hold_alt)} m",
                f"hold until mapping_1.covered({start}, {START_COVERED_PCT}%)",
            )
            mid = far_end(z.center, z.radius_m, base, (edges[k] + edges[k + 1]) / 2.0)
            mapper_lead = (f"goto {fmt_point(mid)} {at}",)
        steps.append(RowStep(polys[k], then, lead, mapper_lead=mapper_lead))
    if end < n:  # a part's last row: both scans end with a cap at its far end, where a row of
        # two lanes ends (`capped`): as one scan, the last of UAVs a relay serves, it would be
        # laid to end nearest the base, in lanes across the row (six seed 0: 523 s, not 230)
        # The mapper goes home as the searcher ends the cap: the two fly home together (a
        # mapper leaving earlier takes the relay out of the searcher's reach, CRF-E402)
        cap = capped(points[end - 1], z.center[0], base, far=True)
        last = polygon_text(cap[1]) if cap else polys[end - 1]
        release = f"searching_{end - first}.covered({last}, {COORDINATED_RELEASE_PCT}%)"
        steps[-1] = replace(steps[-1], mapper_release=release)
        if cap:
            pieces = ";".join(polygon_text(p) for p in cap)
            steps[-1] = replace(steps[-1], search_region=pieces, map_region=pieces)
        return tuple(steps)
    cap = end_cap(points[-1], edges, spacing, z.center[0], base)
    if cap:  # the last lane in two scans: see end_cap
        steps[-1] = replace(steps[-1], search_region=";".join(polygon_text(p) for p in cap))
    if escort:
        release = f"searching_{end - first}.covered({polys[-1]}, {COORDINATED_RELEASE_PCT}%)"
        steps[-1] = replace(steps[-1], mapper_release=release)
    else:
        steps[-1] = replace(steps[-1], relay_leaves=relay_leaves)
    return tuple(steps)


def _to_segment_m(p: Point, a: Point, b: Point) -> float:
    ax, ay, bx, by = a[0], a[1], b[0], b[1]
    dx, dy = bx - ax, by - ay
    s = ((p[0] - ax) * dx + (p[1] - ay) * dy) / max(dx * dx + dy * dy, 1e-9)
    s = min(1.0, max(0.0, s))
    return math.hypot(p[0] - ax - s * dx, p[1] - ay - s * dy)


def _area_m2(poly: list[Point]) -> float:
    pairs = zip(poly, poly[1:] + poly[:1], strict=True)
    return 0.5 * abs(sum(p[0] * q[1] - q[0] * p[1] for p, q in pairs))


def far_pieces(row: list[Point], pad: Point, reach_m: float) -> list[list[Point]] | None:
    """The parts of the (convex) row beyond `reach_m` of `pad` in x, cut square to the rows so
    that what is left is all within reach; None when no part of the row is."""
    dy = max(abs(p[1] - pad[1]) for p in row)
    if dy >= reach_m:
        return None
    w = math.sqrt(reach_m * reach_m - dy * dy)
    pieces = [clip(row, -1.0, 0.0, -(pad[0] + w)), clip(row, 1.0, 0.0, pad[0] - w)]
    return [p for p in pieces if len(p) >= 3 and _area_m2(p) >= MIN_PIECE_M2]


def wait_point(rows: list[list[Point]], y: float, zone_x: float, base_xy: Point, reach_m: float):
    """The point on the line `y` nearest the base in x from which the vertices of `rows` (the
    last two) are within `reach_m`: all of the last row, of the one before those on the far
    side of the point (the searcher's lane towards them; its lane from them heads for the
    base, as the relay does), or None."""
    u = 1.0 if base_xy[0] <= zone_x else -1.0  # away from the base in x
    lo, hi = -math.inf, math.inf  # bounds on u * x
    for k, row in enumerate(rows):
        for p in row:
            dy = abs(p[1] - y)
            if dy >= reach_m:
                return None
            w = math.sqrt(reach_m * reach_m - dy * dy)
            lo = max(lo, u * p[0] - w)
            hi = min(hi, u * p[0] + w) if k == len(rows) - 1 else hi
    if lo > hi:
        return None
    return (u * max(lo, min(hi, u * base_xy[0])), y)


def relay_tail(
    scene: Any, kb: Any, names: dict[str, str], served: str, relay_alt_m: float, leaves: str
):
    """The relay's actions after its takeoff when the mapper goes home once its last row is
    mapped (issue 15): it serves both until the mapper's last scan is done (it ends at the
    base), then waits at a point from which it reaches all of the searcher's last two rows
    until the searcher has begun its last lane (heading for the base; `leaves` "begun") or
    has searched the parts of the last row out of reach from the relay's pad ("far"), flies
    to its pad, waits there until the searcher's last scan is done (task `names["last_search"]`,
    which must end with that scan) and lands from a height it takes as long to come down from
    as the searcher takes to fly home and land, so that the two land together. `names`: the
    searcher, the relay, the searcher's last task and the mapper's last task. None when no
    such point exists (the relay then serves until both have landed)."""
    layout = _layout(scene, kb)
    pad_of, home_of = scene.uav_start(names["relay"]), scene.uav_start(names["searcher"])
    if layout is None or pad_of is None or home_of is None:
        return None
    edges, points, spacing, _, search_alt_m = layout
    lim, z, row = kb.limits, scene.zone, points[-1]
    pad, home = pad_of.position[:2], home_of.position[:2]
    # the searcher's way home from its last row and its landing, in seconds
    near_m = min(_to_segment_m(home, a, b) for a, b in zip(row, row[1:] + row[:1], strict=True))
    home_s = near_m / lim.cruise_speed_mps + search_alt_m / lim.descent_rate_mps + HOME_MARGIN_S
    low = lim.descent_rate_mps * home_s
    low_m = min(relay_alt_m, max(lim.safe_transit_altitude_m, 5.0 * math.ceil(low / 5.0)))
    link_m = lim.relay_link_m - 2.0 * lim.tracking_margin_m
    reach = math.sqrt(link_m * link_m - (low_m - search_alt_m) ** 2) - LANE_OVERSHOOT_M
    q = wait_point(points[-2:], last_lane_y(edges, spacing), z.center[0], scene.base[:2], reach)
    if q is None:
        return None
    last, low_alt = names["last_search"], f"altitude {fmt_num(low_m)} m"
    if leaves == "far":
        pieces = far_pieces(row, pad, reach)
        if not pieces:
            return None
        left = " and ".join(
            f"{last}.covered({polygon_text(p)}, {FAR_COVERED_PCT}%)" for p in pieces
        )
    else:
        lanes = max(1, math.ceil(abs(edges[-1] - edges[-2]) / spacing))
        begun = round(100.0 * (lanes - 1) / lanes) + LAST_LANE_BEGUN_PCT
        left = f"{last}.covered({polygon_text(row)}, {begun}%)"
    return [
        f"relay {served} altitude {fmt_num(relay_alt_m)} m until {names['mapper_last']}.done",
        f"goto {fmt_point((round(q[0]), round(q[1])))} {low_alt}",
        f"hold until {left}",
        f"goto {fmt_point((round(pad[0]), round(pad[1])))} {low_alt}",
        f"hold until {last}.done",
        "return",
    ]
