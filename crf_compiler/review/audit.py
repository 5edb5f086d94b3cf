"""The review audit log: append-only JSON lines, each entry chained to the previous one's hash."""

from __future__ import annotations

import hashlib
import json
import threading
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

FORMAT = "crf-audit/1"
GENESIS = "sha256:" + "0" * 64
FILENAME = "audit.jsonl"


class AuditError(Exception):
    """The audit log cannot be read or extended (a broken chain, an unreadable file)."""


def entry_hash(entry: dict) -> str:
    """The hash of an entry: SHA-256 of its canonical JSON without the `hash` field."""
    body = {k: v for k, v in entry.items() if k != "hash"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True, slots=True)
class ChainReport:
    """The outcome of checking a chain: ok, entries read, and the first bad line (1-based)."""

    ok: bool
    entries: int
    line: int | None = None
    message: str = ""


def verify_chain(path: str | Path) -> ChainReport:
    """Check every line of an audit file: JSON, its own hash, the previous entry's hash, and
    consecutive sequence numbers. A missing file is an empty, valid chain."""
    p = Path(path)
    if not p.exists():
        return ChainReport(True, 0)
    prev, n = GENESIS, 0
    with p.open("r", encoding="utf-8") as fh:
        for lineno, raw in enumerate(fh, start=1):
            problem = _check_line(raw, prev, n)
            if problem:
                return ChainReport(False, n, lineno, problem)
            entry = json.loads(raw)
            prev, n = entry["hash"], n + 1
    return ChainReport(True, n)


def _check_line(raw: str, prev: str, seq: int) -> str:
    try:
        entry = json.loads(raw)
    except json.JSONDecodeError as exc:
        return f"not JSON: {exc.msg} at column {exc.colno}"
    if not isinstance(entry, dict):
        return "an entry must be a JSON object"
    if entry.get("seq") != seq:
        return f"seq is {entry.get('seq')!r}, expected {seq}"
    if entry.get("prev") != prev:
        return f"prev is {entry.get('prev')!r}, but the previous entry's hash is {prev}"
    if entry.get("hash") != entry_hash(entry):
        return f"hash {entry.get('hash')!r} does not match the entry's content"
    return ""


class AuditLog:
    """An append-only chained log in `workdir/audit.jsonl`; safe to share between threads.
    Opening an existing log checks its chain first and refuses to extend a broken one."""

    def __init__(self, workdir: str | Path):
        self.path = Path(workdir) / FILENAME
        self._lock = threading.Lock()
        report = verify_chain(self.path)
        if not report.ok:
            raise AuditError(f"{self.path}:{report.line}: broken audit chain: {report.message}")
        self._seq = report.entries
        self._prev = self._last_hash() if report.entries else GENESIS

    def _last_hash(self) -> str:
        with self.path.open("r", encoding="utf-8") as fh:
            last = None
            for last in fh:  # noqa: B007 - the last line is what we need
                pass
        return json.loads(last)["hash"]

    def append(self, kind: str, t_s: float | None = None, **data: Any) -> dict:
        """Append one entry of `kind` with `data`; returns the entry as written."""
        with self._lock:
            at = datetime.now(UTC).isoformat(timespec="milliseconds")
            entry = {"format": FORMAT, "seq": self._seq, "kind": kind, "at": at, "prev": self._prev}
            if t_s is not None:
                entry["t_s"] = round(float(t_s), 3)
            entry.update(data)
            entry["hash"] = entry_hash(entry)
            line = json.dumps(entry, sort_keys=True, ensure_ascii=False)
            with self.path.open("a", encoding="utf-8") as fh:
                fh.write(line + "\n")
                fh.flush()
            self._seq, self._prev = self._seq + 1, entry["hash"]
            return entry

    def entries(self) -> list[dict]:
        """Every entry, in order."""
        if not self.path.exists():
            return []
        with self._lock, self.path.open("r", encoding="utf-8") as fh:
            return [json.loads(line) for line in fh if line.strip()]
