"""Issue 17: the checks' batched paths give bit for bit what the plain per-pair, per-interval
computations give, on random tracks crowded into a small box (near misses, shared waypoint
times, grounded stretches) and on crafted cases."""

from __future__ import annotations

from itertools import combinations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.verifier.test_separation_broad import LIMIT, RULES, track
from verifier.checks import links, separation
from verifier.checks.context import AIRBORNE_EPS_M, Context, sorted_unique
from verifier.checks.links_any import out_pieces
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import LinkRule, Rules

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


wide = st.floats(-160.0, 160.0, allow_nan=False).map(lambda v: round(v, 1))
low = st.one_of(st.just(0.0), st.floats(0.0, 30.0).map(lambda v: round(v, 1)))


@st.composite
def wide_track(draw, uav: str) -> UavTrack:
    """Waypoints in and out of the base area (50 m), some repeated times, some on the ground."""
    t, wps = draw(st.floats(0.0, 30.0)), []
    for _ in range(draw(st.integers(2, 9))):
        wps.append(Waypoint(t, (draw(wide), draw(wide), draw(low))))
        t += draw(st.one_of(st.just(0.0), st.floats(0.5, 40.0)))
    return UavTrack(uav, "searcher", tuple(wps))


@st.composite
def linked(draw) -> tuple[Plan, Rules]:
    n = draw(st.integers(2, 4))
    plan = Plan("random", "none", {f"UAV{i}": draw(wide_track(f"UAV{i}")) for i in range(1, n + 1)})
    names = sorted(plan.uavs)
    links = []
    for _ in range(draw(st.integers(1, 4))):
        a = draw(st.sampled_from(names))
        b = draw(st.sampled_from(["base", *(u for u in names if u != a)]))
        links.append(LinkRule(a, b, draw(st.floats(20.0, 200.0))))
    return plan, Rules(links=tuple(links))


def _plain_link_hits(ctx: Context, i: int, rule) -> tuple[list, list]:
    """The rule's own timeline (union1d and interpolation), every flagged interval walked."""
    base = rule.b == "base"
    limit = rule.max_m - ctx.rules.tracking_margin_m * (1 if base else 2)
    ta = ctx.tracks[rule.a]
    if base:
        t, pa = ta.t, ta.at(ta.t)
        pb = np.tile(ctx.base_xyz, (len(t), 1))
    else:
        t = np.union1d(ta.t, ctx.tracks[rule.b].t)
        pa, pb = ta.at(t), ctx.tracks[rule.b].at(t)
    d = np.linalg.norm(pa - pb, axis=1)
    flag = np.maximum(d[:-1], d[1:]) > limit
    if not base:
        flag |= np.minimum(pb[:-1, 2], pb[1:, 2]) <= AIRBORNE_EPS_M
    flag &= np.maximum(pa[:-1, 2], pa[1:, 2]) > AIRBORNE_EPS_M
    far, grounded = [], []
    for k in np.nonzero(flag)[0]:
        seg = (t[k], t[k + 1], pa[k], pa[k + 1], pb[k], pb[k + 1])
        for w in out_pieces(ctx, pa[k], pa[k + 1]):
            far += links._far_hits((i, "far"), rule, seg, w, limit)
            g = None if base else links._grounded_hit((i, "ground"), rule, seg, w)
            grounded += [g] if g is not None else []
    return far, grounded


@SETTINGS
@given(case=linked())
def test_link_rules_give_the_plain_hits(case):
    plan, rules = case
    ctx = Context.build(plan, rules, None)
    got = links.rule_hits(ctx)
    for i, rule in enumerate(rules.links):
        far, grounded = _plain_link_hits(ctx, i, rule)
        assert _full(got[i][0]) == _full(far) and _full(got[i][1]) == _full(grounded)


def _plain_pair_intervals(member: np.ndarray, near: np.ndarray):
    """Each pair's own intervals (consecutive members) holding a merged interval m of a near
    block, walked one by one."""
    n = member.shape[1]
    owner, i0, i1 = [], [], []
    for k in range(member.shape[0]):
        idx = np.flatnonzero(member[k])
        for j in range(len(idx) - 1):
            ms = range(idx[j], idx[j + 1])
            if any(m < n - 1 and near[k, m // separation._FEW_BLOCK] for m in ms):
                owner.append(k)
                i0.append(idx[j])
                i1.append(idx[j + 1])
    return owner, i0, i1


@SETTINGS
@given(
    data=st.data(),
    shape=st.tuples(st.integers(1, 4), st.integers(2, 140)),
    block=st.sampled_from([1, 2, 5, 32]),
)
def test_block_pair_intervals_are_the_plain_ones(data, shape, block):
    p, n = shape
    member = np.array(data.draw(st.lists(st.lists(st.booleans(), min_size=n, max_size=n),
                                         min_size=p, max_size=p)))  # fmt: skip
    default = separation._FEW_BLOCK
    try:
        separation._FEW_BLOCK = block
        b = len(range(0, n - 1, block))
        near = np.array(data.draw(st.lists(st.lists(st.booleans(), min_size=b, max_size=b),
                                           min_size=p, max_size=p))).reshape(p, b)  # fmt: skip
        got = separation.block_pair_intervals(member, near)
        assert [x.tolist() for x in got] == [list(x) for x in _plain_pair_intervals(member, near)]
    finally:
        separation._FEW_BLOCK = default


@SETTINGS
@given(
    xs=st.lists(
        st.one_of(
            st.sampled_from([0.0, -0.0, 1.5, -2.25, float("nan"), 1e-300]),
            st.floats(-1e6, 1e6, allow_nan=False),
        ),
        max_size=60,
    )
)
def test_sorted_unique_is_np_unique_bit_for_bit(xs):
    x = np.array(xs, dtype=float)
    assert sorted_unique(x).tobytes() == np.unique(x).tobytes()


@SETTINGS
@given(plan=few())
def test_position_rows_are_each_uavs_interpolation_at_the_breakpoints(plan):
    ctx = Context.build(plan, RULES, None)
    rows = ctx.all_position_rows()
    for i, (u, a) in enumerate(ctx.tracks.items()):
        plain = np.stack([np.interp(ctx.breakpoints, a.t, a.p[:, c]) for c in range(3)])
        assert rows[i].tobytes() == plain.tobytes()
        assert np.array_equal(ctx.at_breakpoints(u), plain.T)


def test_a_pass_a_hair_inside_the_limit_is_found_and_one_outside_is_not():
    """UAV1 crosses UAV2's path once, mid-interval (UAV2's waypoints cut the merged timeline
    into many blocks); at LIMIT - 1 mm the pass is the one finding, at LIMIT + 1 mm none."""
    for miss, found in ((LIMIT - 1e-3, True), (LIMIT + 1e-3, False)):
        one = UavTrack(
            "UAV1", "searcher", (Waypoint(0.0, (0.0, miss, 10.0)), Waypoint(1e3, (1e3, miss, 10)))
        )
        wps = tuple(Waypoint(float(t), (1e3 - t, 0.0, 10.0)) for t in range(0, 1001, 7))
        plan = Plan("crafted", "none", {"UAV1": one, "UAV2": UavTrack("UAV2", "searcher", wps)})
        ctx = Context.build(plan, RULES, None)
        got = separation.few_pairs_hits(ctx, [("UAV1", "UAV2")], LIMIT)
        assert _full(got) == _full(_plain_separation(ctx))
        assert bool(got) == found
