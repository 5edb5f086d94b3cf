"""Routes at a fixed altitude: fast path, OMPL detours certified exactly, determinism, failures."""

from __future__ import annotations

import math
import random
from types import SimpleNamespace

import pytest

from knowledge_base.distance import point_segment_distance
from verifier.geometry.solids import footprint_of, planar_distance, segment_distance_3d
from verifier.routing.router import route, route_length_m

BOUNDS = (-1000.0, -1000.0, 1000.0, 1000.0)
CLEAR = 8.5  # 5 m clearance + 0.5 m airframe + 3 m tracking


class Disc:
    """A minimal Region (circle) for avoid lists."""

    def __init__(self, center, radius):
        self.center, self.radius = center, radius

    def segment_distance(self, p, q):
        return max(0.0, point_segment_distance(self.center, p, q) - self.radius)

    def bounds(self):
        (x, y), r = self.center, self.radius
        return (x - r, y - r, x + r, y + r)


def box(cx, cy, hx, hy, h, yaw=0.0):
    return SimpleNamespace(
        kind="box", center=(cx, cy, h / 2), half_extents=(hx, hy, h / 2), yaw_rad=yaw
    )


def cyl(cx, cy, r, h):
    return SimpleNamespace(
        kind="cylinder", center=(cx, cy, h / 2), radius=r, half_height=h / 2, yaw_rad=0.0
    )


OBSTACLES = [box(300, 0, 20, 80, 40, 0.3), cyl(500, 30, 12, 45)]
AVOID = [(Disc((650, 0), 50), 3.0)]


def assert_certified(points, altitude_m, obstacles, avoid, clearance_m, bounds):
    """Independent re-check of every edge (exact distances), as the checker would do."""
    fps = [footprint_of(s, k) for k, s in enumerate(obstacles)]
    for a, b in zip(points, points[1:], strict=False):
        for p in (a, b):
            assert bounds[0] <= p[0] <= bounds[2] and bounds[1] <= p[1] <= bounds[3]
            assert p == (round(p[0], 3), round(p[1], 3))
        for fp in fps:
            assert segment_distance_3d(fp, a, b, altitude_m) >= clearance_m
        for region, margin_m in avoid:
            assert region.segment_distance(a, b) >= margin_m


def test_straight_line_is_the_fast_path():
    r = route((0, 0), (800, 0), 70, OBSTACLES, [], CLEAR, BOUNDS)
    assert r.fast_path and r.points == ((0.0, 0.0), (800.0, 0.0)) and r.attempts == 0


def test_low_leg_is_routed_and_every_edge_certified():
    r = route((0, 0), (800, 0), 30, OBSTACLES, AVOID, CLEAR, BOUNDS, seed=1)
    assert r.points is not None and not r.fast_path and "corner graph" in r.reason
    assert r.points[0] == (0.0, 0.0) and r.points[-1] == (800.0, 0.0)
    assert_certified(r.points, 30, OBSTACLES, AVOID, CLEAR, BOUNDS)
    assert 800 < route_length_m(r.points) < 1200


def test_same_inputs_same_points_and_seed_matters_only_through_ompl():
    a = route((0, 0), (800, 0), 30, OBSTACLES, AVOID, CLEAR, BOUNDS, seed=3)
    b = route((0, 0), (800, 0), 30, OBSTACLES, AVOID, CLEAR, BOUNDS, seed=3)
    assert a == b


def test_obstacle_matters_only_where_top_plus_clearance_exceeds_altitude():
    wall = [box(400, 0, 2, 900, 40)]
    assert route((0, 0), (800, 0), 48.6, wall, [], CLEAR, BOUNDS).fast_path
    r = route((0, 0), (800, 0), 48.4, wall, [], CLEAR, BOUNDS)
    assert r.points is not None and len(r.points) > 2
    assert_certified(r.points, 48.4, wall, [], CLEAR, BOUNDS)


def test_goal_inside_avoided_region_is_reported():
    r = route((0, 0), (650, 0), 30, [], AVOID, CLEAR, BOUNDS)
    assert r.points is None and "goal" in r.reason and "avoided region #0" in r.reason


def test_blocked_geofence_gives_none_with_reason():
    wall = [box(0, 0, 5, 400, 40)]  # spans the whole (narrow) geofence
    r = route((-100, 0), (100, 0), 30, wall, [], CLEAR, (-300, -300, 300, 300), seed=2)
    assert r.points is None and "no route" in r.reason and r.attempts == 4


def test_bad_bounds_and_solids_raise_clear_errors():
    with pytest.raises(ValueError, match="bounds"):
        route((0, 0), (1, 1), 30, [], [], CLEAR, (0, 0, -1, 1))
    with pytest.raises(ValueError, match=r"obstacles\[0\]"):
        route(
            (0, 0), (1, 1), 30, [SimpleNamespace(kind="cone", center=(0, 0, 1))], [], CLEAR, BOUNDS
        )


def _sampled_distance(fp, a, b, n=400):
    best = math.inf
    c, s = math.cos(fp.yaw_rad), math.sin(fp.yaw_rad)
    for i in range(n + 1):
        t = i / n
        x, y = a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])
        if fp.kind == "cylinder":
            d = max(0.0, math.hypot(x - fp.cx, y - fp.cy) - fp.a)
        else:
            lx, ly = c * (x - fp.cx) + s * (y - fp.cy), -s * (x - fp.cx) + c * (y - fp.cy)
            d = math.hypot(max(abs(lx) - fp.a, 0), max(abs(ly) - fp.b, 0))
        best = min(best, d)
    return best


def test_planar_distance_matches_dense_sampling():
    rng = random.Random(7)
    for _ in range(300):
        solid = (box(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(1, 20), rng.uniform(1, 20), 30,
                     rng.uniform(-3, 3)) if rng.random() < 0.6 else cyl(rng.uniform(-50, 50), 0, rng.uniform(1, 15), 30))  # fmt: skip
        fp = footprint_of(solid, 0)
        a = (rng.uniform(-100, 100), rng.uniform(-100, 100))
        b = (rng.uniform(-100, 100), rng.uniform(-100, 100))
        exact = planar_distance(fp, a, b)
        sampled = _sampled_distance(fp, a, b)
        assert exact <= sampled + 1e-9  # exact is a true minimum, never above a sample
        assert sampled - exact < 0.6  # and samples 0.5 m apart come close to it


def test_own_exact_distance_agrees_with_verifier_exact():
    exact = pytest.importorskip("verifier.geometry.exact")
    geometry = pytest.importorskip("knowledge_base.geometry")
    rng = random.Random(11)
    for _ in range(200):
        h = rng.uniform(10, 45)
        if rng.random() < 0.5:
            solid = geometry.Solid("box", (rng.uniform(-30, 30), rng.uniform(-30, 30), h / 2),
                                   half_extents=(rng.uniform(1, 20), rng.uniform(1, 20), h / 2),
                                   yaw_rad=rng.uniform(-3, 3))  # fmt: skip
        else:
            solid = geometry.Solid("cylinder", (rng.uniform(-30, 30), 0.0, h / 2),
                                   radius=rng.uniform(2, 15), half_height=h / 2)  # fmt: skip
        alt = rng.uniform(5, 70)
        a = (rng.uniform(-100, 100), rng.uniform(-100, 100))
        b = (rng.uniform(-100, 100), rng.uniform(-100, 100))
        ours = segment_distance_3d(footprint_of(solid, 0), a, b, alt)
        theirs = exact.segment_solid_distance((*a, alt), (*b, alt), solid)[0]
        assert ours == pytest.approx(theirs, abs=1e-6)


def test_route_does_not_depend_on_what_was_planned_before(monkeypatch):
    """The corner graph is deterministic whatever OMPL solved earlier in the process."""
    first = route((0, 0), (800, 0), 30, OBSTACLES, AVOID, CLEAR, BOUNDS)
    import verifier.routing.router as routing

    with monkeypatch.context() as m:  # an OMPL solve in between moves its global generator
        m.setattr(routing, "_graph_path", lambda *a: None)
        assert route((0, 10), (800, 10), 30, OBSTACLES, AVOID, CLEAR, BOUNDS).attempts >= 1
    assert route((0, 0), (800, 0), 30, OBSTACLES, AVOID, CLEAR, BOUNDS) == first


def test_ompl_is_the_fallback_and_is_certified(monkeypatch):
    import verifier.routing.router as routing

    monkeypatch.setattr(routing, "_graph_path", lambda *a: None)
    r = route((0, 0), (800, 0), 30, OBSTACLES, AVOID, CLEAR, BOUNDS, seed=1)
    assert r.points is not None and r.attempts >= 1
    assert_certified(r.points, 30, OBSTACLES, AVOID, CLEAR, BOUNDS)


def _ompl_paths_script(first_seed: int | None) -> str:
    """Python source: (optionally) one OMPL solve, then the one under test; prints its raw path
    (before any shortcut, which could hide a different solve)."""
    warm = (
        ""
        if first_seed is None
        else f"router._ompl_paths(prob, (-90, 10), (90, -5), {first_seed})\n"
    )
    return (
        "from tests.verifier.test_routing_route import Disc\n"
        "from verifier.routing import router\n"
        "prob = router._Problem(50.0, (), ((Disc((0, 0), 50), 5.0, '#0'),), 3.0, (-200, -200, 200, 200))\n"
        f"{warm}"
        "print(router._ompl_paths(prob, (-100, 0), (100, 0), 0)[-1])\n"
    )


def test_ompl_solve_is_the_same_in_fresh_processes_and_after_other_solves():
    """OMPL seeds every object from one process-wide stream when it is built: the first solve of a
    process was seeded by the clock, and later ones by whatever was solved before. Both made the
    same in-flight refinement give different plans in different runs."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]

    def raw_path(first_seed):
        out = subprocess.run([sys.executable, "-c", _ompl_paths_script(first_seed)], cwd=root,
                             capture_output=True, text=True, check=True)  # fmt: skip
        return out.stdout.strip().splitlines()[-1]

    fresh = {raw_path(None) for _ in range(2)}
    warmed = {raw_path(s) for s in (5, 11)}
    assert len(fresh) == 1 and fresh == warmed and "(100.0, 0.0)" in fresh.pop()
