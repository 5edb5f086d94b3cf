"""Relay synthesis round an avoided sector (issue 15): z3's avoidance cuts follow the sector's
own boundary (not the disc round its bounding box, ~100 m wider on every side), a crossing is
cut by one line for the knots inside it and its own line for each end, and avoid-northwest's
relay tracks are found on the scenes where synthesis gave up (CRF-U901 on 4, 5, 6, 12, 13)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from knowledge_base.generator import generate_scene
from knowledge_base.geometry import QuarterDisc
from verifier import verify
from verifier.relay.cuts import bad_runs, region_cut, run_cuts

SECTOR = QuarterDisc((476.3, -453.4), 500.0, "NW")  # scene 7's avoided sector
MARGIN = 23.0
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "avoid-northwest.crf"


def _holds(cut, p) -> bool:
    ux, uy, rhs = cut
    return ux * round(p[0] * 1000) + uy * round(p[1] * 1000) >= rhs


def test_a_cut_is_a_tangent_of_the_widened_sector_near_the_segment():
    # a segment across the sector's north tip (476, 47): pushed north, just past the margin
    a, b = (520.0, -6.0), (420.0, -6.0)
    cut = region_cut(SECTOR, MARGIN, [a, b])
    ring = np.asarray(SECTOR.boundary())
    assert not any(_holds(cut, p) for p in ring)  # the whole sector lies beyond the line
    ux, uy, rhs = cut
    n = math.hypot(ux, uy)
    offset = rhs / n / 1000.0 - max((ux * x + uy * y) / n for x, y in ring)
    assert MARGIN <= offset <= MARGIN + 0.1  # tight: the old disc stood ~100 m off


def test_a_crossing_is_cut_once_inside_and_at_each_end():
    track = [(5.0 * k, (600.0 - 40.0 * k, -6.0, 110.0)) for k in range(10)]
    runs = bad_runs(SECTOR, MARGIN, track)
    assert len(runs) == 1
    k0, k1 = runs[0]
    cuts = run_cuts(runs, track)
    assert [list(segs) for _, segs in cuts] == [[k0], [k1], list(range(k0 + 1, k1))]
    # segments that keep their margin need no cut
    clear = [(0.0, (0.0, 100.0, 110.0)), (60.0, (700.0, 100.0, 110.0))]
    assert bad_runs(SECTOR, MARGIN, clear) == []


@pytest.mark.slow
@pytest.mark.parametrize("seed", [4, 5, 6, 7, 8, 12, 13])
def test_avoid_northwest_verifies_where_the_relay_gave_up(seed, kb):
    v = verify(EXAMPLE.read_text(), EXAMPLE.name, generate_scene(seed), kb)
    assert v.verdict == "valid", [d.code for d in v.errors]
