"""What the runtime logs of one in-flight refinement (verifier.inflight.refine)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RefineRecord:
    """What the runtime logs for a refinement: the verdict, the refined plan's hash, what
    changed, and how long it took. The runtime's gate reads `verdict` and `plan_digest`."""

    verdict: str
    plan_digest: str
    parent_digest: str
    event: str
    t_s: float
    changes: tuple[str, ...]
    timings_ms: dict
    rules: object = None
    report: object = None
    plan: object = None  # the refined plan itself (verifier.plan.Plan)

    def to_json(self) -> dict:
        return {
            "verdict": self.verdict,
            "plan_digest": self.plan_digest,
            "parent_digest": self.parent_digest,
            "event": self.event,
            "t_s": round(self.t_s, 3),
            "changes": list(self.changes),
            "timings_ms": {k: round(v, 1) for k, v in self.timings_ms.items()},
        }
