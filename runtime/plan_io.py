"""Reading plan files and verification records for the commands, with clear errors: every bad
file (not UTF-8, not strict JSON, the wrong shape) is one PlanFileError naming file and field."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from knowledge_base.safe_input import unique_keys
from runtime.gate import Verification
from verifier.plan import Plan, PlanFormatError, sha256_text

MAX_FILE_BYTES = 64 * 1024 * 1024  # a 9-UAV, hour-long plan is a few MB; /dev/zero is not a plan


class PlanFileError(ValueError):
    """A plan or record file that cannot be read; the message names the file and the field."""


@dataclass(frozen=True, slots=True)
class ProofRecord:
    """What a record file says was proved: the verdict for one plan hash, and (when the record
    carries them) the scene and knowledge base it was proved on. `kind`: "verification" (a
    `crf check --format json` report, a simulate record) or "confirmation" (an operator's)."""

    kind: str
    verdict: str
    plan_hash: str
    scene_hash: str | None = None
    kb_hash: str | None = None


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number in strict JSON")


def read_json(path: str | Path, what: str) -> tuple[Any, str]:
    """(document, its text) from a bounded, UTF-8, strict-JSON file (no NaN or Infinity)."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise PlanFileError(f"{p}: cannot read {what}: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise PlanFileError(f"{p}: not {what}: larger than {MAX_FILE_BYTES // 2**20} MiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PlanFileError(f"{p}: not {what}: not UTF-8 text (byte {exc.start})") from None
    try:
        return json.loads(
            text, parse_constant=_reject_constant, object_pairs_hook=unique_keys
        ), text
    except json.JSONDecodeError as exc:
        raise PlanFileError(f"{p}:{exc.lineno}:{exc.colno}: not JSON: {exc.msg}") from None
    except ValueError as exc:  # NaN/Infinity, a key given twice, an integer past the digit limit
        raise PlanFileError(f"{p}: not {what}: {exc}") from None
    except RecursionError:
        raise PlanFileError(f"{p}: not {what}: nested too deeply") from None


def load_plan_and_hash(path: str | Path) -> tuple[Plan, str]:
    """A crf-plan/1 file and the SHA-256 of its bytes (what `crf compile` printed and a record
    names)."""
    data, text = read_json(path, "a plan")
    try:
        plan = Plan.from_json(data)
    except PlanFormatError as exc:
        raise PlanFileError(f"{path}: not a crf-plan/1 plan: {exc}") from None
    return plan, sha256_text(text)


def load_plan(path: str | Path) -> Plan:
    """Read a crf-plan/1 JSON file."""
    return load_plan_and_hash(path)[0]


def _field(data: dict, key: str, where: str) -> str | None:
    v = data.get(key)
    if v is not None and not isinstance(v, str):
        raise PlanFileError(f"{where}: {key}: expected a string, got {type(v).__name__}")
    return v


def parse_record(data: Any, where: str) -> ProofRecord:
    """A record document: {"verdict", "plan_hash" | "plan_digest"} (a verification) or
    {"hashes": {"plan", "scene", "kb", ...}} (a confirmation, given only to a valid plan)."""
    if not isinstance(data, dict):
        raise PlanFileError(f"{where}: record: expected an object, got {type(data).__name__}")
    hashes = data.get("hashes")
    if "verdict" not in data and isinstance(hashes, dict) and "plan" in hashes:
        plan = _field(hashes, "plan", f"{where}: hashes")
        return ProofRecord(
            "confirmation",
            "valid",
            plan or "",
            _field(hashes, "scene", f"{where}: hashes"),
            _field(hashes, "kb", f"{where}: hashes"),
        )
    verdict = _field(data, "verdict", where)
    digest = _field(data, "plan_digest", where) or _field(data, "plan_hash", where)
    if verdict is None or digest is None:
        raise PlanFileError(
            f'{where}: a verification record needs "verdict" and "plan_digest" (or "plan_hash", '
            'as `crf check --format json` writes), or a confirmation\'s "hashes"'
        )
    scene = kb = None
    if isinstance(hashes, dict):
        scene, kb = (
            _field(hashes, "scene", f"{where}: hashes"),
            _field(hashes, "kb", f"{where}: hashes"),
        )
    return ProofRecord("verification", verdict, digest, scene, kb)


def load_proof(path: str | Path) -> ProofRecord:
    """Read a verification or confirmation record file."""
    data, _ = read_json(path, "a verification record")
    return parse_record(data, str(path))


def load_record(path: str | Path) -> Verification:
    """Read a verification record for the runtime's gate (verdict and the plan's digest)."""
    rec = load_proof(path)
    return Verification(rec.verdict, rec.plan_hash)
