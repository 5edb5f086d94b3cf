"""Lawnmower over a region with a hole by boustrophedon cells (issue 15): lanes stay out of the
hole and off the ground beyond it, the free part is covered, and the scan is shorter than the
whole region's; a hole in the middle splits the lanes into four cells."""

from __future__ import annotations

import math

import numpy as np
import pytest

from knowledge_base.geometry import Circle, Polygon, QuarterDisc
from verifier.geometry.keepout import grow
from verifier.lowering.patterns import coverage_fraction, in_keepout, scan_paths

ZONE = Circle((-439.2, 415.0), 500.0)
NW = grow(QuarterDisc((-439.2, 415.0), 500.0, "NW"), 23.0)  # avoid sector NW margin 20 m


def _samples(cand, step=1.0):
    pts = np.asarray(cand.points)
    out = []
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(2, math.ceil(np.linalg.norm(b - a) / step) + 1)
        out.append(a + np.linspace(0, 1, n)[:, None] * (b - a))
    return np.vstack(out)


@pytest.mark.parametrize("alt, r", [(100.0, 100.0), (30.0, 30.0)])
def test_zone_without_its_nw_sector_in_cells(alt, r):
    whole = scan_paths(ZONE, "lawnmower", alt, footprint_radius_m=r, directions_deg=(0.0,))
    cells = scan_paths(ZONE, "lawnmower", alt, footprint_radius_m=r, directions_deg=(0.0,),
                       holes=[NW])  # fmt: skip
    assert len(cells) == 4 and all("cells" in c.label for c in cells)
    for c in cells:
        lanes = [k for k in c.kinds if k == "lane"]
        assert lanes
        # lanes and turns never enter the hole (only joins between cells may, routed later)
        pts = np.asarray(c.points)
        for (a, b), kind in zip(zip(pts[:-1], pts[1:], strict=True), c.kinds, strict=True):
            if kind != "connector":
                xs = np.linspace(a[0], b[0], 20)
                ys = np.linspace(a[1], b[1], 20)
                assert not in_keepout([NW], xs, ys).any(), (kind, a, b)
        s = _samples(c)
        # nothing flown round the far side of the hole: within the zone grown by a footprint
        assert np.hypot(s[:, 0] - ZONE.center[0], s[:, 1] - ZONE.center[1]).max() <= 500 + r
        assert coverage_fraction(ZONE, c.points, r, cell_m=4.0, keepouts=[NW]) >= 0.99
        assert c.length_m < 0.9 * whole[0].length_m


def test_a_hole_in_the_middle_makes_four_cells_swept_one_by_one():
    square = Polygon(((0, 0), (600, 0), (600, 600), (0, 600)))
    hole = Polygon(((200, 200), (400, 200), (400, 400), (200, 400)))
    (c, *_) = scan_paths(square, "lawnmower", 30.0, footprint_radius_m=30.0,
                         directions_deg=(0.0,), holes=[hole], start_xy=(0.0, 0.0))  # fmt: skip
    assert "in 4 cells" in c.label
    assert c.kinds.count("connector") == 3
    assert coverage_fraction(square, c.points, 30.0, cell_m=4.0, keepouts=[hole]) >= 0.99
    segs = zip(c.points[:-1], c.points[1:], strict=True)
    lanes = [ab for ab, k in zip(segs, c.kinds, strict=True) if k == "lane"]
    # no lane spans the hole: each lies wholly left of, right of, below or above it
    for a, b in lanes:
        ys = a[1]
        if 200 < ys < 400:
            assert max(a[0], b[0]) < 200 or min(a[0], b[0]) > 400


def test_no_hole_keeps_the_whole_region_lawnmower():
    a = scan_paths(ZONE, "lawnmower", 30.0, footprint_radius_m=30.0)
    b = scan_paths(ZONE, "lawnmower", 30.0, footprint_radius_m=30.0, holes=())
    assert [c.points for c in a] == [c.points for c in b]
