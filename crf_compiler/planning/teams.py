"""Fleets beyond three (issue 18): the zone divided among teams of inspector, searchers and relay.

Each searcher gets a column of the zone (columns in x of equal area, so of about equal lane
time); a team is one inspector, the searchers of adjacent columns and one relay, and its band is
the union of its columns. Rows (stacked in y, counted from the base side) cut bands and columns
into cells. Teams are formed from the pads west to east, so that no two UAVs of different teams
cross on the way out; their mappers and relays fly 10 m apart in height. A spare relay (nine
UAVs) splits what the team relays serve into compact pairs (`relay_groups`); a spare serving
the two mappers would need them within one relay's reach of each other, which the split
prevents."""

from __future__ import annotations

import math
from dataclasses import dataclass

from crf_compiler.planning.cells import _clip

Point = tuple[float, float]

MAX_TEAMS = 2  # the height levels below keep two teams' mappers and relays apart
LEVEL_STEP_M = 10.0  # 1 m collision distance + 6 m tracking margin, rounded up
LOW_RELAY_M = 80.0  # the second team's relay: under its mapper, over the searchers' 60 m transit
EDGE_RELAY_M = 117.0  # the spare relay: over every other level, under the ceiling less 3 m
HIGH_TRANSIT_M = 70.0  # a team's second searcher flies out 7 m over the first's 63 m transit
SEARCH_GAP_M = 40.0  # search cells stop 20 m short of a shared edge: mirrored turns, which reach
# about 14 m past a cell's edge, stay 7 m apart


@dataclass(frozen=True)
class Team:
    """One inspector mapping the band of its searchers' columns, one relay serving all three."""

    inspector: str
    searchers: tuple[str, ...]
    relay: str
    columns: tuple[int, ...]  # the searchers' columns (west to east), same order as searchers
    level: int  # 0, 1: the height level of the team's mapper and relay
    map_altitude_m: float
    relay_altitude_m: float


@dataclass(frozen=True)
class Layout:
    """Column cuts in x (west to east), row cuts in y, rows in order from the base side."""

    center: Point
    radius_m: float
    x_cuts: tuple[float, ...]  # n_columns - 1 cuts
    y_cuts: tuple[float, ...]  # n_rows - 1 cuts
    row_order: tuple[int, ...]  # row indices (south to north) from the base side


def chord_offsets(n: int, weights: tuple[float, ...] | None = None) -> list[float]:
    """Offsets, in radii from the centre, of the n - 1 parallel chords that cut a disc into n
    parts of equal area, or of areas in proportion to `weights` (bisection on the segment
    area, a fixed number of steps)."""

    def area(d: float) -> float:  # the unit disc's area left of the chord at offset d
        return math.pi - math.acos(d) + d * math.sqrt(1.0 - d * d)

    w = weights or (1.0,) * n
    out = []
    for i in range(1, n):
        target = math.pi * sum(w[:i]) / sum(w)
        lo, hi = -1.0, 1.0
        for _ in range(60):
            mid = (lo + hi) / 2.0
            lo, hi = (mid, hi) if area(mid) < target else (lo, mid)
        out.append((lo + hi) / 2.0)
    return out


def disc_polygon(center: Point, radius_m: float, vertices: int = 72) -> list[Point]:
    """A polygon circumscribing the disc (whole-metre rounding stays outside it), as in cells."""
    cx, cy = center
    r = radius_m / math.cos(math.pi / vertices) + 1.0
    return [
        (
            cx + r * math.cos(2 * math.pi * k / vertices),
            cy + r * math.sin(2 * math.pi * k / vertices),
        )
        for k in range(vertices)
    ]


def band(poly: list[Point], axis: str, lo: float | None, hi: float | None) -> list[Point]:
    """The part of a convex polygon with lo <= x <= hi (axis "x") or lo <= y <= hi ("y")."""
    a, b = (1.0, 0.0) if axis == "x" else (0.0, 1.0)
    if hi is not None:
        poly = _clip(poly, a, b, hi)
    if lo is not None:
        poly = _clip(poly, -a, -b, -lo)
    return poly


def layout(center: Point, radius_m: float, base_xy: Point, columns: int, rows: int) -> Layout:
    """Columns of equal area in x, rows of equal height in y ordered from the base side."""
    cx, cy = center
    x_cuts = tuple(cx + d * radius_m for d in chord_offsets(columns))
    y_cuts = tuple(cy - radius_m + 2.0 * radius_m * i / rows for i in range(1, rows))
    order = list(range(rows))
    if abs(cy + radius_m - base_xy[1]) < abs(cy - radius_m - base_xy[1]):
        order.reverse()
    return Layout(center, radius_m, x_cuts, y_cuts, tuple(order))


def lane_layout(
    center: Point,
    radius_m: float,
    base_xy: Point,
    columns: int,
    rows: int,
    lane_m: float,
    weights: tuple[float, ...] | None = None,
) -> Layout:
    """As `layout`, with rows whole numbers of search lanes high: the fewest lanes `lane_m`
    apart over the zone's height, shared among the rows (the rows flown first take one more
    where they do not divide), each row as high as its lanes' share of the height, so that a
    lawnmower lays no lane more than it must; columns of areas in proportion to `weights`
    (west to east; None: equal)."""
    cx, cy = center
    x_cuts = tuple(cx + d * radius_m for d in chord_offsets(columns, weights))
    lanes = max(rows, math.ceil(2.0 * radius_m / lane_m - 1e-9))
    flown = [lanes // rows + (1 if k < lanes % rows else 0) for k in range(rows)]
    base_south = abs(cy - radius_m - base_xy[1]) <= abs(cy + radius_m - base_xy[1])
    south_north = flown if base_south else flown[::-1]
    y, cuts = cy - radius_m, []
    for n in south_north[:-1]:
        y += 2.0 * radius_m * n / lanes
        cuts.append(y)
    order = tuple(range(rows)) if base_south else tuple(reversed(range(rows)))
    return Layout(center, radius_m, x_cuts, tuple(cuts), order)


def _cut(cuts: tuple[float, ...], i: int) -> tuple[float | None, float | None]:
    return (cuts[i - 1] if i > 0 else None, cuts[i] if i < len(cuts) else None)


def cells(lay: Layout, first_col: int, last_col: int, gap_m: float = 0.0) -> list[list[Point]]:
    """The cells of columns first_col..last_col (one band), in row order from the base side;
    `gap_m`: the band stops gap_m / 2 short of every column cut it shares with another band."""
    lo, _ = _cut(lay.x_cuts, first_col)
    _, hi = _cut(lay.x_cuts, last_col)
    lo = None if lo is None else lo + gap_m / 2.0
    hi = None if hi is None else hi - gap_m / 2.0
    column = band(disc_polygon(lay.center, lay.radius_m), "x", lo, hi)
    return [band(column, "y", *_cut(lay.y_cuts, r)) for r in lay.row_order]


GROWN_SLACK_M = 2.0  # the lowering grows a region by circumscribed discs: a little more


def even_spacing_m(poly: list[Point], default_m: float, margin_m: float) -> float:
    """Lane spacing for an east-west lawnmower over a row cell: the lawnmower lays
    n = ceil(H / spacing) lanes, centred, over the cell's height grown by the mapping margin
    (H); here the n lanes of the default spacing spread over all of H (with a little slack and
    rounded up to 0.1 m, so that n lanes still do)."""
    ys = [p[1] for p in poly]
    height = max(ys) - min(ys) + 2.0 * margin_m + GROWN_SLACK_M
    if height <= 2.0 * margin_m + GROWN_SLACK_M or default_m <= 0.0:
        return default_m
    n = max(1, math.ceil(height / default_m - 1e-9))
    return min(default_m, math.ceil(10.0 * height / n) / 10.0)


FENCE_INSET_M = 36.0  # the mapping margin (30 m), the tracking margin (3 m) and a raster cell


def inside_fence(poly: list[Point], area, inset_m: float = FENCE_INSET_M) -> list[Point]:
    """The polygon kept inset_m inside the operating area (a mapping scan maps its region grown
    by the mapping margin: its lanes then need no clipping at the geofence)."""
    poly = band(poly, "x", area.min[0] + inset_m, area.max[0] - inset_m)
    return band(poly, "y", area.min[1] + inset_m, area.max[1] - inset_m)


def _by_pad(scene, uavs: list[str]) -> list[str]:
    """UAVs west to east by their pads (then south to north, then id)."""

    def key(u: str) -> tuple:
        start = scene.uav_start(u) if hasattr(scene, "uav_start") else None
        p = start.position if start is not None else (0.0, 0.0, 0.0)
        return (round(p[0], 3), round(p[1], 3), u)

    return sorted(uavs, key=key)


def form_teams(
    kb, scene, map_altitude_m: float, relay_altitude_m: float
) -> tuple[list[Team], list[str]]:
    """The teams for the KB's fleet, and the relays left on the pad; no teams (an empty list)
    when the fleet has one searcher, so the three-UAV forms stay as they are."""
    by_role: dict[str, list[str]] = {"inspector": [], "searcher": [], "relay": []}
    for uid in sorted(kb.fleet):
        spec = kb.fleet[uid]
        wants = {"inspector": "scene", "searcher": "infrared", "relay": "comms"}.get(spec.role)
        if wants and spec.has(wants):
            by_role[spec.role].append(uid)
    searchers = _by_pad(scene, by_role["searcher"])
    n = min(len(by_role["inspector"]), len(by_role["relay"]), len(searchers), MAX_TEAMS)
    if len(searchers) < 2 or n < 1:
        return [], []
    inspectors = _by_pad(scene, by_role["inspector"])[:n]
    relays = _by_pad(scene, by_role["relay"])
    teams, start = [], 0
    for k in range(n):
        size = len(searchers) // n + (1 if k < len(searchers) % n else 0)
        cols = tuple(range(start, start + size))
        teams.append(
            Team(
                inspectors[k],
                tuple(searchers[c] for c in cols),
                relays[k],
                cols,
                k,
                map_altitude_m - LEVEL_STEP_M * k,
                relay_altitude_m if k == 0 else LOW_RELAY_M - LEVEL_STEP_M * (k - 1),
            )
        )
        start += size
    return teams, relays[n:]


@dataclass(frozen=True)
class RelayGroup:
    """One relay and the field UAVs its `relay` action serves (and the stated links bind)."""

    relay: str
    served: tuple[str, ...]
    altitude_m: float
    team: int  # index of the team the group belongs to in the task tree


def relay_groups(teams: list[Team], spare: list[str]) -> list[RelayGroup]:
    """Who each relay serves. One relay per team by default; with a spare relay and two teams of
    two searchers (nine UAVs), a compact pair per relay, west to east: the first team's mapper
    with its western searcher, the two searchers on the teams' shared edge (the spare), the
    second team's mapper with its eastern searcher. A relay serving a mapper and two searchers
    must span a whole band row and the row behind it; pairs of neighbours leave it room."""
    if len(teams) != 2 or not spare or any(len(t.searchers) != 2 for t in teams):
        return [
            RelayGroup(t.relay, (t.inspector, *t.searchers), t.relay_altitude_m, k)
            for k, t in enumerate(teams)
        ]
    west, east = teams
    return [
        RelayGroup(west.relay, (west.inspector, west.searchers[0]), west.relay_altitude_m, 0),
        RelayGroup(spare[0], (west.searchers[1], east.searchers[0]), EDGE_RELAY_M, 1),
        RelayGroup(east.relay, (east.inspector, east.searchers[1]), east.relay_altitude_m, 1),
    ]
