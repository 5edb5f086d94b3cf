"""Issue 17: the geofence check in one pass over the whole plan, and its shortcut (the box of
every waypoint deeper than the margin: nothing to examine), give the diagnostics of the plain
computation, one UAV after the other, bit for bit: on random tracks against discs, turned
convex polygons and a U-shaped fence, partly outside them and with edges near the margin."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from knowledge_base.geometry import Circle, Polygon
from verifier.checks import geofence
from verifier.checks.common import diagnostics_from_hits
from verifier.checks.context import Context
from verifier.geometry.exact import outside_disc_pieces
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import Rules

SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
coord = st.floats(-300.0, 300.0, allow_nan=False).map(lambda v: round(v, 2))
alt = st.one_of(st.just(0.0), st.floats(0.0, 80.0).map(lambda v: round(v, 2)))


@st.composite
def track(draw, uav: str) -> UavTrack:
    t, wps = 0.0, []
    for _ in range(draw(st.integers(1, 10))):
        wps.append(Waypoint(t, (draw(coord), draw(coord), draw(alt))))
        t += draw(st.floats(0.5, 40.0))
    return UavTrack(uav, "searcher", tuple(wps))


@st.composite
def fences(draw):
    kind = draw(st.sampled_from(["disc", "square", "turned", "u"]))
    size = draw(st.floats(50.0, 420.0))
    if kind == "disc":
        return Circle((draw(coord) / 10, draw(coord) / 10), size)
    if kind == "u":
        s = size
        pts = ((-s, -s), (s, -s), (s, s), (s / 3, s), (s / 3, 0), (-s / 3, 0), (-s / 3, s), (-s, s))
        return Polygon(pts)
    turn = draw(st.floats(0.0, math.pi)) if kind == "turned" else 0.0
    n = draw(st.integers(3, 8)) if kind == "turned" else 4
    ang = [turn + 2 * math.pi * i / n + (math.pi / 4 if kind == "square" else 0) for i in range(n)]
    return Polygon(tuple((size * math.cos(a), size * math.sin(a)) for a in ang))


@st.composite
def cases(draw):
    n = draw(st.integers(1, 4))
    plan = Plan("random", "none", {f"UAV{i}": draw(track(f"UAV{i}")) for i in range(1, n + 1)})
    rules = Rules(geofence=draw(fences()), base_area_radius_m=draw(st.sampled_from([0.0, 50.0])))
    return plan, rules


def _plain(ctx: Context) -> list:
    """Each UAV's segments in turn; a segment with both ends deeper than the margin skipped
    (the depth is concave on these fences), the others cut into their violating pieces."""
    fence = geofence.fence_of(ctx)
    margin = ctx.rules.tracking_margin_m
    depth_fn, pieces_fn = geofence._strategy(fence, margin)
    concave = geofence._has_concave_depth(fence)
    hits = []
    for uav in ctx.tracks:
        t0s, t1s, p0s, p1s = ctx.segments(uav)
        todo = range(len(t0s))
        if concave:
            d = [depth_fn(p) for p in np.concatenate([p0s[:1], p1s])]
            todo = [k for k in todo if not (d[k] >= margin and d[k + 1] >= margin)]
        for k in todo:
            p0, p1 = p0s[k], p1s[k]
            for piece in outside_disc_pieces(p0, p1, ctx.base_xy, ctx.rules.base_area_radius_m):
                for w in pieces_fn(p0, p1, piece):
                    hits.append(geofence._hit(uav, t0s[k], t1s[k], p0, p1, w, depth_fn))
    return diagnostics_from_hits(
        "CRF-E305", hits, ctx, span=None, limit=margin, describe=lambda h, w: "", hint=""
    )


def _bare(diags) -> list:
    """What the plain computation shares with the check: code, counterexample, related."""
    return [(d.code, d.counterexample, d.related) for d in diags]


@SETTINGS
@given(case=cases())
def test_one_pass_gives_the_plain_diagnostics(case):
    plan, rules = case
    ctx = Context.build(plan, rules, None)
    assert _bare(geofence.check(ctx)) == _bare(_plain(ctx))


def test_a_plan_just_inside_its_fence_by_the_margin_is_examined():
    """The box of the waypoints 1 um deeper than the margin: no shortcut, no finding; a corner
    waypoint 1 um too shallow is a finding at that corner."""
    m = Rules().tracking_margin_m
    square = Polygon(((-100.0, -100.0), (100.0, -100.0), (100.0, 100.0), (-100.0, 100.0)))
    for edge, found in ((100.0 - m - 2e-6, False), (100.0 - m + 1e-6, True)):
        wps = (
            Waypoint(0.0, (-50.0, -50.0, 0.0)),
            Waypoint(10.0, (-50.0, -50.0, 30.0)),
            Waypoint(40.0, (edge, edge, 30.0)),
            Waypoint(70.0, (0.0, 0.0, 30.0)),
        )
        plan = Plan("edge", "none", {"UAV1": UavTrack("UAV1", "searcher", wps)})
        ctx = Context.build(plan, Rules(geofence=square, base_area_radius_m=0.0), None)
        got = geofence.check(ctx)
        assert bool(got) == found and _bare(got) == _bare(_plain(ctx))
        if found:
            assert got[0].counterexample.t_s == 40.0
