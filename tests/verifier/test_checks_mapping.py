"""The mapped-ground raster (cells wholly inside a footprint, first time) and coverage painting."""

from __future__ import annotations

import math

import numpy as np

from knowledge_base.distance import point_segment_distance_array
from knowledge_base.geometry import Circle, rect
from tests.support.checks import make_plan, make_rules, make_scene
from verifier.geometry.coverage import _paint, coverage_of
from verifier.geometry.raster import MappedRaster
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import AvoidRule, CoverRule


def _one_segment_plan(p0, p1, t1=10.0, sensor="scene"):
    wps = (Waypoint(0.0, p0, sensor), Waypoint(t1, p1))
    return Plan("m", "s", {"UAV1": UavTrack("UAV1", "inspector", wps)})


def test_hover_maps_only_cells_wholly_inside_the_disc():
    plan = _one_segment_plan((0.0, 0.0, 10.0), (0.0, 0.0, 10.0))
    r = MappedRaster.from_plan(plan, None, base_radius_m=0.0, bounds=(-20, -20, 20, 20))
    assert r.mapped_time(3.0, 3.0) == 0.0  # cell [2,4]^2: farthest corner 5.66 m
    assert r.mapped_time(7.0, 7.0) == math.inf  # cell [6,8]^2: corner at 11.3 m
    assert r.mapped_time(9.0, 1.0) == math.inf  # cell [8,10]x[0,2]: corner (10, 2) at 10.2 m
    assert r.mapped_time(7.0, 1.0) == 0.0  # cell [6,8]x[0,2]: corner (8, 2) at 8.2 m


def test_mapped_times_are_real_and_never_early():
    rng = np.random.default_rng(7)
    for _ in range(5):
        p0 = (*rng.uniform(-50, 50, 2), 20.0)
        p1 = (*rng.uniform(-50, 50, 2), 20.0)
        plan = _one_segment_plan(p0, p1, t1=100.0)
        r = MappedRaster.from_plan(plan, None, base_radius_m=0.0, bounds=(-80, -80, 80, 80))
        ts = np.linspace(0.0, 100.0, 2001)
        centre = np.array(p0[:2]) + (ts[:, None] / 100.0) * (np.array(p1[:2]) - np.array(p0[:2]))
        for j in range(0, r.ny, 7):
            for i in range(0, r.nx, 7):
                x0, y0 = r.xmin + i * 2.0, r.ymin + j * 2.0
                corners = np.array([(x0, y0), (x0 + 2, y0), (x0, y0 + 2), (x0 + 2, y0 + 2)])
                far = np.max(np.linalg.norm(centre[:, None, :] - corners[None], axis=2), axis=1)
                inside = far <= 20.0
                tm = r.t_mapped[j, i]
                if math.isinf(tm):
                    assert not inside.any()
                else:
                    k = int(round(tm / 0.05))  # at the reported time the cell is inside
                    assert far[k] <= 20.0 + 0.5
                    assert not inside[: max(0, k - 1)].any()  # and not before


def test_base_area_and_known_obstacles_count_as_mapped():
    plan = make_plan()
    r = MappedRaster.from_plan(plan, make_scene())
    assert r.mapped_time(10.0, 10.0) == 0.0 and r.mapped_time(0.0, 49.0) == math.inf
    assert r.mapped_time(400.0, 300.0) < 200.0  # under UAV1's lanes
    assert r.mapped_time(-500.0, -500.0) == math.inf
    every = MappedRaster.from_plan(plan, make_scene(known_obstacles=True))
    assert every.all_mapped and every.mapped_time(-500.0, -500.0) == 0.0
    assert r.mapped_fraction(rect((300, 200), (500, 400))) == 1.0


def test_painting_equals_brute_force_distance():
    rng = np.random.default_rng(5)
    xs = np.arange(-100, 100, 2.0) + 1
    ys = np.arange(-80, 120, 2.0) + 1
    gx, gy = np.meshgrid(xs, ys)
    segs = []
    for _ in range(80):
        p0 = np.r_[rng.uniform(-120, 120, 2), rng.uniform(0, 40)]
        p1 = np.r_[p0[:2] + rng.uniform(-60, 60, 2) * (rng.random() > 0.2), p0[2]]
        segs.append((p0, p1, "scan"))
    got = _paint(gx, gy, xs, ys, 2.0, segs)
    want = np.zeros_like(got)
    for p0, p1, _ in segs:
        want |= point_segment_distance_array(gx, gy, p0, p1) <= min(p0[2], p1[2])
    assert (got == want).all()


def test_coverage_reports_exclusions():
    plan = make_plan()
    rules = make_rules()
    cover = CoverRule(Circle((400.0, 300.0), 100.0), "infrared", 0.9, "the circle")
    hole = AvoidRule(Circle((400.0, 300.0), 30.0), 5.0, "the hole")
    res, miss = coverage_of(plan, cover, (hole,), (), 0.0)
    assert res.region_area_m2 == np.float64(res.region_area_m2)
    assert abs(res.excluded["avoid the hole"] - math.pi * 35.0**2) < 0.03 * math.pi * 35.0**2
    assert res.flyable_area_m2 + res.excluded_area_m2 == res.region_area_m2
    assert res.achieved == 1.0 and miss is None and res.cell_m == 2.0
    assert rules.covers  # the reference rules keep their objectives
