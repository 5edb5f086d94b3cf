"""Algorithm 1's DecomposeAndAssign (a recursive task tree) and the sequencing of its leaves."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

ATOMIC = ("mapping", "search", "inspection", "relay", "return")
DUTY_ROLE = {"mapping": "inspector", "search": "searcher", "relay": "relay"}
DUTY_SENSOR = {"mapping": "scene", "search": "infrared", "relay": "comms"}


class PlanningError(ValueError):
    """The intent cannot be planned with this knowledge base (a missing role or tactic)."""


@dataclass
class TaskNode:
    """A node of the task tree: a composite task, or an atomic one assigned to a UAV."""

    task: str
    duty: str
    region: str = ""
    sensor: str = ""
    role: str = ""
    uav: str = ""
    name: str = ""
    depends_on: list[str] = field(default_factory=list)
    condition: str = ""  # the `after` condition when it is not "every dependency done"
    release: str = ""  # what this UAV's homing waits for, when not this task's end
    reason: str = ""
    lead: tuple[str, ...] = ()  # actions before the duty's own (after a takeoff)
    then: tuple[str, ...] = ()  # actions after the duty's own
    subtasks: list[TaskNode] = field(default_factory=list)

    @property
    def atomic(self) -> bool:
        return self.duty in ATOMIC

    def leaves(self) -> list[TaskNode]:
        """The atomic tasks, depth first, in order."""
        if not self.subtasks:
            return [self]
        return [leaf for s in self.subtasks for leaf in s.leaves()]

    def to_json(self) -> dict:
        out: dict[str, Any] = {"task": self.task, "duty": self.duty}
        for key in ("region", "sensor", "role", "uav", "name", "reason"):
            if getattr(self, key):
                out[key] = getattr(self, key)
        if self.depends_on:
            out["after"] = list(self.depends_on)
        if self.subtasks:
            out["subtasks"] = [s.to_json() for s in self.subtasks]
        return out


@dataclass(frozen=True)
class RowStep:
    """One row of the coordinated-rows form (planning.rows): its region, what the mapper does
    after mapping it, what the searcher does before searching it."""

    region: str
    mapper_then: tuple[str, ...] = ()
    searcher_lead: tuple[str, ...] = ()
    mapper_release: str = ""  # last row: what the mapper's homing waits for ("" its end)
    relay_leaves: str = ""  # last row: when the relay heads home (planning.rows.relay_tail)
    mapper_lead: tuple[str, ...] = ()  # what the mapper does before mapping the row
    search_region: str = ""  # the searcher's scans of the row (`;`-separated), if not `region`
    map_region: str = ""  # the mapper's scans of the row (`;`-separated), if not `region`


@dataclass(frozen=True)
class Decomposition:
    """The choices that shape the tree: the scope, sectors for pipelining, what is known."""

    task_type: str
    region: str
    sensor_for_inspection: str = "scene"
    inspect_sensors: tuple[str, ...] = ()  # several inspectors: one orbit per sensor
    sectors: tuple[str, ...] = ()  # sector names, in scan order, when split by sector
    pipelined: bool = False
    follow: str = ""  # search the whole region once mapping has covered this sector
    cells: tuple[str, ...] = ()  # coordinated: cell regions (mission-language), in search order
    rows: tuple[RowStep, ...] = ()  # coordinated-rows: the rows in the order flown
    ground_known: bool = False  # every obstacle known before flight: all ground counts as mapped
    relay_needed: bool = True


def scope(d: Decomposition) -> str:
    """What the duty leaves scan: the region, or its remaining sectors (`;`-separated)."""
    return ";".join(f"sector {s}" for s in d.sectors) if d.sectors else d.region


def _root_children(d: Decomposition) -> list[TaskNode]:
    tt, region = d.task_type, d.region
    if tt == "map_and_search":
        return [TaskNode(f"map {region}, then search it", "map_and_search", region)]
    if tt == "map":
        return [TaskNode(f"map {region}", "mapping", scope(d))]
    if tt == "search" and not d.ground_known:
        return [
            TaskNode(
                f"search {region} (low, over mapped ground only)",
                "map_and_search",
                region,
                reason="rule 2: the searcher flies low only over mapped ground, "
                "so the region is mapped first",
            )
        ]
    if tt == "search":
        return [TaskNode(f"search {region}", "search", scope(d))]
    if tt == "inspect":
        sensors = d.inspect_sensors or (d.sensor_for_inspection,)
        return [
            TaskNode(f"inspect {region} with {s}", "inspection", region, sensor=s) for s in sensors
        ]
    return []


def _split(node: TaskNode, d: Decomposition) -> list[TaskNode]:
    """The 'Decompose' step for a composite node."""
    if node.duty == "mission":
        children = _root_children(d)
        if d.relay_needed:
            children.append(
                TaskNode(
                    "keep every field UAV linked to the base",
                    "relay",
                    "",
                    reason="rule 3: a relay within 400 m of every field UAV "
                    "outside the base area; rule 4: within 1000 m of base",
                )
            )
        return children
    if node.duty == "map_and_search":
        if d.rows:
            return _coordinated_rows(node, d)
        if d.cells:
            return _coordinated(node, d)
        if d.follow:
            return _overlapped(node, d)
        if d.pipelined and d.sectors:
            maps = [
                TaskNode(f"map sector {s}", "mapping", f"sector {s}", name=f"mapping_{s}")
                for s in d.sectors
            ]
            searches = [
                TaskNode(
                    f"search sector {s}",
                    "search",
                    f"sector {s}",
                    name=f"search_{s}",
                    depends_on=[f"mapping_{s}"],
                    reason=f"sector {s} is low-flyable once mapping_{s} is done",
                )
                for s in d.sectors
            ]
            return [
                TaskNode("map the sectors in order", "sectors", node.region, subtasks=maps),
                TaskNode(
                    "search each sector once mapped", "sectors", node.region, subtasks=searches
                ),
            ]
        return [
            TaskNode(f"map {node.region}", "mapping", scope(d), name="mapping"),
            TaskNode(
                f"search {node.region}",
                "search",
                scope(d),
                name="searching",
                depends_on=["mapping"],
                reason="mapping before low-altitude search (rule 2)",
            ),
        ]
    raise PlanningError(f"no decomposition for {node.duty!r}")


def _overlapped(node: TaskNode, d: Decomposition) -> list[TaskNode]:
    """Map and search the whole region, the search starting once mapping has covered the
    first sector (the searcher follows mapped ground; the verifier checks rule 2)."""
    cond = f"mapping.covered(sector {d.follow}, 95%)"
    return [
        TaskNode(f"map {node.region}", "mapping", scope(d), name="mapping"),
        TaskNode(
            f"search {node.region}",
            "search",
            scope(d),
            name="searching",
            depends_on=["mapping"],
            condition=cond,
            reason=f"starts once mapping has covered sector {d.follow}, following "
            "mapped ground (rule 2)",
        ),
    ]


# The mapper starts a cell once the searcher has covered this much of the cell before it: late
# enough that the two stay close (one relay serves both), early enough that the mapper, about
# twice as fast per cell, is done before the searcher gets there.
COORDINATED_START_PCT = 40
# The mapper goes home once the searcher has covered this much of the last cell (it stays near
# the searcher until then: a mapper at the base and a searcher at the zone's far side would be
# too far apart for one relay).
COORDINATED_RELEASE_PCT = 90


def _coordinated(node: TaskNode, d: Decomposition) -> list[TaskNode]:
    """Map and search cell by cell as a team: the mapper maps cell k while the searcher searches
    cell k - 1 (it starts cell k once the searcher has covered part of cell k - 1), the searcher
    searches cell k once it is mapped. The verifier proves rule 2 and the relay as for any
    program."""
    cells = d.cells
    maps, searches = [], []
    for k, cell in enumerate(cells, start=1):
        cond = ""
        if k >= 3:
            cond = f"searching_{k - 1}.covered({cells[k - 2]}, {COORDINATED_START_PCT}%)"
        maps.append(
            TaskNode(
                f"map cell {k} of {len(cells)}",
                "mapping",
                cell,
                name=f"mapping_{k}",
                depends_on=[f"searching_{k - 1}"] if k >= 3 else [],
                condition=cond,
                reason="mapped while the searcher works on the cell before"
                if cond
                else "the searcher's first cells, mapped first",
            )
        )
        searches.append(
            TaskNode(
                f"search cell {k} of {len(cells)}",
                "search",
                cell,
                name=f"searching_{k}",
                depends_on=[f"mapping_{k}"],
                reason=f"cell {k} is low-flyable once mapping_{k} is done (rule 2)",
            )
        )
    maps[-1].release = f"searching_{len(cells)}.covered({cells[-1]}, {COORDINATED_RELEASE_PCT}%)"
    return [
        TaskNode("map the cells in order", "sectors", node.region, subtasks=maps),
        TaskNode("search each cell once mapped", "sectors", node.region, subtasks=searches),
    ]


def _coordinated_rows(node: TaskNode, d: Decomposition) -> list[TaskNode]:
    """Map and search row by row, in step (planning.rows): the mapper maps rows 1 and 2 at
    once, then row k + 1 once the searcher has finished row k - 1; the searcher searches row k
    once it is mapped, its first after a hold near it; the mapper goes home when the last row's
    step says (its `mapper_release`)."""
    rows = d.rows
    maps, searches = [], []
    for k, row in enumerate(rows, start=1):
        cond = f"searching_{k - 2}.done" if k >= 3 else ""
        maps.append(
            TaskNode(
                f"map row {k} of {len(rows)}",
                "mapping",
                row.map_region or row.region,
                name=f"mapping_{k}",
                depends_on=[f"searching_{k - 2}"] if k >= 3 else [],
                condition=cond,
                reason="mapped alongside the searcher's lanes of the row before"
                if k >= 2
                else "the searcher's first row, mapped while it flies there",
                then=row.mapper_then,
                lead=row.mapper_lead,
            )
        )
        searches.append(
            TaskNode(
                f"search row {k} of {len(rows)}",
                "search",
                row.search_region or row.region,
                name=f"searching_{k}",
                depends_on=[f"mapping_{k}"] if k >= 2 else [],
                reason=f"row {k} is low-flyable once mapping_{k} is done (rule 2)",
                lead=row.searcher_lead,
            )
        )
    maps[-1].release = rows[-1].mapper_release
    return [
        TaskNode("map the rows in order", "sectors", node.region, subtasks=maps),
        TaskNode("search each row once mapped", "sectors", node.region, subtasks=searches),
    ]


def _assign(node: TaskNode, kb: Any) -> None:
    """The 'Assign role' step: the first fleet UAV whose role and payload allow the duty."""
    if node.duty == "inspection":
        role = "inspector" if node.sensor == "scene" else "searcher"
    else:
        role = DUTY_ROLE[node.duty]
    sensor = node.sensor or DUTY_SENSOR[node.duty]
    for uid in sorted(kb.fleet):
        spec = kb.fleet[uid]
        if spec.role == role and spec.has(sensor):
            node.role, node.uav, node.sensor = role, uid, sensor
            return
    raise PlanningError(f"the fleet has no {role} carrying {sensor} for {node.task!r}")


def recursive_decompose(node: TaskNode, d: Decomposition, kb: Any) -> TaskNode:
    """RecursiveDecompose: atomic nodes get a role and UAV; composite ones are split."""
    if node.atomic:
        _assign(node, kb)
        return node
    if node.duty == "sectors":
        for child in node.subtasks:
            recursive_decompose(child, d, kb)
        return node
    node.subtasks = [recursive_decompose(c, d, kb) for c in _split(node, d)]
    return node


def decompose_and_assign(d: Decomposition, utterance: str, kb: Any) -> TaskNode:
    """DecomposeAndAssign(I, ...): the task tree rooted at the whole mission."""
    root = TaskNode(utterance or d.task_type, "mission", d.region)
    return recursive_decompose(root, d, kb)


def sequence(tree: TaskNode, kb: Any) -> list[TaskNode]:
    """Sequence the leaves: name them, order them by UAV (fleet order) keeping each UAV's order,
    and split a UAV's return into a `homing` task when others wait on its last task, so that
    they start when its work ends, not when it has landed."""
    leaves = tree.leaves()
    if any(not leaf.atomic for leaf in leaves):
        raise PlanningError(f"nothing to do for {tree.task!r}: no duty could be derived")
    names: set[str] = set()
    for leaf in leaves:
        base = (
            leaf.name
            or {
                "mapping": "mapping",
                "search": "searching",
                "inspection": "inspection",
                "relay": "relaying",
            }[leaf.duty]
        )
        name, k = base, 2
        while name in names:
            name, k = f"{base}_{k}", k + 1
        leaf.name = name
        names.add(name)
    waited_on = {dep for leaf in leaves for dep in leaf.depends_on}
    ordered: list[TaskNode] = []
    for uid in sorted(kb.fleet):
        own = [leaf for leaf in leaves if leaf.uav == uid]
        if not own:
            continue
        ordered += own
        if own[-1].name in waited_on:
            homing = TaskNode(
                f"{uid} returns to its pad",
                "return",
                uav=uid,
                role=own[-1].role,
                name="homing" if "homing" not in names else f"homing_{uid}",
                depends_on=[own[-1].name],
                condition=own[-1].release,
                reason=f"{own[-1].name}.done must not wait for {uid}'s landing",
            )
            names.add(homing.name)
            ordered.append(homing)
    return ordered
