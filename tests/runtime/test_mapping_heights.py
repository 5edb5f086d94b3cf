"""The runtime's map is never smaller than what the camera saw: a thin wall seen only by oblique
rays (its sides) is mapped at its top over its whole footprint (seed 20: a 1.6 m wall mapped
~10 m low, no conflict raised, CRF-E301), and a scan maps ground up to where it ends."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime import simulate
from runtime.params import SimSettings, limits_from_kb
from runtime.scene_view import scene_view
from runtime.sensors import GroundMap, MappingCamera
from runtime.world import build_world
from tests.support.runtime_plans import plan_of, scene, track, verified

# As seed 20's obstacle-4: 23.6 m long, 1.6 m thick, 25 m high, at about 34 deg.
WALL = {"id": "wall", "kind": "wall", "start": [600, -12], "end": [619.4, 1.4],
        "thickness_m": 1.6, "height_m": 25}  # fmt: skip


def _camera():
    view = scene_view(scene(obstacles=[WALL]))
    world = build_world(view, SimSettings(), ["UAV1", "UAV2", "UAV3"])
    ground = GroundMap(view, 2.0, 50.0)
    lim = limits_from_kb(None)
    cam = MappingCamera(world, ground, 24, lim.footprint_ratio, np.random.default_rng(20))
    return cam, ground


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
