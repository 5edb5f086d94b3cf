"""Issue 18, the `teams-rows` form: every searcher flies out at once and holds over the first
lane of its first cell, over the safe transit altitude, until its mapper has mapped that cell;
the form verifies and is faster than `teams`, which waits for that mapping on the pad."""

from __future__ import annotations

import math
import re

import pytest

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning import team_leads as L
from crf_compiler.planning import teams as T
from crf_compiler.planning.emit import TaskBlock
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
        assert re.match(r"hold until mapping_\d_1\.(done|covered\(polygon .+, 100%\))$", actions[2])
        assert actions[3].startswith("scan ")
    # the variants move area between the teams: the first cut lies west, then east
    first = [re.search(r"^task search_1_1 by \w+ \{\n(?:.*\n)*?  scan polygon (.*?) with",
                       forms[f], re.M).group(1) for f in ("teams-rows-west", "teams-rows",
                                                          "teams-rows-east")]  # fmt: skip
    east = [max(float(x) for x, _ in re.findall(r"\((-?\d+), (-?\d+)\)", p)) for p in first]
    assert east[0] < east[1] < east[2]
    v = verify(text, "teams-rows.crf", scene, kb)
    assert v.verdict == "valid", [(d.code, d.message) for d in v.diagnostics if d.is_error]
    teams = verify(forms["teams"], "teams.crf", scene, kb)
    assert v.plan.duration_s < teams.plan.duration_s - 30.0


def test_the_hold_is_at_the_outer_lane_end_nearest_the_pad():
    cell = "polygon (0, 0) (400, 0) (400, 250) (0, 250)"
    assert L.hold_point(cell, (450.0, -100.0), True) == (400.0, 27.0)
    assert L.hold_point(cell, (-50.0, 300.0), False) == (0.0, 223.0)


def test_the_searcher_waits_for_the_strip_the_mappers_first_lane_maps():
    kb = load_kb(fleet="six")
    lim = kb.limits
    row = "polygon (0, 0) (400, 0) (400, 250) (0, 250)"
    # 310 m of grown cell (250 + 2 x 30): two lanes 157 m apart, the first at -30 + 76.5
    reach = L.first_lane_reach(f"scan {row} with scene pattern lawnmower altitude 100 m "
                               "spacing 157 m", lim, True)  # fmt: skip
    assert reach == pytest.approx(-30.0 + 76.5 + 90.0)
    south = L.first_lane_reach(f"scan {row} with scene pattern lawnmower altitude 100 m "
                               "spacing 157 m", lim, False)  # fmt: skip
    assert south == pytest.approx(250.0 - (reach - 0.0))
    search = TaskBlock("search_1_1", "UAV5", ["takeoff 60 m", f"scan {row} with infrared "
                       "pattern lawnmower altitude 30 m"], "mapping_1_1.done")  # fmt: skip
    mapping = TaskBlock("mapping_1_1", "UAV4", [f"scan {row} with scene pattern lawnmower "
                        "altitude 100 m spacing 157 m"])  # fmt: skip
    assert L.lead(search, mapping, (-20.0, 0.0), 66.0, lim, True)
    assert search.after == ""
    assert search.actions[1] == "goto (0, 27) altitude 66 m"
    assert search.actions[2] == (
        "hold until mapping_1_1.covered(polygon (0, 0) (400, 0) (400, 136) (0, 136), 100%)"
    )
    # lanes 180 m apart (the first at y = 35 maps to 125) and a cell starting 40 m inside the
    # row: the first lane maps less than its first two lanes, so it waits for the whole row
    wide = TaskBlock("mapping_1_1", "UAV4", [f"scan {row} with scene pattern lawnmower "
                     "altitude 100 m spacing 180 m"])  # fmt: skip
    inner = "polygon (0, 40) (400, 40) (400, 250) (0, 250)"
    late = TaskBlock("search_2_1", "UAV7", ["takeoff 70 m", f"scan {inner} with infrared "
                     "pattern lawnmower altitude 30 m"], "mapping_1_1.done")  # fmt: skip
    assert L.lead(late, wide, (-20.0, 0.0), 72.0, lim, True)
    assert late.actions[1:3] == ["goto (0, 67) altitude 72 m", "hold until mapping_1_1.done"]


def test_lane_rows_lay_the_fewest_lanes_and_outer_columns_are_smaller():
    center, r, spacing = (400.0, 500.0), 500.0, 54.0
    lay = T.lane_layout(center, r, (0.0, 0.0), 4, 4, spacing, (0.93, 1.0, 1.0, 0.93))
    edges = [center[1] - r, *lay.y_cuts, center[1] + r]
    lanes = [math.ceil((b - a) / spacing - 1e-9) for a, b in zip(edges, edges[1:], strict=False)]
    assert sum(lanes) == math.ceil(2.0 * r / spacing) == 19  # equal rows (250 m) lay 20
    assert lanes == [5, 5, 5, 4] and lay.row_order == (0, 1, 2, 3)  # the base is south
    north = T.lane_layout(center, r, (0.0, 2000.0), 4, 4, spacing)
    assert north.row_order == (3, 2, 1, 0) and north.y_cuts[0] - (center[1] - r) < 215.0
    equal = T.layout(center, r, (0.0, 0.0), 4, 4)  # the outer columns' cuts move outwards
    assert lay.x_cuts[0] < equal.x_cuts[0] and lay.x_cuts[2] > equal.x_cuts[2]
    assert lay.x_cuts[1] == pytest.approx(center[0])


def test_low_forms_lower_the_relays_for_the_last_rows():
    """`teams-rows-low` (six UAVs): each relay relays at its height until the searchers it
    serves have begun their last rows, then at 70 m; it lands sooner after the last UAV it
    serves, and the plan (seed 0) is shorter than teams-rows'. Nine UAVs (a spare relay): not
    offered."""
    forms, scene, kb = _forms("six", 0)
    text = forms["teams-rows-low"]
    for uav, high, start in (
        ("UAV6", "110", "mapping_1_4.done"),
        ("UAV3", "80", "mapping_2_4.done"),
    ):
        name = re.search(rf"^task (relaying_\d+) by {uav} ", text, re.M).group(1)
        _, actions = _task(text, name)
        served = re.match(r"relay (.+) altitude", actions[1]).group(1)
        assert actions == [
            f"takeoff {high} m",
            f"relay {served} altitude {high} m until {start}",
            f"relay {served} altitude 70 m",
            "return",
        ]
    low = verify(text, "low.crf", scene, kb)
    assert low.verdict == "valid", [(d.code, d.message) for d in low.diagnostics if d.is_error]
    rows = verify(forms["teams-rows"], "rows.crf", scene, kb)
    assert (round(low.plan.duration_s, 1), round(rows.plan.duration_s, 1)) == (1353.7, 1374.9)
    nine, _, _ = _forms("nine", 0)
    assert not any(name.endswith("-low") for name in nine)
