"""Issue 18, the tier forms (`planning.tiers`): the zone's full-width rows cut into a far and a
near tier, each team of the six-UAV fleet flying the three-UAV coordinated-rows discipline over
its own tier (`planning.rows` lays out a part of the rows)."""

from __future__ import annotations

import re

import pytest

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning import rows
from crf_compiler.planning.tactics import Policy, TacticsPlanner
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from verifier import verify

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"
_POINT = re.compile(r"\((-?\d+(?:\.\d+)?), (-?\d+(?:\.\d+)?)\)")


def _points(text: str) -> list[tuple[float, float]]:
    return [(float(x), float(y)) for x, y in _POINT.findall(text)]


def test_a_part_of_the_rows_numbers_its_tasks_from_one_and_flies_out_to_its_first_row():
    kb, scene = load_kb(), generate_scene(0)
    whole = rows.coordinated_rows(scene, kb)
    near = rows.coordinated_rows(scene, kb, "begun", (4, len(whole)))
    assert len(whole) == 10 and len(near) == 6
    assert [s.region for s in near[:-1]] == [s.region for s in whole[4:-1]]
    # row 5 is the part's first: both fly out to its far end, the searcher holds over its
    # first lane until mapping_1 has mapped the start of it
    goto, hold = near[0].searcher_lead
    y5 = [p[1] for p in _points(whole[4].region)]
    hold_y = _points(goto)[0][1]
    assert max(y5) - 30.0 < hold_y < max(y5)  # the lane 27 m inside the row's far edge
    assert hold.startswith("hold until mapping_1.covered(")
    assert near[1].mapper_then == () and near[2].mapper_then[0].startswith(
        "hold until searching_2.covered("
    )
    assert near[-1].relay_leaves == "begun"


def test_a_far_part_ends_with_both_scans_capped_at_the_far_side_and_the_mapper_released_late():
    kb, scene = load_kb(), generate_scene(0)
    far = rows.coordinated_rows(scene, kb, "", (0, 4))
    last = far[-1]
    rest, cap = last.search_region.split(";")
    assert last.map_region == last.search_region
    cx = scene.zone.center[0]  # the base lies west of the zone: the far side is east
    assert min(x for x, _ in _points(cap)) > cx + 300.0
    assert max(x for x, _ in _points(cap)) - min(x for x, _ in _points(cap)) <= 100.0 + 1.0
    # the mapper goes home once the searcher has covered 90 % of the cap, its last scan
    assert last.mapper_release == f"searching_4.covered({cap}, 90%)"
    assert not any("way" in a or a.startswith("scan") for a in last.mapper_then)


def _forms(seed: int):
    kb = load_kb(fleet="six")
    scene = generate_scene(seed, kb.fleet)
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    planner = TacticsPlanner(kb, Policy(fleet_tiers=True))
    pkg = plan_mission(ctx, kb, backend=planner, verify=None, use_embeddings=False)
    return {a.name: a.program_text for a in pkg.attempts}, scene, kb


def _searched_y(text: str, uav: str) -> tuple[float, float]:
    ys = []
    for block in re.findall(rf"^task \w+ by {uav}\b.*?\n}}", text, re.M | re.S):
        for scan in re.findall(r"scan (polygon [^\n]*?) with infrared", block):
            ys += [p[1] for p in _points(scan)]
    return min(ys), max(ys)


def _end_s(text: str, scene, kb) -> float:
    v = verify(text, "m.crf", scene, kb)
    assert v.verdict == "valid", [(d.code, d.message) for d in v.diagnostics if d.is_error]
    return max(t.waypoints[-1].t_s for t in v.plan.uavs.values())


def test_six_uav_tiers_split_the_rows_verify_and_fly_full_width_lanes():
    forms, scene, kb = _forms(8)
    assert [n for n in forms if n.startswith("tiers")] == ["tiers", "tiers-lands"]
    text = forms["tiers-lands"]
    # the far team (the western pads, UAV4-UAV6) searches rows 1-4, the near team the rest
    far, near = _searched_y(text, "UAV5"), _searched_y(text, "UAV2")
    z = scene.zone
    cy = z.center[1]
    if scene.base[1] > cy:  # mirrored, so that the far side (away from the base) is north
        far, near, cy = (-far[1], -far[0]), (-near[1], -near[0]), -cy
    assert far[1] == pytest.approx(cy + z.radius_m, abs=8.0)
    assert near[0] == pytest.approx(cy - z.radius_m, abs=8.0)
    assert far[0] == near[1]  # the tiers meet at one row edge
    assert re.search(r"^task mapping_1_4 by UAV4 after searching_1_2\.done", text, re.M)
    assert re.search(r"^task searching_2_1 by UAV2 \{", text, re.M)
    # full-width lanes: the widest row's scan spans the zone's chord there
    widest = max(
        (
            max(x for x, _ in _points(s)) - min(x for x, _ in _points(s))
            for s in re.findall(r"scan (polygon [^\n]*?) with infrared", text)
        ),
    )
    assert widest > 1.9 * z.radius_m
    assert _end_s(text, scene, kb) < _end_s(forms["teams-rows-low"], scene, kb)


def test_tier_forms_are_offered_only_when_asked_and_only_by_the_tactics_planner():
    from crf_compiler.planning.factory import BackendError, BackendOptions, build_backend

    kb = load_kb(fleet="six")
    assert not build_backend(BackendOptions(), kb).planner.policy.fleet_tiers
    assert build_backend(BackendOptions(fleet_tiers=True), kb).planner.policy.fleet_tiers
    with pytest.raises(BackendError, match="--tiers"):
        build_backend(BackendOptions(name="openai", model="m", fleet_tiers=True), kb)
