"""Tier forms of a fleet (issue 18): the zone's full-width rows shared among teams, each team
flying the three-UAV `coordinated-rows` discipline over its own tier.

The zone's rows (planning.rows: two search lanes high, across the whole zone, from the side
away from the base) are cut into one contiguous tier per team of one inspector, one searcher
and one relay: the first team takes the far rows, the next the rows nearer the base. Within
its tier a team flies exactly as the three UAVs fly the zone: both fly out to the tier's first
row, the mapper one row ahead and waiting at the row's far end for the searcher, one relay
serving both. Against the `teams-rows` forms (one column per searcher, half the zone wide) the
lanes are as long as the zone is wide, so a searcher turns about half as often for the same
ground. A tier short of the zone's last row ends with its mapper waiting over the last row's
middle until the searcher ends it, and its relay serving both until they have landed; the last
tier ends as the three-UAV forms do.
Both mappers fly at the tactic's height: 8 m lower (as in `teams-rows`) one mapping lane no
longer maps a row and its margins, and the searcher held about 400 s for a second lane (six seed
0); the two mappers' ways out part from pads 20 m apart, and the verifier proves separation.
Offered only with `Policy.fleet_tiers` (`crf bench mission --tiers`; off by default, see the
note there: faster, but 2 of 18 tier flights failed in flight where the team-rows forms fly)."""

from __future__ import annotations

import re
from dataclasses import replace

from crf_compiler.planning import rows, team_forms
from crf_compiler.planning import teams as T
from crf_compiler.planning.emit import Draft, TaskBlock, emit_program
from crf_compiler.planning.tree import Decomposition, TaskNode, decompose_and_assign, sequence

# (form, the last tier's relay ending: planning.forms.ROW_FORMS)
LAST_TIER_ENDS = (("tiers", "home"), ("tiers-lands", "begun"))
# The far tier has this many rows fewer than half of them: the far team flies further out
# and home, and the rows near the zone's middle are the longest. Planned on six-UAV scenes 1-10,
# one fewer was the fastest tier form on the 8 where it verified (1,335-1,462 s); on the other
# two only two fewer verified (1,608-1,613 s); half the rows (1,525-1,564 s) never was.
FEWER_FAR_ROWS = 1
_TASK = re.compile(r"\b(mapping|searching)_(\d+)\b")

NOTES = {
    "tiers": "the zone's full-width rows shared among teams (inspector, searcher, relay), each "
    "team mapping and searching its tier row by row in step, as three UAVs fly the zone",
    "tiers-lands": "as tiers, the last tier's relay landing with its searcher",
}


def tier_programs(planner, intent, scene, tactics: dict, base: Decomposition) -> list[tuple]:
    """(name, program text, decomposition, task tree, tactics used) per tier form; none unless
    every team is one inspector, one searcher and one relay (six UAVs)."""
    teams, _ = team_forms.fleet_teams(planner, scene, tactics)
    if len(teams) != 2 or any(len(t.searchers) != 1 for t in teams):
        return []
    n = len(rows.coordinated_rows(scene, planner.kb))
    cut = n // 2 - FEWER_FAR_ROWS
    used = sorted({tactics[k].name for k in ("mapping", "search", "moving_relay")})
    far = _team_draft(planner, intent, scene, tactics, base, teams[0], 1, (0, cut, ""))
    out = []
    for name, ends in LAST_TIER_ENDS:  # the forms differ in the near tier's end only
        near = _team_draft(planner, intent, scene, tactics, base, teams[1], 2, (cut, n, ends))
        programs = [far, near]
        if far is None or near is None:
            continue
        draft = _merged(planner._mission_name(intent, name), [d for d, _ in programs])
        subtasks = [t for _, t in programs]
        tree = TaskNode(intent.utterance or intent.task_type, "mission", "zone", subtasks=subtasks)
        out.append((name, emit_program(draft), base, tree, used))
    return out


def _team_draft(planner, intent, scene, tactics, base, team: T.Team, k: int, part):
    """Team k's draft over its tier (rows first..end - 1) and its task tree, its tasks named
    for the team (mapping_K_J, ...), or None when the tier has too few rows."""
    first, end, ends = part
    steps = rows.coordinated_rows(scene, planner.kb, relay_leaves=ends, part=(first, end))
    if not steps:
        return None
    own = (team.inspector, *team.searchers, team.relay)
    kb = replace(planner.kb, fleet={u: planner.kb.fleet[u] for u in own})
    sub = type(planner)(kb, planner.policy)
    d = replace(base, rows=steps)
    tree = decompose_and_assign(d, intent.utterance, kb)
    leaves = sequence(tree, kb)
    draft = sub._draft(intent, scene, d, leaves, dict(tactics, relay=tactics["moving_relay"]),
                       {}, "tiers")  # fmt: skip
    draft.constraints = [_named(c, k) for c in draft.constraints]  # (none names a task today)
    for b in draft.tasks:
        b.name, b.after = _named(b.name, k), _named(b.after, k)
        b.actions = [_named(a, k) for a in b.actions]
    tree.task = f"team {k}: {team.inspector} maps, {team.searchers[0]} searches rows " + (
        f"{first + 1}-{end}"
    )
    return draft, tree


def _named(text: str, k: int) -> str:
    """Team k's task names in `text`: mapping_J -> mapping_K_J, searching_J -> searching_K_J,
    homing -> homing_K, relaying -> relaying_K (homing_UAVn names its UAV already)."""
    text = _TASK.sub(lambda m: f"{m.group(1)}_{k}_{m.group(2)}", text)
    return re.sub(r"\b(homing|relaying)\b", rf"\1_{k}", text)


def _merged(name: str, drafts: list[Draft]) -> Draft:
    """One draft of the teams' drafts: their fleets and tasks in order, their constraints once
    each (the shared ones, such as coverage, appear in every team's)."""
    fleet = sorted({u for d in drafts for u in d.fleet})
    constraints = list(dict.fromkeys(c for d in drafts for c in d.constraints))
    links = [c for c in constraints if c.startswith("link ")]
    rest = [c for c in constraints if not c.startswith("link ")]
    tasks: list[TaskBlock] = [b for d in drafts for b in d.tasks]
    return Draft(name, fleet, links + rest, tasks)
