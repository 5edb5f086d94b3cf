"""The coordinated-rows form (issue 15): rows across the zone from the side away from the base,
the mapper one row ahead of the searcher and in step with it; proved by the verifier."""

from __future__ import annotations

import math
import re

import pytest

from crf_compiler.bench.floor import floor_s, plan_figures
from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.rows import (
    LANES_PER_ROW,
    far_end,
    far_pieces,
    row_edges,
    row_height,
    wait_point,
)
from crf_compiler.planning.tactics import Policy, TacticsPlanner
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from verifier import verify

UNIFIED = "map the zone, then search it for survivors with thermal, keep a relay link"


def _rows_program(scene, kb, name: str = "coordinated-rows-lands") -> str:
    """The program of form `name`, the relay's landing with the searcher offered too."""
    ctx = ContextPackage(UNIFIED, world_state_from_scene(scene, kb))
    team = TacticsPlanner(kb, Policy(coordinated_search=True, relay_lands_early=True))
    pkg = plan_mission(ctx, kb, backend=team, verify=None, use_embeddings=False)
    return next(a.program_text for a in pkg.attempts if a.name == name)


def _task(text: str, name: str) -> list[str]:
    body = re.search(rf"task {name} by \w+(?: after [^\n]*)? \{{(.*?)\n\}}", text, re.S)
    return [ln.strip() for ln in body.group(1).strip().splitlines()]


def test_rows_run_from_the_far_side_to_the_base_and_cover_the_zone():
    center, radius, base = (476.3, -453.4), 500.0, (0.0, 0.0)
    height = row_height(radius, 54.0)
    assert height == pytest.approx(LANES_PER_ROW * 1000.0 / 19)  # 19 lanes, the fewest
    edges = row_edges(center, radius, base, height)
    assert edges[0] == pytest.approx(center[1] - radius)  # the base is above: start at the bottom
    assert edges[-1] == pytest.approx(center[1] + radius)
    steps = [b - a for a, b in zip(edges, edges[1:], strict=False)]
    assert all(s == pytest.approx(height) for s in steps[:-1])
    assert steps[-1] == pytest.approx(height / 2)  # the odd lane: a last row of one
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
    # it follows the mapper along row 1 once the start of its first lane is mapped
    assert lines[2].startswith("hold until mapping_1.covered(polygon ") and lines[2].endswith(
        "90%)"
    )
    assert lines[3].startswith("scan polygon")
    hx, hy = map(int, re.search(r"goto \((-?\d+), (-?\d+)\)", lines[1]).groups())
    box = [tuple(map(int, p)) for p in re.findall(r"\((-?\d+), (-?\d+)\)", lines[2])]
    assert hx in {x for x, _ in box} and min(y for _, y in box) < hy < max(y for _, y in box)
    # the mapper flies out to row 1's far end and maps rows 1 and 2 in one go
    assert _task(text, "mapping_1")[1].startswith("goto (")
    assert [ln.split(" ")[0] for ln in _task(text, "mapping_2")] == ["scan"]
    # mapping rows 1 and 2 at once, then row k once the searcher has finished row k - 2
    assert re.search(r"task mapping_2 by UAV1 \{", text)
    for k in range(3, rows + 1):
        assert f"task mapping_{k} by UAV1 after searching_{k - 2}.done {{" in text
    # the mapper goes home once its last row is mapped, the searcher after its last scan
    assert f"task homing by UAV1 after mapping_{rows}.done {{" in text
    assert f"task homing_UAV2 by UAV2 after searching_{rows}.done {{" in text
    assert _task(text, "homing_UAV2") == ["return"]
    home = _rows_program(scene, kb, "coordinated-rows")  # the default: refined in flight
    assert f"task homing by UAV1 after mapping_{rows}.done {{" in home
    assert _task(home, "relaying") == ["takeoff 80 m", "relay UAV1, UAV2 altitude 80 m", "return"]
    escort = _rows_program(scene, kb, "coordinated-rows-escort")
    assert f"task homing by UAV1 after searching_{rows}.covered(" in escort
    assert "until" not in " ".join(_task(escort, "relaying"))


def test_rows_relay_lands_with_the_searcher(kb):
    """The relay serves both until the mapper's last scan (its way home) is done, waits where
    it reaches the searcher's last two rows until the searcher has begun its last lane, flies
    ahead of it to its pad, waits there for the last scan to end and comes down from a height
    it takes as long to leave as the searcher takes to get home and land."""
    scene = generate_scene(7)
    text = _rows_program(scene, kb)
    n = len(re.findall(r"^task searching_\d+ by UAV2", text, re.M))
    lines = _task(text, "relaying")
    assert lines[:2] == ["takeoff 110 m", f"relay UAV1, UAV2 altitude 110 m until mapping_{n}.done"]
    m = re.fullmatch(r"goto \((-?\d+), (-?\d+)\) altitude (\d+) m", lines[2])
    low = int(m.group(3))
    assert 60 <= low < 110 and low % 5 == 0
    assert re.fullmatch(rf"hold until searching_{n}\.covered\(polygon [^%]*, 5%\)", lines[3])
    pad = scene.uav_start("UAV3").position
    assert lines[4:] == [
        f"goto ({pad[0]:g}, {pad[1]:g}) altitude {low} m",
        f"hold until searching_{n}.done",
        "return",
    ]
    # the mapper's last scan is the searcher's way home: a strip ending at the base
    last_map = _task(text, f"mapping_{n}")[-1]
    assert last_map.startswith("scan polygon ") and "with scene" in last_map


def test_wait_point_reaches_the_last_row_and_the_far_side_of_the_one_before():
    rows = [
        [(0.0, 100.0), (800.0, 100.0), (800.0, 200.0), (0.0, 200.0)],
        [(100.0, 0.0), (700.0, 0.0), (700.0, 100.0), (100.0, 100.0)],
    ]
    x, y = wait_point(rows, 50.0, 400.0, (0.0, 0.0), 400.0)
    assert y == 50.0
    assert x == pytest.approx(800.0 - math.sqrt(400.0**2 - 150.0**2))  # the far corner
    assert all(math.hypot(px - x, py - y) <= 400.0 + 1e-6 for px, py in rows[1])
    assert wait_point(rows, 50.0, 400.0, (0.0, 0.0), 200.0) is None  # too far apart


def test_far_pieces_are_the_row_beyond_reach_in_x():
    row = [(100.0, 0.0), (700.0, 0.0), (700.0, 50.0), (100.0, 50.0)]
    (piece,) = far_pieces(row, (0.0, 25.0), 350.0)
    xs = [p[0] for p in piece]
    assert min(xs) == pytest.approx(math.sqrt(350.0**2 - 25.0**2))
    assert max(xs) == pytest.approx(700.0)
    assert far_pieces(row, (0.0, 25.0), 20.0) is None  # no part of the row within reach
    assert far_pieces(row, (0.0, 25.0), 800.0) == []  # all of it within reach
    late = _rows_program(generate_scene(7), load_kb(), "coordinated-rows-late")
    assert re.search(r"hold until searching_\d+\.covered\(polygon [^%]*, 90%\)", late)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [7, 13])
def test_rows_program_verifies_faster_than_the_cells(seed, kb):
    """The first of the rows forms that verifies (seed 13: the relay heading home as the
    searcher begins its last lane loses it, CRF-E401, the late variant keeps it)."""
    scene = generate_scene(seed)
    for name in ("coordinated-rows-lands", "coordinated-rows-late", "coordinated-rows"):
        v = verify(_rows_program(scene, kb, name), "rows.crf", scene, kb)
        if v.verdict == "valid":
            break
    assert v.verdict == "valid", [d.code for d in v.errors]
    fig = plan_figures(v.plan, kb)
    assert fig["searcher_wait_s"] < 60.0
    assert v.plan.duration_s < 2350.0  # the cells form plans 2,650-2,700 s on these scenes
    assert v.plan.duration_s > floor_s(scene, kb)
    ends = {u: t.waypoints[-1].t_s for u, t in v.plan.uavs.items()}
    assert ends["UAV3"] <= ends["UAV2"] + 30.0  # the relay lands about with the searcher
