"""Time parameterisation: flyability invariants, trapezoid durations, corners, the checker."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from verifier.lowering import kinematics as K
from verifier.lowering.kinematics import (
    FlightLimits,
    KinematicsError,
    flyable_violations,
    time_polyline,
)

LIM = FlightLimits()
V = LIM.cruise_mps * K._SPEED_MARGIN  # the speed the generator targets
A = LIM.accel_mps2 * K._ACCEL_MARGIN


def _velocities(timed):
    ts = np.array([t for t, _ in timed])
    ps = np.array([p for _, p in timed])
    return np.diff(ps, axis=0) / np.diff(ts)[:, None]


def test_straight_leg_matches_trapezoid():
    timed = time_polyline([(0, 0, 100), (1000, 0, 100)])
    assert timed[0] == (0.0, (0.0, 0.0, 100.0))
    assert timed[-1][1] == (1000.0, 0.0, 100.0)
    assert timed[-1][0] == pytest.approx(1000 / V + V / A, abs=0.01)
    assert not flyable_violations(timed, check_accel=True, tol=0.02)


def test_short_leg_matches_triangle_profile():
    timed = time_polyline([(0, 0, 50), (10, 0, 50)])
    assert timed[-1][0] == pytest.approx(2 * math.sqrt(10 / A), abs=0.01)


def test_climb_and_descent_rates():
    up = time_polyline([(0, 0, 0), (0, 0, 100)], t0_s=5.0)
    v_up = LIM.climb_mps * K._SPEED_MARGIN
    assert up[0][0] == 5.0
    assert up[-1][0] - 5.0 == pytest.approx(100 / v_up + v_up / A, abs=0.01)
    down = time_polyline([(0, 0, 100), (0, 0, 0)])
    v_dn = LIM.descent_mps * K._SPEED_MARGIN
    assert down[-1][0] == pytest.approx(100 / v_dn + v_dn / A, abs=0.01)


def test_mixed_segment_respects_both_limits():
    timed = time_polyline([(0, 0, 0), (300, 0, 100)])
    vel = _velocities(timed)
    assert np.max(vel[:, 2]) <= LIM.climb_mps + 1e-3
    assert np.max(np.hypot(vel[:, 0], vel[:, 1])) <= LIM.cruise_mps + 1e-3
    # climb-limited: the vertical rate reaches (nearly) 3 m/s, horizontal stays at 9 m/s
    assert np.max(vel[:, 2]) > 0.99 * LIM.climb_mps


def test_sharp_corner_slows_down_and_gentle_arc_keeps_speed():
    corner = time_polyline([(0, 0, 30), (200, 0, 30), (200, 200, 30)])
    vel = _velocities(corner)
    ts = [t for t, _ in corner]
    k = [p for _, p in corner].index((200.0, 0.0, 30.0))
    jump = np.linalg.norm(vel[k] - vel[k - 1])
    assert jump <= LIM.dv_max_mps
    assert np.linalg.norm(vel[k]) <= LIM.dv_max_mps / math.sqrt(2) + 1e-3
    assert not flyable_violations(corner)
    arc = [
        (300 * math.cos(math.radians(a)), 300 * math.sin(math.radians(a)), 30)
        for a in np.arange(0, 181, 2.0)
    ]
    timed = time_polyline(arc)
    speeds = np.linalg.norm(_velocities(timed), axis=1)
    assert np.median(speeds) == pytest.approx(V, rel=1e-3)  # sqrt(a R) > cruise here
    assert not flyable_violations(timed)
    assert ts == sorted(ts)


def test_arc_interior_respects_acceleration():
    radius = 27.0
    arc = [
        (radius * math.sin(a), radius - radius * math.cos(a), 30)
        for a in np.linspace(0, math.pi, 19)
    ]
    timed = time_polyline(arc)
    vel = _velocities(timed)
    dts = np.diff([t for t, _ in timed])
    speeds = np.linalg.norm(vel, axis=1)
    assert np.max(speeds) <= math.sqrt(LIM.accel_mps2 * radius) * 1.05  # centripetal limit
    mid = slice(len(vel) // 3, 2 * len(vel) // 3)
    jumps = np.linalg.norm(np.diff(vel[mid], axis=0), axis=1)
    allowed = LIM.accel_mps2 * (dts[mid][:-1] + dts[mid][1:]) / 2
    assert np.all(jumps <= allowed + 1e-2)


def test_chaining_with_end_speed():
    timed = time_polyline([(0, 0, 50), (500, 0, 50)], v_end=V)
    vel = _velocities(timed)
    assert np.linalg.norm(vel[-1]) == pytest.approx(V, rel=1e-3)
    assert not flyable_violations(timed, end_at_rest=False)
    assert flyable_violations(timed, end_at_rest=True)
    nxt = time_polyline([(500, 0, 50), (900, 0, 50)], t0_s=timed[-1][0], v_start=V)
    joined = timed + nxt[1:]
    assert not flyable_violations(joined)


def test_speed_cap_and_edges_labels():
    timed, edges = time_polyline(
        [(0, 0, 30), (100, 0, 30), (100, 100, 30)], speed_mps=4.0, with_edges=True
    )
    assert np.max(np.linalg.norm(_velocities(timed), axis=1)) <= 4.0
    assert len(edges) == len(timed) - 1 and edges[0] == 0 and edges[-1] == 1
    assert edges == sorted(edges)


def test_checker_finds_each_kind():
    wps = [
        (0.0, (0, 0, 0)),
        (1.0, (1.5, 0, 0)),
        (2.0, (20, 0, 0)),
        (2.0, (21, 0, 0)),
        (3.0, (21, 0, 4)),
        (4.0, (21, 0, 1)),
        (5.0, (21, 0, 1)),
    ]
    kinds = {v.kind for v in flyable_violations(wps)}
    assert {"horizontal_speed", "dv", "time_order", "climb", "descent"} <= kinds
    assert flyable_violations([(0.0, (0, 0, 0)), (2.0, (5, 0, 0))])  # 2.5 m/s from rest
    assert not flyable_violations([(0.0, (0, 0, 0)), (2.0, (1, 0, 0)), (3.0, (1, 0, 0))])
    assert str(flyable_violations(wps)[0])


def test_bad_input_is_a_clear_error():
    with pytest.raises(KinematicsError, match=r"points_3d\[1\]"):
        time_polyline([(0, 0, 0), (float("nan"), 0, 0)])
    with pytest.raises(KinematicsError, match="shape"):
        time_polyline([(0, 0), (1, 1)])
    with pytest.raises(KinematicsError, match="v_start"):
        time_polyline([(0, 0, 0), (1, 0, 0)], v_start=-1.0)
    with pytest.raises(KinematicsError, match="cruise_mps"):
        FlightLimits(cruise_mps=12.0)
    assert time_polyline([(1, 2, 3), (1, 2, 3)], t0_s=4.0) == [(4.0, (1.0, 2.0, 3.0))]


def _lawnmower_points(radius=500.0, alt=30.0, spacing=54.0):
    pts = []
    n = 20
    for i in range(n):
        y = -radius + spacing / 2 + i * spacing
        half = math.sqrt(max(radius * radius - y * y, 0.0)) + 10
        xs = np.linspace(-half, half, 60)
        if i % 2:
            xs = xs[::-1]
        pts.extend((float(x), y, alt) for x in xs)
        sgn = 1.0 if i % 2 == 0 else -1.0
        for k in range(1, 36):
            a = math.pi * k / 36
            pts.append(
                (
                    sgn * (half + spacing / 2 * math.sin(a)),
                    y + spacing / 2 - spacing / 2 * math.cos(a),
                    alt,
                )
            )
    return pts


def test_lawnmower_is_fast_flyable_and_deterministic():
    pts = _lawnmower_points()
    assert len(pts) >= 1800
    t0 = time.perf_counter()
    a = time_polyline(pts)
    elapsed = time.perf_counter() - t0
    assert elapsed < 1.0  # typically ~60 ms; generous for a shared machine
    assert not flyable_violations(a)
    assert a == time_polyline(pts)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-300, 300), st.floats(-300, 300), st.floats(0, 120)),
        min_size=2,
        max_size=12,
    ),
    st.sampled_from([None, 3.0, 7.0]),
)
@example([(0.0, 0.0, 0.0), (0.0, 0.0, 5.03125)], None)  # 1 ms rounding lifted a climb to 3.013 m/s
def test_random_polylines_are_flyable(points, speed):
    timed = time_polyline(points, speed_mps=speed)
    assert not flyable_violations(timed)
    ts = [t for t, _ in timed]
    assert all(b > a for a, b in zip(ts[:-1], ts[1:], strict=True))
    # every input vertex is on the output, in order
    out = [p for _, p in timed]
    j = 0
    for p in points:
        q = tuple(round(c, 3) + 0.0 for c in p)
        while j < len(out) and max(abs(out[j][i] - q[i]) for i in range(3)) > 2e-3:
            j += 1
        assert j < len(out), p
