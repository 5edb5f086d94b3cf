"""The reasoning steps and operator summary of a tactics plan, as text."""

from __future__ import annotations

from typing import Any

from crf_compiler.grounding.intent import Intent


def analyze(intent: Intent, scene: Any, exemplar: Any) -> str:
    """The Analyze step: the task, its constraints and what is known of the site."""
    parts = [
        f"task {intent.task_type} over {intent.spatial_context.region}"
        f" ({intent.spatial_context.description})"
    ]
    if intent.constraints:
        parts.append("constraints: " + ", ".join(c.describe() for c in intent.constraints))
    known = (
        "all obstacles known"
        if scene.known.obstacles
        else (
            f"{len(scene.known_obstacles())} landmark(s) known, other obstacles learned by mapping"
        )
    )
    parts.append(known)
    winds = scene.known_wind_zones(0.0)
    parts.append(f"{len(winds)} wind zone(s) announced" if winds else "no wind zone announced yet")
    if getattr(exemplar, "exemplar", None) is not None:
        parts.append(
            f"closest exemplar {exemplar.id} ({exemplar.method} similarity {exemplar.score:.2f})"
        )
    return "; ".join(parts)


def retrieve_text(knowledge, used_names, exemplar) -> str:
    """The Retrieve step: tactics matched and used, the exemplar."""
    names = ", ".join(t.name for t in getattr(knowledge, "tactics", ())[:6]) or "none"
    used = ", ".join(used_names)
    ex = getattr(exemplar, "id", "") or "none"
    return f"keywords matched tactics {names}; used {used}; exemplar {ex}"


def assign_text(tree) -> str:
    """The Assign step: each leaf and its UAV."""
    return "; ".join(
        f"{leaf.task} -> {leaf.uav} ({leaf.role}, {leaf.sensor})" for leaf in tree.leaves()
    )


def sequence_text(tree, d) -> str:
    """The Sequence step: dependencies and why."""
    parts = []
    for leaf in tree.leaves():
        if leaf.depends_on:
            parts.append(
                f"{leaf.name} after {' and '.join(leaf.depends_on)}"
                + (f" ({leaf.reason})" if leaf.reason else "")
            )
    parts.append("the relay flies from the start and lands last; every UAV returns to its pad")
    if d.pipelined:
        parts.insert(0, "mapper scans " + ", ".join(d.sectors) + " in order; the searcher follows")
    return "; ".join(parts)


def summary(intent: Intent, d, alternatives) -> str:
    """One paragraph for the operator."""
    what = {
        "map_and_search": "Map and then search",
        "map": "Map",
        "search": "Search",
        "inspect": "Inspect",
        "relay": "Relay over",
    }[intent.task_type]
    s = f"{what} {intent.spatial_context.description or d.region}"
    extras = [c.describe() for c in intent.constraints if c.kind not in ("keep_relay_link",)]
    if extras:
        s += " (" + ", ".join(extras) + ")"
    s += ", with a relay keeping every UAV linked to the base." if d.relay_needed else "."
    if alternatives:
        s += " Also offered: " + "; ".join(a.note for a in alternatives) + "."
    return s
