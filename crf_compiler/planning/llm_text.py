"""The LLM planner's prompt slots as text: diagnostics, the scene, the exemplar, the tactics.

Split from llm_backend so the planner module holds the protocol and its stages only.
"""

from __future__ import annotations

import json
from typing import Any

from crf_compiler.grounding.context import ContextPackage, fmt_num, fmt_point
from crf_compiler.planning.retrieval import field_of


def diagnostic_line(d: dict) -> str:
    where = f"line {d['line']}" if d.get("line") else "no line"
    out = f"{d.get('code', '?')} {where}: {d.get('message', '')}"
    if d.get("counterexample"):
        out += f" (counterexample: {json.dumps(d['counterexample'], sort_keys=True)})"
    if d.get("hint"):
        out += f" (hint: {d['hint']})"
    return out


def scene_text(context: ContextPackage) -> str:
    """What the planner may know of the site: zone, sectors, base, known objects, UAVs, alerts."""
    scene, world = context.scene, context.world_state
    zone = scene.zone
    lines = [
        f"zone: centre {fmt_point(tuple(zone.center))}, radius {fmt_num(zone.radius_m)} m",
        "sectors: " + ", ".join(f"{n} ({q})" for n, q in zone.sectors.items()),
        f"base: {fmt_point(tuple(scene.base[:2]))}",
        f"mapped before flight: {world.mapped}",
    ]
    for o in scene.known_obstacles():
        if o.label:
            c = o.center() if callable(o.center) else o.center
            lines.append(f'known object "{o.label}" ({o.id}) at {fmt_point((c[0], c[1]))}')
    for u in world.uavs:
        lines.append(f"{u.id}: {u.role or 'no role'}, on its pad at {fmt_point(u.position[:2])}")
    lines += [f"alert: {a}" for a in world.alerts] or ["no alerts"]
    for m in context.annotations:
        lines.append(f"operator mark {m.id} ({m.kind}): {m.region_text() or fmt_point(m.center)}")
    return "\n".join(lines)


def exemplar_text(match: Any, with_program: bool) -> str:
    e = getattr(match, "exemplar", None)
    if e is None:
        return "none"
    r = field_of(e, "reasoning")
    parts = [f"Intent: {field_of(e, 'intent', '')}"]
    if r is not None:
        for key in ("analyze", "retrieve", "assign", "sequence"):
            parts.append(f"{key}: {field_of(r, key, '')}")
    if with_program:
        parts.append("Program:\n" + str(field_of(e, "program", "")).strip())
    return "\n".join(parts)


def tactics_text(knowledge: Any, kb: Any) -> str:
    pool = list(getattr(knowledge, "tactics", ()) or ()) or list(getattr(kb, "tactics", ()) or ())
    blocks = []
    for t in pool:
        params = ", ".join(
            f"{field_of(p, 'name')}={field_of(p, 'default')}" for p in field_of(t, "parameters", ())
        )
        blocks.append(
            f"tactic {field_of(t, 'name')} (duty {field_of(t, 'duty')}): "
            f"{field_of(t, 'when', '')}\nparameters: {params or 'none'}\n"
            f"template:\n{field_of(t, 'template', '')}"
        )
    return "\n\n".join(blocks) or "none"
