"""Issue 17: rule 2 (CRF-E304) with its segment prefilter and band of cells gives exactly the
diagnostics of the plain computation (every segment, every cell of each piece's box), on random
mapper and low-searcher tracks and on long diagonal pieces."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from verifier.checks import unmapped
from verifier.checks.context import Context
from verifier.geometry.raster import MappedRaster
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import AltitudeRule, Rules

RULES = Rules(altitudes=(AltitudeRule("UAV2", ">=", 60.0, over_unmapped=True),))
xy = st.floats(-300.0, 300.0, allow_nan=False).map(lambda v: round(v, 1))


@st.composite
def track(draw, uav: str, sensor: str, z_lo: float, z_hi: float) -> UavTrack:
    n = draw(st.integers(2, 8))
    t, wps = draw(st.floats(0.0, 100.0)), []
    for _ in range(n):
        z = draw(st.floats(z_lo, z_hi).map(lambda v: round(v, 1)))
        wps.append(Waypoint(round(t, 3), (draw(xy), draw(xy), z), sensor))
        t += draw(st.floats(1.0, 120.0))
    return UavTrack(uav, "searcher", tuple(wps))


@st.composite
def plans(draw) -> Plan:
    mapper = draw(track("UAV1", "scene", 30.0, 90.0))
    return Plan("random", "none", {"UAV1": mapper, "UAV2": draw(track("UAV2", "off", 0.0, 80.0))})


def _plain_cells(raster, box, a, b, pad):
    got, outside = raster.cells_near(*box)
    return (None if got is None else tuple(x.ravel() for x in got)), outside


def _both(plan: Plan) -> tuple[list, list]:
    raster = MappedRaster.from_plan(plan, None, base_radius_m=RULES.base_area_radius_m)
    ctx = Context.build(plan, RULES, None, None, raster)
    fast = unmapped.check(ctx)
    may_hit, cells = unmapped._may_hit, unmapped._cells_near
    try:  # every segment, every cell of the box: the computation before the batching
        unmapped._may_hit = lambda _r, segs, _l, _reach: np.arange(len(segs[0]))
        unmapped._cells_near = _plain_cells
        plain = unmapped.check(ctx)
    finally:
        unmapped._may_hit, unmapped._cells_near = may_hit, cells
    return fast, plain


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=plans())
def test_prefilter_and_band_give_the_plain_diagnostics(plan):
    fast, plain = _both(plan)
    assert fast == plain


def test_long_diagonal_low_pieces_over_partly_mapped_ground():
    """A mapper sweeps a diagonal strip late; the searcher flies long low diagonals across it
    before and after: findings in the band, the same cell and instants as the plain sweep."""
    mapper = UavTrack(
        "UAV1",
        "mapper",
        (Waypoint(0.0, (0, 0, 40), "scene"), Waypoint(200.0, (400, 380, 40), "scene")),
    )
    low = tuple(
        Waypoint(float(t), p, "off")
        for t, p in ((0, (0, 0, 0)), (10, (0, 0, 20)), (80, (420, 390, 20)), (300, (-50, 10, 20)))
    )
    plan = Plan("crafted", "none", {"UAV1": mapper, "UAV2": UavTrack("UAV2", "searcher", low)})
    fast, plain = _both(plan)
    assert fast == plain and any(d.code == "CRF-E304" for d in fast)
