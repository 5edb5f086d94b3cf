"""Reading plan files and verification records for the commands, with clear errors."""

from __future__ import annotations

import json
from pathlib import Path

from runtime.gate import Verification
from verifier.plan import Plan


class PlanFileError(ValueError):
    """A plan or record file that cannot be read; the message names the file and the field."""


def load_plan(path: str | Path) -> Plan:
    """Read a crf-plan/1 JSON file."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise PlanFileError(f"{p}: cannot read: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise PlanFileError(f"{p}:{exc.lineno}:{exc.colno}: not JSON: {exc.msg}") from None
    try:
        plan = Plan.from_json(data)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise PlanFileError(f"{p}: not a crf-plan/1 plan: {exc!s}") from None
    for uid, tr in plan.uavs.items():
        if not tr.waypoints:
            raise PlanFileError(f"{p}: uavs.{uid}.waypoints: empty")
    return plan


def load_record(path: str | Path) -> Verification:
    """Read a verification record: JSON with "verdict" and the verified plan's "plan_digest"."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise PlanFileError(f"{p}: cannot read the verification record: {exc}") from None
    digest = data.get("plan_digest") or data.get("plan_hash")
    if not isinstance(data.get("verdict"), str) or not isinstance(digest, str):
        raise PlanFileError(
            f'{p}: a verification record needs "verdict" and "plan_digest" (or "plan_hash", as `crf check --format json` writes)'
        )
    return Verification(data["verdict"], digest)
