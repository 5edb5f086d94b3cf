"""The LLM-CRF pipeline: ground, retrieve, plan, check, repair, and re-plan on feedback.

The phases, in order (one function each):
  1. ground     grounder.ground(context) -> Intent | Clarification (a question ends the cycle)
  2. retrieve   retrieval.retrieve_knowledge(intent, kb) -> Knowledge (tactics, rules)
  3. exemplar   retrieval.find_most_similar_exemplar(utterance, kb.exemplars)
  4. plan       backend.plan(...) -> PlanAttempt (Algorithm 1; candidates and alternatives)
  5. check      every candidate parsed and verified (`verifier.verify`), fastest valid kept
  6. repair     diagnostics back to the planner, bounded rounds (repair.repair_loop)
  7. feedback   each operator rejection -> constraints -> phases 2-6 again, what changed
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

from crf_compiler.grounding.constraints import FeedbackConflict
from crf_compiler.grounding.context import ContextPackage
from crf_compiler.grounding.feedback import apply_feedback, program_diff
from crf_compiler.grounding.intent import Clarification, Intent
from crf_compiler.grounding.places import check_intent, scene_facts
from crf_compiler.grounding.rules import RulesGrounder
from crf_compiler.planning.backend import PlanAttempt
from crf_compiler.planning.emit import TemplateError
from crf_compiler.planning.package import SolutionPackage
from crf_compiler.planning.repair import (
    RepairResult,
    VerifyFn,
    default_verify,
    make_checker,
    repair_loop,
)
from crf_compiler.planning.retrieval import find_most_similar_exemplar, retrieve_knowledge
from crf_compiler.planning.tactics import TacticsPlanner
from crf_compiler.planning.tree import PlanningError

log = logging.getLogger(__name__)
DEFAULT = object()
STATUS = {"valid": "ok", "invalid": "invalid", "unknown": "unknown", "unverified": "unverified"}


def _plan_and_check(context, intent, kb, backend, check, max_rounds, use_embeddings, say=None):
    say = say or _silent
    say("retrieving", "tactics, rules and the nearest exemplar")
    knowledge = retrieve_knowledge(intent, kb)
    match = find_most_similar_exemplar(intent.utterance, kb.exemplars, use_embeddings)
    tries = [0]

    def plan_fn(diagnostics, previous):
        tries[0] += 1
        stage = "repairing" if diagnostics else "planning"
        say(stage, f"attempt {tries[0]} of {max_rounds + 1}, {getattr(backend, 'name', '')}")
        try:
            return backend.plan(context, intent, knowledge, match, diagnostics, previous)
        except (PlanningError, TemplateError) as exc:  # the KB cannot plan this: say so
            return PlanAttempt("", error=str(exc))

    def checked(text, filename):
        say("verifying", f"attempt {tries[0]}")
        return check(text, filename)

    return knowledge, match, repair_loop(plan_fn, checked, max_rounds)


def _silent(stage: str, detail: str) -> None:
    """The default progress callback: nothing to report to."""


def _fill(pkg: SolutionPackage, intent: Intent, knowledge, match, rr: RepairResult) -> None:
    pa = rr.plan_attempt
    pkg.intent = intent
    pkg.knowledge, pkg.exemplar = knowledge.to_json(), match.to_json()
    pkg.summary = getattr(pa, "summary", "")
    pkg.reasoning = dict(getattr(pa, "reasoning", {}))
    pkg.task_tree = dict(getattr(pa, "usage", {}).get("task_tree", {}))
    pkg.usage = {k: v for k, v in getattr(pa, "usage", {}).items() if k != "task_tree"}
    pkg.attempts.extend(rr.attempts)
    pkg.stopped = rr.stopped
    chosen, outcome = (rr.chosen, rr.outcome) if rr.chosen else (rr.last or (None, None))
    if chosen is None:
        pkg.program, pkg.verdict, pkg.report = "", "invalid", {}
        pkg.status = "invalid"
        return
    pkg.program, pkg.candidate = chosen.program_text, chosen.name
    pkg.verdict, pkg.report = outcome.verdict, outcome.report_json
    pkg.status = STATUS.get(outcome.verdict, "invalid")
    if chosen.name != getattr(pa, "name", chosen.name) and outcome.duration_s is not None:
        pkg.reasoning["choice"] = (
            f"chose the {chosen.name} candidate: it verifies and takes "
            f"{outcome.duration_s / 60:.1f} min"
        )


def _conflict_from(rr: RepairResult, text: str) -> FeedbackConflict:
    diags = rr.last[1].diagnostics if rr.last else ()
    errs = [f"{d.code} {d.message}" for d in diags if d.severity in ("error", "unknown")][:3]
    why = "; ".join(errs) if errs else rr.stopped
    return FeedbackConflict(
        f"{text!r} cannot be honoured together with the rules: {why}", "verifier"
    )


def plan_mission(
    context: ContextPackage,
    kb: Any,
    *,
    backend: Any = None,
    grounder: Any = None,
    verify: VerifyFn | None | object = DEFAULT,
    feedback: Sequence[str] = (),
    max_rounds: int = 3,
    use_embeddings: bool = False,
    progress: Any = None,
) -> SolutionPackage:
    """Run the pipeline on one context package; never raises on bad operator input (an
    unclear request comes back as a clarification, a rejected feedback as a conflict).
    `progress(stage, detail)`, when given, hears each stage as it starts (grounding,
    planning, verifying, repairing; the detail names the attempt). `use_embeddings`: the
    exemplar is found by sentence embeddings (torch) instead of lexical similarity."""
    backend = backend or TacticsPlanner(kb)
    grounder = grounder or RulesGrounder(kb)
    verify_fn = default_verify() if verify is DEFAULT else verify
    check = make_checker(context.scene, kb, verify_fn)
    pkg = SolutionPackage(
        "clarification",
        context.to_json(),
        backend=backend.name,
        grounder=grounder.name,
        verifier="verifier.verify" if verify_fn else "dsl.parse only",
    )
    say = progress or _silent
    say("grounding", getattr(grounder, "name", ""))
    grounded = grounder.ground(context)
    if isinstance(grounded, Clarification):
        pkg.clarification = grounded
        return pkg
    question = check_intent(grounded, scene_facts(context.scene, kb))
    if question is not None:
        pkg.clarification = question
        return pkg
    intent = grounded
    knowledge, match, rr = _plan_and_check(
        context, intent, kb, backend, check, max_rounds, use_embeddings, say
    )
    _fill(pkg, intent, knowledge, match, rr)
    facts = scene_facts(context.scene, kb)
    for i, text in enumerate(feedback, start=1):
        say("feedback", f"{i} of {len(feedback)}: {text}")
        pkg.revisions.append(
            _revise(
                pkg, text, i, context, facts, kb, backend, check, max_rounds, use_embeddings, say
            )
        )
    return pkg


def _revise(
    pkg, text, index, context, facts, kb, backend, check, max_rounds, use_embeddings, say=None
) -> dict:
    """One operator rejection: constraints, re-plan, re-check; the package keeps the last
    program that honours everything so far."""
    new_intent, outcome = apply_feedback(pkg.intent, text, context, facts, kb)
    rev = outcome.to_json()
    rev["honoured"] = False
    if outcome.conflict is not None or outcome.clarification is not None:
        return rev
    before = pkg.program
    knowledge, match, rr = _plan_and_check(
        context, new_intent, kb, backend, check, max_rounds, use_embeddings, say
    )
    for a in rr.attempts:
        a.stage = f"feedback {index}"
    worse = pkg.verdict == "valid" and rr.outcome is not None and rr.outcome.verdict != "valid"
    if rr.chosen is None or worse:  # keep the verified program; say why the new one is not
        pkg.attempts.extend(rr.attempts)
        if worse:
            rr.last = (rr.chosen, rr.outcome)
        rev["conflict"] = _conflict_from(rr, text).to_json()
        return rev
    _fill(pkg, new_intent, knowledge, match, rr)
    rev["changes"] = list(program_diff(before, pkg.program))
    rev["verdict"] = pkg.verdict
    rev["honoured"] = pkg.verdict in ("valid", "unverified")  # unknown is not honoured
    return rev
