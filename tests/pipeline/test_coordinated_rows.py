"""The coordinated-rows form (issue 15): rows across the zone from the side away from the base,
the mapper one row ahead of the searcher and in step with it; proved by the verifier."""

from __future__ import annotations

import math
import re

import pytest

from crf_compiler.bench.floor import floor_s, plan_figures
from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.rows import LANES_PER_ROW, ROW_SLACK_M, far_end, row_edges
from crf_compiler.planning.tactics import Policy, TacticsPlanner
from knowledge_base.generator import generate_scene
from verifier import verify

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


def _rows_program(scene, kb) -> str:
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    team = TacticsPlanner(kb, Policy(coordinated_search=True))
    pkg = plan_mission(ctx, kb, backend=team, verify=None, use_embeddings=False)
    return next(a.program_text for a in pkg.attempts if a.name == "coordinated-rows")


def test_rows_run_from_the_far_side_to_the_base_and_cover_the_zone():
    center, radius, base = (476.3, -453.4), 500.0, (0.0, 0.0)
    height = LANES_PER_ROW * 54.0 - ROW_SLACK_M
    edges = row_edges(center, radius, base, height)
    assert edges[0] == pytest.approx(center[1] - radius)  # the base is above: start at the bottom
    assert edges[-1] == pytest.approx(center[1] + radius)
    steps = [b - a for a, b in zip(edges, edges[1:], strict=False)]
    assert all(s == pytest.approx(height) for s in steps[:-1])
    assert 0.0 < steps[-1] <= height * 1.25 + 1e-9  # the rest: at most one lane more
    # the far end of a chord is the one away from the base in x, inside the zone
    x, y = far_end(center, radius, base, center[1])
    assert x > center[0] and math.hypot(x - center[0], y - center[1]) < radius


def test_rows_program_holds_the_searcher_and_keeps_the_mapper_in_step(kb):
    scene = generate_scene(7)
    text = _rows_program(scene, kb)
    rows = len(re.findall(r"^task searching_\d+ by UAV2", text, re.M))
    assert rows >= 8
    first = re.search(r"task searching_1 by UAV2 \{(.*?)\n\}", text, re.S).group(1)
    lines = [ln.strip() for ln in first.strip().splitlines()]
    assert (
        lines[0] == "takeoff 60 m" and lines[1].startswith("goto ") and "altitude 70 m" in lines[1]
    )
    assert lines[2] == "hold until mapping_1.done" and lines[3].startswith("scan polygon")
    # mapping rows 1 and 2 at once, then row k once the searcher has finished row k - 2
    assert re.search(r"task mapping_2 by UAV1 \{", text)
    for k in range(3, rows + 1):
        assert f"task mapping_{k} by UAV1 after searching_{k - 2}.done {{" in text
    assert f"task homing by UAV1 after searching_{rows}.covered(" in text


@pytest.mark.slow
@pytest.mark.parametrize("seed", [7, 13])
def test_rows_program_verifies_faster_than_the_cells(seed, kb):
    scene = generate_scene(seed)
    v = verify(_rows_program(scene, kb), "rows.crf", scene, kb)
    assert v.verdict == "valid", [d.code for d in v.errors]
    fig = plan_figures(v.plan, kb)
    assert fig["searcher_wait_s"] < 120.0
    assert v.plan.duration_s < 2450.0  # the cells form plans 2,650-2,700 s on these scenes
    assert v.plan.duration_s > floor_s(scene, kb)
