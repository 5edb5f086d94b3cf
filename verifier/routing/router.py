"""Routes at a fixed altitude around obstacle solids and avoided regions (OMPL), every edge
certified exactly before it is returned."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from verifier.geometry.exact import segment_clear
from verifier.geometry.solids import Footprint, Point2, footprint_of, segment_distance_3d
from verifier.routing.graph import corners_of_footprint, corners_of_region, graph_route

log = logging.getLogger(__name__)

PLAN_INFLATION_M = 0.05  # planning keeps this much extra room, so 1 mm rounding still certifies
MAX_ATTEMPTS = 4  # OMPL solves with seeds seed, seed+1, ... before giving up
PLANNER_BUDGET = 4000  # termination-condition polls per solve (a count, never wall-clock)
SIMPLIFY_BUDGET = 400
EXTERNAL_CHECK_BAND_M = 5.0  # verifier.geometry.exact re-checks every solid this close to an edge
DENSIFY_MIN_STEP_M = 10.0  # shortcut candidates along the planner's path
DENSIFY_MAX_POINTS = 200


@dataclass(frozen=True, slots=True)
class RouteResult:
    """A certified polyline (start first, goal last, 1 mm precision) or None and the reason."""

    points: tuple[Point2, ...] | None
    reason: str = ""
    fast_path: bool = False  # the straight line certified, no OMPL call
    attempts: int = 0  # OMPL solves made


@dataclass(frozen=True, slots=True)
class _Problem:
    altitude_m: float
    footprints: tuple[Footprint, ...]
    avoid: tuple[tuple[Any, float, str], ...]  # (region, margin_m, name)
    clearance_m: float
    bounds: tuple[float, float, float, float]


def _round_point(p: Sequence[float]) -> Point2:
    x, y = round(float(p[0]), 3), round(float(p[1]), 3)
    return (x + 0.0, y + 0.0)


def _in_bounds(prob: _Problem, p: Point2) -> bool:
    xmin, ymin, xmax, ymax = prob.bounds
    return xmin <= p[0] <= xmax and ymin <= p[1] <= ymax


def _edge_problem(prob: _Problem, a: Point2, b: Point2, extra_m: float) -> str | None:
    """None if edge ab keeps every distance (plus extra_m); else what it violates."""
    if not (_in_bounds(prob, a) and _in_bounds(prob, b)):
        return "the geofence"
    need = prob.clearance_m + extra_m
    for fp in prob.footprints:
        if segment_distance_3d(fp, a, b, prob.altitude_m) < need:
            return f"obstacle {fp.name}"
    for region, margin_m, name in prob.avoid:
        d = region.segment_distance(a, b)
        if d < margin_m + extra_m or d <= 0.0:  # margin 0: crossing is still entering
            return f"avoided region {name}"
    return None


def _external_clear(prob: _Problem, solids: Sequence[Any], a: Point2, b: Point2) -> bool:
    """The exact checker of verifier.geometry.exact: a second, independent opinion."""
    z = prob.altitude_m
    pa, pb = (a[0], a[1], z), (b[0], b[1], z)
    near = prob.clearance_m + EXTERNAL_CHECK_BAND_M
    return all(
        segment_clear(pa, pb, s, prob.clearance_m)
        for s, fp in zip(solids, prob.footprints, strict=True)
        if segment_distance_3d(fp, a, b, z) < near  # far solids: our own exact test suffices
    )


def _certify(prob: _Problem, solids: Sequence[Any], pts: Sequence[Point2]) -> str | None:
    for a, b in zip(pts, pts[1:], strict=False):
        what = _edge_problem(prob, a, b, 0.0)
        if what is None and not _external_clear(prob, solids, a, b):
            what = "an obstacle (exact checker)"
        if what is not None:
            return f"edge {a} -> {b} violates {what}"
    return None


def _densify(pts: Sequence[Point2], step_m: float) -> list[Point2]:
    """Insert points along each edge, at most step_m apart (more shortcut candidates)."""
    out = [pts[0]]
    for a, b in zip(pts, pts[1:], strict=False):
        n = max(1, math.ceil(math.dist(a, b) / step_m))
        out.extend(
            (a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n) for k in range(1, n + 1)
        )
    return out


def _shortcut(prob: _Problem, pts: Sequence[Point2]) -> list[Point2]:
    """Greedy, deterministic: from each kept point jump to the farthest point it sees clearly.
    Points in between lie on edges that were already clear, so the result is clear too."""
    length = sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))
    pts = _densify(pts, max(DENSIFY_MIN_STEP_M, length / DENSIFY_MAX_POINTS))
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and _edge_problem(prob, pts[i], pts[j], PLAN_INFLATION_M) is not None:
            j -= 1
        out.append(pts[j])
        i = j
    return out


def _point_ok(prob: _Problem, p: Point2) -> bool:
    return _edge_problem(prob, p, p, 0.0) is None


def _graph_path(prob: _Problem, solids: Sequence[Any], start: Point2, goal: Point2):
    """The deterministic corner-graph route (verifier.routing.graph), edges certified exactly."""
    grow = prob.clearance_m + PLAN_INFLATION_M
    keepouts = []
    for fp in prob.footprints:
        corners = corners_of_footprint(fp.kind, fp.cx, fp.cy, fp.a, fp.b, fp.yaw_rad, grow)
        keepouts.append(
            (lambda a, b, fp=fp: segment_distance_3d(fp, a, b, prob.altitude_m) < grow, corners)
        )
    for region, margin_m, _name in prob.avoid:
        corners = corners_of_region(region, margin_m + PLAN_INFLATION_M)
        keepouts.append(
            (
                lambda a, b, r=region, m=margin_m: r.segment_distance(a, b) < m + PLAN_INFLATION_M,
                corners,
            )
        )

    def edge_ok(a: Point2, b: Point2) -> bool:
        return _edge_problem(prob, a, b, PLAN_INFLATION_M) is None

    return graph_route(start, goal, keepouts, lambda p: _point_ok(prob, p), edge_ok)


def _ompl_paths(prob: _Problem, start: Point2, goal: Point2, seed: int) -> list[list[Point2]]:
    """One seeded RRTConnect solve; returns [simplified, raw] paths, or [] if none found."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    # Before any OMPL object exists: each one draws its random seed from this stream when it is
    # built, so seeding later would leave the solve depending on earlier solves in the process.
    ou.RNG.setSeed(int(seed) + 1)  # OMPL maps seed 0 to 1
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    xmin, ymin, xmax, ymax = prob.bounds
    bounds.setLow(0, xmin)
    bounds.setLow(1, ymin)
    bounds.setHigh(0, xmax)
    bounds.setHigh(1, ymax)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    si = setup.getSpaceInformation()

    def valid(s: Any) -> bool:
        return _point_ok(prob, (s[0], s[1]))

    class ExactMotion(ob.MotionValidator):
        def checkMotion(self, s1: Any, s2: Any, *rest: Any) -> bool:  # noqa: N802 (OMPL name)
            return _edge_problem(prob, (s1[0], s1[1]), (s2[0], s2[1]), PLAN_INFLATION_M) is None

    motion = ExactMotion(si)
    setup.setStateValidityChecker(valid)
    si.setMotionValidator(motion)
    s, g = space.allocState(), space.allocState()
    s[0], s[1], g[0], g[1] = start[0], start[1], goal[0], goal[1]
    setup.setStartAndGoalStates(s, g)
    setup.setPlanner(og.RRTConnect(si))
    if not setup.solve(_counting_ptc(ob, PLANNER_BUDGET)) or not setup.haveExactSolutionPath():
        return []
    path = setup.getSolutionPath()
    raw = [(st[0], st[1]) for st in path.getStates()]
    og.PathSimplifier(si).simplify(path, _counting_ptc(ob, SIMPLIFY_BUDGET))
    simplified = [(st[0], st[1]) for st in path.getStates()]
    return [simplified, raw]


def _counting_ptc(ob: Any, budget: int) -> Any:
    calls = [0]

    def done() -> bool:
        calls[0] += 1
        return calls[0] > budget

    return ob.PlannerTerminationCondition(done)


def _finish(prob: _Problem, solids: Sequence[Any], pts: Sequence[Point2]) -> tuple | None:
    short = _shortcut(prob, list(pts))
    rounded: list[Point2] = []
    for p in short:
        q = _round_point(p)
        if not rounded or q != rounded[-1]:
            rounded.append(q)
    if len(rounded) == 1:
        rounded.append(rounded[0])
    problem = _certify(prob, solids, rounded)
    if problem is not None:
        log.debug("route candidate rejected: %s", problem)
        return None
    return tuple(rounded)


def route(
    start_xy: Sequence[float],
    goal_xy: Sequence[float],
    altitude_m: float,
    obstacles: Sequence[Any],
    avoid: Sequence[tuple[Any, float]],
    clearance_m: float,
    bounds: Sequence[float],
    seed: int = 0,
) -> RouteResult:
    """Plan a polyline from start to goal at altitude_m.

    It keeps `clearance_m` (3-D) from every obstacle solid (only solids whose top + clearance
    exceed the altitude can matter), stays `margin` outside every avoided region and inside
    `bounds` = (xmin, ymin, xmax, ymax). The straight line is tried first; otherwise seeded
    RRTConnect solves (bounded by counts) are simplified and every edge certified exactly.
    Same inputs give the same points. No certified route: points None with the reason.
    """
    start, goal = _round_point(start_xy), _round_point(goal_xy)
    if len(bounds) != 4 or not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
        raise ValueError(
            f"bounds: expected (xmin, ymin, xmax, ymax) with min < max, got {bounds!r}"
        )
    if clearance_m < 0:
        raise ValueError(f"clearance_m: expected >= 0, got {clearance_m}")
    fps = [footprint_of(s, k) for k, s in enumerate(obstacles)]
    keep = [k for k, f in enumerate(fps) if f.top_m + clearance_m > altitude_m]
    prob = _Problem(
        float(altitude_m),
        tuple(fps[k] for k in keep),
        tuple((r, float(m), f"#{k}") for k, (r, m) in enumerate(avoid)),
        float(clearance_m),
        tuple(float(b) for b in bounds),  # type: ignore[arg-type]
    )
    solids = [obstacles[k] for k in keep]
    for label, p in (("start", start), ("goal", goal)):
        what = _edge_problem(prob, p, p, 0.0)
        if what is not None:
            return RouteResult(None, f"{label} {p} at {altitude_m:g} m violates {what}")
    if _certify(prob, solids, [start, goal]) is None:
        return RouteResult((start, goal), "straight line", fast_path=True)
    graph = _graph_path(prob, solids, start, goal)
    if graph is not None:
        pts = _finish(prob, solids, graph)
        if pts is not None:
            return RouteResult(pts, f"routed on the corner graph ({len(pts) - 1} edges)")
    for attempt in range(MAX_ATTEMPTS):
        for candidate in _ompl_paths(prob, start, goal, seed + attempt):
            candidate[0], candidate[-1] = start, goal
            pts = _finish(prob, solids, candidate)
            if pts is not None:
                return RouteResult(pts, f"routed ({len(pts) - 1} edges)", attempts=attempt + 1)
    return RouteResult(
        None,
        f"no route from {start} to {goal} at {altitude_m:g} m within the geofence "
        f"(after {MAX_ATTEMPTS} bounded planner attempts)",
        attempts=MAX_ATTEMPTS,
    )


def route_length_m(points: Sequence[Point2]) -> float:
    """Length of a polyline in metres."""
    return sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False))
