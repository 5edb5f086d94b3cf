"""The offline `tactics` planner: Algorithm 1 done deterministically with the KB's tactics."""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass
from typing import Any

from crf_compiler.grounding.context import ContextPackage, fmt_num, fmt_point
from crf_compiler.grounding.intent import Intent
from crf_compiler.planning import forms, reasoning, rows, team_forms, tiers
from crf_compiler.planning.backend import Alternative, PlanAttempt
from crf_compiler.planning.emit import (
    Draft,
    TaskBlock,
    around,
    clamp_altitudes,
    duration,
    emit_program,
    fill_template,
    laps_asked,
    slug,
)
from crf_compiler.planning.tree import Decomposition, PlanningError, decompose_and_assign, sequence

log = logging.getLogger(__name__)
sector_tour = forms.sector_tour  # where the tests and callers have always found it
ROW_ROLES = ("inspector", "searcher", "relay")
RELAY_LINE = re.compile(r"relay (.+) altitude (\d+(?:\.\d+)?) m$")


@dataclass(frozen=True)
class Policy:
    """The planner's own margins on top of the KB rules (the spec's unified mission uses them)."""

    clearance_m: float = 10.0  # twice the KB's 5 m: margin for obstacles seen only by mapping
    wind_margin_m: float = 20.0
    point_search_radius_m: float = 150.0  # a search "around a point" covers this disc
    orbit_min_radius_m: float = 40.0
    relay_standoff_m: float = 200.0  # a fixed station this far short of the target
    orbit_separation_m: float = 20.0  # a second orbiter flies this much wider ...
    orbit_altitude_step_m: float = 15.0  # ... and the camera this much higher
    cell_rows: int = 4  # coordinated map-and-search: the zone in rows x 2 columns of cells
    # The coordinated forms (coordinated-rows, the cells) are offered with the others: flown
    # with refinement on 30 scenes coordinated-rows succeeded on 30 at a median 2,496 s against
    # 30 of 30 at 3,057 s for the overlapped and sequential forms (docs/decisions.md).
    coordinated_search: bool = True
    # coordinated-rows: also the forms whose relay lands with the searcher (planning.forms
    # TAIL_LEAVES). Flown with refinement on 30 scenes (237cfb5, on): 30 of 30, median 2,282 s
    # against 2,331 s without them (docs/decisions.md).
    relay_lands_early: bool = True
    # Fleets of one-searcher teams (six UAVs): also the tier forms (planning.tiers). Off: flown
    # with refinement on 30 scenes (511d368) they were chosen on 18 and cut the median from
    # 1,426 to 1,400 s, but 2 of the 18 failed (seed 4: the far relay's track after a wind alert
    # not found, z3's resource limit; seed 15: the near relay's landing tail 1.2 m beyond its
    # link once the lanes went round the zone), against 30 of 30 with the team-rows forms.
    fleet_tiers: bool = False


def _param(tactic: Any, name: str) -> str | None:
    for p in tactic.parameters:
        if p.name == name:
            return str(p.default)
    return None


def _number(q: str | None) -> float | None:
    m = re.match(r"\s*(-?\d+(?:\.\d+)?)", q or "")
    return float(m.group(1)) if m else None


class TacticsPlanner:
    """Deterministic planner backend (implements planning.backend.PlannerBackend)."""

    name = "tactics"

    def __init__(self, kb: Any, policy: Policy | None = None):
        self.kb = kb
        self.policy = policy or Policy()

    # --- Algorithm 1 --------------------------------------------------------------------

    def plan(
        self,
        context: ContextPackage,
        intent: Intent,
        knowledge: Any,
        exemplar: Any,
        diagnostics: list[dict] | None = None,
        previous: str | None = None,
    ) -> PlanAttempt:
        """GenerateSolutionPackage for one intent: the primary program and its alternatives."""
        scene = context.scene
        tweaks = self._fixes(diagnostics or [], previous)
        analysis = reasoning.analyze(intent, scene, exemplar)
        chosen = self._choose_tactics(intent, knowledge)
        variants = self._variants(intent, scene)
        programs, trees, used = [], [], []
        for name, d, relay_tactic in variants:
            tree = decompose_and_assign(d, intent.utterance, self.kb)
            leaves = sequence(tree, self.kb)
            tactics = dict(chosen, relay=chosen[relay_tactic])
            draft = self._draft(intent, scene, d, leaves, tactics, tweaks, name)
            programs.append((name, emit_program(draft), d))
            trees.append(tree)
            used.append(
                sorted({tactics[leaf.duty].name for leaf in leaves if leaf.duty in tactics})
            )
        team_forms.put_first(self, intent, scene, chosen, variants, (programs, trees, used))
        main_name, main_text, main_d = programs[0]
        steps = {
            "analyze": analysis,
            "retrieve": reasoning.retrieve_text(knowledge, used[0], exemplar),
            "assign": reasoning.assign_text(trees[0]),
            "sequence": reasoning.sequence_text(trees[0], main_d),
        }
        if tweaks:
            steps["repair"] = "; ".join(f"{k}: {v}" for k, v in tweaks.items())
        alternatives = tuple(Alternative(n, t, self._variant_note(n)) for n, t, _ in programs[1:])
        return PlanAttempt(
            program_text=main_text,
            reasoning=steps,
            summary=reasoning.summary(intent, main_d, alternatives),
            usage={"backend": self.name, "tokens": 0, "task_tree": trees[0].to_json()},
            name=main_name,
            alternatives=alternatives,
        )

    def _tactic(self, knowledge: Any, duty: str, want: str = "") -> Any:
        pool = list(getattr(knowledge, "tactics", ())) + [
            t for t in self.kb.tactics if t not in getattr(knowledge, "tactics", ())
        ]
        for t in pool:
            if t.duty == duty and want in t.template and (not want or t.name):
                return t
        raise PlanningError(f"the knowledge base has no {duty} tactic with {want!r}")

    def _choose_tactics(self, intent: Intent, knowledge: Any) -> dict[str, Any]:
        """Identify tactics: one per duty, by the intent's pattern and target."""
        compact = intent.target.kind in ("point",)
        search_pattern = "pattern spiral" if compact else "pattern lawnmower"
        for c in intent.of_kind("pattern"):
            if c.applies_to in ("search", "all") and c.value == "perimeter":
                search_pattern = "pattern perimeter"
        return {
            "mapping": self._tactic(knowledge, "mapping", "pattern lawnmower"),
            "search": self._tactic(knowledge, "search", search_pattern),
            "inspection": self._tactic(knowledge, "inspection", "orbit"),
            "moving_relay": self._tactic(knowledge, "relay", "relay {SERVED}"),
            "station": self._tactic(knowledge, "relay", "station {POINT}"),
        }

    def _variants(self, intent: Intent, scene: Any) -> list[tuple[str, Decomposition, str]]:
        """The candidate decompositions, primary first (the fixed order the pipeline tries)."""
        return forms.candidate_forms(self.policy, self.kb, intent, scene)

    @staticmethod
    def _variant_note(name: str) -> str:
        return tiers.NOTES.get(name) or team_forms.NOTES.get(name) or forms.NOTES.get(name, name)

    # --- drafting -----------------------------------------------------------------------

    def _draft(self, intent, scene, d, leaves, tactics, tweaks, variant) -> Draft:
        used = []
        for leaf in leaves:
            if (leaf.uav, leaf.role) not in used:
                used.append((leaf.uav, leaf.role))
        fleet = sorted(used)
        blocks = []
        for leaf in leaves:
            actions = self._actions(leaf, intent, scene, tactics, fleet, tweaks)
            actions = around(actions, leaf.lead, leaf.then)
            after = leaf.condition or " and ".join(f"{dep}.done" for dep in leaf.depends_on)
            blocks.append(TaskBlock(leaf.name, leaf.uav, actions, after))
        self._fix_takeoffs_and_returns(blocks)
        if d.rows and d.rows[-1].relay_leaves in forms.TAIL_LEAVES:  # the relay lands early
            self._land_relay_with_searcher(blocks, fleet, scene, d.rows[-1].relay_leaves)
        if d.rows and d.rows[-1].relay_leaves == "home" and not intent.of_kind("relay_altitude"):
            self._lower_relay(blocks, fleet)
        self._apply_altitude_bounds(blocks, intent)
        self._apply_patterns(blocks, leaves, intent)
        constraints = self._constraints(intent, scene, d, leaves, fleet, blocks)
        return Draft(self._mission_name(intent, variant), fleet, constraints, blocks)

    def _land_relay_with_searcher(self, blocks: list[TaskBlock], fleet, scene, leaves: str) -> None:
        """The relay's actions after its takeoff from planning.rows.relay_tail, when it gives
        them (issue 15: the relay lands with the searcher, not after everyone has landed); the
        searcher's return then gets a task of its own, so that its last task ends with its
        last scan."""
        role = dict(fleet)
        last = {r: [b for b in blocks if role.get(b.uav) == r] for r in ROW_ROLES}
        if not all(last.values()):
            return
        relay = last["relay"][-1]
        k = next((i for i, a in enumerate(relay.actions) if a.startswith("relay ")), None)
        m = RELAY_LINE.match(relay.actions[k]) if k is not None else None
        if m is None:
            return
        search = last["searcher"][-1]
        home = f"homing_{search.uav}"
        if search.actions[-1:] != ["return"] or home in {b.name for b in blocks}:
            return
        names = {
            "searcher": search.uav,
            "relay": relay.uav,
            "last_search": search.name,
            "mapper_last": next(
                b.name
                for b in reversed(last["inspector"])
                if any(a.startswith("scan ") for a in b.actions)
            ),
        }
        tail = rows.relay_tail(scene, self.kb, names, m.group(1), float(m.group(2)), leaves)
        if tail:
            relay.actions[k:] = tail
            search.actions.pop()
            blocks.insert(
                blocks.index(search) + 1,
                TaskBlock(home, search.uav, ["return"], f"{search.name}.done"),
            )

    def _lower_relay(self, blocks: list[TaskBlock], fleet) -> None:
        """coordinated-rows: the relay flies rows.RELAY_ABOVE_TRANSIT_M over the transit
        altitude, not at its tactic's height: the mission ends with its descent after the
        searcher has landed (from 110 m 56 s, from 80 m 40 s)."""
        alt = fmt_num(self.kb.limits.safe_transit_altitude_m + rows.RELAY_ABOVE_TRANSIT_M)
        relays = {u for u, role in fleet if role == "relay"}
        for b in blocks:
            if b.uav in relays:
                b.actions = [
                    re.sub(r"^(takeoff|relay .* altitude) \d+(?:\.\d+)? m", rf"\1 {alt} m", a)
                    for a in b.actions
                ]

    def _mission_name(self, intent: Intent, variant: str) -> str:
        region = intent.spatial_context.region
        if intent.task_type == "map_and_search" and region == "zone":
            name = "unified-sar"
        elif intent.target.kind == "object":
            name = f"{intent.task_type}-{slug(intent.target.label)}"
        else:
            where = region if intent.target.kind in ("zone", "sector") else intent.target.kind
            name = f"{intent.task_type.replace('_', '-')}-{slug(where)}"
        return name if variant == "sequential" else f"{name}-{variant}"

    def _actions(self, leaf, intent, scene, tactics, fleet, tweaks) -> list[str]:
        if leaf.duty == "return":
            return ["return"]
        if leaf.duty == "relay":
            t = tactics["relay"]
            served = ", ".join(u for u, role in fleet if role != "relay")
            high = [c.amount for c in intent.of_kind("relay_altitude")]
            slots = {
                "altitude": f"{fmt_num(high[0])} m" if high else _param(t, "altitude") or "110 m",
                "SERVED": served,
                "POINT": self._station_point(intent, scene),
            }
            return fill_template(t.template, slots)
        if leaf.duty == "inspection":
            return self._orbit_actions(leaf, intent, scene, tactics["inspection"], tweaks)
        t = tactics[leaf.duty]
        slots = {p.name: str(p.default) for p in t.parameters}
        slots["SENSOR"] = leaf.sensor
        for c in intent.of_kind("scan_altitude"):
            if c.applies_to in (leaf.duty if leaf.duty == "search" else "map", "all"):
                slots["altitude"] = f"{fmt_num(c.amount)} m"
        if "{spacing}" in t.template and intent.of_kind("scan_altitude"):
            spacing = self.kb.limits.lane_spacing_m(leaf.sensor, _number(slots["altitude"]))
            slots["spacing"] = f"{fmt_num(spacing)} m"
        regions = leaf.region.split(";")
        lines = fill_template(t.template, dict(slots, REGION=regions[0]))
        per_region = [ln for ln in t.template.splitlines() if "{REGION}" in ln]
        for region in regions[1:]:
            lines += fill_template("\n".join(per_region), dict(slots, REGION=region))
        return lines

    def _orbit_actions(self, leaf, intent, scene, tactic, tweaks) -> list[str]:
        template = tactic.template
        target = intent.target
        slots = {p.name: str(p.default) for p in tactic.parameters}
        slots["SENSOR"] = leaf.sensor
        radius = self.policy.orbit_min_radius_m
        if target.kind == "object":
            slots["LABEL"] = target.label
            obstacle = scene.object_by_label(target.label, known_only=True)
            if obstacle is not None:
                cx, cy = target.coordinates
                reach = max(math.hypot(x - cx, y - cy) for x, y in obstacle.footprint().boundary())
                lim = self.kb.limits
                need = (
                    reach + self.policy.clearance_m + lim.airframe_radius_m + lim.tracking_margin_m
                )
                radius = max(radius, 5.0 * math.ceil(need / 5.0))
        else:
            template = template.replace('object "{LABEL}"', "{POINT}")
            slots["POINT"] = fmt_point(target.coordinates or (0.0, 0.0))
        radius = tweaks.get("orbit_radius_m", radius)
        laps = laps_asked(intent.utterance)
        if laps is not None:
            slots["laps"] = str(laps)
        if intent.of_kind("team") and intent.of_kind("team")[0].amount >= 2:
            # two orbiters: separated radially and in height (the camera above the infrared)
            base_alt = _number(slots.get("altitude")) or self.kb.limits.safe_transit_altitude_m
            if leaf.sensor == "infrared":
                radius += self.policy.orbit_separation_m
            else:
                slots["altitude"] = f"{fmt_num(base_alt + self.policy.orbit_altitude_step_m)} m"
        slots["radius"] = f"{fmt_num(radius)} m"
        lines = fill_template(template, slots)
        altitude = _number(slots.get("altitude")) or self.kb.limits.safe_transit_altitude_m
        return [f"takeoff {fmt_num(altitude)} m", *lines]

    def _station_point(self, intent: Intent, scene: Any) -> str:
        """A fixed relay point on the line from the base to the target, short of it."""
        tx, ty = intent.target.coordinates or scene.zone.center
        d = math.hypot(tx, ty)
        lim = self.kb.limits
        s = min(max(d - self.policy.relay_standoff_m, 0.0), lim.relay_base_m - 150.0)
        k = 0.0 if d == 0 else s / d
        return fmt_point((round(tx * k), round(ty * k)))

    @staticmethod
    def _fix_takeoffs_and_returns(blocks: list[TaskBlock]) -> None:
        """One takeoff per UAV (its first task), one return (its last task)."""
        by_uav: dict[str, list[TaskBlock]] = {}
        for b in blocks:
            by_uav.setdefault(b.uav, []).append(b)
        for own in by_uav.values():
            for i, b in enumerate(own):
                if i > 0:
                    b.actions = [a for a in b.actions if not a.startswith("takeoff")]
                if i < len(own) - 1:
                    b.actions = [a for a in b.actions if a != "return"]
            first, last = own[0], own[-1]
            if not first.actions or not first.actions[0].startswith("takeoff"):
                first.actions.insert(0, "takeoff 60 m")
            if not last.actions or last.actions[-1] not in ("return", "land"):
                last.actions.append("return")

    @staticmethod
    def _apply_altitude_bounds(blocks: list[TaskBlock], intent: Intent) -> None:
        """Operator altitude bounds move every altitude of that UAV inside them."""
        for c in intent.of_kind("altitude"):
            for b in blocks:
                if b.uav != c.uav:
                    continue
                b.actions = [clamp_altitudes(a, c.op, c.amount) for a in b.actions]

    @staticmethod
    def _apply_patterns(blocks, leaves, intent: Intent) -> None:
        duties = {
            leaf.name: leaf.duty for leaf in leaves
        }  # blocks added after (a return) scan nothing
        for c in intent.of_kind("pattern"):
            for b in blocks:
                scope = {"mapping": "map", "search": "search"}.get(duties.get(b.name, ""), "")
                if c.applies_to in (scope, "all") and scope:
                    b.actions = [
                        re.sub(r"pattern \w+", f"pattern {c.value}", a)
                        if a.startswith("scan")
                        else a
                        for a in b.actions
                    ]

    def _constraints(self, intent, scene, d, leaves, fleet, blocks) -> list[str]:
        lim = self.kb.limits
        out = []
        relay = next((u for u, role in fleet if role == "relay"), None)
        if relay:
            out += [
                f"link {u} -- {relay} <= {fmt_num(lim.relay_link_m)} m"
                for u, role in fleet
                if role != "relay"
            ]
            out.append(f"link {relay} -- base <= {fmt_num(lim.relay_base_m)} m")
        for uav in dict.fromkeys(b.uav for b in blocks):
            alts = [
                float(h)
                for b in blocks
                if b.uav == uav
                for h in re.findall(r"altitude (\d+(?:\.\d+)?) m", " ".join(b.actions))
            ]
            if alts and min(alts) < lim.safe_transit_altitude_m and not scene.known.obstacles:
                out.append(
                    f"altitude {uav} >= {fmt_num(lim.safe_transit_altitude_m)} m over unmapped"
                )
        clearance = max([self.policy.clearance_m] + [c.amount for c in intent.of_kind("clearance")])
        out.append(f"clearance >= {fmt_num(clearance)} m")
        out.append(f"avoid wind_zones margin {fmt_num(self.policy.wind_margin_m)} m")
        for c in intent.constraints:
            if c.kind == "avoid" and c.value != "wind_zones":
                out.append(c.describe())
            elif c.kind == "altitude":
                out.append(c.describe())
        duties = {leaf.duty for leaf in leaves}
        for o in self.kb.objectives:
            if (
                o.kind == "coverage"
                and {"inspector": "mapping", "searcher": "search"}.get(o.role) in duties
            ):
                out.append(f"cover {d.region} with {o.sensor} >= {fmt_num(o.min_coverage * 100)}%")
        deadlines = [c.amount for c in intent.of_kind("deadline")]
        out.append(f"deadline {duration(min(deadlines) if deadlines else lim.endurance_s)}")
        return out

    # --- repair and reporting -----------------------------------------------------------

    @staticmethod
    def _fixes(diagnostics: list[dict], previous: str | None) -> dict[str, Any]:
        """Deterministic answers to diagnostics the planner knows how to address."""
        tweaks: dict[str, Any] = {}
        codes = [dg.get("code") for dg in diagnostics]
        m = re.search(r"^\s*orbit .* radius (\d+(?:\.\d+)?) m", previous or "", re.M)
        if "CRF-E301" in codes and m:
            tweaks["orbit_radius_m"] = float(m.group(1)) + 20.0  # widen the orbit's clearance
        return tweaks
