"""The planner and grounder seams: what any backend (tactics, openai, hf) implements.

A planner backend turns a grounded intent into a mission program, as TEXT in the mission
language (`shared/spec/mission-language.md`). It never runs anything: the pipeline parses and
verifies whatever it returns exactly like a file an operator wrote.

To implement one with an LLM, prompt it with: the context package (`context.to_json()`), the
intent (`intent.to_xml()`), the retrieved knowledge (`knowledge.to_json()` plus the tactics'
`when` and `template` texts), the most similar exemplar (`exemplar.exemplar.intent`,
`.reasoning`, `.program`) and, in a repair round, the `diagnostics` of the previous attempt
(each a dict with code, line, message, hint: see `repair.concise_diagnostics`). Return a
`PlanAttempt`: the program text, the reasoning steps (analyze, retrieve, assign, sequence),
a summary for the operator and the token usage. `alternatives` is optional: extra candidate
programs the pipeline verifies too, keeping the fastest that verifies.

A grounder turns the context package into an `Intent` (serialisable as the paper's Intention
XML) or a `Clarification` when a reference is ambiguous or unknown: never a guess.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from crf_compiler.grounding.context import ContextPackage
from crf_compiler.grounding.intent import Clarification, Intent


@dataclass(frozen=True, slots=True)
class Alternative:
    """One more candidate program offered with an attempt (e.g. mapping and search pipelined)."""

    name: str
    program_text: str
    note: str = ""


@dataclass(frozen=True, slots=True)
class PlanAttempt:
    """What a backend returns for one planning round."""

    program_text: str
    reasoning: dict[str, str] = field(default_factory=dict)  # analyze/retrieve/assign/sequence
    summary: str = ""
    usage: dict[str, Any] = field(default_factory=dict)  # tokens, model, backend
    name: str = "primary"
    alternatives: tuple[Alternative, ...] = ()
    error: str | None = None  # set when no program could be produced (e.g. no code block)


@runtime_checkable
class PlannerBackend(Protocol):
    """plan(context, intent, knowledge, exemplar, diagnostics=None) -> PlanAttempt.

    `knowledge` is a `retrieval.Knowledge`, `exemplar` a `retrieval.ExemplarMatch`;
    `diagnostics` is None in the first round, else the concise diagnostics of the previous
    attempt, with `previous` (its program text) as the first element's context."""

    name: str

    def plan(
        self,
        context: ContextPackage,
        intent: Intent,
        knowledge: Any,
        exemplar: Any,
        diagnostics: list[dict] | None = None,
        previous: str | None = None,
    ) -> PlanAttempt: ...


@runtime_checkable
class Grounder(Protocol):
    """ground(context) -> Intent | Clarification."""

    name: str

    def ground(self, context: ContextPackage) -> Intent | Clarification: ...
