"""The survivors-in-reach referee (crf_compiler.bench.reach): which survivors no searcher in its
duty band can see from outside the wind zones grown by the margins, checked on hand-worked
geometry."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from crf_compiler.bench.reach import shadowed
from knowledge_base.generator import generate_scene
from knowledge_base.scene import Survivor, WindZone


def _scene(survivors, zones):
    return replace(generate_scene(0), survivors=tuple(survivors), wind_zones=tuple(zones))


def _zone(z_m=40.0, r_m=80.0):
    return WindZone("wind-x", (0.0, 0.0, z_m), r_m, (12.0, 0.0, 0.0), 100.0, 150.0)


def _at(x, y=0.0, sid="s", thermal=0.9):
    return Survivor(sid, (x, y, 0.0), thermal)


def test_generated_scenes_six_and_23_each_hide_one_survivor_under_the_programs_margin(kb):
    # scene 6: wind-2 (centre z 57.7 m, r 85 m); survivor-2 lies 57.8 m from its centre. With
    # 3 + 20 m the zone's cross-section at 30 m is 104.4 m wide, and 87.8 m is as far as a
    # 30 m footprint reaches; at 10 m, 96.9 m against 67.8 m.
    assert shadowed(generate_scene(6), kb, 20.0) == ["survivor-2"]
    assert shadowed(generate_scene(23), kb, 20.0) == ["survivor-1"]
    # with the tracking margin alone a 30 m footprint reaches past the zone: nothing is hidden
    assert shadowed(generate_scene(6), kb) == [] and shadowed(generate_scene(23), kb) == []


def test_the_edge_of_reach_is_where_the_footprint_just_leaves_the_grown_zone(kb):
    # Zone centre z 40 m, r 80 m, grown by 3 m: at altitude h its cross-section is
    # sqrt(83^2 - (h - 40)^2); from h = 30 m (footprint 30 m) that is 82.40 m, and a survivor
    # is seen from outside once it lies more than 82.40 - 30 = 52.40 m from the centre. Lower
    # altitudes do worse (h = 10: 77.39 - 10 = 67.39 m).
    edge = math.sqrt(83.0**2 - 10.0**2) - 30.0
    inside, outside = _at(edge - 0.01, sid="in"), _at(edge + 0.01, sid="out")  # exact for one zone
    assert shadowed(_scene([inside, outside], [_zone()]), kb) == ["in"]


def test_a_high_zone_leaves_the_ground_under_it_in_reach_from_below(kb):
    # centre z 100 m, r 60 m: the grown sphere's bottom is at 37 m, above the whole duty band
    assert shadowed(_scene([_at(0.0)], [_zone(z_m=100.0, r_m=60.0)]), kb) == []


def test_a_survivor_too_cold_to_detect_is_never_in_reach(kb):
    assert shadowed(_scene([_at(900.0, thermal=0.3)], []), kb) == ["s"]


@settings(max_examples=25, deadline=None)
@given(x=st.floats(0.0, 200.0), z=st.floats(0.0, 90.0), r=st.floats(50.0, 100.0),
       extra=st.floats(0.0, 30.0))  # fmt: skip
def test_a_wider_margin_never_brings_a_survivor_into_reach(kb, x, z, r, extra):
    sc = _scene([_at(x)], [_zone(z, r)])
    if shadowed(sc, kb):
        assert shadowed(sc, kb, extra) == ["s"]


@pytest.mark.parametrize("dx", [-130.0, 250.0])
def test_moving_survivor_and_zone_together_keeps_the_verdict(kb, dx):
    base = shadowed(_scene([_at(40.0)], [_zone()]), kb)
    moved = _scene([_at(40.0 + dx, dx)], [replace(_zone(), center=(dx, dx, 40.0))])
    assert shadowed(moved, kb) == base == ["s"]
