"""Lawnmower turns (verifier.lowering.scan_turns): tangent arc-line-arc shapes inside a tight fence,
coverage kept, flyable, and faster than the equalised-semicircle layout they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from knowledge_base.geometry import Circle, rect
from verifier.geometry.keepout import Intersection
from verifier.lowering import scan_turns
from verifier.lowering.kinematics import flyable_violations, time_polyline
from verifier.lowering.patterns import coverage_fraction, scan_paths

ALT = 30.0
REGION = Circle((0.0, 0.0), 300.0)
# The lowering's fence for a low scan: the region grown by the mapping margin less the
# tracking margin and a raster cell (30 - 3 - 3 m): lanes reach past the region, turns are tight.
TIGHT = Circle((0.0, 0.0), 324.0)
# Measured with the layout before scan_turns (lane ends equalised, semicircle turns, straight
# diagonal connectors where the fence clipped them): the first candidate flew 787.3 s.
BEFORE_TIGHT_S = 787.3
BEFORE_FREE_S = 755.0  # the same without a fence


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


def test_free_turns_keep_speed_and_beat_equalised_semicircles():
    cand = scan_paths(REGION, "lawnmower", ALT)[0]
    timed = _timed(cand)
    speeds, ts = _speeds(timed)
    mid = (ts[:-1] > 10.0) & (ts[1:] < ts[-1] - 10.0)
    assert speeds[mid].min() >= 2.0  # the slowest: a short tight arc at an outer lane
    dts = np.diff(ts)[mid]
    assert float(speeds[mid] @ dts / dts.sum()) >= 8.3  # mean speed mid-scan (8.6)
    assert timed[-1][0] < BEFORE_FREE_S - 5.0  # measured 744.8 s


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
    # tangent up to half a chord (tight arcs merge their chords into pieces >= 1 m)
    assert first @ np.array([direction, 0.0]) > math.cos(math.radians(30))
    assert last @ np.array([-direction, 0.0]) > math.cos(math.radians(30))
    # turns one way only (no loop): the headings sweep 180 degrees in total
    seg = np.diff(pts, axis=0)
    ang = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    assert abs(ang[-1] - ang[0]) == pytest.approx(math.pi, abs=math.radians(60))
    assert np.all(np.diff(ang) * np.sign(ang[-1] - ang[0]) >= -1e-9)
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


def _around(center, radius, steps=8):
    def connect(a, b):
        cx, cy = center
        ta, tb = math.atan2(a[1] - cy, a[0] - cx), math.atan2(b[1] - cy, b[0] - cx)
        dt = (tb - ta + math.pi) % (2 * math.pi) - math.pi
        rim = radius / math.cos(abs(dt) / (2 * steps))  # chords outside the circle
        mids = [
            (
                cx + rim * math.cos(ta + dt * (k - 0.5) / steps),
                cy + rim * math.sin(ta + dt * (k - 0.5) / steps),
            )
            for k in range(1, steps + 1)
        ]
        return [a, *mids, b]

    return connect


def test_detour_corners_are_filleted_outside_keepouts(monkeypatch):
    region = Circle((0.0, 0.0), 250.0)
    keep = Circle((20.0, 10.0), 60.0)
    connect = _around((20.0, 10.0), 70.0)
    cand = scan_paths(region, "lawnmower", ALT, keepouts=[keep], connector=connect)[0]
    d = _dense(cand.points, step=0.25)
    assert not np.any(keep.contains_array(d[:, 0], d[:, 1]) & ~_on_boundary(keep, d))
    timed = _timed(cand)
    assert not flyable_violations(timed)
    monkeypatch.setattr(scan_turns, "fillet_detours", lambda p, k, b: (list(p), list(k)))
    sharp = scan_paths(region, "lawnmower", ALT, keepouts=[keep], connector=connect)[0]
    assert len(sharp.points) < len(cand.points)
    assert timed[-1][0] < _timed(sharp)[-1][0] - 5.0


def _on_boundary(circle, pts, tol=0.02):
    r = np.hypot(pts[:, 0] - circle.center[0], pts[:, 1] - circle.center[1])
    return r >= circle.radius - tol
