"""Program emission: a draft (fleet, constraints, task blocks) as mission-language text."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from crf_compiler.grounding.context import fmt_num

_SLOT = re.compile(r"\{([A-Za-z_]+)\}")


class TemplateError(ValueError):
    """A tactic template with a slot the planner cannot fill."""


@dataclass
class TaskBlock:
    """`task NAME by UAV [after COND] { ACTION ... }`"""

    name: str
    uav: str
    actions: list[str]
    after: str = ""


@dataclass
class Draft:
    """A program under construction."""

    name: str
    fleet: list[tuple[str, str]]  # (uav, role) in fleet order
    constraints: list[str] = field(default_factory=list)
    tasks: list[TaskBlock] = field(default_factory=list)


def quantity(value: float, unit: str) -> str:
    """`100 m`, `60 min`, `95%`."""
    return f"{fmt_num(value)}%" if unit == "%" else f"{fmt_num(value)} {unit}"


def duration(seconds: float) -> str:
    """A duration in minutes when whole, else seconds."""
    return quantity(seconds / 60.0, "min") if seconds % 60 == 0 else quantity(seconds, "s")


def fill_template(template: str, slots: dict[str, str]) -> list[str]:
    """A tactic template with its {SLOTS} filled, as action lines; a missing slot raises."""
    missing = sorted({m for m in _SLOT.findall(template) if m not in slots})
    if missing:
        raise TemplateError(f"template slots without a value: {', '.join(missing)}")
    text = _SLOT.sub(lambda m: slots[m.group(1)], template)
    return [line.strip() for line in text.splitlines() if line.strip()]


def emit_program(draft: Draft) -> str:
    """The draft in canonical layout (2-space indentation, a blank line between blocks)."""
    out = [f'mission "{draft.name}"', "", "fleet {"]
    out += [f"  {uav} as {role}" for uav, role in draft.fleet]
    out.append("}")
    if draft.constraints:
        out += ["", "constraints {"] + [f"  {c}" for c in draft.constraints] + ["}"]
    for t in draft.tasks:
        after = f" after {t.after}" if t.after else ""
        out += ["", f"task {t.name} by {t.uav}{after} {{"]
        out += [f"  {a}" for a in t.actions]
        out.append("}")
    return "\n".join(out) + "\n"


def slug(text: str) -> str:
    """A mission name part: lower case letters, digits and hyphens."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "mission"


def clamp_altitudes(action: str, op: str, limit: float) -> str:
    """An action's altitudes moved inside an operator's bound."""

    def repl(m: re.Match) -> str:
        h = float(m.group(2))
        h = max(h, limit) if op == ">=" else min(h, limit)
        return f"{m.group(1)} {fmt_num(h)} m"

    if action.startswith(("takeoff", "scan", "orbit", "relay", "station", "goto")):
        return re.sub(r"(takeoff|altitude) (\d+(?:\.\d+)?) m", repl, action)
    return action


_LAP_WORDS = {"once": 1, "twice": 2, "three times": 3, "four times": 4}


def laps_asked(utterance: str) -> int | None:
    """Laps the operator asked for (`3 laps`, `twice`), else None (the tactic's default)."""
    t = utterance.lower()
    m = re.search(r"\b(\d+)\s+(laps?|times|circles)\b", t)
    if m and int(m.group(1)) > 0:
        return int(m.group(1))
    return next((n for w, n in _LAP_WORDS.items() if re.search(rf"\b{w}\b", t)), None)


def around(actions: list[str], lead: tuple[str, ...], then: tuple[str, ...]) -> list[str]:
    """A duty's actions with `lead` before them (after a leading takeoff) and `then` after."""
    if not lead and not then:
        return actions
    k = 1 if actions and actions[0].startswith("takeoff") else 0
    return [*actions[:k], *lead, *actions[k:], *then]
