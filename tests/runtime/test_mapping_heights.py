"""The runtime's map is never smaller than what the camera saw: a thin wall is mapped at its top
over its whole footprint (seed 20: a 1.6 m wall mapped ~10 m low from oblique rays, no conflict
raised, CRF-E301), every obstacle on ground the camera maps is found in that frame (rays 8 m
apart missed thin walls), and a scan maps ground up to where it ends."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime import simulate
from runtime.params import limits_from_kb
from runtime.scene_view import scene_view
from runtime.sensors import GroundMap, MappingCamera
from tests.support.runtime_plans import plan_of, scene, track, verified

# As seed 20's obstacle-4: 23.6 m long, 1.6 m thick, 25 m high, at about 34 deg.
WALL = {"id": "wall", "kind": "wall", "start": [600, -12], "end": [619.4, 1.4],
        "thickness_m": 1.6, "height_m": 25}  # fmt: skip


def _camera(obstacles=(WALL,)):
    view = scene_view(scene(obstacles=list(obstacles)))
    ground = GroundMap(view, 2.0, 50.0)
    return MappingCamera(ground, limits_from_kb(None).footprint_ratio), ground


def _axis(k: int, n: int) -> tuple[float, float]:
    s = k / (n - 1)
    (ax, ay), (bx, by) = WALL["start"], WALL["end"]
    return ax + s * (bx - ax), ay + s * (by - ay)


def test_a_thin_wall_seen_from_afar_is_mapped_at_its_top_along_its_length():
    cam, ground = _camera()
    # a mapping lane at 100 m passing 80 m off the wall: every ray that meets it is oblique
    for k, x in enumerate(np.arange(560.0, 661.0, 19.0)):
        new = cam.frame("UAV1", (float(x), -90.0, 100.0), 2.0 * k)
        if new:
            assert new == ["wall"] and cam.raised is not None
            x0, y0, x1, y1, ids = cam.raised
            assert ids == ("wall",)
            assert x0 <= 600 and y0 <= -12 and x1 >= 619.4 and y1 >= 1.4
    assert "wall" in ground.discovered
    for k in range(12):
        p = _axis(k, 12)
        assert ground.max_height_near(p, p, 0.0) == pytest.approx(25.0)


def test_a_low_leg_passing_the_thin_wall_sees_its_top():
    """The provisional-leg check asks the map for heights within its reach of the leg: a leg at
    30 m, 10.3 m from the wall's face, parallel to it (the seed-20 searcher's)."""
    cam, ground = _camera()
    for k, x in enumerate(np.arange(560.0, 661.0, 19.0)):
        cam.frame("UAV1", (float(x), -90.0, 100.0), 2.0 * k)
    (ax, ay), (bx, by) = WALL["start"], WALL["end"]
    L = math.hypot(bx - ax, by - ay)
    nx, ny = (by - ay) / L, -(bx - ax) / L  # the unit normal, south-east side
    off = 0.8 + 10.3
    a, b = (ax + off * nx, ay + off * ny), (bx + off * nx, by + off * ny)
    assert ground.max_height_near(a, b, 12.5) == pytest.approx(25.0)


def _scan_track(hover_s: float):
    """UAV3 maps at 100 m from its pad 300 m east (a relay's role: no link to keep); when its
    camera goes off."""
    tr = track("UAV3", "relay", (0, 25), 100.0, [(300, 25)], "scene", hover_s=hover_s)
    wps = tr.waypoints
    k = max(i for i, w in enumerate(wps) if w.sensor == "scene")
    return tr, wps[k + 1].t_s


def test_the_camera_maps_up_to_where_it_is_switched_off():
    """Frames come every 2 s; a scan ending 1.75 s after one lost its last stretch, which the
    verifier counts mapped (seed 12: a searcher at its 60 m bound over that ground, CRF-E304)."""
    _, t_off = _scan_track(0.0)
    tr, t_off = _scan_track((1.75 - t_off) % 2.0)
    assert t_off % 2.0 == pytest.approx(1.75)
    plan = plan_of(tr)
    res = simulate(plan, scene(), None, verification=verified(plan))
    # the cell 96 m ahead of the scan's end lies wholly inside the footprint there (100 m)
    assert not res.metrics["violations"]
    covered = res.ground.raster.covered_at
    assert covered(396.0, 25.0) <= t_off + 0.1 and covered(402.0, 25.0) == math.inf


# A wall thinner than any ray grid, east-west at y = 0 from x = 690 to 710 (in the zone).
THIN = {"id": "thin", "kind": "wall", "start": [690, 0], "end": [710, 0],
        "thickness_m": 0.2, "height_m": 30}  # fmt: skip


def test_an_obstacle_is_found_by_the_first_frame_whose_footprint_reaches_it():
    cam, ground = _camera([THIN])
    r = 100.0 * limits_from_kb(None).footprint_ratio
    assert cam.frame("UAV1", (700.0, r + 0.2, 100.0), 1.0) == []  # 0.1 m beyond its face
    assert cam.frame("UAV1", (700.0, r + 0.05, 100.0), 2.0) == ["thin"]
    assert ground.discovered == {"thin": 2.0}
    reach = math.hypot(10.0, 0.1)  # its bounding disc's box
    assert cam.raised[:4] == pytest.approx((700 - reach, -reach, 700 + reach, reach))
    assert cam.raised[4] == ("thin",)


def test_the_path_between_two_frames_finds_what_it_passes():
    """Frames come once a second; the footprint swept between two frames 60 m apart maps a
    capsule, and the wall beside its middle is found though neither frame's disc reaches it."""
    cam, ground = _camera([THIN])
    r = 100.0 * limits_from_kb(None).footprint_ratio
    y = r + 0.1 + 0.5  # the wall's face is 0.5 m inside the capsule's side
    assert cam.frame("UAV1", (650.0, y, 100.0), 1.0) == []
    assert math.hypot(40.0, y - 0.1) > r  # neither end's disc reaches the wall
    assert cam.frame("UAV1", (750.0, y, 100.0), 2.0) == ["thin"]


@given(
    st.lists(
        st.tuples(st.floats(500, 900), st.floats(-200, 200), st.floats(5, 120)),
        min_size=1,
        max_size=6,
    )
)
@settings(max_examples=60, deadline=None)
def test_every_obstacle_on_mapped_ground_is_found(frames):
    """The referee reads the raster, not the camera's geometry: any cell counted mapped that
    touches an obstacle's footprint means that obstacle was found by then."""
    obstacles = [
        THIN,
        {"id": "post", "kind": "cylinder", "center": [820, -80], "radius_m": 0.4, "height_m": 20},
        {"id": "hut", "kind": "box", "center": [600, 90], "size_m": [3, 1], "height_m": 4,
         "yaw_deg": 30},
    ]  # fmt: skip
    cam, ground = _camera(obstacles)
    for k, (x, y, z) in enumerate(frames):
        cam.frame("UAV1", (x, y, z), float(k))
    raster = ground.raster
    half_diag = raster.cell * math.sqrt(0.5)
    jj, ii = np.nonzero(np.isfinite(raster.first_s))
    for oid, solid in ground.solids.items():
        touching = [
            float(raster.first_s[j, i])
            for j, i in zip(jj, ii, strict=True)
            if solid.distance_2d(float(raster.xc[i]), float(raster.yc[j])) <= half_diag
        ]
        if touching:
            assert oid in ground.discovered and ground.discovered[oid] <= min(touching), oid
