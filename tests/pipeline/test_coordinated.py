"""Coordinated map-and-search (issue 15): the tactics planner's `coordinated` form verifies and
starts the search soon after the mapper's first lane; a far zone mapped whole and then searched
exceeds the relay's endurance (CRF-E203) while the coordinated form of it verifies."""

from __future__ import annotations

import pytest

from crf_compiler.bench.floor import floor_s, plan_figures
from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.cells import zone_cells
from crf_compiler.planning.tactics import Policy, TacticsPlanner
from knowledge_base.generator import generate_scene
from verifier import verify

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


def forms(scene, kb) -> dict:
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    team = TacticsPlanner(kb, Policy(coordinated_search=True))
    pkg = plan_mission(ctx, kb, backend=team, verify=None, use_embeddings=False)
    return {a.name: a.program_text for a in pkg.attempts}


def test_cells_cover_the_zone_in_a_snake_from_the_base():
    cells = zone_cells((500.0, -450.0), 500.0, (0.0, 0.0))
    assert len(cells) == 8
    first = cells[0]
    # the first cell is the one nearest the base (its vertices nearest (0, 0))
    near = min(min(x * x + y * y for x, y in c) for c in cells)
    assert min(x * x + y * y for x, y in first) == near


@pytest.mark.slow
@pytest.mark.parametrize("seed", [7, 2])
def test_coordinated_unified_mission_verifies_and_search_follows_mapping(seed, kb):
    scene = generate_scene(seed)
    text = forms(scene, kb)["coordinated"]
    v = verify(text, "coordinated.crf", scene, kb)
    assert v.verdict == "valid", [d.code for d in v.errors]
    fig = plan_figures(v.plan, kb)
    assert fig["search_first_lane_s"] - fig["mapping_first_lane_s"] <= 200.0
    assert v.plan.duration_s < 2800.0
    assert v.plan.duration_s > floor_s(scene, kb)


def _far(scene):
    """The scene with its zone moved 200 m further from the base."""
    import dataclasses

    cx, cy = scene.zone.center
    k = 1.0 + 200.0 / (cx * cx + cy * cy) ** 0.5
    return dataclasses.replace(scene, zone=dataclasses.replace(scene.zone, center=(cx * k, cy * k)))


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="not done: moving seed 7's zone 200 m out leaves the operating area (E305/E308/E502 "
    "before E203); needs a generated far-zone scene with a larger operating area",
)
def test_far_zone_sequential_exceeds_endurance_coordinated_verifies(kb):
    scene = _far(generate_scene(7))
    f = forms(scene, kb)
    seq = verify(f["sequential"], "sequential.crf", scene, kb)
    assert "CRF-E203" in {d.code for d in seq.errors}
    coord = verify(f["coordinated"], "coordinated.crf", scene, kb)
    assert coord.verdict == "valid", [d.code for d in coord.errors]


def test_coordinated_forms_are_offered_by_default_and_can_be_left_out(kb):
    scene = generate_scene(7)
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    default = plan_mission(ctx, kb, verify=None, use_embeddings=False)
    names = [a.name for a in default.attempts]
    assert "coordinated-rows" in names and "coordinated" in names
    plain = TacticsPlanner(kb, Policy(coordinated_search=False))
    without = plan_mission(ctx, kb, backend=plain, verify=None, use_embeddings=False)
    assert not {"coordinated", "coordinated-rows"} & {a.name for a in without.attempts}
