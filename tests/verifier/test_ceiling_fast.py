"""Issue 17: the ceiling check in one pass over the whole plan gives the diagnostics of the
plain computation, one UAV after the other, bit for bit (random tracks about the ceiling)."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from verifier.checks import altitude
from verifier.checks.common import diagnostics_from_hits
from verifier.checks.context import Context
from verifier.geometry.exact import linear_violation
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import Rules

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
RULES = Rules()
PLANNED = RULES.ceiling_m - RULES.tracking_margin_m
near_ceiling = st.one_of(
    st.sampled_from([0.0, PLANNED, PLANNED + 1e-6, PLANNED + 2e-6, RULES.ceiling_m]),
    st.floats(0.0, RULES.ceiling_m + 20.0),
)


@st.composite
def track(draw, uav: str) -> UavTrack:
    t, wps = 0.0, []
    for _ in range(draw(st.integers(1, 9))):
        wps.append(Waypoint(t, (draw(st.floats(-50, 50)), 0.0, draw(near_ceiling))))
        t += draw(st.floats(0.5, 30.0))
    return UavTrack(uav, "searcher", tuple(wps))


def _plain(ctx: Context) -> list:
    hits = []
    for uav in ctx.tracks:
        t0s, t1s, p0s, p1s = ctx.segments(uav)
        for k in range(len(t0s)):
            win = linear_violation(p0s[k][2], p1s[k][2], "<=", PLANNED)
            if win is not None:
                key = ("ceiling", uav)
                hits.append(
                    altitude._segment_hit(key, uav, t0s[k], t1s[k], p0s[k], p1s[k], win, "<=")
                )
    return diagnostics_from_hits(
        "CRF-E303", hits, ctx, span=None, limit=PLANNED, describe=lambda h, w: "", hint=""
    )


@SETTINGS
@given(data=st.data(), n=st.integers(1, 4))
def test_one_pass_ceiling_gives_the_plain_diagnostics(data, n):
    plan = Plan("random", "none", {f"UAV{i}": data.draw(track(f"UAV{i}")) for i in range(n)})
    ctx = Context.build(plan, RULES, None)
    got = [(d.counterexample, d.related) for d in altitude._ceiling(ctx)]
    assert got == [(d.counterexample, d.related) for d in _plain(ctx)]
