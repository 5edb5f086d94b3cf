"""The tactics planner: Algorithm 1 gives the spec's unified mission, pipelined and other plans."""

from __future__ import annotations

import re

import pytest

import dsl
from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.grounding.intent import Intent
from crf_compiler.grounding.rules import RulesGrounder
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.backend import PlannerBackend
from crf_compiler.planning.retrieval import (
    find_most_similar_exemplar,
    lexical_similarity,
    retrieve_knowledge,
)
from crf_compiler.planning.tactics import TacticsPlanner, sector_tour
from knowledge_base.generator import generate_scene

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


@pytest.fixture(scope="module")
def scene():
    return generate_scene(7)


def plan(text, scene, kb, **kw):
    ctx = ContextPackage(text, world_state_from_scene(scene, kb))
    return plan_mission(ctx, kb, verify=None, use_embeddings=False, **kw)


def strip_comments(text: str) -> str:
    lines = [re.sub(r"\s*#.*$", "", ln) for ln in text.splitlines()]
    return "\n".join(ln for ln in lines if ln.strip())


def tasks(program: str) -> list[str]:
    return re.findall(r"^task (.+?) \{$", program, re.M)


def test_tactics_planner_implements_the_seam(kb):
    assert isinstance(TacticsPlanner(kb), PlannerBackend)


def test_unified_mission_is_the_spec_example(scene, kb):
    pkg = plan(UNIFIED, scene, kb)
    assert pkg.status == "unverified" and pkg.verdict == "unverified"  # parse only: never valid
    assert pkg.candidate == "sequential"
    expected = kb.exemplar("unified-sar").program  # the spec's example, kept in the KB
    assert strip_comments(pkg.program) == strip_comments(expected)
    assert set(pkg.reasoning) >= {"analyze", "retrieve", "assign", "sequence"}
    assert "mapping before low-altitude search" in pkg.reasoning["sequence"]
    assert pkg.exemplar["id"] == "unified-sar" and pkg.exemplar["method"] == "lexical"
    assert pkg.task_tree["duty"] == "mission"


def test_pipelined_candidate_follows_the_mapper(scene, kb):
    pkg = plan(UNIFIED, scene, kb)
    piped = [a for a in pkg.attempts if a.name == "pipelined"]
    assert len(piped) == 1 and piped[0].verdict == "unverified"
    text = piped[0].program_text
    order = sector_tour(scene, scene.base[:2])
    assert sorted(order) == ["A", "B", "C", "D"]
    assert tasks(text) == (
        [f"mapping_{s} by UAV1" for s in order]
        + [f"homing by UAV1 after mapping_{order[-1]}.done"]
        + [f"search_{s} by UAV2 after mapping_{s}.done" for s in order]
        + ["relaying by UAV3"]
    )
    assert text.count("takeoff") == 3 and text.count("return") == 3
    assert "relay UAV1, UAV2 altitude 110 m" in text
    assert dsl.parse(text, "p.crf").ok


def test_sector_tour_starts_near_the_base_and_skips_avoided(kb):
    s = generate_scene(7)
    tour = sector_tour(s)
    without = sector_tour(s, excluded=frozenset({tour[1]}))
    assert without[0] == tour[0] and tour[1] not in without and len(without) == 3


def test_building_inspection_orbits_the_object(kb):
    s = generate_scene(7)
    label = next(o.label for o in s.known_obstacles() if o.label)
    word = label.split()[-1]
    pkg = plan(f"inspect the {label} twice", s, kb)
    assert pkg.intent.task_type == "inspect"
    assert re.search(
        rf'orbit object "{re.escape(label)}" radius \d+ m altitude 60 m laps 2 '
        r"with scene",
        pkg.program,
    ), pkg.program
    assert "task relaying by UAV3" in pkg.program and "relay UAV1 altitude 110 m" in pkg.program
    assert "UAV2" not in pkg.program  # only the UAVs the task needs
    station = [a for a in pkg.attempts if a.name == "fixed-relay"]
    assert station and "station (" in station[0].program_text
    assert word


def test_sector_search_maps_first_then_searches(scene, kb):
    pkg = plan("search sector C for survivors with thermal", scene, kb)
    p = pkg.program
    assert "scan sector C with scene pattern lawnmower altitude 100 m" in p
    assert "scan sector C with infrared pattern lawnmower altitude 30 m" in p
    assert "task searching by UAV2 after mapping.done" in p
    assert "cover sector C with infrared >= 95%" in p


def test_point_search_uses_a_spiral_disc(scene, kb):
    cx, cy = scene.zone.center
    pkg = plan(f"search around ({cx:.0f}, {cy:.0f}) for survivors with infrared", scene, kb)
    assert (
        f"scan circle ({cx:.0f}, {cy:.0f}) radius 150 m with infrared pattern spiral" in pkg.program
    )


def test_every_emitted_program_parses(scene, kb):
    texts = [
        UNIFIED,
        "search the zone but avoid the north-west quadrant",
        "map sector A",
        "inspect the marked point",
        "search sector D, finish within 40 min",
    ]
    for text in texts:
        pkg = plan(text, scene, kb)
        for a in pkg.attempts:
            assert dsl.parse(a.program_text, "x.crf").ok, (text, a.program_text)


def test_knowledge_retrieval_and_lexical_exemplar(scene, kb):
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    intent = RulesGrounder(kb).ground(ctx)
    assert isinstance(intent, Intent)
    k = retrieve_knowledge(intent, kb)
    names = [t.name for t in k.tactics]
    assert "wide-area-lawnmower-mapping" in names and "wide-area-lawnmower-search" in names
    assert "pipelined-map-and-search" in names
    assert any(r.id == 3 for r in k.rules)  # relay link
    m = find_most_similar_exemplar(
        "search but avoid the north-west quadrant", kb.exemplars, use_embeddings=False
    )
    assert m.id == "search-avoid-sector" and m.method == "lexical"
    assert lexical_similarity("map the zone", "map the zone") == pytest.approx(1.0)
    assert lexical_similarity("map", "orbit") == 0.0


def test_plans_are_deterministic(scene, kb):
    a, b = plan(UNIFIED, scene, kb), plan(UNIFIED, scene, kb)
    assert a.to_json()["attempts"] == b.to_json()["attempts"]


def test_overlapped_candidate_searches_once_the_first_sector_is_mapped(scene, kb):
    pkg = plan(UNIFIED, scene, kb)
    (over,) = [a for a in pkg.attempts if a.name == "overlapped"]
    first = sector_tour(scene, scene.base[:2])[0]
    assert f"task searching by UAV2 after mapping.covered(sector {first}, 95%) {{" in (
        over.program_text
    )
    assert "scan zone with infrared pattern lawnmower altitude 30 m" in over.program_text
    assert [a.name for a in pkg.attempts] == [
        "sequential",
        "overlapped",
        "pipelined",
        "coordinated-rows-lands",
        "coordinated-rows-late",
        "coordinated-rows",
        "coordinated-rows-escort",
        "coordinated",
    ]
    sequential_only = plan(UNIFIED + ", map everything first", scene, kb)
    assert [a.name for a in sequential_only.attempts] == ["sequential"]
