"""Replaying a flight's refinement events against the in-flight refiner (verifier.inflight),
shared by the tests of refinements that once declined: the unified intent planned by the
tactics planner, one form's program verified, then refined at each event in turn."""

from __future__ import annotations

from pathlib import Path

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.tactics import Policy, TacticsPlanner
from runtime.replan import RefineEvent, WorldKnowledge
from verifier import verify
from verifier.inflight.refine import make_refiner

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


class _Ground:
    class raster:  # noqa: N801 - stands in for the runtime's GroundMap.raster
        cell = 2.0


def program_of(scene, kb, form: str | None = None, policy: Policy | None = None) -> str:
    """The unified intent's program for `scene`: the attempt named `form`, else the one kept."""
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    team = TacticsPlanner(kb, policy or Policy())
    if form is None:
        return plan_mission(ctx, kb, backend=team, use_embeddings=False).program
    pkg = plan_mission(ctx, kb, backend=team, verify=None, use_embeddings=False)
    return next(a.program_text for a in pkg.attempts if a.name == form)


def stored_program(name: str) -> str:
    """A program as planned for a flight whose refinements are replayed, kept with the tests
    (tests/support/programs): the planner may change, the refiner's answer on it must not."""
    return (Path(__file__).parent / "programs" / f"{name}.crf").read_text(encoding="utf-8")


def replay(text: str, scene, kb, events: list) -> tuple[list, list]:
    """Refine the verified plan of `text` at each (t_s, kind, details, discovered, alerted) in
    turn, each on the plan the one before made; every refinement must be proved valid. The
    plans (the verified one first) and the records."""
    res = verify(text, "mission.crf", scene, kb)
    assert res.verdict == "valid"
    refine = make_refiner(text, "mission.crf", scene, kb)
    plans, records = [res.plan], []
    for t_s, kind, details, found, alerted in events:
        out = refine(RefineEvent(kind, t_s, tuple(plans[-1].uavs), details),
                     WorldKnowledge(t_s, plans[-1], {}, {}, found, alerted, _Ground()))  # fmt: skip
        assert out is not None, f"the refinement at t={t_s} s ({kind}) was declined"
        plan, record = out
        assert record.verdict == "valid" and record.plan_digest == plan.digest()
        plans.append(plan)
        records.append(record)
    return plans, records
