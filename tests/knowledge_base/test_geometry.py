"""Geometry helpers against hand-computed cases: yawed boxes, walls, sectors on their boundaries."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from knowledge_base.geometry import (
    Circle,
    Polygon,
    QuarterDisc,
    Region,
    oriented_rect,
    rect,
    region_gap,
    segment_segment_distance,
)
from knowledge_base.scene import BoxObstacle, CylinderObstacle, WallObstacle

S2 = math.sqrt(2.0)


def test_every_region_satisfies_the_protocol():
    for r in (Circle((0, 0), 1), rect((0, 0), (1, 1)), QuarterDisc((0, 0), 1, "NE")):
        assert isinstance(r, Region)


def test_circle_distance_and_segment_distance():
    c = Circle((10, 0), 5)
    assert c.contains(15, 0) and not c.contains(15.01, 0)
    assert c.distance(20, 0) == pytest.approx(5)
    assert c.distance(10, 0) == 0
    # A segment passing 8 m from the centre: 3 m from the disc.
    assert c.segment_distance((0, 8), (20, 8)) == pytest.approx(3)
    assert c.segment_distance((0, 0), (20, 0)) == 0  # crosses
    assert c.segment_distance((0, 0), (0, 1)) == pytest.approx(5)  # endpoint nearest


def test_box_yawed_45_degrees_is_a_diamond():
    box = BoxObstacle("b", (0, 0), (20, 20), 30, yaw_deg=45)
    fp = box.footprint()
    # Corners at distance 10*sqrt(2) along the axes.
    corners = sorted((round(x, 6), round(y, 6)) for x, y in fp.vertices)
    r = round(10 * S2, 6)
    assert corners == sorted([(r, 0.0), (0.0, r), (-r, 0.0), (0.0, -r)])
    assert fp.contains(14.0, 0) and not fp.contains(14.2, 0)
    assert not fp.contains(10, 10)  # the axis-aligned box's corner is outside the diamond
    # (20, 0) is nearest the corner (14.14, 0).
    assert fp.distance(20, 0) == pytest.approx(20 - 10 * S2)
    # (10, 10) lies on the diamond's edge normal at distance 20/sqrt2 - 10 = 4.142.
    assert fp.distance(10, 10) == pytest.approx(20 / S2 - 10)
    solid = box.solid()
    assert solid.kind == "box" and solid.center == (0, 0, 15)
    assert solid.half_extents == (10, 10, 15) and solid.yaw_rad == pytest.approx(math.pi / 4)
    assert solid.distance(0, 0, 40) == pytest.approx(10)  # above the roof
    assert solid.distance(20, 0, 40) == pytest.approx(math.hypot(20 - 10 * S2, 10))


def test_box_yaw_rotates_counter_clockwise_from_east():
    box = BoxObstacle("b", (100, 50), (40, 10), 20, yaw_deg=90)  # long side now north-south
    fp = box.footprint()
    assert fp.bounds() == pytest.approx((95, 30, 105, 70))


def test_wall_between_two_points():
    wall = WallObstacle("w", (0, 0), (30, 40), thickness_m=2, height_m=10)
    assert wall.length_m == pytest.approx(50)
    fp = wall.footprint()
    assert fp.area() == pytest.approx(100)
    assert fp.contains(15, 20) and fp.contains(0, 0) and fp.contains(30, 40)
    assert not fp.contains(-0.5, -0.5)  # no end cap past the start point
    # A point 5 m off the centre line, at the middle: 4 m from the wall's face.
    nx, ny = -0.8, 0.6
    assert fp.distance(15 + 5 * nx, 20 + 5 * ny) == pytest.approx(4)
    s = wall.solid()
    assert s.center == (15, 20, 5)
    assert s.half_extents == pytest.approx((25, 1, 5))
    assert s.yaw_rad == pytest.approx(math.atan2(40, 30))
    assert np.allclose(s.footprint().vertices, fp.vertices)


def test_cylinder_solid():
    cyl = CylinderObstacle("c", (5, 5), 4, 20)
    s = cyl.solid()
    assert (s.kind, s.center, s.radius, s.half_height) == ("cylinder", (5, 5, 10), 4, 10)
    assert s.height_m == 20
    assert cyl.footprint().distance(15, 5) == pytest.approx(6)


def test_polygon_given_clockwise_is_stored_counter_clockwise():
    p = Polygon(((0, 0), (0, 10), (10, 10), (10, 0)))
    assert p.area() == pytest.approx(100)
    assert p.boundary()[0] == p.boundary()[-1]


def test_polygon_segment_distance():
    sq = rect((0, 0), (10, 10))
    assert sq.segment_distance((-5, 5), (15, 5)) == 0  # crosses, both ends outside
    assert sq.segment_distance((12, -5), (12, 15)) == pytest.approx(2)
    assert sq.segment_distance((13, 14), (20, 20)) == pytest.approx(5)  # to corner (10, 10)
    with pytest.raises(ValueError):
        Polygon(((0, 0), (1, 1), (2, 2)))


def test_segment_segment_distance():
    assert segment_segment_distance((0, 0), (10, 0), (5, 3), (5, 10)) == pytest.approx(3)
    assert segment_segment_distance((0, 0), (10, 0), (5, -3), (5, 10)) == 0


@pytest.mark.parametrize(
    "point, inside",
    [
        ((5, 0), {"NE", "SE"}),  # on the east axis: both eastern quadrants
        ((0, 5), {"NE", "NW"}),
        ((-5, 0), {"NW", "SW"}),
        ((0, -5), {"SW", "SE"}),
        ((0, 0), {"NE", "NW", "SW", "SE"}),  # the centre belongs to all four
        ((3, 4), {"NE"}),
        ((-3, -4), {"SW"}),
        ((10, 0), {"NE", "SE"}),  # on the rim and the axis
        ((10.001, 0), set()),
        ((7.07, 7.07), {"NE"}),
    ],
)
def test_sector_membership_on_boundaries(point, inside):
    got = {q for q in ("NE", "NW", "SW", "SE") if QuarterDisc((0, 0), 10, q).contains(*point)}
    assert got == inside


def test_quarter_disc_distances():
    ne = QuarterDisc((0, 0), 10, "NE")
    assert ne.distance(-3, 5) == pytest.approx(3)  # to the north radius
    assert ne.distance(-3, -4) == pytest.approx(5)  # to the centre corner
    assert ne.distance(12, 16) == pytest.approx(10)  # radially to the arc
    assert ne.distance(13, -4) == pytest.approx(5)  # to the arc's end (10, 0)
    assert ne.bounds() == (0, 0, 10, 10)
    # Segment outside the arc, closest at its interior point (foot of the centre).
    assert ne.segment_distance((20, 0), (0, 20)) == pytest.approx(20 / S2 - 10)
    assert ne.segment_distance((-1, 5), (-1, 8)) == pytest.approx(1)
    assert ne.segment_distance((-5, 5), (5, 5)) == 0  # crosses the radius
    assert ne.segment_distance((-5, -5), (-1, -1)) == pytest.approx(S2)


def test_region_gap():
    assert region_gap(Circle((0, 0), 1), Circle((5, 0), 1)) == pytest.approx(3)
    assert region_gap(rect((0, 0), (1, 1)), Circle((4, 0.5), 1)) == pytest.approx(2)
    assert region_gap(rect((0, 0), (1, 1)), rect((3, 3), (4, 4))) == pytest.approx(2 * S2)
    assert region_gap(rect((0, 0), (4, 4)), rect((1, 1), (2, 2))) == 0  # nested


coords = st.floats(-60, 60, allow_nan=False)
REGIONS = [
    Circle((3, -2), 17),
    oriented_rect((5, 5), 20, 4, 0.7),
    QuarterDisc((0, 0), 30, "SW"),
    Polygon(((0, 0), (30, 0), (30, 30), (15, 10), (0, 30))),  # non-convex
]


@settings(max_examples=150, deadline=None)
@given(x=coords, y=coords)
def test_contains_array_agrees_with_contains(x, y):
    for r in REGIONS:
        assert bool(r.contains_array(np.array([x]), np.array([y]))[0]) == r.contains(x, y)
        assert (r.distance(x, y) == 0) == r.contains(x, y)


@settings(max_examples=50, deadline=None)
@given(x0=coords, y0=coords, x1=coords, y1=coords)
def test_segment_distance_matches_dense_sampling(x0, y0, x1, y1):
    ts = np.linspace(0, 1, 401)
    for r in REGIONS:
        sampled = min(r.distance(x0 + t * (x1 - x0), y0 + t * (y1 - y0)) for t in ts)
        exact = r.segment_distance((x0, y0), (x1, y1))
        step = math.hypot(x1 - x0, y1 - y0) / 400
        assert exact <= sampled + 1e-9
        assert exact >= sampled - step - 1e-9


def test_polygon_contains_array_grid_and_loop_agree_exactly():
    """The edges x points grid and the loop over edges give the same answers, boundary included."""
    import math

    import numpy as np

    import knowledge_base.geometry as G

    rng = np.random.default_rng(3)
    for n in (3, 7, 60):
        verts = tuple(
            (100 * math.cos(2 * math.pi * k / n) * (1 + 0.3 * (k % 2)),
             100 * math.sin(2 * math.pi * k / n) * (1 + 0.3 * (k % 2)))
            for k in range(n)
        )  # fmt: skip
        poly = G.Polygon(verts)
        xs, ys = rng.uniform(-150, 150, 40), rng.uniform(-150, 150, 40)
        xs[:3], ys[:3] = [verts[0][0], 0.0, 130.0], [verts[0][1], 0.0, 0.0]  # vertex, inside, out
        grid = poly._contains_grid(xs, ys)
        loop = poly.contains_array(xs, ys) if len(xs) * n > G._GRID_MAX else None
        if loop is None:
            saved, G._GRID_MAX = G._GRID_MAX, -1
            try:
                loop = poly.contains_array(xs, ys)
            finally:
                G._GRID_MAX = saved
        assert (grid == loop).all()
        assert grid[0] and grid[1] and not grid[2]
