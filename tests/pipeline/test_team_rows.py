"""Issue 18, the `teams-rows` form: every searcher flies out at once and holds over the first
lane of its first cell, over the safe transit altitude, until its mapper has mapped that cell;
the form verifies and is faster than `teams`, which waits for that mapping on the pad."""

from __future__ import annotations

import re

import pytest

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning import team_forms as F
from crf_compiler.planning.tactics import TacticsPlanner
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from verifier import verify

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


def _forms(fleet: str, seed: int):
    kb = load_kb(fleet=fleet)
    scene = generate_scene(seed, kb.fleet)
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    pkg = plan_mission(ctx, kb, backend=TacticsPlanner(kb), verify=None, use_embeddings=False)
    return {a.name: a.program_text for a in pkg.attempts}, scene, kb


def _task(text: str, name: str) -> tuple[str, list[str]]:
    m = re.search(rf"^task {name} by \w+( after [^{{]+)? {{\n(.*?)\n}}", text, re.M | re.S)
    assert m, name
    return (m.group(1) or "").strip(), [a.strip() for a in m.group(2).splitlines()]


@pytest.mark.parametrize("fleet", ["six", "nine"])
def test_searchers_fly_out_and_hold_over_their_first_cell(fleet):
    forms, scene, kb = _forms(fleet, 0)
    text = forms["teams-rows"]
    firsts = re.findall(r"^task (search_\d+_1) by (\w+)", text, re.M)
    assert len(firsts) == sum(1 for s in kb.fleet.values() if s.role == "searcher")
    for name, _ in firsts:
        after, actions = _task(text, name)
        assert after == ""  # takes off at once
        assert actions[0].startswith("takeoff")
        goto = re.match(r"goto \((-?\d+), (-?\d+)\) altitude (\d+) m", actions[1])
        assert goto and float(goto.group(3)) >= 63.0  # over the safe transit bound
        assert re.match(r"hold until mapping_\d_1\.done$", actions[2])
        assert actions[3].startswith("scan ")
    v = verify(text, "teams-rows.crf", scene, kb)
    assert v.verdict == "valid", [(d.code, d.message) for d in v.diagnostics if d.is_error]
    teams = verify(forms["teams"], "teams.crf", scene, kb)
    assert v.plan.duration_s < teams.plan.duration_s - 30.0


def test_the_hold_is_at_the_outer_lane_end_nearest_the_pad():
    cell = "polygon (0, 0) (400, 0) (400, 250) (0, 250)"

    class Scene:
        @staticmethod
        def uav_start(_):
            return type("S", (), {"position": (450.0, -100.0, 0.0)})

    north = F._hold_lead(Scene, "UAV2", cell, "mapping_1_1.done", 66.0, True)
    assert north == ("goto (400, 27) altitude 66 m", "hold until mapping_1_1.done")
    south = F._hold_lead(Scene, "UAV2", cell, "mapping_1_1.done", 66.0, False)
    assert south[0] == "goto (400, 223) altitude 66 m"
