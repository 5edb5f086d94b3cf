"""What may be exported to an autopilot: exactly the plan a record proves valid, for the scene
and knowledge base it was proved on; written only as safe file names inside the output folder.

A record is an integrity binding, not a signature: whoever can write a plan can write a record
naming its hash. So besides the proof, the few facts the export itself relies on (time runs
forward, speeds an airframe can fly, nothing below ground) are checked on every plan."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from runtime.gate import Verification
from runtime.plan_io import ProofRecord
from verifier.plan import Plan

# The mission language's identifiers (spec: names the fleet defines), bounded: these become
# file names, so no dot, slash or drive letter can get in.
_UAV_ID = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}\Z")
_DEVICE_NAMES = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(10)), *(f"LPT{i}" for i in range(10))}  # fmt: skip
_SPEED_SLACK_MPS = 0.05  # the plan's 1 mm / 1 ms rounding can nudge a segment's speed


class ExportError(ValueError):
    """The plan or scene cannot be exported; the message says why, in one line."""


def as_proof(record: Any) -> ProofRecord | None:
    """A ProofRecord from what the callers hold: a ProofRecord, or the runtime gate's
    Verification (verdict and plan digest only)."""
    if record is None or isinstance(record, ProofRecord):
        return record
    if isinstance(record, Verification):
        return ProofRecord("verification", record.verdict, record.plan_digest)
    raise ExportError(f"the proof must be a verification or confirmation record, got {type(record).__name__}")  # fmt: skip


def check_proof(
    plan: Plan,
    record: Any,
    scene_digest: str,
    kb_digest: str | None,
    file_hash: str | None = None,
) -> None:
    """Refuse unless `record` proves this plan valid on this scene (and knowledge base).
    `file_hash`: the SHA-256 of the plan file's bytes, which must be the plan's canonical form
    (what the verifier hashed), so that no field outside the parsed plan hides in the file."""
    proof = as_proof(record)
    digest = plan.digest()
    if proof is None:
        raise ExportError(
            "no proof: give --record (the `crf check --format json` report or a confirmation) "
            "or --mission (to verify it again)"
        )
    if file_hash is not None and file_hash != digest:
        raise ExportError(
            f"the plan file is not in the form the verifier hashed (file {file_hash}, "
            f"plan {digest}): it was edited or re-written"
        )
    if proof.verdict != "valid":
        raise ExportError(f"the {proof.kind} record's verdict is {proof.verdict!r}, not 'valid'")
    if proof.plan_hash != digest:
        raise ExportError(
            f"the {proof.kind} record proves plan {proof.plan_hash}, this plan is {digest}"
        )
    planned_on = plan.hashes.get("scene")
    if planned_on is None:
        raise ExportError("the plan does not name the scene it was verified on (hashes.scene)")
    for what, held, given in (("scene", planned_on, scene_digest), ("record's scene", proof.scene_hash, scene_digest)):  # fmt: skip
        if held is not None and held != given:
            raise ExportError(
                f"the plan was verified on another scene ({what} {held}, --scene is {given})"
            )
    if kb_digest is not None:
        for held in (plan.hashes.get("kb"), proof.kb_hash):
            if held is not None and held != kb_digest:
                raise ExportError(
                    f"the plan was verified with another knowledge base ({held}, this one is "
                    f"{kb_digest}); give the same --kb"
                )


def check_flyable(plan: Plan, max_speed_mps: float) -> None:
    """The facts the export turns into autopilot items: every UAV id is a safe file name, time
    runs forward, no segment is faster than the airframe, nothing is below the ground."""
    for uid, track in plan.uavs.items():
        safe_uav_id(uid)
        prev = None
        for i, w in enumerate(track.waypoints):
            where = f"uavs.{uid}.waypoints[{i}]"
            if not all(math.isfinite(c) for c in (w.t_s, *w.p)):
                raise ExportError(f"{where}: not a finite number")
            if w.p[2] < 0.0:
                raise ExportError(f"{where}.p: altitude {w.p[2]} m is below the ground")
            if prev is not None:
                dt = w.t_s - prev.t_s
                if dt < 0.0:
                    raise ExportError(
                        f"{where}.t_s: time runs backwards ({w.t_s} s after {prev.t_s} s)"
                    )
                d = math.dist(w.p, prev.p)
                if d > 0.0 and (dt == 0.0 or d / dt > max_speed_mps + _SPEED_SLACK_MPS):
                    speed = "an instant jump" if dt == 0.0 else f"{d / dt:.2f} m/s"
                    raise ExportError(
                        f"{where}: {speed} from the previous waypoint, the airframe's limit is "
                        f"{max_speed_mps} m/s"
                    )
            prev = w


def safe_uav_id(uid: str) -> str:
    """A UAV id usable as a file name on every ground station's system, or ExportError."""
    if not isinstance(uid, str) or not _UAV_ID.match(uid) or uid.upper() in _DEVICE_NAMES:
        raise ExportError(f"uavs: {uid!r} is not a UAV id (letters, digits and _), refused as a file name")  # fmt: skip
    return uid


def plan_file(out_dir: Path, uid: str) -> Path:
    """<out_dir>/<uid>.plan, checked to lie directly inside out_dir."""
    out = out_dir.resolve()
    path = (out / f"{safe_uav_id(uid)}.plan").resolve()
    if path.parent != out:
        raise ExportError(f"uavs.{uid}: {path} is outside the output folder {out}")
    return path
