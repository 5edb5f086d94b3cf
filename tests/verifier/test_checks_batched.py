"""Issue 17: the checks' batched paths give bit for bit what the plain per-pair, per-interval
computations give, on random tracks crowded into a small box (near misses, shared waypoint
times, grounded stretches) and on crafted cases."""

from __future__ import annotations

from itertools import combinations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.verifier.test_separation_broad import LIMIT, RULES, track
from verifier.checks import separation
from verifier.checks.context import Context
from verifier.plan import Plan, UavTrack, Waypoint

SETTINGS = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def few(draw) -> Plan:
    n = draw(st.integers(2, separation._FEW_UAVS))
    return Plan("random", "none", {f"UAV{i}": draw(track(f"UAV{i}")) for i in range(1, n + 1)})


def _plain_arrays(tr: UavTrack) -> tuple[np.ndarray, np.ndarray]:
    t = np.array([w.t_s for w in tr.waypoints], dtype=float)
    return t, np.array([w.p for w in tr.waypoints], dtype=float).reshape(-1, 3)


@SETTINGS
@given(plan=few())
def test_track_arrays_and_pair_timelines_are_the_plain_ones(plan):
    ctx = Context.build(plan, RULES, None)
    for u, a in ctx.tracks.items():
        t, p = _plain_arrays(plan.uavs[u])
        assert np.array_equal(a.t, t) and np.array_equal(a.p, p)
    for a, b in combinations(ctx.tracks, 2):
        ta, tb = ctx.tracks[a], ctx.tracks[b]
        t = np.union1d(ta.t, tb.t)
        got = ctx.pair_timeline(a, b)
        assert all(np.array_equal(x, y) for x, y in zip(got, (t, ta.at(t), tb.at(t)), strict=True))


def _full(hits) -> list:
    """Every field of every hit, in order (merging keeps the first of equal worst hits)."""
    return [
        (h.key, h.t_lo, h.t_hi, h.t_worst, h.value, h.badness, h.positions, h.uav) for h in hits
    ]


def _plain_separation(ctx: Context) -> list:
    out = []
    for a, b in combinations(ctx.tracks, 2):
        out += separation._pair_hits(ctx, a, b, LIMIT, None)
    return out


@SETTINGS
@given(plan=few())
def test_few_pairs_in_one_pass_find_the_per_pair_hits(plan):
    ctx = Context.build(plan, RULES, None)
    pairs = list(combinations(ctx.tracks, 2))
    plain = _full(_plain_separation(ctx))
    default = separation._FEW_BLOCK
    try:  # small blocks, so that the pruning cuts these short timelines
        for size in (default, 1, 2, 5):
            separation._FEW_BLOCK = size
            assert _full(separation.few_pairs_hits(ctx, pairs, LIMIT)) == plain
    finally:
        separation._FEW_BLOCK = default


def test_a_long_pair_interval_across_blocks_is_found_once():
    """UAV1 flies one 1,000 s segment while UAV2's many waypoints cut the merged timeline into
    blocks; they pass 2 m apart once, far from where either box is small."""
    one = UavTrack(
        "UAV1", "searcher", (Waypoint(0.0, (0.0, 0.0, 10.0)), Waypoint(1e3, (1e3, 0, 10)))
    )
    wps = tuple(
        Waypoint(float(t), (1e3 - t, 2.0 if t == 500 else 50.0, 10.0)) for t in range(0, 1001, 5)
    )
    plan = Plan("crafted", "none", {"UAV1": one, "UAV2": UavTrack("UAV2", "searcher", wps)})
    ctx = Context.build(plan, RULES, None)
    got = separation.few_pairs_hits(ctx, [("UAV1", "UAV2")], LIMIT)
    assert _full(got) == _full(_plain_separation(ctx))
    assert len(got) == 2 and abs(got[0].t_hi - 500.0) < 1e-9
