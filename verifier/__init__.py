"""The verifier: resolve a mission, lower it to a timed plan, and check every rule exactly.

The phases, in order (see verifier.verify): resolve -> lower -> check."""

from verifier.checks.run import check
from verifier.lowering.lower import lower
from verifier.resolution.resolve import resolve
from verifier.verify import Verification, verify

__all__ = ["Verification", "check", "lower", "resolve", "verify"]
