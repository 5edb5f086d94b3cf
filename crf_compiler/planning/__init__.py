"""Planning (Algorithm 1): from an Intent to a verified mission program.

Entry point: a backend's `plan(context, intent, knowledge, exemplar, diagnostics, previous)`
(`tactics.TacticsPlanner` offline, `llm_backend.LlmPlanner`), built by
`factory.build_backend(options, kb)`. Around it: `retrieval` (knowledge and exemplar),
`repair` (check and repair rounds), `package` (the SolutionPackage written out), `recall`
(the in-flight re-plan hook). The task tree is `tree`, program text `emit`.
"""

from crf_compiler.planning.backend import Alternative, Grounder, PlanAttempt, PlannerBackend

__all__ = ["Alternative", "Grounder", "PlanAttempt", "PlannerBackend"]
