"""The unified mission flown in MuJoCo with the refine hook: provisional legs re-routed around
what mapping reveals, wind zones announced in flight avoided, every refinement verified and
recorded in the trace with its hash; without re-planning the wind zone is entered (CRF-E307)."""

from __future__ import annotations

import json
import math

import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli as cli_main
from knowledge_base.generator import generate_scene
from knowledge_base.scene import scene_to_json
from runtime import simulate
from tests.support.paths import EXAMPLES
from verifier import verify
from verifier.geometry.exact import segment_solid_distance
from verifier.inflight.refine import make_refiner

EXAMPLE = EXAMPLES / "unified-sar.crf"
PROGRAM = EXAMPLE.read_text()


def fly(scene, kb, replan: bool = True):
    res = verify(PROGRAM, "unified-sar.crf", scene, kb)
    assert res.verdict == "valid"
    refine = make_refiner(PROGRAM, "unified-sar.crf", scene, kb, wind_alerts=replan)
    sim = simulate(res.plan, scene, kb, seed=0, verification=res, refine=refine, replan=replan)
    return res.plan, refine, sim


def _decisions(sim, kind):
    return [e for e in sim.trace_events if e["kind"] == "decision" and e["type"] == kind]


def assert_refined_flight(scene, kb, plan, refine, sim) -> None:
    m = sim.metrics
    assert m["violations"] == [], m["violations"][:3]
    assert m["success"] and all(row["met"] for row in m["objectives"])
    assert m["search_coverage"] >= 0.9  # the paper's figure, over the whole zone
    swaps = _decisions(sim, "replan")
    assert swaps and len(swaps) == len(refine.records) == m["replans"]
    assert [s["plan_digest"] for s in swaps] == [r.plan_digest for r in refine.records]
    assert refine.records[0].parent_digest == plan.digest()
    for a, b in zip(refine.records, refine.records[1:], strict=False):
        assert b.parent_digest == a.plan_digest  # each refines the one flying
    assert not _decisions(sim, "refine_declined") and not _decisions(sim, "failsafe_return")


def assert_clear_of_revealed(scene, kb, flown_plan_tracks) -> None:
    need = 10.0 + kb.limits.airframe_radius_m + kb.limits.tracking_margin_m
    for wps in flown_plan_tracks:
        for a, b in zip(wps, wps[1:], strict=False):
            for o in scene.obstacles:
                assert segment_solid_distance(a.p, b.p, o.solid())[0] >= need - 1e-3


def test_revealed_obstacles_rerouted_seed0(kb):
    """Fast representative case: 7 hidden obstacles under the search lanes of scene 0."""
    scene = generate_scene(0)
    plan, refine, sim = fly(scene, kb)
    assert_refined_flight(scene, kb, plan, refine, sim)
    assert any("re-routed" in c for r in refine.records for c in r.changes)
    final = refine.records[-1].plan  # every obstacle is known by the last refinement
    assert_clear_of_revealed(scene, kb, [final.uavs["UAV2"].waypoints])
    assert all(r.report.verdict == "valid" for r in refine.records)
    assert sim.metrics["survivors_found"] == sim.metrics["survivors_total"]


@pytest.mark.slow
def test_revealed_obstacles_rerouted_seed7(kb):
    scene = generate_scene(7)  # 6 obstacles, 2 known before flight
    assert sum(scene.is_known(o) for o in scene.obstacles) == 2
    plan, refine, sim = fly(scene, kb)
    assert_refined_flight(scene, kb, plan, refine, sim)


@pytest.mark.slow
def test_wind_zone_announced_in_flight(kb):
    from tests.verifier.test_refine_plan import wind_scene

    scene, _ = wind_scene(kb)
    zone = scene.wind_zones[0]
    plan, refine, sim = fly(scene, kb)
    assert_refined_flight(scene, kb, plan, refine, sim)
    assert refine.records[0].event == "wind_alert" and refine.records[0].t_s == zone.alert_s
    # without re-planning the same flight enters the zone once it is active
    _, _, blind = fly(scene, kb, replan=False)
    hits = [v for v in blind.metrics["violations"] if v["code"] == "CRF-E307"]
    assert hits and not blind.metrics["success"]
    assert min(v["t_s"] for v in hits) >= zone.active_s
    assert _decisions(blind, "alert_ignored")


_KNOWN_FAILURES = {  # measured over seeds 0-23; strict=False so that a fix shows up as XPASS
    1: "relay endurance: the detours of two wind zones and seven revealed obstacles leave UAV3 "
    "8 s over its usable endurance; the refinement is declined and UAV2 sent home",
}
SWEEP_SEEDS = range(24)  # the issue asks for at least 20 generated scenes


@pytest.mark.slow
@pytest.mark.parametrize(
    "seed",
    [
        pytest.param(s, marks=pytest.mark.xfail(reason=_KNOWN_FAILURES[s], strict=False))
        if s in _KNOWN_FAILURES
        else s
        for s in SWEEP_SEEDS
    ],
)
def test_unified_mission_over_generated_scenes(kb, seed):
    scene = generate_scene(seed)
    plan, refine, sim = fly(scene, kb)
    assert_refined_flight(scene, kb, plan, refine, sim)


@pytest.mark.slow
def test_crf_simulate_wires_the_refiner(tmp_path):
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(scene_to_json(generate_scene(0)))
    out = tmp_path / "out"
    res = CliRunner().invoke(cli_main, ["simulate", str(EXAMPLE), "--scene", str(scene_file),
                                        "--out", str(out), "--no-plots", "--format", "json"])  # fmt: skip
    assert res.exit_code == 0, res.output
    metrics = json.loads(res.output.strip().splitlines()[-1])
    assert metrics["success"] and metrics["replans"] >= 1
    trace = [json.loads(line) for line in (out / "trace.jsonl").read_text().splitlines()]
    swaps = [e for e in trace if e.get("type") == "replan"]
    assert len(swaps) == metrics["replans"]
    assert all(s["plan_digest"].startswith("sha256:") for s in swaps)
    assert math.isfinite(metrics["mission_time_s"])
