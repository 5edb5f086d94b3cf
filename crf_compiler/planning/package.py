"""The solution package: summary, reasoning, program, report, every attempt; written to a folder."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from crf_compiler.grounding.intent import Clarification, Intent

FORMAT = "crf-package/1"


@dataclass
class SolutionPackage:
    """What the pipeline hands the operator (the paper's Solution Package, plus the checks)."""

    status: str  # "ok" | "clarification" | "invalid" | "unverified" | "unknown"
    context: dict
    intent: Intent | None = None
    clarification: Clarification | None = None
    summary: str = ""
    reasoning: dict[str, str] = field(default_factory=dict)
    task_tree: dict = field(default_factory=dict)
    program: str = ""
    candidate: str = ""
    verdict: str = "unverified"
    report: dict = field(default_factory=dict)
    knowledge: dict = field(default_factory=dict)
    exemplar: dict = field(default_factory=dict)
    attempts: list[Any] = field(default_factory=list)
    revisions: list[dict] = field(default_factory=list)
    backend: str = ""
    grounder: str = ""
    verifier: str = ""
    stopped: str = ""
    usage: dict = field(default_factory=dict)  # the planner's token counts and latency

    @property
    def feedback_honoured(self) -> bool:
        """True when every piece of feedback became constraints that the final program keeps."""
        return all(r.get("honoured") for r in self.revisions)

    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "status": self.status,
            "verdict": self.verdict,
            "summary": self.summary,
            "intent": self.intent.to_json() if self.intent else None,
            "intent_xml": self.intent.to_xml() if self.intent else None,
            "clarification": self.clarification.to_json() if self.clarification else None,
            "reasoning": self.reasoning,
            "task_tree": self.task_tree,
            "program": self.program,
            "candidate": self.candidate,
            "knowledge": self.knowledge,
            "exemplar": self.exemplar,
            "attempts": [a.to_json() for a in self.attempts],
            "revisions": self.revisions,
            "backend": self.backend,
            "grounder": self.grounder,
            "verifier": self.verifier,
            "stopped": self.stopped,
            "usage": self.usage,
            "context": self.context,
        }

    def report_document(self) -> dict:
        """The `check` document of the final program (spec/cli.md)."""
        if self.report:
            return self.report
        note = self.clarification.question if self.clarification else self.stopped
        return {
            "verdict": "unverified",
            "mission": "",
            "diagnostics": [],
            "stats": {},
            "note": note,
        }

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write mission.crf (when there is a program), report.json and package.json."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        if self.program:
            p = out / "mission.crf"
            p.write_text(self.program, encoding="utf-8")
            written.append(p)
        for name, doc in (
            ("report.json", self.report_document()),
            ("package.json", self.to_json()),
        ):
            p = out / name
            p.write_text(json.dumps(doc, indent=2, sort_keys=False) + "\n", encoding="utf-8")
            written.append(p)
        return written
