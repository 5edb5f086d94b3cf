"""What the review server asks of a planner, and the adapter that runs the LLM-CRF pipeline."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Protocol

log = logging.getLogger(__name__)


@dataclass
class Draft:
    """A planner's answer: the solution package's parts and the verifier's result for its program.

    `status`: ok | invalid | unknown | unverified | clarification | error. `verification` is what
    `verifier.verify` returned for `program` (it carries the Plan), or None when there is none.
    """

    status: str
    summary: str = ""
    reasoning: dict[str, str] = field(default_factory=dict)
    program: str = ""
    verification: Any = None
    question: str = ""
    revisions: list[dict] = field(default_factory=list)
    package: dict = field(default_factory=dict)


class Planner(Protocol):
    """intent + marks on the map + the operator's rejections so far (in order) -> a Draft."""

    def __call__(self, intent: str, marks: tuple, feedback: tuple[str, ...]) -> Draft: ...


class CachingVerify:
    """`verifier.verify` remembered by program text: a re-plan after feedback re-checks the
    earlier programs for free, and the server gets the Plan of the program the pipeline chose."""

    def __init__(self, verify=None):
        if verify is None:
            from verifier import verify
        self._verify = verify
        self._cache: dict[tuple[str, str], Any] = {}

    def __call__(self, text: str, filename: str, scene, kb):
        key = (text, filename)
        if key not in self._cache:
            self._cache[key] = self._verify(text, filename, scene, kb)
        return self._cache[key]

    def result_for(self, text: str) -> Any:
        """The verification of `text` (any filename), or None if it was never checked."""
        return next((v for (t, _), v in self._cache.items() if t == text), None)


class PipelinePlanner:
    """The default planner: `crf_compiler.pipeline.plan_mission` with the tactics backend
    (or the one given), verifying with a cache."""

    def __init__(self, scene, kb, backend=None, use_embeddings: bool = True, grounder=None):
        self.scene, self.kb, self.backend = scene, kb, backend
        self.grounder = grounder  # None: the rules grounder
        self.use_embeddings = use_embeddings
        self.verify = CachingVerify()

    def __call__(
        self, intent: str, marks: tuple, feedback: tuple[str, ...], progress=None
    ) -> Draft:
        """`progress(stage, detail)`, when given, hears each stage as it begins (grounding,
        planning, verifying, repairing; the detail names the round and attempt)."""
        from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
        from crf_compiler.pipeline import plan_mission

        context = ContextPackage(intent, world_state_from_scene(self.scene, self.kb), tuple(marks))
        staged = _Stages(progress, len(feedback))
        pkg = plan_mission(
            context,
            self.kb,
            backend=staged.backend(self.backend, self.kb),
            grounder=staged.grounder(self.kb, self.grounder),
            verify=staged.verify(self.verify),
            feedback=tuple(feedback),
            use_embeddings=self.use_embeddings,
        )
        ver = self.verify.result_for(pkg.program) if pkg.program else None
        question = pkg.clarification.question if pkg.clarification else ""
        return Draft(
            pkg.status,
            pkg.summary,
            dict(pkg.reasoning),
            pkg.program,
            ver,
            question,
            list(pkg.revisions),
            pkg.to_json(),
        )


class _Stages:
    """Reports the pipeline's stages to `progress` by wrapping what plan_mission calls (the
    grounder, the backend's plan, the verifier): no change to the pipeline itself. A backend
    call without diagnostics starts a round: the request, then each piece of feedback."""

    def __init__(self, progress, n_feedback: int):
        self.progress, self.n_feedback = progress, n_feedback
        self.round, self.attempt, self.checked = 0, 0, 0

    def _say(self, stage: str, detail: str = "") -> None:
        if self.progress is not None:
            try:
                self.progress(stage, detail)
            except Exception:  # noqa: BLE001 - reporting must never stop planning
                log.debug("progress callback failed", exc_info=True)

    def _where(self) -> str:
        if self.round <= 1:
            return "the request"
        return f"feedback {self.round - 1} of {self.n_feedback}"

    def grounder(self, kb, grounder=None):
        from crf_compiler.grounding.rules import RulesGrounder

        return _Proxy(
            grounder or RulesGrounder(kb),
            "ground",
            lambda *a, **k: self._say("grounding", "the request"),
        )

    def backend(self, backend, kb):
        if backend is None:
            from crf_compiler.planning.tactics import TacticsPlanner

            backend = TacticsPlanner(kb)

        def before(*args, **kwargs):
            diagnostics = args[4] if len(args) > 4 else kwargs.get("diagnostics")
            if not diagnostics:
                self.round, self.attempt = self.round + 1, 0
            self.attempt += 1
            stage = "planning" if self.attempt == 1 else "repairing"
            self._say(stage, f"{self._where()}, attempt {self.attempt}")

        return _Proxy(backend, "plan", before)

    def verify(self, verify):
        def staged(text, filename, scene, kb):
            self.checked += 1
            self._say("verifying", f"{self._where()}, candidate {self.checked}")
            return verify(text, filename, scene, kb)

        return staged


class _Proxy:
    """`target` with `before()` called ahead of its method `method`; everything else as is."""

    def __init__(self, target, method: str, before):
        self._target, self._method, self._before = target, method, before

    def __getattr__(self, name):
        attr = getattr(self._target, name)
        if name != self._method:
            return attr

        def call(*args, **kwargs):
            self._before(*args, **kwargs)
            return attr(*args, **kwargs)

        return call
