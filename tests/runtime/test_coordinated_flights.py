"""Whole flights of the coordinated form (issue 15) that broke rules in flight the verifier had
proved: seed 20 passed 10.3 m from a thin wall mapped at 666 s (CRF-E301: its height mapped from
its sides, ~10 m low, so no conflict was raised), seed 12 flew at its 60 m bound over ground the
plan had mapped in a scan's last 1.9 s, which no camera frame saw (CRF-E304)."""

from __future__ import annotations

import pytest

from crf_compiler.bench import mission
from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.factory import BackendOptions
from crf_compiler.planning.tactics import Policy, TacticsPlanner
from knowledge_base.generator import generate_scene

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


@pytest.mark.slow
@pytest.mark.parametrize("seed", [12, 20])
def test_coordinated_flight_keeps_clearance_and_mapped_ground(seed, kb):
    scene = generate_scene(seed)
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    team = TacticsPlanner(kb, Policy(coordinated_search=True))
    pkg = plan_mission(ctx, kb, backend=team, verify=None, use_embeddings=False)
    text = next(a.program_text for a in pkg.attempts if a.name == "coordinated")
    job = mission.SceneJob(seed, seed, ("full",), BackendOptions(), use_embeddings=False)
    run = mission._empty_run(job, scene, "full", 0.0)
    sim = mission._fly(run, text, scene, kb, job, replan=True, unverified=False)
    assert run["verdict"] == "valid" and sim is not None
    codes = {v["code"] for v in sim.metrics["violations"]}
    assert not codes & {"CRF-E301", "CRF-E304"}, sim.metrics["violations"][:3]
    assert run["success"]
