"""The relay check's batched interpolation (track_check.positions) returns position()'s tuples,
also at, before and after the track's points and where two points share a time."""

from __future__ import annotations

import numpy as np

from verifier.relay.track_check import position, positions


def test_positions_equal_position_one_time_at_a_time():
    rng = np.random.default_rng(0)
    for _ in range(200):
        n = int(rng.integers(1, 30))
        ts = np.sort(np.round(rng.uniform(0, 100, n), int(rng.integers(0, 4))))  # some repeat
        pts = [(float(t), tuple(map(float, rng.normal(0, 300, 3)))) for t in ts]
        times = [float(x) for x in np.round(rng.uniform(-10, 110, 50), 3)] + [p[0] for p in pts]
        assert positions(pts, times) == [position(pts, t) for t in times]
    assert positions([(0.0, (1.0, 2.0, 3.0))], []) == []
