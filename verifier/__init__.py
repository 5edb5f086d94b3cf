"""The verifier: resolve a mission, lower it to a timed plan, and check every rule exactly."""

from verifier.lower import lower
from verifier.resolve import resolve
from verifier.verify import Verification, verify


def check(plan, rules, scene, kb=None, **kw):
    """Check a plan against rules (imported lazily: the checks pull in FCL)."""
    from verifier.check import check as _check

    return _check(plan, rules, scene, kb, **kw)


__all__ = ["Verification", "check", "lower", "resolve", "verify"]
