"""The LLM planner backend: Algorithm 1's stages as prompts, the answer's program extracted, typed.

One planning round (no diagnostics yet), with the knowledge base:
  analyze -> tactics -> decompose/assign -> sequence -> generate
each stage a separate chat request (the system turn, then the stage's template filled with the
earlier stages' replies); every reply is kept as a reasoning step. Without the knowledge base
(`use_kb=False`, the paper's B2 "LLM-Direct") a round is one generate prompt: the intent, the
world state and the language reference, no tactics, no exemplar, no reasoning steps. A repair
round is one repair prompt with the previous program and the concise diagnostics. Generate and
repair requests carry the generation grammar; clients that can constrain decoding do.

What the LLM answers is untrusted text: the program is cut out of it (`extract_program`), and
each way it can fail is typed (`NO_PROGRAM`, `DOES_NOT_PARSE`, `DOES_NOT_VERIFY`) so the repair
loop and the package say what went wrong. Token counts and latency of every exchange go into
`PlanAttempt.usage["stages"]`.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import dsl
import prompts
from crf_compiler.grounding.context import ContextPackage, fmt_num
from crf_compiler.grounding.intent import Intent
from crf_compiler.llm import LlmClient, LlmReply, generation_grammar, make_request
from crf_compiler.planning.backend import PlanAttempt
from crf_compiler.planning.llm_text import diagnostic_line, exemplar_text, scene_text, tactics_text
from crf_compiler.planning.retrieval import field_of

log = logging.getLogger(__name__)

NO_PROGRAM = "no_program"
DOES_NOT_PARSE = "does_not_parse"
DOES_NOT_VERIFY = "does_not_verify"
FAILURES = (NO_PROGRAM, DOES_NOT_PARSE, DOES_NOT_VERIFY)
SYNTAX_CODES = frozenset({"CRF-E001", "CRF-E002"})
NO_PROGRAM_CODE = "no-program"  # the code repair.repair_loop feeds back for an empty attempt

# Algorithm 1's stages -> the reasoning keys every backend uses (see planning.backend).
STAGE_KEYS = {
    "analyze": "analyze",
    "tactics": "retrieve",
    "decompose": "assign",
    "sequence": "sequence",
}
_FENCE = re.compile(r"```[^\n`]*\n(.*?)(?:```|\Z)", re.S)
_MISSION_LINE = re.compile(r'^[ \t]*mission[ \t]+"', re.M)


class NoProgramFound(ValueError):
    """The answer holds no mission program (no `mission "NAME"` line)."""


def extract_program(answer: str) -> str:
    """The mission program in an LLM answer: the first fenced block that holds a `mission`
    line, else the text from the first `mission "` line on. Raise NoProgramFound otherwise."""
    for block in _FENCE.findall(answer):
        m = _MISSION_LINE.search(block)
        if m:
            return _tidy(block[m.start() :])
    m = _MISSION_LINE.search(answer)
    if m is None:
        preview = " ".join(answer.split())[:80]
        raise NoProgramFound(
            'no program found in the answer (no line starting `mission "NAME"`); '
            f"it began: {preview!r}"
            if preview
            else "no program found in the answer: it was empty"
        )
    return _tidy(answer[m.start() :])


def _tidy(text: str) -> str:
    lines = [ln.rstrip() for ln in text.strip("\n").splitlines()]
    return "\n".join(lines).strip() + "\n"


def failure_kind(diagnostics: list[dict] | None) -> str | None:
    """The typed failure that diagnostics (concise or full) describe, or None if they hold
    no error: a missing program, a syntax error, else a verification failure."""
    if not diagnostics:
        return None
    codes = [d.get("code") for d in diagnostics if d.get("severity", "error") == "error"]
    if NO_PROGRAM_CODE in codes:
        return NO_PROGRAM
    if any(c in SYNTAX_CODES for c in codes):
        return DOES_NOT_PARSE
    return DOES_NOT_VERIFY if codes else None


def attempt_failure(attempt: Any) -> str | None:
    """The typed failure of one checked attempt (a `repair.Attempt` or its JSON), or None
    when it was usable (valid, unknown or unverified)."""
    get = attempt.get if isinstance(attempt, dict) else lambda k: getattr(attempt, k, None)
    if get("error"):
        return NO_PROGRAM
    if get("verdict") != "invalid":
        return None
    return failure_kind(list(get("diagnostics") or ())) or DOES_NOT_VERIFY


@dataclass(frozen=True, slots=True)
class StageRecord:
    """One exchange with the model: which stage, token counts, latency, how it ended."""

    stage: str
    round: int
    model: str
    prompt_tokens: int | None
    completion_tokens: int | None
    latency_s: float
    finish_reason: str | None
    constrained: bool
    outcome: str = ""  # generate/repair: "program" or a failure kind
    answering: str = ""  # repair: the failure kind it answers

    def to_json(self) -> dict:
        out = {
            "stage": self.stage,
            "round": self.round,
            "model": self.model,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "latency_s": round(self.latency_s, 4),
            "finish_reason": self.finish_reason,
            "constrained": self.constrained,
        }
        if self.outcome:
            out["outcome"] = self.outcome
        if self.answering:
            out["answering"] = self.answering
        return out


class LlmPlanner:
    """PlannerBackend over any LlmClient (implements planning.backend.PlannerBackend)."""

    def __init__(
        self,
        client: LlmClient,
        kb: Any,
        *,
        use_kb: bool = True,
        name: str | None = None,
        constrain: bool = True,
        stage_max_tokens: int = 600,
        program_max_tokens: int = 2048,
        temperature: float = 0.0,
        seed: int = 0,
        progress: Callable[[str, str], None] | None = None,
    ) -> None:
        self.client = client
        self.kb = kb
        self.use_kb = use_kb
        self.name = name or (client.name if use_kb else f"{client.name}-direct")
        self.constrain = constrain
        self.stage_max_tokens = stage_max_tokens
        self.program_max_tokens = program_max_tokens
        self.temperature = temperature
        self.seed = seed
        self.progress = progress  # progress(stage, detail) before each exchange with the model
        self._context: ContextPackage | None = None
        self._records: list[StageRecord] = []
        self._steps: dict[str, str] = {}
        self._round = 0
        self._last_answer = ""

    # --- the protocol -------------------------------------------------------------------

    def plan(
        self,
        context: ContextPackage,
        intent: Intent,
        knowledge: Any,
        exemplar: Any,
        diagnostics: list[dict] | None = None,
        previous: str | None = None,
    ) -> PlanAttempt:
        """One round: the staged prompts (first round) or a repair prompt (later rounds).
        LLM transport failures (`LlmError`) propagate: they are not the program's fault."""
        if context is not self._context:  # a new decision cycle: a fresh usage log
            self._context, self._records = context, []
        if diagnostics is None:
            self._round, self._steps = 0, {}
            if self.use_kb:
                self._steps = self._reason(context, intent, knowledge, exemplar)
                answer, rec = self._ask("generate", self._generate_prompt(intent, exemplar), True)
            else:
                answer, rec = self._ask("generate", self._direct_prompt(context, intent), True)
        else:
            self._round += 1
            prompt = self._repair_prompt(diagnostics, previous)
            answer, rec = self._ask("repair", prompt, True, failure_kind(diagnostics) or "")
        return self._attempt(intent, answer, rec)

    # --- stages -------------------------------------------------------------------------

    def _reason(self, context, intent, knowledge, exemplar) -> dict[str, str]:
        """analyze -> tactics -> decompose/assign -> sequence; each reply kept."""
        xml = intent.to_xml()
        kb_text = self._kb_text()
        ex = exemplar_text(exemplar, with_program=False)
        analysis = self._say(
            "analyze", intent=xml, scene=scene_text(context), knowledge=kb_text, exemplar=ex
        )
        tactics = self._say(
            "tactics", analysis=analysis, tactics=tactics_text(knowledge, self.kb), exemplar=ex
        )
        tasks = self._say(
            "decompose",
            intent=xml,
            analysis=analysis,
            tactics=tactics,
            knowledge=self._fleet_text(),
        )
        order = self._say("sequence", tasks=tasks, knowledge=self._rules_text())
        return {"analyze": analysis, "retrieve": tactics, "assign": tasks, "sequence": order}

    def _say(self, stage: str, **slots: str) -> str:
        text, _ = self._ask(stage, prompts.render(stage, **slots), False)
        return _slot(text)

    def _generate_prompt(self, intent: Intent, exemplar: Any) -> str:
        return prompts.render(
            "generate",
            intent=intent.to_xml(),
            analysis=self._steps["analyze"],
            sequence=self._steps["assign"] + "\n\n" + self._steps["sequence"],
            exemplar=exemplar_text(exemplar, with_program=True),
        )

    def _direct_prompt(self, context: ContextPackage, intent: Intent) -> str:
        """LLM-Direct: the intent and the world state; no tactics, exemplar or reasoning."""
        return prompts.render(
            "generate",
            intent=intent.to_xml(),
            analysis="not given: plan directly from the intent and this world state.\n\n"
            + scene_text(context),
            sequence="not given",
            exemplar="none",
        )

    def _repair_prompt(self, diagnostics: list[dict], previous: str | None) -> str:
        program = previous or self._last_answer.strip() or "(the answer was empty)"
        lines = [diagnostic_line(d) for d in diagnostics]
        if failure_kind(diagnostics) == NO_PROGRAM:
            lines.append('write the program itself, starting with the line `mission "NAME"`')
        return prompts.render("repair", program=program, diagnostics="\n".join(lines))

    def _ask(
        self, stage: str, prompt: str, program: bool, answering: str = ""
    ) -> tuple[str, StageRecord]:
        grammar = generation_grammar() if program and self.constrain else None
        request = make_request(
            [("system", prompts.render("system")), ("user", prompt)],
            grammar=grammar,
            max_tokens=self.program_max_tokens if program else self.stage_max_tokens,
            temperature=self.temperature,
            seed=self.seed,
        )
        self._report(stage, answering)
        reply = self.client.complete(request)
        rec = _record(stage, self._round, reply, answering)
        self._records.append(rec)
        log.info("%s: %s tokens in %.2f s", stage, rec.completion_tokens, rec.latency_s)
        return reply.text, rec

    def _report(self, stage: str, answering: str) -> None:
        if self.progress is None:
            return
        detail = f"round {self._round + 1}, asking {self.client.name}"
        if answering:
            detail += f" (the last answer: {answering.replace('_', ' ')})"
        try:
            self.progress(stage, detail)
        except Exception:  # noqa: BLE001 - reporting must never stop planning
            log.debug("progress callback failed", exc_info=True)

    # --- the attempt --------------------------------------------------------------------

    def _attempt(self, intent: Intent, answer: str, rec: StageRecord) -> PlanAttempt:
        self._last_answer = answer
        error, text, outcome = None, "", "program"
        try:
            text = extract_program(answer)
            parsed = dsl.parse(text, "mission.crf")
            if parsed.program is None or any(d.is_error for d in parsed.diagnostics):
                outcome = DOES_NOT_PARSE
        except NoProgramFound as exc:
            error, outcome = str(exc), NO_PROGRAM
        if rec.finish_reason == "length" and outcome != "program":
            error = error and f"{error} (the answer was cut at the token limit)"
        self._records[-1] = _with_outcome(rec, outcome)
        reasoning = dict(self._steps)
        if rec.stage == "repair":
            reasoning["repair"] = f"round {self._round}: answered {rec.answering or 'diagnostics'}"
        return PlanAttempt(
            program_text=text,
            reasoning=reasoning,
            summary=self._summary(intent, text),
            usage=self._usage(),
            name="primary",
            error=error,
        )

    def _summary(self, intent: Intent, program: str) -> str:
        how = "with the knowledge base" if self.use_kb else "directly (no knowledge base)"
        m = re.search(r'mission\s+"([^"]*)"', program)
        title = f' "{m.group(1)}"' if m else ""
        where = intent.spatial_context.description or intent.spatial_context.region
        return f"{intent.task_type.replace('_', ' ')} over {where}: program{title} written by {self.name} {how}."

    def _usage(self) -> dict[str, Any]:
        recs = self._records
        return {
            "backend": self.name,
            "model": recs[-1].model if recs else "",
            "use_kb": self.use_kb,
            "prompt_tokens": _total(r.prompt_tokens for r in recs),
            "completion_tokens": _total(r.completion_tokens for r in recs),
            "tokens": _total(
                (r.prompt_tokens or 0) + (r.completion_tokens or 0)
                if r.prompt_tokens is not None and r.completion_tokens is not None
                else None
                for r in recs
            ),
            "latency_s": round(sum(round(r.latency_s, 4) for r in recs), 4),
            "stages": [r.to_json() for r in recs],
        }

    # --- knowledge as text ----------------------------------------------------------------

    def _fleet_text(self) -> str:
        lines = []
        for uid, spec in sorted((getattr(self.kb, "fleet", None) or {}).items()):
            payload = ", ".join(field_of(spec, "payload", ()) or ()) or "none"
            lines.append(
                f"{uid}: role {field_of(spec, 'role', '?')}, payload {payload}, "
                f"cruise {fmt_num(field_of(spec, 'cruise_speed_mps'))} m/s, "
                f"max {fmt_num(field_of(spec, 'max_speed_mps'))} m/s"
            )
        return "\n".join(lines) or "no fleet"

    def _rules_text(self) -> str:
        lines = [
            f"rule {field_of(r, 'id', '?')} ({field_of(r, 'name', '')}): {field_of(r, 'text', '')}"
            for r in getattr(self.kb, "rules", None) or ()
        ]
        return "\n".join(lines) or "no rules"

    def _kb_text(self) -> str:
        objectives = [
            f"objective {field_of(o, 'name', '')}: {field_of(o, 'text', '')}"
            for o in getattr(self.kb, "objectives", None) or ()
        ]
        return "\n\n".join(
            (self._fleet_text(), self._rules_text(), "\n".join(objectives) or "no objectives")
        )


def _slot(text: str) -> str:
    """A reply used as a later stage's slot: never empty (render refuses empty slots)."""
    return text.strip() or "(no answer)"


def _total(values) -> int | None:
    vals = list(values)
    return None if not vals or any(v is None for v in vals) else int(sum(vals))


def _record(stage: str, rnd: int, reply: LlmReply, answering: str) -> StageRecord:
    return StageRecord(
        stage,
        rnd,
        reply.model,
        reply.usage.prompt_tokens,
        reply.usage.completion_tokens,
        float(reply.latency_s),
        reply.finish_reason,
        reply.constrained,
        answering=answering,
    )


def _with_outcome(rec: StageRecord, outcome: str) -> StageRecord:
    return StageRecord(
        rec.stage,
        rec.round,
        rec.model,
        rec.prompt_tokens,
        rec.completion_tokens,
        rec.latency_s,
        rec.finish_reason,
        rec.constrained,
        outcome,
        rec.answering,
    )
