"""A mapping scan's region grown by the mapping margin is cut at the geofence: ground beyond it
is flown over by no one, and a lane laid there could not be clipped (a lane wholly outside the
fence: avoid-northwest seed 22 never verified, CRF-E305 18.6 m outside at 1,018.6 m)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from knowledge_base.generator import generate_scene
from knowledge_base.geometry import Circle, Polygon
from knowledge_base.kb import load_kb
from verifier import verify
from verifier.geometry.keepout import clip_to_box, grow

# Scene 22's zone reaches y = 998.6 m; the area ends at 1,000 m, 997 m with the tracking margin.
SECTOR_A_AT_FENCE = """mission "map-sector-at-fence"

fleet {
  UAV1 as inspector
  UAV3 as relay
}

task mapping by UAV1 {
  takeoff 100 m
  scan sector A with scene pattern lawnmower altitude 100 m
  return
}

task relaying by UAV3 {
  takeoff 110 m
  relay UAV1 altitude 110 m
  return
}
"""


def test_region_inside_the_box_is_kept_as_it_is():
    c = Circle((0.0, 0.0), 100.0)
    assert clip_to_box(c, (-200.0, -200.0, 200.0, 200.0)) is c


def test_region_crossing_the_box_is_cut_at_its_edges():
    square = Polygon(((0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)))
    cut = clip_to_box(square, (-10.0, -10.0, 60.0, 80.0))
    assert sorted(cut.vertices) == sorted([(0.0, 0.0), (60.0, 0.0), (60.0, 80.0), (0.0, 80.0)])
    assert cut.area() == pytest.approx(60.0 * 80.0)


def test_region_wholly_outside_the_box_is_returned_unchanged():
    square = Polygon(((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)))
    assert clip_to_box(square, (20.0, 20.0, 30.0, 30.0)) is square


def test_circle_is_cut_along_its_own_boundary_polygon():
    c = Circle((0.0, 0.0), 100.0)
    cut = clip_to_box(c, (-200.0, -200.0, 200.0, 50.0))
    ys = [p[1] for p in cut.vertices]
    assert max(ys) == pytest.approx(50.0)
    assert min(ys) == pytest.approx(-100.0)
    inside = [p for p in c.boundary() if p[1] <= 50.0]
    assert all(p in cut.vertices for p in inside)


def test_mapping_a_sector_at_the_fence_verifies_with_every_point_inside():
    scene, kb = generate_scene(22), load_kb()
    res = verify(SECTOR_A_AT_FENCE, "m.crf", scene, kb)
    assert res.verdict == "valid", [(d.code, d.message) for d in res.diagnostics]
    top = scene.area.max[1] - kb.limits.tracking_margin_m
    ys = [w.p[1] for w in res.plan.uavs["UAV1"].waypoints]
    assert max(ys) <= top
    # the lanes still reach the sector's far edge: its top lane within a spacing of the fence
    assert max(ys) >= top - kb.limits.lane_spacing_m("scene", 100.0)


def test_a_mapped_region_beyond_the_fence_is_not_cut_the_check_reports_it():
    # the region itself crosses the fence (the area ends at 1,000 m): the margin may be cut,
    # the program's own region is not, and its lane outside the fence is CRF-E305 as before
    text = SECTOR_A_AT_FENCE.replace("scan sector A", "scan rect (-400, 900) (-100, 1030)")
    res = verify(text, "m.crf", generate_scene(22), load_kb())
    assert res.verdict == "invalid"
    e305 = [d for d in res.diagnostics if d.code == "CRF-E305"]
    assert e305 and e305[0].span.line == 10


_coord = st.floats(-500.0, 500.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(
    centre=st.tuples(_coord, _coord),
    radius=st.floats(5.0, 400.0),
    box=st.tuples(_coord, _coord, st.floats(1.0, 800.0), st.floats(1.0, 800.0)),
)
def test_clip_keeps_exactly_the_points_in_both(centre, radius, box):
    """Referee: on a grid of sample points, the cut region holds a point exactly when the
    region's own polygon and the box both do (a band of 1 mm at the edges aside)."""
    region = grow(Circle(centre, radius), 30.0)  # a mapping scan's grown region
    own = Polygon(tuple(region.boundary()))  # the polygon the lanes are laid on, and cut
    x0, y0, w, h = box
    b = (x0, y0, x0 + w, y0 + h)
    cut = clip_to_box(region, b)
    xs, ys = np.meshgrid(np.linspace(-1000, 1000, 81), np.linspace(-1000, 1000, 81))
    xs, ys = xs.ravel(), ys.ravel()
    in_box = (xs >= b[0]) & (xs <= b[2]) & (ys >= b[1]) & (ys <= b[3])
    both = np.asarray(own.contains_array(xs, ys), dtype=bool) & in_box
    if cut is region:  # kept whole: inside the box, or nothing of it inside
        assert both.sum() in (0, np.asarray(own.contains_array(xs, ys)).sum())
        return
    got = np.asarray(cut.contains_array(xs, ys), dtype=bool)
    edge = (np.minimum(np.abs(xs - b[0]), np.abs(xs - b[2])) < 1e-3) | (
        np.minimum(np.abs(ys - b[1]), np.abs(ys - b[3])) < 1e-3
    )
    assert np.array_equal(got[~edge], both[~edge])
