"""A relay planned at the ceiling is lowered the tracking margin inside it (117 m under a 120 m
ceiling); refined in flight, its track must be re-made at the same 117 m. Before, refinement
asked for the program's 120 m from a relay flying at 117 m and raised ValueError mid-flight."""

from __future__ import annotations

from knowledge_base.generator import generate_scene
from runtime.replan import RefineEvent, WorldKnowledge
from tests.support.paths import EXAMPLES
from verifier import verify
from verifier.inflight.refine import make_refiner

PROGRAM = (EXAMPLES / "sector-search.crf").read_text()  # relay UAV1, UAV2 altitude 120 m


class _Ground:
    class raster:  # noqa: N801 - stands in for the runtime's GroundMap.raster (2 m cells)
        cell = 2.0


def test_a_relay_at_the_ceiling_is_refined_at_its_planned_altitude(kb):
    scene = generate_scene(6)
    zone = scene.wind_zones[0]
    plan = verify(PROGRAM, "sector-search.crf", scene, kb).plan
    relay_z = {round(w.p[2], 3) for w in plan.uavs["UAV3"].waypoints if w.action == "relay"}
    assert relay_z == {117.0}
    refine = make_refiner(PROGRAM, "sector-search.crf", scene, kb)
    event = RefineEvent("wind_alert", zone.alert_s, ("UAV1", "UAV2", "UAV3"), {"zone": zone.id})
    knowledge = WorldKnowledge(zone.alert_s, plan, {}, {}, {}, (), _Ground())
    out = refine(event, knowledge)  # a refined plan or None (declined), never an exception
    if out is not None:
        refined = out[0].uavs["UAV3"].waypoints
        assert {round(w.p[2], 3) for w in refined if w.action == "relay"} == {117.0}
