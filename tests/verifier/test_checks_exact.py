"""Exact primitives: segment-solid distances against dense sampling and FCL, quadratics, 2-D."""

from __future__ import annotations

import math

import fcl
import numpy as np
import pytest

from knowledge_base.distance import segment_segment_distance
from knowledge_base.geometry import Circle, Solid, rect
from verifier.geometry.exact import (
    closest_approach,
    linear_violation,
    outside_disc_pieces,
    roots_at_distance,
    segment_clear,
    segment_region_distance,
    segment_solid_distance,
    segments_solid_distance,
    solid_point_distance,
)

BOX = Solid("box", (10.0, 5.0, 16.0), half_extents=(15.0, 10.0, 16.0), yaw_rad=0.3)
CYL = Solid("cylinder", (-5.0, 3.0, 20.0), radius=12.0, half_height=20.0)


def sampled_min(p, q, solid, n=20001):
    s = np.linspace(0.0, 1.0, n)
    pts = np.asarray(p) + s[:, None] * (np.asarray(q) - np.asarray(p))
    return min(solid.distance(*pt) for pt in pts[:: max(1, n // 2001)]), pts


@pytest.mark.parametrize("solid", [BOX, CYL], ids=["box", "cylinder"])
def test_distance_never_above_sampled_and_close_to_it(solid):
    rng = np.random.default_rng(1)
    p = rng.uniform(-60, 60, (300, 3))
    q = rng.uniform(-60, 60, (300, 3))
    d, s = segments_solid_distance(p, q, solid)
    grid = np.linspace(0.0, 1.0, 4001)
    for i in range(len(p)):
        pts = p[i] + grid[:, None] * (q[i] - p[i])
        dense = solid_point_distance(pts, solid).min()
        assert d[i] <= dense + 1e-9  # exact minimum is never above a sampled value
        assert dense - d[i] < 0.05  # and sampling at 4001 points gets within 5 cm of it
        # the reported parameter is where the minimum is
        at = solid_point_distance([p[i] + s[i] * (q[i] - p[i])], solid)[0]
        assert at == pytest.approx(d[i], abs=1e-6)


def test_point_distance_matches_geometry_module():
    rng = np.random.default_rng(2)
    pts = rng.uniform(-50, 50, (200, 3))
    for solid in (BOX, CYL):
        mine = solid_point_distance(pts, solid)
        theirs = [solid.distance(*pt) for pt in pts]
        assert np.allclose(mine, theirs, atol=1e-9)


def _fcl_box(solid):
    hx, hy, hz = solid.half_extents
    c, s = math.cos(solid.yaw_rad / 2), math.sin(solid.yaw_rad / 2)
    tf = fcl.Transform(np.array([c, 0, 0, s]), np.array(solid.center))
    return fcl.CollisionObject(fcl.Box(2 * hx, 2 * hy, 2 * hz), tf)


def _fcl_capsule(p, q, radius):
    p, q = np.asarray(p, float), np.asarray(q, float)
    axis = q - p
    length = float(np.linalg.norm(axis))
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, axis / length)
    w = 1.0 + float(z @ (axis / length))
    quat = np.array([w, *v])
    quat /= np.linalg.norm(quat)
    tf = fcl.Transform(quat, (p + q) / 2)
    return fcl.CollisionObject(fcl.Capsule(radius, length), tf)


def test_box_distance_agrees_with_fcl_capsule():
    rng = np.random.default_rng(3)
    box = _fcl_box(BOX)
    checked = 0
    for _ in range(100):
        p, q = rng.uniform(-80, 80, 3), rng.uniform(-80, 80, 3)
        d, _ = segment_solid_distance(p, q, BOX)
        if d < 2.0:
            continue  # FCL reports penetration depth differently; compare separated pairs
        res = fcl.DistanceResult()
        got = fcl.distance(_fcl_capsule(p, q, 1.0), box, fcl.DistanceRequest(), res)
        assert got + 1.0 == pytest.approx(d, abs=1e-3)
        checked += 1
    assert checked > 50


def test_segment_through_thin_wall_is_caught():
    wall = Solid("box", (0.0, 0.0, 10.0), half_extents=(40.0, 1.0, 10.0), yaw_rad=0.0)
    p, q = (0.0, -500.0, 5.0), (0.0, 500.0, 5.0)  # a long leg straight through a 2 m wall
    d, s = segment_solid_distance(p, q, wall)
    assert d == 0.0 and 0.499 - 1e-9 <= s <= 0.501 + 1e-9
    assert not segment_clear(p, q, wall, 0.1)
    assert segment_clear((0, -500, 30), (0, 500, 30), wall, 9.9)
    assert not segment_clear((0, -500, 30), (0, 500, 30), wall, 10.1)


def test_cylinder_rim_and_side_values():
    # over the top: distance is the vertical gap
    assert segment_solid_distance((-100, 3, 50), (100, 3, 50), CYL)[0] == pytest.approx(10.0)
    # beside it at mid height: radial gap
    assert segment_solid_distance((-100, 30, 20), (100, 30, 20), CYL)[0] == pytest.approx(15.0)
    # near the rim: hypot of both gaps (segment at 3 m over the top, 4 m out)
    d, _ = segment_solid_distance((-5 + 16, -100, 43), (-5 + 16, 100, 43), CYL)
    assert d == pytest.approx(5.0, abs=1e-9)


def test_quadratic_helpers():
    d, s = closest_approach(np.array([[-10.0, 5.0, 0.0]]), np.array([[20.0, 0.0, 0.0]]))
    assert d[0] == pytest.approx(5.0) and s[0] == pytest.approx(0.5)
    r = roots_at_distance(np.array([-10.0, 0.0]), np.array([20.0, 0.0]), 5.0)
    assert r == pytest.approx((0.25, 0.75))
    assert roots_at_distance(np.array([-10.0, 9.0]), np.array([20.0, 0.0]), 5.0) is None
    assert linear_violation(70, 50, ">=", 60) == pytest.approx((0.5, 1.0))
    assert linear_violation(70, 80, ">=", 60) is None
    assert linear_violation(100, 130, "<=", 120) == pytest.approx((2 / 3, 1.0))
    pieces = outside_disc_pieces((-100, 0), (100, 0), (0, 0), 50)
    assert np.allclose(pieces, [(0.0, 0.25), (0.75, 1.0)])
    assert outside_disc_pieces((0, 0), (10, 0), (0, 0), 50) == []


def test_2d_helpers():
    assert segment_segment_distance((0, 0), (10, 0), (5, -1), (5, 1)) == 0.0
    assert segment_segment_distance((0, 0), (10, 0), (12, 3), (15, 3)) == pytest.approx(
        math.hypot(2, 3)
    )
    sq = rect((0, 0), (10, 10))
    assert segment_region_distance((-5, 20), (15, 20), sq) == pytest.approx(10.0)
    assert segment_region_distance((-5, 5), (15, 5), sq) == 0.0
    assert segment_region_distance((-5, 20), (15, 20), Circle((5, 5), 5)) == pytest.approx(10.0)
