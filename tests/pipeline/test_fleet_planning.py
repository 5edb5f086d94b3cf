"""Fleets beyond three (issue 18): the tactics planner divides the zone among teams of the six-
and nine-UAV fleets; the teams form verifies and takes at most 0.55x (six) and 0.4x (nine) of
the three-UAV plan; nine UAVs fly every searcher and relay."""

from __future__ import annotations

import math
import re

import pytest

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning import teams as T
from crf_compiler.planning.tactics import TacticsPlanner
from knowledge_base.generator import generate_scene
from knowledge_base.geometry import Polygon
from knowledge_base.kb import load_kb
from verifier import verify

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


def _attempts(fleet: str | None, seed: int) -> tuple[dict, object, object]:
    kb = load_kb(fleet=fleet) if fleet else load_kb()
    scene = generate_scene(seed, kb.fleet) if fleet else generate_scene(seed)
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    pkg = plan_mission(ctx, kb, backend=TacticsPlanner(kb), verify=None, use_embeddings=False)
    return {a.name: a.program_text for a in pkg.attempts}, scene, kb


def _searcher_lane_s(plan, uav: str) -> float:
    w = plan.uavs[uav].waypoints
    return sum(b.t_s - a.t_s for a, b in zip(w, w[1:], strict=False) if a.sensor == "infrared")


def test_equal_area_chords():
    assert T.chord_offsets(2) == pytest.approx([0.0], abs=1e-12)
    quarter = T.chord_offsets(4)
    assert quarter == pytest.approx([-0.40397, 0.0, 0.40397], abs=1e-4)


@pytest.mark.parametrize("fleet,searchers", [("six", 2), ("nine", 4)])
def test_columns_cover_the_zone_with_equal_areas(fleet, searchers):
    kb = load_kb(fleet=fleet)
    scene = generate_scene(3, kb.fleet)
    z = scene.zone
    lay = T.layout(z.center, z.radius_m, scene.base[:2], searchers, 4)
    areas = []
    for c in range(searchers):
        disc = [Polygon(tuple(p)) for p in T.cells(lay, c, c)]
        areas.append(sum(_clipped_area(p, z) for p in disc))
    assert sum(areas) == pytest.approx(3.14159 * z.radius_m**2, rel=0.01)
    assert max(areas) / min(areas) < 1.02
    teams, spare = T.form_teams(kb, scene, 100.0, 110.0)
    assert sorted(u for t in teams for u in t.searchers) == sorted(
        u for u, s in kb.fleet.items() if s.role == "searcher"
    )
    assert len(teams) == 2 and len(spare) == (1 if fleet == "nine" else 0)


def _clipped_area(poly: Polygon, zone) -> float:
    """The area of a cell inside the zone disc (a grid of 5 m points)."""
    import numpy as np

    xs = np.arange(zone.center[0] - zone.radius_m, zone.center[0] + zone.radius_m, 5.0) + 2.5
    ys = np.arange(zone.center[1] - zone.radius_m, zone.center[1] + zone.radius_m, 5.0) + 2.5
    gx, gy = (g.ravel() for g in np.meshgrid(xs, ys))
    keep = (gx - zone.center[0]) ** 2 + (gy - zone.center[1]) ** 2 <= zone.radius_m**2
    return float(poly.contains_array(gx[keep], gy[keep]).sum()) * 25.0


@pytest.mark.parametrize("fleet", ["six", "nine"])
def test_team_forms_come_first_use_every_searcher_and_are_deterministic(fleet):
    forms, _, kb = _attempts(fleet, 4)
    rows = ["teams-rows", "teams-rows-west", "teams-rows-east"]
    low = [f"{name}-low" for name in rows] if fleet == "six" else []  # no spare relay
    expected = [*rows, *low, "teams", "teams-sequential"]  # no tier forms: Policy.fleet_tiers
    assert list(forms)[: len(expected)] == expected
    text = forms["teams"]
    for uav, spec in kb.fleet.items():
        if spec.role != "relay":
            assert re.search(rf"^task \w+ by {uav}\b", text, re.M), uav
    served = [r.split(", ") for r in re.findall(r"^  relay (.+) altitude", text, re.M)]
    n_relays = sum(1 for s in kb.fleet.values() if s.role == "relay")
    assert len(served) == n_relays  # six: one per team; nine: the third relay flies too
    assert len(re.findall(r"^  link \w+ -- base", text, re.M)) == n_relays
    field = sorted(u for u, s in kb.fleet.items() if s.role != "relay")
    assert sorted(u for group in served for u in group) == field  # each served once
    for group in served:  # and bound to that relay by a stated link
        relay = re.search(rf"^  link {group[0]} -- (UAV\d+) <= 400 m", text, re.M).group(1)
        assert all(re.search(rf"^  link {u} -- {relay} <= 400 m", text, re.M) for u in group)
    assert forms == _attempts(fleet, 4)[0]


def test_nine_uav_relays_serve_compact_pairs_west_to_east():
    kb = load_kb(fleet="nine")
    scene = generate_scene(4, kb.fleet)
    teams, spare = T.form_teams(kb, scene, 100.0, 110.0)
    groups = T.relay_groups(teams, spare)
    west, east = teams
    assert [g.served for g in groups] == [
        (west.inspector, west.searchers[0]),
        (west.searchers[1], east.searchers[0]),
        (east.inspector, east.searchers[1]),
    ]
    assert len({g.relay for g in groups}) == 3 and groups[1].relay == spare[0]
    heights = sorted(
        [t.map_altitude_m for t in teams] + [g.altitude_m for g in groups] + [T.HIGH_TRANSIT_M]
    )
    assert min(b - a for a, b in zip(heights, heights[1:], strict=False)) >= 7.0
    six = load_kb(fleet="six")
    six_teams, six_spare = T.form_teams(six, generate_scene(4, six.fleet), 100.0, 110.0)
    assert [g.relay for g in T.relay_groups(six_teams, six_spare)] == [t.relay for t in six_teams]


def test_three_uav_fleet_is_offered_no_team_form():
    forms, _, _ = _attempts(None, 4)
    assert not any(name.startswith("teams") for name in forms)


@pytest.fixture(scope="module")
def three_uav_s() -> float:
    """The three-UAV plan's duration on scene 4 (its chosen, sequential form)."""
    three, scene3, kb3 = _attempts(None, 4)
    v3 = verify(three["sequential"], "sequential.crf", scene3, kb3)
    assert v3.verdict == "valid"
    return v3.plan.duration_s


@pytest.mark.parametrize("fleet,ratio", [("six", 0.55), ("nine", 0.4)])
def test_teams_form_verifies_uses_every_uav_balanced_and_fast(fleet, ratio, three_uav_s):
    forms, scene, kb = _attempts(fleet, 4)
    v = verify(forms["teams"], "teams.crf", scene, kb)
    assert v.verdict == "valid", [(d.code, d.message) for d in v.diagnostics]
    lanes = [_searcher_lane_s(v.plan, u) for u, s in kb.fleet.items() if s.role == "searcher"]
    assert min(lanes) > 0 and max(lanes) / min(lanes) <= 1.3
    for uav in kb.fleet:  # every UAV of the fleet flies, the nine-UAV fleet's third relay too
        assert max(w.p[2] for w in v.plan.uavs[uav].waypoints) > 20.0, uav
    assert v.plan.duration_s <= ratio * three_uav_s


@pytest.mark.slow
@pytest.mark.parametrize("fleet,seed", [("six", 0), ("six", 7), ("nine", 5), ("nine", 9)])
def test_pipeline_chooses_a_teams_rows_plan(fleet, seed):
    kb = load_kb(fleet=fleet)
    scene = generate_scene(seed, kb.fleet)
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    pkg = plan_mission(ctx, kb, use_embeddings=False)
    assert pkg.status == "ok" and pkg.candidate.startswith("teams-rows")
    assert pkg.verdict == "valid"


def _mapping_lane_ys(plan, uav: str) -> list[float]:
    """The heights (y) of a mapper's east-west lanes (level scene-camera runs over 100 m)."""
    w = plan.uavs[uav].waypoints
    return sorted(
        a.p[1]
        for a, b in zip(w, w[1:], strict=False)
        if a.sensor == "scene" and abs(a.p[1] - b.p[1]) < 0.5 and abs(a.p[0] - b.p[0]) > 100
    )


def test_team_mapping_lanes_are_evenly_spaced_over_the_band():
    """Issue 18, seeds 2 and 6: a row scan that starts or ends inside an announced wind zone is
    cut where it comes out, and the ground its lane left is mapped by no neighbour at 1.8 x the
    altitude; the refinement then keeps every low leg that much farther from the zone and the
    searchers miss survivors beside it. Rows' lanes are spread evenly over their cells: no two
    consecutive lanes of a band farther apart than 160 m (the default at 100 m: 180 m). Teams of
    two searchers (nine UAVs) keep the default spacing."""
    forms, scene, kb = _attempts("six", 4)
    text = forms["teams"]
    assert re.search(r"with scene pattern lawnmower altitude 100 m spacing 15\d(\.\d)? m", text)
    v = verify(text, "teams.crf", scene, kb)
    assert v.verdict == "valid", [(d.code, d.message) for d in v.diagnostics if d.is_error]
    teams, _ = T.form_teams(kb, scene, 100.0, 110.0)
    for team in teams:
        ys = _mapping_lane_ys(v.plan, team.inspector)
        gaps = [b - a for a, b in zip(ys, ys[1:], strict=False) if b - a > 1.0]
        assert len(gaps) >= 4, ys
        assert max(gaps) <= 160.0, (team.inspector, ys)
    nine = _attempts("nine", 4)[0]["teams"]
    assert "with scene" in nine and not re.search(r"with scene .* spacing", nine)


def test_even_spacing_keeps_the_lane_count():
    cell = [(0.0, 0.0), (500.0, 0.0), (500.0, 250.0), (0.0, 250.0)]
    s = T.even_spacing_m(cell, 180.0, 30.0)
    grown = 250.0 + 60.0 + T.GROWN_SLACK_M
    assert math.ceil(grown / s) == math.ceil(grown / 180.0) == 2
    assert 150.0 < s < 160.0
    assert T.even_spacing_m(cell, 400.0, 30.0) == pytest.approx(grown, abs=0.1)  # one lane
