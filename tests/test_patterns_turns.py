"""Lawnmower turns (verifier.scan_turns): tangent arc-line-arc shapes inside a tight fence,
coverage kept, flyable, and faster than the equalised-semicircle layout they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from knowledge_base.geometry import Circle, rect
from verifier import scan_turns
from verifier.keepout import Intersection
from verifier.kinematics import flyable_violations, time_polyline
from verifier.patterns import coverage_fraction, scan_paths

ALT = 30.0
REGION = Circle((0.0, 0.0), 300.0)
# The lowering's fence for a low scan: the region grown by the mapping margin less the
# tracking margin and a raster cell (30 - 3 - 3 m): lanes reach past the region, turns are tight.
TIGHT = Circle((0.0, 0.0), 324.0)
# Measured with the layout before scan_turns (lane ends equalised, semicircle turns, straight
# diagonal connectors where the fence clipped them): the first candidate flew 787.3 s.
BEFORE_TIGHT_S = 787.3


def _timed(cand):
    return time_polyline([(x, y, ALT) for x, y in cand.points])


def _dense(points, step=0.5):
    pts = np.asarray(points, dtype=float)
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, math.ceil(np.linalg.norm(b - a) / step))
        out.append(a + (np.arange(1, n + 1)[:, None] / n) * (b - a))
    return np.vstack(out)


def _speeds(timed):
    ts = np.array([t for t, _ in timed])
    ps = np.array([p for _, p in timed])
    return np.linalg.norm(np.diff(ps, axis=0), axis=1) / np.diff(ts), ts


@pytest.fixture(scope="module")
def tight_cands():
    return scan_paths(REGION, "lawnmower", ALT, geofence=TIGHT, directions_deg=(0.0, 45.0))


def test_turns_stay_inside_a_tight_fence(tight_cands):
    for cand in tight_cands:
        d = _dense(cand.points)
        assert np.all(TIGHT.contains_array(d[:, 0], d[:, 1])), cand.label


def test_coverage_kept_with_tight_fence(tight_cands):
    for cand in tight_cands[::4]:
        assert coverage_fraction(REGION, cand.points, ALT) >= 0.995, cand.label


def test_tight_scan_is_flyable_and_faster_than_before(tight_cands):
    cand = tight_cands[0]
    timed = _timed(cand)
    assert not flyable_violations(timed)
    assert timed[-1][0] < BEFORE_TIGHT_S - 30.0  # measured 744.8 s


def test_free_turns_keep_semicircle_speed():
    cand = scan_paths(REGION, "lawnmower", ALT)[0]
    speeds, ts = _speeds(_timed(cand))
    mid = (ts[:-1] > 10.0) & (ts[1:] < ts[-1] - 10.0)
    # the semicircle's centripetal speed sqrt(a h / 2), a = 2 m/s^2 less the 2 % margin
    assert speeds[mid].min() >= 0.98 * math.sqrt(1.96 * 27.0)


def test_clipped_lanes_still_join_and_stay_inside():
    fence = Intersection(rect((-290.0, -1000.0), (1000.0, 1000.0)), TIGHT)
    for cand in scan_paths(REGION, "lawnmower", ALT, geofence=fence, directions_deg=(0.0,)):
        d = _dense(cand.points)
        assert np.all(fence.contains_array(d[:, 0], d[:, 1])), cand.label
        assert not flyable_violations(_timed(cand))


def _turn(a, b, direction, inside):
    pts = scan_turns.smooth_turn(a, b, direction, inside)
    return np.asarray([a, *pts])


def _all_inside(pts):
    return np.ones(len(pts), dtype=bool)


@pytest.mark.parametrize("direction", [1.0, -1.0])
@pytest.mark.parametrize("dy", [54.0, -54.0])
@pytest.mark.parametrize("du", [0.0, 40.0, -95.0])
def test_turn_is_tangent_to_both_lanes_and_ends_at_the_next_lane(direction, dy, du):
    a = (100.0, 20.0)
    b = (a[0] + direction * du, a[1] + dy)
    pts = _turn(a, b, direction, _all_inside)
    assert tuple(pts[-1]) == b
    first = (pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0])
    last = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
    assert first @ np.array([direction, 0.0]) > math.cos(math.radians(11))
    assert last @ np.array([-direction, 0.0]) > math.cos(math.radians(11))
    # turns one way only (no loop): the headings sweep 180 degrees in total
    seg = np.diff(pts, axis=0)
    ang = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    assert abs(ang[-1] - ang[0]) == pytest.approx(math.pi, abs=math.radians(11))
    assert np.all(np.linalg.norm(seg, axis=1) >= 0.999)  # no tiny pieces


def test_tighter_fence_gives_tighter_turn_and_none_fits_gives_connector():
    a, b = (0.0, 0.0), (0.0, 54.0)
    free = _turn(a, b, 1.0, _all_inside)
    assert free[:, 0].max() == pytest.approx(27.0, abs=0.2)  # the semicircle
    tight = _turn(a, b, 1.0, lambda p: p[:, 0] <= 10.0)
    assert 1.0 < tight[:, 0].max() <= 10.0
    assert scan_turns.smooth_turn(a, b, 1.0, lambda p: p[:, 0] <= 1e-6) == [b]


def test_turns_are_deterministic():
    a = scan_paths(REGION, "lawnmower", ALT, geofence=TIGHT, directions_deg=(90.0,))
    b = scan_paths(REGION, "lawnmower", ALT, geofence=TIGHT, directions_deg=(90.0,))
    assert a == b
