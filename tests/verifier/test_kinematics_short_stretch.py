"""time_polyline on a path whose edge between two corner plateaus leaves a stretch of a few
millimetres (a refined detour's fillets, coordinated-rows seed 18 at 1,838 s): the piece lasted
1 ms and rounding lifted its velocity step over the bound, which used to end the refinement
("internal limit breach"); the profile is now made again without such stretches."""

from __future__ import annotations

from verifier.lowering.flyability import FlightLimits, flyable_violations
from verifier.lowering.kinematics import time_polyline

FILLETS = [(-664.042, 46.189, 30.0), (-665.965, 45.128, 30.0), (-671.932, 42.354, 30.0),
           (-673.494, 41.768, 30.0)]  # fmt: skip


def test_a_millimetre_stretch_between_plateaus_is_timed_and_flyable():
    lim = FlightLimits()
    out = time_polyline(FILLETS, t0_s=0.0, limits=lim)
    assert [p for _, p in out if p in FILLETS] == FILLETS  # every vertex kept, in order
    assert not flyable_violations(out, lim, start_at_rest=True, end_at_rest=True)
    gaps = [b[0] - a[0] for a, b in zip(out, out[1:], strict=False)]
    assert min(gaps) >= 0.05  # no piece of a few milliseconds left


def test_ordinary_paths_keep_their_timing():
    """A path without such a stretch takes the first profile (plans are unchanged)."""
    lim = FlightLimits()
    square = [(0.0, 0.0, 30.0), (100.0, 0.0, 30.0), (100.0, 100.0, 30.0), (0.0, 100.0, 30.0)]
    out = time_polyline(square, t0_s=5.0, limits=lim)
    assert out[0] == (5.0, square[0]) and out[-1][1] == square[-1]
    assert not flyable_violations(out, lim, start_at_rest=True, end_at_rest=True)
