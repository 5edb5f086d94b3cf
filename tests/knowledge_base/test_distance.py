"""The one planar distance module: 3-D inputs read as (x, y), touching with and without a
tolerance, degenerate segments, and the scalar and array forms agreeing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from knowledge_base.distance import (
    closest_point,
    point_polygon_distance,
    point_segment_distance,
    point_segment_distance_array,
    polygon_contains,
    segment_circle_distance,
    segment_polygon_distance,
    segment_segment_distance,
    segments_intersect,
)

SQUARE = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0))
coord = st.floats(-1e3, 1e3, allow_nan=False)
point = st.tuples(coord, coord)


def test_point_segment_distance_cases():
    assert point_segment_distance((5, 3), (0, 0), (10, 0)) == 3.0
    assert point_segment_distance((-3, 4), (0, 0), (10, 0)) == 5.0  # beyond the start
    assert point_segment_distance((13, 4), (0, 0), (10, 0)) == 5.0  # beyond the end
    assert closest_point((5, 3), (0, 0), (10, 0)) == (5.0, 0.0)


def test_three_d_inputs_use_x_and_y_only():
    p3, a3, b3 = np.array([5.0, 3.0, 40.0]), (0.0, 0.0, -7.0), [10.0, 0.0, 99.0]
    assert point_segment_distance(p3, a3, b3) == point_segment_distance((5, 3), (0, 0), (10, 0))
    assert segment_segment_distance(a3, b3, (5.0, -1.0, 2.0), (5.0, 1.0, 3.0)) == 0.0
    assert polygon_contains(SQUARE, (5.0, 5.0, 1e6))


def test_degenerate_segments_are_points():
    assert point_segment_distance((3, 4), (0, 0), (0, 0)) == 5.0
    assert closest_point((3, 4), (1, 1), (1, 1)) == (1.0, 1.0)
    assert segment_segment_distance((0, 0), (0, 0), (3, 4), (3, 4)) == 5.0
    assert segment_segment_distance((0, 0), (0, 0), (-1, 0), (1, 0)) == 0.0
    assert segment_circle_distance((0, 0), (0, 0), (3, 4), 2.0) == 3.0
    xs, ys = np.array([3.0, 0.0]), np.array([4.0, 0.0])
    assert point_segment_distance_array(xs, ys, (0, 0), (0, 0)).tolist() == [5.0, 0.0]


@pytest.mark.parametrize("end", [(0.1, 0.7), (3.0, -2.9), (1e3 / 3, 7.1)])
def test_both_ends_are_exactly_zero(end):
    a = (3.0, 0.1)
    assert point_segment_distance(a, a, end) == 0.0
    assert point_segment_distance(end, a, end) == 0.0


def test_touching_exact_and_with_tolerance():
    # T-junction: an end lies on the other segment, exactly
    assert segments_intersect((5, 0), (5, 5), (0, 0), (10, 0))
    assert segment_segment_distance((5, 0), (5, 5), (0, 0), (10, 0)) == 0.0
    # a hair's gap: apart at tol 0, touching at the regions' 1e-9
    gap = 1e-10
    assert not segments_intersect((5, gap), (5, 5), (0, 0), (10, 0))
    assert segment_segment_distance((5, gap), (5, 5), (0, 0), (10, 0)) == pytest.approx(gap)
    assert segments_intersect((5, gap), (5, 5), (0, 0), (10, 0), tol=1e-9)
    assert segment_segment_distance((5, gap), (5, 5), (0, 0), (10, 0), tol=1e-9) == 0.0
    # end to end, and collinear overlap
    assert segments_intersect((0, 0), (1, 1), (1, 1), (2, 0))
    assert segments_intersect((0, 0), (4, 0), (2, 0), (6, 0))
    assert not segments_intersect((0, 0), (1, 0), (2, 0), (3, 0))


def test_polygon_boundary_belongs_by_tolerance():
    assert polygon_contains(SQUARE, (10.0, 5.0))  # on an edge
    assert polygon_contains(SQUARE, (10.0, 10.0))  # on a vertex
    assert not polygon_contains(SQUARE, (10.0 + 1e-10, 5.0))
    assert polygon_contains(SQUARE, (10.0 + 1e-10, 5.0), tol=1e-9)
    assert point_polygon_distance(SQUARE, (13.0, 14.0)) == 5.0
    assert segment_polygon_distance((-5, 20), (15, 20), SQUARE) == 10.0
    assert segment_polygon_distance((-5, 5), (15, 5), SQUARE) == 0.0  # crosses


@settings(max_examples=200, deadline=None)
@given(point, point, point)
def test_matches_dense_sampling_and_array_form(p, a, b):
    d = point_segment_distance(p, a, b)
    s = np.linspace(0.0, 1.0, 2001)
    sampled = np.hypot(a[0] + s * (b[0] - a[0]) - p[0], a[1] + s * (b[1] - a[1]) - p[1]).min()
    assert d <= sampled + 1e-9
    assert d >= sampled - math.hypot(b[0] - a[0], b[1] - a[1]) / 2000 - 1e-9
    arr = point_segment_distance_array(np.array([p[0]]), np.array([p[1]]), a, b)[0]
    assert arr == pytest.approx(d, rel=1e-12, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(point, point, point, point)
def test_segment_distance_is_symmetric_and_bounded(p, q, a, b):
    d = segment_segment_distance(p, q, a, b)
    assert d == segment_segment_distance(a, b, p, q)
    assert d <= min(point_segment_distance(p, a, b), point_segment_distance(a, p, q))
