"""Survivors beside wind zones: a low leg re-routed round a zone kept a ring 10 m past the zone's
disc at the mapping altitude, as if the mapper's detour left all that ground unmapped. The
mapper's footprint (radius = its altitude) reaches far inside its own keep-out, so the low
keep-out now follows the ground the refined mapping really leaves unmapped
(verifier.inflight.unmapped_ground) and is else the zone's own disc at the leg's altitude.
Default mission, seed 2: survivors 1 and 4, 66 and 86 m from wind-1's centre, were missed
(the searcher came no nearer than 82 and 96 m); now it passes within 10 m of both."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import pytest

from verifier.geometry.keepout import wind_disc
from verifier.inflight.path import Hazards, conflicts
from verifier.inflight.unmapped_ground import unmapped_beside

ZONE = SimpleNamespace(id="wind-1", center=(0.0, 0.0, 80.0), radius_m=60.0, active_s=0.0)
MARGIN_M = 13.0  # rule margin 10 m + tracking margin 3 m


def _orbit(radius_m: float, z_m: float, a0: float, a1: float, n: int = 72) -> list:
    """A mapping track on an arc round the zone (angles in degrees), as scene segments."""
    pts = [(radius_m * math.cos(math.radians(a)), radius_m * math.sin(math.radians(a)), z_m)
           for a in [a0 + (a1 - a0) * k / n for k in range(n + 1)]]  # fmt: skip
    pairs = zip(pts, pts[1:], strict=False)
    return [(float(k), float(k + 1), p, q) for k, (p, q) in enumerate(pairs)]


def _hazards(segments) -> Hazards:
    hz = Hazards([], [ZONE], 5.0, 5.0, MARGIN_M, 63.0, (100.0,))
    ground = unmapped_beside([ZONE], segments, (100.0,), MARGIN_M, 3.0, (900.0, 900.0), 50.0,
                             False)  # fmt: skip
    return replace(hz, unmapped=ground)


def test_where_the_mapping_footprint_covers_the_zone_the_low_keep_out_is_its_own_disc():
    ring = _hazards(_orbit(72.0, 100.0, 0.0, 360.0))  # the detour at 100 m, 100 m footprint
    own = wind_disc(ZONE, 30.0, MARGIN_M)
    assert own.radius == pytest.approx(53.19, abs=0.01)
    assert ring.disc(ZONE, 30.0).radius == pytest.approx(own.radius)
    assert ring.unmapped_keepouts(ZONE, 30.0) == []
    # before (nothing known of the ground): the disc at 100 m with 10 m more margin (80.6 m)
    old = Hazards([], [ZONE], 5.0, 5.0, MARGIN_M, 63.0, (100.0,))
    assert old.disc(ZONE, 30.0).radius == pytest.approx(wind_disc(ZONE, 100.0, 23.0).radius)
    lane = ((-150.0, 55.0, 30.0), (150.0, 55.0, 30.0))  # 55 m from the centre: beside the disc
    assert conflicts(ring, *lane, 10.0) == []
    assert conflicts(old, *lane, 10.0) == ["wind-1"]
    assert ring.disc(ZONE, 70.0).radius == pytest.approx(wind_disc(ZONE, 70.0, MARGIN_M).radius)


def test_low_legs_keep_off_the_ground_the_mapping_leaves_unmapped_and_only_that():
    # one mapping lane at x = 40 m, 100 m up: the ground west of x = -60 m is never mapped
    lane = _hazards([(0.0, 100.0, (40.0, -300.0, 100.0), (40.0, 300.0, 100.0))])
    keep = lane.unmapped_keepouts(ZONE, 30.0)
    assert len(keep) == 1  # one patch: west of the lane, within 60 m of the mapping disc
    reach = 3.0 + 3 * math.sqrt(2.0)  # tracking margin, half a cell's and a cell's diagonal
    x0, _y0, x1, _y1 = keep[0].bounds()
    r_near = wind_disc(ZONE, 100.0, MARGIN_M).radius + 60.0
    assert x0 == pytest.approx(-r_near - reach, abs=1.5)
    assert x1 == pytest.approx(-59.0 + reach, abs=1.0)  # a cell reaching past x = -60 m
    ground = lane.unmapped["wind-1"]
    assert keep[0].contains_array(ground.xs, ground.ys).all()
    mapped = ((-50.0, 60.0, 30.0), (-50.0, 120.0, 30.0))  # beside the disc, over mapped ground
    unmapped = ((-58.0, 60.0, 30.0), (-58.0, 120.0, 30.0))  # within reach of unmapped ground
    east = ((55.0, -100.0, 30.0), (55.0, 100.0, 30.0))
    assert conflicts(lane, *mapped, 10.0) == [] and conflicts(lane, *east, 10.0) == []
    assert conflicts(lane, *unmapped, 10.0) == ["wind-1"]
    old = Hazards([], [ZONE], 5.0, 5.0, MARGIN_M, 63.0, (100.0,))  # the ring: 80.6 m
    assert conflicts(old, *mapped, 10.0) == ["wind-1"]
    assert lane.unmapped_keepouts(ZONE, 70.0) == []  # above the transit altitude: any ground


@pytest.mark.slow
def test_default_mission_seed2_the_searcher_passes_the_survivors_beside_wind_1():
    """`crf bench mission --seed 2` at e052b12 (the program stored as flown): the refinement at
    437.7 s (wind-1 announced) keeps the searcher's low lanes round wind-1's disc at 30 m; its
    infrared footprint (30 m) now reaches survivors 1 and 4 (82.2 and 95.9 m before)."""
    from knowledge_base.distance import point_segment_distance
    from knowledge_base.generator import generate_scene
    from knowledge_base.kb import load_kb
    from tests.support.refine_replay import replay, stored_program

    kb, scene = load_kb(), generate_scene(2)
    o5, o4 = {"obstacle-5": 228.0}, {"obstacle-4": 376.0}
    plans, records = replay(stored_program("rows_lands_seed2"), scene, kb, [
        (228.0, "obstacles_revealed", {"obstacles": ["obstacle-5"],
                                       "legs_from_s": {"UAV2": 228.0}}, o5, ()),
        (332.32, "wind_alert", {"zone": "wind-2"}, o5, ("wind-2",)),
        (437.72, "wind_alert", {"zone": "wind-1"}, {**o5, **o4}, ("wind-2", "wind-1")),
    ])  # fmt: skip
    assert any(c.startswith("UAV2 scan") and "around wind-1" in c for c in records[-1].changes)
    wps = plans[-1].uavs["UAV2"].waypoints
    low_ir = [(a.p[:2], b.p[:2]) for a, b in zip(wps, wps[1:], strict=False)
              if b.t_s > 437.72 and a.sensor == "infrared" and a.p[2] == b.p[2] == 30.0]  # fmt: skip
    near = {s.id: min(point_segment_distance(s.position[:2], a, b) for a, b in low_ir)
            for s in scene.survivors if s.id in ("survivor-1", "survivor-4")}  # fmt: skip
    assert near["survivor-1"] < 15.0 and near["survivor-4"] < 15.0, near
