"""The tactics planner's candidate forms of a mission (Algorithm 1's decompositions), primary
first, and what each form means: sequential, overlapped, pipelined, whole-zone, fixed-relay, and
the two coordinated map-and-search forms (issue 15): `coordinated-rows` (full-width rows, the
mapper one row ahead of the searcher and in step with it, `planning.rows`) and `coordinated`
(cells in two columns, `planning.cells`)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from crf_compiler.grounding.context import fmt_num, fmt_point
from crf_compiler.grounding.intent import Intent
from crf_compiler.planning.cells import polygon_text, zone_cells
from crf_compiler.planning.rows import coordinated_rows
from crf_compiler.planning.tree import Decomposition

CIRCULAR = ("NE", "NW", "SW", "SE")
# The coordinated-rows forms, by when the relay heads home (planning.rows.relay_tail): as the
# searcher begins its last lane, once it has searched what the relay's pad does not reach,
# or after everyone has landed (the mapper then waits over the last row)
ROW_FORMS = (
    ("coordinated-rows-lands", "begun"),
    ("coordinated-rows-late", "far"),
    ("coordinated-rows", "home"),
    ("coordinated-rows-escort", ""),
)
# The forms whose relay has a tail (`planning.rows.relay_tail`: waits on other tasks after its
# `relay`, lowered in flight by verifier.inflight.known since 237cfb5); `Policy.relay_lands_early`
# (on by default) offers them
TAIL_LEAVES = ("begun", "far")
SIGNS = {"NE": (1, 1), "NW": (-1, 1), "SW": (-1, -1), "SE": (1, -1)}

NOTES = {
    "pipelined": "mapping and search pipelined sector by sector",
    "overlapped": "search of the zone starting once the first sector is mapped",
    "coordinated": "mapper and searcher cell by cell as a team: the mapper maps the "
    "next cell while the searcher searches the one before, one relay serving both",
    "coordinated-rows": "mapper and searcher row by row across the zone, in step: the mapper "
    "maps the next row alongside the searcher's lanes, one relay serving both; the mapper goes "
    "home after its last row, mapping the searcher's way home",
    "coordinated-rows-lands": "coordinated-rows with the relay landing with the searcher: home "
    "as the searcher begins its last lane",
    "coordinated-rows-late": "coordinated-rows with the relay landing with the searcher: home "
    "once the part of the last row out of reach from its pad is searched",
    "coordinated-rows-escort": "coordinated-rows with the mapper waiting over the last row "
    "and the relay serving both until they have landed",
    "fixed-relay": "a fixed relay station instead of a moving relay",
    "whole-zone": "scans of the whole zone, lanes routed around the avoided sector",
    "sequential": "map everything, then search",
}


def sector_tour(
    scene: Any, base_xy: tuple[float, float] = (0.0, 0.0), excluded: frozenset[str] = frozenset()
) -> list[str]:
    """The zone's quadrants in scan order, as scene sector names, without `excluded` ones:
    nearest the base first, then around the zone without crossing an excluded sector, towards
    the nearer neighbour when both ways are open (ties: counter-clockwise)."""
    cx, cy = scene.zone.center
    r = scene.zone.radius_m / 2.0
    allowed = [q for q in CIRCULAR if scene.sector_label(q) not in excluded]
    if not allowed:
        return []

    def dist(q: str) -> float:
        sx, sy = SIGNS[q]
        return round(math.hypot(cx + sx * r - base_xy[0], cy + sy * r - base_xy[1]), 6)

    start = min(allowed, key=lambda q: (dist(q), CIRCULAR.index(q)))
    i = CIRCULAR.index(start)

    def run(step: int) -> list[str]:
        out = []
        for k in range(1, 4):
            q = CIRCULAR[(i + k * step) % 4]
            if q not in allowed:
                break
            out.append(q)
        return out

    ccw, cw = run(1), run(-1)
    if len(ccw) != len(cw):
        first = ccw if len(ccw) > len(cw) else cw
    else:
        first = ccw if not ccw or dist(ccw[0]) <= dist(cw[0]) else cw
    order = [start, *first] + [q for q in (cw if first is ccw else ccw) if q not in first]
    order += [q for q in sorted(allowed, key=dist) if q not in order]  # not adjacent: jump
    return [scene.sector_label(q) for q in order]


def candidate_forms(
    policy: Any, kb: Any, intent: Intent, scene: Any
) -> list[tuple[str, Decomposition, str]]:
    """(name, decomposition, relay tactic) per form, primary first (the fixed order the
    pipeline tries). The coordinated forms are offered when `policy.coordinated_search` is
    set (the default) or the operator asks for a pipelined schedule, not when the operator
    asks for everything to be mapped first."""
    region = intent.spatial_context.region
    if intent.target.kind == "point" and intent.task_type in ("search", "map_and_search", "map"):
        region = (
            f"circle {fmt_point(intent.target.coordinates)} radius "
            f"{fmt_num(policy.point_search_radius_m)} m"
        )
    avoided = {c.value for c in intent.of_kind("avoid")}
    sectors: tuple[str, ...] = ()
    sectors_split: tuple[str, ...] = ()
    if region == "zone":
        excluded = frozenset(v.removeprefix("sector ") for v in avoided if v.startswith("sector "))
        sectors = tuple(sector_tour(scene, scene.base[:2], excluded))
        sectors_split = () if len(sectors) == 4 else sectors
    sensor = "infrared" if intent.has("use_thermal_imaging") else "scene"
    team = [c.amount for c in intent.of_kind("team")]
    pair = intent.task_type == "inspect" and bool(team) and team[0] >= 2
    base = Decomposition(
        intent.task_type,
        region,
        sensor_for_inspection=sensor,
        inspect_sensors=("scene", "infrared") if pair else (),
        sectors=sectors_split,
        ground_known=bool(scene.known.obstacles),
        relay_needed=intent.task_type != "relay",
    )
    out = [("sequential", base, "moving_relay")]
    schedule = [c.value for c in intent.of_kind("schedule")]
    mapped_search = intent.task_type == "map_and_search" or (
        intent.task_type == "search" and not scene.known.obstacles
    )
    if mapped_search and sectors and "sequential" not in schedule:
        piped = replace(base, sectors=sectors, pipelined=True)
        follow = replace(base, follow=sectors[0])
        at = 0 if "pipelined" in schedule else 1
        out[at:at] = [
            ("overlapped", follow, "moving_relay"),
            ("pipelined", piped, "moving_relay"),
        ]
    # the operator's "map everything first" rules the team forms out
    coordinated = (policy.coordinated_search or "pipelined" in schedule) and (
        "sequential" not in schedule
    )
    if mapped_search and region == "zone" and not sectors_split and coordinated:
        z = scene.zone
        for name, leaves in ROW_FORMS:
            if leaves in TAIL_LEAVES and not policy.relay_lands_early:
                continue
            rows = coordinated_rows(scene, kb, relay_leaves=leaves)
            if rows:
                out.append((name, replace(base, rows=rows), "moving_relay"))
        cells = zone_cells(z.center, z.radius_m, scene.base[:2], rows=policy.cell_rows)
        cells_text = tuple(polygon_text(c) for c in cells)
        out.append(("coordinated", replace(base, cells=cells_text), "moving_relay"))
    if sectors_split:  # a sector avoided: also scan the zone, lanes routed around it
        out.append(("whole-zone", replace(base, sectors=()), "moving_relay"))
    if intent.task_type == "inspect":
        out.append(("fixed-relay", base, "station"))
    return out
