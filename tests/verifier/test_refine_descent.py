"""In-flight refinement: a transit cut where it enters a wind zone's keep-out, with a descent to
a lower scan there, ends outside the keep-out at the scan's height too.

Seed 8 with the operator's "avoid the north-west quadrant" (`crf bench mission --feedback`,
0d62121): wind-1 was announced at 384.1 s over the start of the searcher's first scan. Its
transit (63 m) was cut where it entered the zone's keep-out at 63 m, the descent moved there;
at 30 m the keep-out reaches farther (the unmapped ground round the zone), so the scan began
inside it, left it the short way out, radially, and that point lay 0.03 m inside the avoided
sector's margin: "no route at 30 m around wind-1", declined, the team recalled. When the
legs cannot be re-routed as cut, the refiner tries again with the cut run ending outside the
keep-outs at both heights (as cut first: that way coordinated-rows seed 2 stays valid).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

from knowledge_base.scene import WindZone
from verifier.inflight.path import Hazards, Piece
from verifier.inflight.reroute import Router, repair_joined
from verifier.plan import Waypoint

ZONE = WindZone("wind-1", (0.0, 0.0, 54.1), 75.1, (0.0, -14.0, 0.0), 0.0, 0.0)


def _router() -> Router:
    ctx = SimpleNamespace(bounds=(-1000.0, -1000.0, 1000.0, 1000.0), avoids=[], solids=[],
                          clearance_m=5.0)  # fmt: skip
    hz = Hazards([], [ZONE], 5.0, 5.0, 23.0, low_m=63.0, map_alts_m=(100.0,))
    return Router(ctx, hz)


def test_the_descent_of_a_cut_transit_lies_outside_the_lower_keep_out():
    router = _router()
    a, b, c = (-300.0, 20.0, 63.0), (-10.0, 20.0, 63.0), (-10.0, 20.0, 30.0)
    transit = Piece([Waypoint(0.0, a, task="s", action="transit"),
                     Waypoint(30.0, b, task="s", action="transit")], c, 40.0, False)  # fmt: skip
    scan = Piece([Waypoint(40.0, c, task="s", action="scan")], (300.0, 20.0, 30.0), 80.0, False)
    low = router.split_keepouts(["wind-1"], 30.0)
    high = router.split_keepouts(["wind-1"], 63.0)
    assert low[0].radius > high[0].radius  # the lower keep-out reaches farther
    (t_pts, _t_attrs), (s_pts, _s_attrs) = repair_joined(router, [transit, scan], below=True)
    down = t_pts[-1]
    assert down[2] == 30.0 and math.dist(t_pts[-2][:2], down[:2]) < 1e-9  # a descent there
    assert not any(k.contains(down[0], down[1]) for k in low + high)
    assert math.dist(s_pts[0][:2], down[:2]) < 1e-9  # the scan starts where it came down
    assert math.dist(down[:2], (-10.0, 20.0)) > 80.0  # well back along the transit
