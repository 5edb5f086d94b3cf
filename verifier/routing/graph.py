"""A deterministic detour planner: shortest path over the corners of the grown keep-outs that
block the way (a visibility graph), every edge certified by the caller's exact test.

OMPL's sampling planners draw from a process-wide random generator that its new bindings do not
let us reseed per solve, so the same leg could get a different route depending on what ran
before: plans would not be byte-identical. This graph is tried first; OMPL stays the fallback."""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Sequence

from verifier.geometry.keepout import grow

Point2 = tuple[float, float]
EdgeOk = Callable[[Point2, Point2], bool]

CORNER_ROOM_M = 1.0  # corners sit this far outside the exact limit
DISC_SIDES = 16
MAX_ROUNDS = 4


def corners_of_footprint(
    kind: str, cx: float, cy: float, a: float, b: float, yaw: float, grow_m: float
) -> list[Point2]:
    """Points just outside an obstacle footprint grown by grow_m (box corners rounded by a
    circumscribed arc; discs by a circumscribed polygon)."""
    r = grow_m + CORNER_ROOM_M
    out: list[Point2] = []
    if kind == "cylinder":
        rr = (a + r) / math.cos(math.pi / DISC_SIDES)
        return [
            (
                cx + rr * math.cos(2 * math.pi * k / DISC_SIDES),
                cy + rr * math.sin(2 * math.pi * k / DISC_SIDES),
            )
            for k in range(DISC_SIDES)
        ]
    c, s = math.cos(yaw), math.sin(yaw)
    rr = r / math.cos(math.pi / 8)
    for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        base = math.atan2(sy, sx)
        for da in (-math.pi / 4, 0.0, math.pi / 4):
            ang = base + da
            lx, ly = sx * a + rr * math.cos(ang), sy * b + rr * math.sin(ang)
            out.append((cx + c * lx - s * ly, cy + s * lx + c * ly))
    return out


def corners_of_region(region, margin_m: float) -> list[Point2]:
    """Points just outside a 2-D region widened by margin_m."""
    if not hasattr(region, "boundary"):  # a region that only knows its box
        x0, y0, x1, y1 = region.bounds()
        d = (margin_m + CORNER_ROOM_M) * math.sqrt(2.0)
        return [(x0 - d, y0 - d), (x1 + d, y0 - d), (x1 + d, y1 + d), (x0 - d, y1 + d)]
    grown = grow(region, margin_m + CORNER_ROOM_M)
    center = getattr(grown, "center", None)
    radius = getattr(grown, "radius", None)
    if center is not None and radius is not None and not hasattr(grown, "quadrant"):
        rr = radius / math.cos(math.pi / DISC_SIDES)
        return [
            (
                center[0] + rr * math.cos(2 * math.pi * k / DISC_SIDES),
                center[1] + rr * math.sin(2 * math.pi * k / DISC_SIDES),
            )
            for k in range(DISC_SIDES)
        ]
    return [tuple(p) for p in grown.boundary()]


def graph_route(
    start: Point2,
    goal: Point2,
    keepouts: Sequence[tuple[Callable, list[Point2]]],
    point_ok: Callable[[Point2], bool],
    edge_ok: EdgeOk,
) -> list[Point2] | None:
    """`keepouts`: (blocks(a, b) -> bool, corner points) per obstacle or avoided region.
    Starts from the keep-outs that block the straight line, adds those that block tried edges,
    and returns the shortest certified corner path, or None."""
    active: list[int] = [k for k, (blocks, _) in enumerate(keepouts) if blocks(start, goal)]
    for _ in range(MAX_ROUNDS):
        nodes = [start, goal] + sorted(
            {_r(p) for k in active for p in keepouts[k][1] if point_ok(_r(p))}
        )
        path, failed = _dijkstra(nodes, edge_ok)
        if path is not None:
            return path
        more = sorted(
            {
                k
                for k, (blocks, _) in enumerate(keepouts)
                if k not in active and any(blocks(a, b) for a, b in failed)
            }
        )
        if not more:
            return None
        active += more
    return None


def _r(p: Point2) -> Point2:
    return (round(p[0], 3) + 0.0, round(p[1], 3) + 0.0)


def _dijkstra(nodes: list[Point2], edge_ok: EdgeOk):
    """Shortest path from nodes[0] to nodes[1]; edges are checked lazily, once each."""
    dist = {0: 0.0}
    prev: dict[int, int] = {}
    heap = [(0.0, 0)]
    done: set[int] = set()
    failed: list[tuple[Point2, Point2]] = []
    checked: dict[tuple[int, int], bool] = {}
    while heap:
        d, i = heapq.heappop(heap)
        if i in done:
            continue
        done.add(i)
        if i == 1:
            out = [nodes[1]]
            while i != 0:
                i = prev[i]
                out.append(nodes[i])
            return out[::-1], failed
        for j in range(len(nodes)):
            if j in done:
                continue
            nd = d + math.dist(nodes[i], nodes[j])
            if nd >= dist.get(j, math.inf):
                continue
            key = (min(i, j), max(i, j))
            if key not in checked:
                checked[key] = edge_ok(nodes[i], nodes[j])
                if not checked[key] and len(failed) < 64:
                    failed.append((nodes[i], nodes[j]))
            if checked[key]:
                dist[j] = nd
                prev[j] = i
                heapq.heappush(heap, (nd, j))
    return None, failed
