"""Issue 18: separation (CRF-E302) over N UAVs. The broad phase (time blocks, a box per UAV and
block, only candidate pairs and their intervals examined exactly) finds exactly the hits of
the exact test run on every pair over its whole timeline, on random tracks of 5-9 UAVs crowded
into a small box so that near misses, touching boxes and grounded stretches are common."""

from __future__ import annotations

from itertools import combinations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from verifier.checks import separation
from verifier.checks.context import Context
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import Rules

RULES = Rules()  # 1 m separation, 0.5 m airframe, 3 m tracking margin: a 7 m limit
LIMIT = separation.separation_limit_m(RULES)


def _hits_key(hits) -> list:
    return sorted((h.key, h.t_lo, h.t_hi, h.t_worst, h.value, h.uav) for h in hits)


def broad_hits(ctx: Context) -> list:
    out = []
    for (a, b), blocks in separation.candidate_pairs(ctx, LIMIT).items():
        out += separation._pair_hits(ctx, a, b, LIMIT, blocks)
    return _hits_key(out)


def brute_hits(ctx: Context) -> list:
    out = []
    for a, b in combinations(ctx.tracks, 2):
        out += separation._pair_hits(ctx, a, b, LIMIT, None)
    return _hits_key(out)


coord = st.floats(-40.0, 40.0, allow_nan=False).map(lambda v: round(v, 1))
alt = st.one_of(st.just(0.0), st.floats(0.0, 30.0).map(lambda v: round(v, 1)))


@st.composite
def track(draw, uav: str) -> UavTrack:
    """Waypoints at increasing times within 0-200 s; some on the ground (altitude 0)."""
    n = draw(st.integers(2, 9))
    steps = draw(st.lists(st.floats(0.5, 40.0), min_size=n - 1, max_size=n - 1))
    t0 = draw(st.floats(0.0, 30.0))
    times = [t0]
    for s in steps:
        times.append(times[-1] + s)
    pts = [(draw(coord), draw(coord), draw(alt)) for _ in range(n)]
    return UavTrack(uav, "searcher", tuple(Waypoint(t, p) for t, p in zip(times, pts, strict=True)))


@st.composite
def fleet(draw) -> Plan:
    n = draw(st.integers(5, 9))  # above separation._FEW_UAVS: the broad phase runs
    tracks = {f"UAV{i}": draw(track(f"UAV{i}")) for i in range(1, n + 1)}
    return Plan("random", "none", tracks)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=fleet())
def test_broad_phase_finds_what_all_pairs_find(plan):
    ctx = Context.build(plan, RULES, None)
    assert len(ctx.tracks) > separation._FEW_UAVS
    assert broad_hits(ctx) == brute_hits(ctx)


def _line(uav: str, y: float, z: float, t_end: float = 100.0) -> UavTrack:
    """Flying east along y at altitude z, from x = 0 to 1000 m in t_end s."""
    wps = (Waypoint(0.0, (0.0, y, z)), Waypoint(t_end, (1000.0, y, z)))
    return UavTrack(uav, "searcher", wps)


def test_a_crafted_near_miss_among_nine_is_the_one_finding():
    """Nine UAVs on parallel lines 20 m apart; UAV5 and UAV6 only 6 m apart (limit 7 m), and
    UAV9 crosses UAV1's line above it: the two pairs found, with their windows, the rest
    pruned before the exact test."""
    tracks = {f"UAV{i}": _line(f"UAV{i}", 20.0 * i, 30.0) for i in range(1, 9)}
    tracks["UAV6"] = _line("UAV6", 106.0, 30.0)  # 6 m from UAV5
    cross = (Waypoint(0.0, (500.0, -180.0, 35.0)), Waypoint(100.0, (500.0, 220.0, 35.0)))
    tracks["UAV9"] = UavTrack("UAV9", "relay", cross)
    ctx = Context.build(Plan("near", "none", tracks), RULES, None)
    pairs = separation.candidate_pairs(ctx, LIMIT)
    assert len(pairs) < 36 and ("UAV5", "UAV6") in pairs
    assert broad_hits(ctx) == brute_hits(ctx)
    found = separation.check(ctx)
    assert [d.code for d in found] == ["CRF-E302"] * len(found)
    named = {tuple(sorted(d.counterexample.positions)) for d in found}
    assert ("UAV5", "UAV6") in named
    (d56,) = [d for d in found if set(d.counterexample.positions) == {"UAV5", "UAV6"}]
    assert d56.counterexample.value == 6.0 and d56.counterexample.window_s == (0.0, 100.0)
    # UAV9 passes 5 m above UAV1 at t = 50 s, (500, 20): closing at (10, 4) m/s, within 7 m
    # while 116 tau^2 < 49 - 25
    (d19,) = [d for d in found if "UAV9" in d.counterexample.positions]
    assert set(d19.counterexample.positions) == {"UAV1", "UAV9"}
    half = (24.0 / 116.0) ** 0.5
    assert d19.counterexample.window_s == pytest.approx((50.0 - half, 50.0 + half))
    assert d19.counterexample.value == pytest.approx(5.0)
