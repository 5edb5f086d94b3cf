"""The runtime's gate: a plan flies only with a verification record saying valid for its hash."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from verifier.plan import Plan


class PlanRejected(ValueError):
    """The plan has no valid verification record for its hash (and no override was given)."""


@dataclass(frozen=True, slots=True)
class Verification:
    """What the verifier said about which plan: verdict and the plan's digest."""

    verdict: str
    plan_digest: str
    rules: Any = None  # verifier.resolution.rules.Rules, when known (objectives come from it)


def _get(obj: Any, name: str) -> Any:
    return obj.get(name) if isinstance(obj, dict) else getattr(obj, name, None)


def as_verification(record: Any) -> Verification | None:
    """Normalise a record: a Verification; a dict {verdict, plan_digest | plan_hash}; or the
    object verifier.verify returns (.verdict, .plan, .rules)."""
    if record is None or isinstance(record, Verification):
        return record
    verdict = _get(record, "verdict")
    if not isinstance(verdict, str):
        verdict = _get(_get(record, "report"), "verdict")
    digest = _get(record, "plan_digest") or _get(record, "plan_hash") or _get(record, "digest")
    plan = _get(record, "plan")
    if digest is None and isinstance(plan, Plan):
        digest = plan.digest()
    if not isinstance(verdict, str) or not isinstance(digest, str):
        raise PlanRejected("verification: the record gives no verdict and plan digest")
    return Verification(verdict, digest, _get(record, "rules"))


def admit(plan: Plan, record: Any, allow_invalid: bool) -> tuple[Verification | None, list[str]]:
    """Check the plan may fly. Returns the normalised record and the marks every output must
    carry (empty for a verified plan). Raises PlanRejected when it may not fly."""
    ver = as_verification(record)
    digest = plan.digest()
    problem = None
    if ver is None:
        problem = "no verification record"
    elif ver.verdict != "valid":
        problem = f"the verifier's verdict is {ver.verdict!r}"
    elif ver.plan_digest != digest:
        problem = f"the verified plan was {ver.plan_digest}, this plan is {digest}"
    if problem is None:
        return ver, []
    if not allow_invalid:
        raise PlanRejected(
            f"plan {plan.mission!r} may not fly: {problem} "
            "(allow_invalid=True / --allow-invalid flies it for experiments)"
        )
    return ver, [f"UNVERIFIED: flown with allow_invalid ({problem})"]
