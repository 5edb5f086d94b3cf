"""Which words became which part of the Intention XML (`crf plan --explain-grounding`)."""

from __future__ import annotations

from crf_compiler.grounding.intent import Intent


def explain_grounding(intent: Intent) -> list[str]:
    """One line per part: the operator's words (as each constraint recorded them) -> the XML."""
    lines = [
        f"task_type: {intent.task_type}",
        f"target: {intent.target.kind} {intent.target.region!r}"
        + (f" (label {intent.target.label!r})" if intent.target.label else ""),
        f"priority: {intent.priority}",
    ]
    for c in intent.constraints:
        words = f"{c.text!r}" if c.text else "(implied)"
        lines.append(f"{words} -> <constraint kind={c.kind!r}>: {c.describe()}")
    return lines
