"""Operator review: a local web page to propose, review, reject, confirm and fly verified plans."""

from crf_compiler.review.audit import AuditLog, verify_chain
from crf_compiler.review.state import Proposal, ReviewError, ReviewSession

__all__ = ["AuditLog", "Proposal", "ReviewError", "ReviewSession", "verify_chain"]
