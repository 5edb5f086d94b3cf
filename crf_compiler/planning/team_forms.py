"""The team forms of a fleet with several searchers (issue 18): task blocks, links, task tree.

`teams`: per team, its band mapped and searched row by row from the base side (the coordinated
form, one column per searcher). A team of one searcher holds its mapper back (row k >= 2 once
the searcher has covered 40 % of row k - 1: the mapper maps about twice as fast and must stay
within one relay's reach of it); with two searchers the mapper keeps pace and waits once, for
row 2 until they have reached row 1 (while they fly out, its relay must not also follow it to
row 2's far end). A team's second searcher flies out higher. The mapper goes home once its
searchers have nearly covered the last row. `teams-sequential`: each team maps its band, then
its searchers search their columns whole."""

from __future__ import annotations

import re

from crf_compiler.grounding.context import fmt_num
from crf_compiler.planning import team_leads, tiers
from crf_compiler.planning import teams as T
from crf_compiler.planning.cells import polygon_text
from crf_compiler.planning.emit import Draft, TaskBlock, emit_program, fill_template
from crf_compiler.planning.tree import (
    COORDINATED_RELEASE_PCT,
    COORDINATED_START_PCT,
    Decomposition,
    TaskNode,
)

NOTES = {
    "teams": "the zone split among teams (inspector, searchers, relay), each mapping and "
    "searching its band row by row",
    "teams-sequential": "the zone split among teams, each mapping its band, then searching it",
    "teams-rows-west": "as teams-rows, the western team's columns a little smaller",
    "teams-rows-east": "as teams-rows, the eastern team's columns a little smaller",
    "teams-rows": "the zone split among teams, each searcher flown out to hold over its first "
    "cell while its mapper maps it, then following the mapper row by row",
}
# `teams-rows-low` (and -west-low, -east-low): as teams-rows, each relay flown lower once the
# searchers it serves have begun their last rows (`_relays_descend_early`)
LOW_SUFFIX = "-low"
for _name in ("teams-rows", "teams-rows-west", "teams-rows-east"):
    NOTES[_name + LOW_SUFFIX] = f"as {_name}, the relays lower for their searchers' last rows"
# The lowered relays' height: 10 m over the 60 m the searchers fly home at over unmapped
# ground. Not offered with a spare relay (nine UAVs): flown on scenes 0-9 two of ten failed
# (scene 5: every refinement after obstacles were revealed put the team relay at 70 m and the
# spare at 77 m 5 m apart near the base, CRF-E302, and the searchers' blocked legs ended in
# failsafe returns).
LOW_RELAY_M = 70.0
LEAD_SPACING_M = 54.0  # the infrared lanes' spacing at 30 m (1.8 x altitude): where lanes lie
# `teams-rows`: rows of whole search lanes (teams.lane_layout), the outer columns of four a
# little smaller; the second team maps 8 m lower (7 m apart at least), where two mapping lanes
# still map a row of five search lanes and its margins.
OUTER_WEIGHT = 0.93
LEAD_LEVEL_STEP_M = 8.0
SHIFT = 0.06  # the variants' share of area moved from one team to the other
HOLD_ROWS = (1,)  # two searchers: the rows (0-based) whose mapping waits for them
ARRIVED_PCT = 5  # a searcher has reached its cell and begun its lanes
_ALT = re.compile(r"(takeoff|altitude) (\d+(?:\.\d+)?) m")
# Mapping lanes spread evenly over a row (`_spaced`) for one-searcher teams (six UAVs) only: on
# the nine-UAV fleet the moved row times brought a team's two searchers' mirrored turns together
# (scenes 1 and 9, CRF-E302), and nine found 96 % of the survivors as it was.
EVEN_LANES_TEAM = 1
_POINT = re.compile(r"\((-?\d+(?:\.\d+)?), (-?\d+(?:\.\d+)?)\)")


def offered(intent, scene, variants: list) -> bool:
    """Team forms for map-and-search of the whole zone with no avoided sector or team size."""
    base = variants[0][1]
    mapped_search = intent.task_type == "map_and_search" or (
        intent.task_type == "search" and not scene.known.obstacles
    )
    return (
        mapped_search
        and base.region == "zone"
        and not base.sectors
        and not intent.of_kind("team")
        and not any(c.value.startswith("sector ") for c in intent.of_kind("avoid"))
    )


def put_first(planner, intent, scene, tactics: dict, variants: list, lists: tuple) -> None:
    """Issue 18: the team forms, when offered, go before the three-UAV forms in `lists`
    (programs, trees, tactics used); with one searcher nothing is added."""
    if not variants or not offered(intent, scene, variants):
        return
    programs, trees, used = lists
    extra = []
    if planner.policy.fleet_tiers:
        extra = tiers.tier_programs(planner, intent, scene, tactics, variants[0][1])
    extra += team_programs(planner, intent, scene, tactics, variants[0][1])
    programs[:0] = [(name, text, d) for name, text, d, _, _ in extra]
    trees[:0] = [tree for _, _, _, tree, _ in extra]
    used[:0] = [u for _, _, _, _, u in extra]


def fleet_teams(planner, scene, tactics: dict) -> tuple[list[T.Team], list[str]]:
    """`teams.form_teams` for the planner's fleet at the mapping and relay tactics' heights."""
    m_alt = _first_altitude(tactics["mapping"].template, tactics["mapping"]) or 100.0
    r_alt = _first_altitude(tactics["moving_relay"].template, tactics["moving_relay"]) or 110.0
    return T.form_teams(planner.kb, scene, m_alt, r_alt)


def team_programs(planner, intent, scene, tactics: dict, base: Decomposition) -> list[tuple]:
    """(name, program text, decomposition, task tree, tactics used) per team form, or none."""
    teams, spare = fleet_teams(planner, scene, tactics)
    if not teams:
        return []
    groups = T.relay_groups(teams, spare)
    z = scene.zone
    n_cols = sum(len(t.searchers) for t in teams)
    lay = T.layout(z.center, z.radius_m, scene.base[:2], n_cols, planner.policy.cell_rows)
    lane_lays = {
        name: T.lane_layout(
            z.center,
            z.radius_m,
            scene.base[:2],
            n_cols,
            planner.policy.cell_rows,
            team_leads.SEARCH_SPACING_M,
            w,
        )  # fmt: skip
        for name, w in _weights(n_cols).items()
    }
    schedule = [c.value for c in intent.of_kind("schedule")]
    lowered_ok = not intent.of_kind("relay_altitude") and not spare
    low = [f"{n}{LOW_SUFFIX}" for n in lane_lays] if lowered_ok else []
    names = [*lane_lays, *low, "teams", "teams-sequential"]
    if "sequential" in schedule:
        names = ["teams-sequential"]
    out = []
    for name in names:
        form = _sequential if name == "teams-sequential" else _pipelined
        lowered = name.endswith(LOW_SUFFIX)
        name_lay = name.removesuffix(LOW_SUFFIX)
        lead = name_lay in lane_lays
        lanes = lane_lays.get(name_lay, lay)
        leaves = form(teams, lanes, scene, groups, lead=lead)
        relays = {f"relaying_{i}": g for i, g in enumerate(groups, start=1)}
        blocks = [
            _block(planner, intent, scene, tactics, leaf, team, relays.get(leaf.name), lead)
            for leaf, team in leaves
        ]
        planner._fix_takeoffs_and_returns(blocks)
        _lift_second_searchers(blocks, teams)
        planner._apply_altitude_bounds(blocks, intent)
        nodes = [leaf for leaf, _ in leaves]
        planner._apply_patterns(blocks, nodes, intent)
        if lead:
            _lead_searchers(blocks, teams, scene, planner.kb.limits, lanes)
        fleet = sorted({(b.uav, leaf.role) for b, leaf in zip(blocks, nodes, strict=True)})
        if lowered:
            _relays_descend_early(blocks, groups)
        links = _links(groups, planner.kb.limits)
        rest = planner._constraints(intent, scene, base, nodes, fleet, blocks)
        constraints = links + [c for c in rest if not c.startswith("link ")]
        draft = Draft(planner._mission_name(intent, name), fleet, constraints, blocks)
        tree = _tree(intent, teams, leaves)
        used = sorted({tactics[k].name for k in ("mapping", "search", "moving_relay")})
        out.append((name, emit_program(draft), base, tree, used))
    return out


def _weights(columns: int) -> dict[str, tuple[float, ...]]:
    """`teams-rows` and its variants: the columns' areas (west to east). Four columns: the
    outer ones at OUTER_WEIGHT of an inner one's (their lanes reach the disc's slanted edge on
    one side, where lanes and turns are longer). The variants move area between the two teams
    by SHIFT (the pads' side of the zone, wind zones and lane ends make them unequal), and the
    planner keeps the fastest that verifies."""
    if columns == 4:
        w = [OUTER_WEIGHT, 1.0, 1.0, OUTER_WEIGHT]
    else:
        w = [1.0] * columns
    half = columns // 2
    out = {"teams-rows": tuple(w)}
    for side, sign in (("west", -1.0), ("east", 1.0)):
        shifted = [
            x * (1.0 + sign * SHIFT if i < half else 1.0 - sign * SHIFT) for i, x in enumerate(w)
        ]
        out[f"teams-rows-{side}"] = tuple(shifted)
    return out


def _first_altitude(template: str, tactic) -> float | None:
    for p in tactic.parameters:
        if p.name == "altitude":
            m = re.match(r"\s*(\d+(?:\.\d+)?)", str(p.default))
            return float(m.group(1)) if m else None
    return None


def _leaf(task, duty, region, uav, role, name, after="", reason="") -> TaskNode:
    sensor = {"mapping": "scene", "search": "infrared", "relay": "comms"}.get(duty, "")
    node = TaskNode(task, duty, region, sensor, role, uav, name, reason=reason)
    node.condition = after
    node.depends_on = re.findall(r"(\w+)\.(?:done|covered)", after)
    return node


def _regions(team: T.Team, lay: T.Layout, scene) -> tuple[list[str], list[list[str]]]:
    """The team's mapping rows (its band, kept inside the fence) and each searcher's cells."""
    first, last = team.columns[0], team.columns[-1]
    maps = [polygon_text(T.inside_fence(c, scene.area)) for c in T.cells(lay, first, last)]
    # A search cell stays inside its mapping cell where the zone meets the fence: the low lanes'
    # turns then stay over the ground its mapping scan maps (rule 2, CRF-E304).
    searches = [
        [
            polygon_text(T.inside_fence(c, scene.area))
            for c in T.cells(lay, col, col, T.SEARCH_GAP_M)
        ]
        for col in team.columns
    ]
    return maps, searches


def _pipelined(
    teams: list[T.Team], lay: T.Layout, scene, groups, lead: bool = False
) -> list[tuple[TaskNode, T.Team]]:
    """Rows mapped and searched in order; `lead`: each searcher flies out at once and holds
    over its first cell (over the safe transit altitude) until its mapper has mapped it."""
    out: list[tuple[TaskNode, T.Team]] = []
    rows = len(lay.row_order)
    for k, team in enumerate(teams, start=1):
        maps, searches = _regions(team, lay, scene)
        cols = list(zip(team.searchers, team.columns, searches, strict=True))
        # The mapper outpaces one searcher: held at 40 % of the row behind. Two searchers keep
        # pace with it: held only until they have reached the row behind (a few per cent).
        pct = COORDINATED_START_PCT if len(team.searchers) == 1 else ARRIVED_PCT
        for r in range(rows):
            after, why = "", ""
            if r >= 1 and (len(team.searchers) == 1 or (r in HOLD_ROWS and not lead)):
                after = " and ".join(
                    f"search_{c + 1}_{r}.covered({cs[r - 1]}, {pct}%)" for _, c, cs in cols
                )
                why = "held back so that one relay serves the mapper and a searcher"
            out.append((_leaf(f"map row {r + 1} of band {k}", "mapping", maps[r], team.inspector,
                              "inspector", f"mapping_{k}_{r + 1}", after, why), team))  # fmt: skip
        release = " and ".join(
            f"search_{c + 1}_{rows}.covered({cs[-1]}, {COORDINATED_RELEASE_PCT}%)"
            for _, c, cs in cols
        )
        out.append((_leaf(f"{team.inspector} home with its searchers", "return", "",
                          team.inspector, "inspector", f"homing_{k}", release), team))  # fmt: skip
        for uav, c, cs in cols:
            for r in range(rows):
                leaf = _leaf(f"search row {r + 1} of column {c + 1}", "search", cs[r], uav,
                             "searcher", f"search_{c + 1}_{r + 1}", f"mapping_{k}_{r + 1}.done",
                             "low-flyable once mapped (rule 2)")  # fmt: skip
                out.append((leaf, team))
        out += _relay_leaves(k, team, groups)
    return out


def _sequential(
    teams: list[T.Team], lay: T.Layout, scene, groups, lead: bool = False
) -> list[tuple[TaskNode, T.Team]]:
    out: list[tuple[TaskNode, T.Team]] = []
    for k, team in enumerate(teams, start=1):
        first, last = team.columns[0], team.columns[-1]
        band = T.inside_fence(T.band(T.disc_polygon(lay.center, lay.radius_m), "x",
                                     *_span(lay, first, last)), scene.area)  # fmt: skip
        name = f"mapping_{k}"
        out.append((_leaf(f"map band {k}", "mapping", polygon_text(band), team.inspector,
                          "inspector", name), team))  # fmt: skip
        out.append((_leaf(f"{team.inspector} home", "return", "", team.inspector, "inspector",
                          f"homing_{k}", f"{name}.done"), team))  # fmt: skip
        for uav, c in zip(team.searchers, team.columns, strict=True):
            column = T.inside_fence(T.band(T.disc_polygon(lay.center, lay.radius_m), "x",
                                           *_span(lay, c, c, True)), scene.area)  # fmt: skip
            out.append((_leaf(f"search column {c + 1}", "search", polygon_text(column), uav,
                              "searcher", f"searching_{c + 1}", f"{name}.done",
                              "mapping before low-altitude search (rule 2)"), team))  # fmt: skip
        out += _relay_leaves(k, team, groups)
    return out


def _span(lay: T.Layout, first: int, last: int, gap: bool = False) -> tuple:
    lo, _ = T._cut(lay.x_cuts, first)
    _, hi = T._cut(lay.x_cuts, last)
    g = T.SEARCH_GAP_M / 2.0 if gap else 0.0
    return (None if lo is None else lo + g, None if hi is None else hi - g)


def _relay_leaves(k: int, team: T.Team, groups: list[T.RelayGroup]) -> list:
    """The relay leaves of team k (1-based): its groups', numbered over all groups."""
    return [
        (
            _leaf(
                f"keep {', '.join(g.served)} linked to the base",
                "relay",
                "",
                g.relay,
                "relay",
                f"relaying_{i}",
                reason="rule 3 for the UAVs it serves, rule 4",
            ),
            team,
        )  # fmt: skip
        for i, g in enumerate(groups, start=1)
        if g.team == k - 1
    ]


def _block(planner, intent, scene, tactics, leaf: TaskNode, team, group, lead=False) -> TaskBlock:
    # `teams-rows`: a first row's lanes spread evenly, so that its first lane maps the searchers'
    # first two lanes (planning.team_leads)
    first_row = lead and leaf.name.startswith("mapping_") and leaf.name.endswith("_1")
    if leaf.duty == "relay":
        served = ", ".join(group.served)
        high = [c.amount for c in intent.of_kind("relay_altitude")]
        alt = high[0] if high and group.relay == team.relay and not team.level else group.altitude_m
        t = tactics["moving_relay"]
        actions = fill_template(t.template, {"altitude": f"{fmt_num(alt)} m", "SERVED": served})
    elif leaf.duty == "return":
        actions = [f"goto center of {leaf.region}", "return"] if leaf.region else ["return"]
    else:
        actions = planner._actions(leaf, intent, scene, tactics, [], {})
        if leaf.duty == "mapping" and team.level:  # the second team maps lower
            drop = (LEAD_LEVEL_STEP_M if lead else T.LEVEL_STEP_M) * team.level
            actions = [_ALT.sub(lambda m: _lower(m, drop), a) for a in actions]
        if leaf.duty == "mapping" and (len(team.searchers) == EVEN_LANES_TEAM or first_row):
            actions = [_spaced(a, leaf.region, planner.kb.limits) for a in actions]
    return TaskBlock(leaf.name, leaf.uav, actions, leaf.condition)


def _spaced(action: str, region: str, lim) -> str:
    """A mapping scan with its lanes spread evenly over its cell (`teams.even_spacing_m`): a
    lane cut short around a wind zone then leaves no ground out of its neighbours' reach (a
    gap the refinement keeps every low leg out of). Other actions, or an explicit spacing, as
    they are."""
    alt = _ALT.search(action)
    if not action.startswith("scan ") or " spacing " in action or alt is None:
        return action
    pts = [(float(x), float(y)) for x, y in _POINT.findall(region)]
    default = lim.lane_spacing_m("scene", float(alt.group(2)))
    spacing = T.even_spacing_m(pts, default, lim.mapping_margin_m)
    if spacing >= default:
        return action
    return f"{action} spacing {fmt_num(spacing)} m"


def _lead_searchers(blocks: list[TaskBlock], teams: list[T.Team], scene, lim, lay) -> None:
    """`teams-rows`: each searcher's first search flown out to a hold (planning.team_leads)."""
    north = lay.row_order[0] < lay.row_order[-1]
    by_name = {b.name: b for b in blocks}
    for k, team in enumerate(teams, start=1):
        for rank, (uav, c) in enumerate(zip(team.searchers, team.columns, strict=True)):
            pad = scene.uav_start(uav).position[:2]
            search, mapping = by_name[f"search_{c + 1}_1"], by_name[f"mapping_{k}_1"]
            alt = team_leads.HOLD_M[min(rank, len(team_leads.HOLD_M) - 1)]
            team_leads.lead(search, mapping, pad, alt, lim, north)


def _lift_second_searchers(blocks: list[TaskBlock], teams: list[T.Team]) -> None:
    """A team's searchers take off together: all but the first fly out at a higher transit
    altitude, so their ways from neighbouring pads may cross (CRF-E302)."""
    late = {u for t in teams for u in t.searchers[1:]}
    for b in blocks:
        if b.uav in late and b.actions and b.actions[0].startswith("takeoff"):
            b.actions[0] = f"takeoff {fmt_num(T.HIGH_TRANSIT_M)} m"
            late.discard(b.uav)


def _relays_descend_early(blocks: list[TaskBlock], groups: list[T.RelayGroup]) -> None:
    """`-low` forms: each relay down to LOW_RELAY_M, still relaying, once the searchers it
    serves have begun their last rows (their last searches' start conditions): it lands 35 s
    after the last UAV it serves instead of 55 s (from 110 m). Lowered later, as the searchers
    fly home, a relay cannot descend and keep up with them (CRF-E402, nine seed 0)."""
    last = {}
    for b in blocks:
        if any(a.startswith("scan ") and " with infrared " in a for a in b.actions):
            last[b.uav] = b
    for g in groups:
        starts = list(dict.fromkeys(last[u].after for u in g.served if u in last))
        relay = next((b for b in blocks if b.uav == g.relay), None)
        line = next((a for a in relay.actions if a.startswith("relay ")), None) if relay else None
        if not starts or "" in starts or line is None or " until " in line:
            continue
        high = re.search(r"altitude (\d+(?:\.\d+)?) m$", line)
        if high is None or float(high.group(1)) <= LOW_RELAY_M:  # lowering only
            continue
        k = relay.actions.index(line)
        lowered = line[: high.start()] + f"altitude {fmt_num(LOW_RELAY_M)} m"
        relay.actions[k : k + 1] = [f"{line} until {' and '.join(starts)}", lowered]


def _lower(m: re.Match, drop: float) -> str:
    return f"{m.group(1)} {fmt_num(float(m.group(2)) - drop)} m"


def _links(groups: list[T.RelayGroup], lim) -> list[str]:
    """Every field UAV linked to the relay serving it, every relay to the base (stated rules)."""
    out = []
    for g in groups:
        out += [f"link {u} -- {g.relay} <= {fmt_num(lim.relay_link_m)} m" for u in g.served]
        out.append(f"link {g.relay} -- base <= {fmt_num(lim.relay_base_m)} m")
    return out


def _tree(intent, teams: list[T.Team], leaves: list[tuple[TaskNode, T.Team]]) -> TaskNode:
    subtasks = []
    for k, team in enumerate(teams, start=1):
        own = [leaf for leaf, t in leaves if t is team]
        desc = f"team {k}: {team.inspector} maps, {', '.join(team.searchers)} search"
        subtasks.append(TaskNode(desc, "team", "", subtasks=own))
    return TaskNode(intent.utterance or intent.task_type, "mission", "zone", subtasks=subtasks)
