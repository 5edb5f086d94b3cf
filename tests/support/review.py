"""A fast deterministic planner and a tiny scene for the review server tests."""

from __future__ import annotations

from dataclasses import dataclass, field

from crf_compiler.review.planner import Draft
from tests.support.runtime_plans import plan_of, scene, track

PROGRAM = """mission "review-test"

fleet {{
  UAV1 as inspector
}}

task look by UAV1 {{
  takeoff {alt} m
  goto (200, -25) altitude {alt} m
}}
"""


@dataclass
class FakeVerification:
    """What verifier.verify returns, for a hand-built plan."""

    verdict: str
    plan: object
    diagnostics: list = field(default_factory=list)
    rules: object = None

    @property
    def errors(self):
        return [d for d in self.diagnostics if d.get("severity") == "error"]

    def to_json(self) -> dict:
        return {
            "verdict": self.verdict,
            "mission": "review-test",
            "diagnostics": self.diagnostics,
            "stats": {"uavs": 1},
            "plan_hash": self.plan.digest() if self.plan else None,
        }


class FakePlanner:
    """Each piece of feedback raises the altitude by 10 m; "invalid" in the intent gives an
    invalid plan with a located diagnostic; "crash" raises."""

    def __init__(self):
        self.calls = []

    def __call__(self, intent, marks, feedback):
        self.calls.append((intent, tuple(marks), tuple(feedback)))
        if "crash" in intent:
            raise RuntimeError("planner exploded")
        alt = 30 + 10 * len(feedback)
        plan = plan_of(
            track("UAV1", "inspector", (0, -25), alt, [(200, -25)]), mission="review-test"
        )
        diags = []
        verdict = "valid"
        if "invalid" in intent:
            verdict = "invalid"
            diags = [
                {
                    "code": "CRF-E301",
                    "severity": "error",
                    "message": "too close",
                    "span": {
                        "file": "m.crf",
                        "line": 9,
                        "column": 3,
                        "end_line": 9,
                        "end_column": 30,
                    },
                    "counterexample": {
                        "t_s": 20.0,
                        "positions": {"UAV1": [100.0, -25.0, 30.0]},
                        "value": 2.0,
                        "limit": 10.0,
                    },
                }
            ]
        ver = FakeVerification(verdict, plan, diags)
        return Draft(
            "ok" if verdict == "valid" else "invalid",
            f"fly UAV1 at {alt} m",
            {"analyze": "one inspector", "sequence": "takeoff, goto"},
            PROGRAM.format(alt=alt),
            ver,
        )


def tiny_scene():
    return scene()
