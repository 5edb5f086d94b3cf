"""The review audit log: append-only JSON lines, each entry chained to the previous one's hash.

Two things a hash chain alone cannot show are covered here: that no entries were cut off the
end (the head, last hash and entry count, is kept outside the log in the work dir's state file
and in each confirmation record, see `workstate`), and that nobody rewrote the chain with every
later hash recomputed (with `CRF_AUDIT_KEY` set, every hash is an HMAC that needs the key)."""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import threading
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from crf_compiler.review import workstate

FORMAT = "crf-audit/1"
GENESIS = "sha256:" + "0" * 64
FILENAME = "audit.jsonl"
KEY_ENV = "CRF_AUDIT_KEY"
PLAIN, KEYED = "sha256:", "hmac-sha256:"


class AuditError(Exception):
    """The audit log cannot be read or extended (a broken chain, an unreadable file)."""


def audit_key() -> bytes | None:
    """The HMAC key from CRF_AUDIT_KEY (UTF-8), or None when it is unset or empty."""
    raw = os.environ.get(KEY_ENV, "")
    return raw.encode("utf-8", "surrogateescape") if raw else None


def canonical(doc: dict) -> bytes:
    """Sorted keys, no spaces, UTF-8: the bytes a hash or MAC is taken over."""
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return text.encode("utf-8")


def entry_hash(entry: dict, key: bytes | None = None) -> str:
    """The hash of an entry without its `hash` field: `sha256:` of its canonical JSON, or with a
    key `hmac-sha256:` (HMAC-SHA256), which nobody without the key can recompute."""
    body = canonical({k: v for k, v in entry.items() if k != "hash"})
    if key is None:
        return PLAIN + hashlib.sha256(body).hexdigest()
    return KEYED + hmac.new(key, body, hashlib.sha256).hexdigest()


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclass(frozen=True, slots=True)
class ChainReport:
    """The outcome of checking a chain: ok, entries read, the first bad line (1-based) and what
    is wrong there; `keyed` whether the hashes are HMACs; `head` the last hash and count."""

    ok: bool
    entries: int
    line: int | None = None
    message: str = ""
    keyed: bool = False
    head: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "ok": self.ok,
            "entries": self.entries,
            "line": self.line,
            "message": self.message,
            "keyed": self.keyed,
            "head": self.head,
        }


def _decode(raw: bytes) -> tuple[dict | None, str]:
    """One line as an entry, or why it is not one (never raises)."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        return None, f"not UTF-8: byte 0x{raw[exc.start]:02x} at column {exc.start + 1}"
    try:
        entry = json.loads(text)
    except json.JSONDecodeError as exc:
        return None, f"not JSON: {exc.msg} at column {exc.colno}"
    except RecursionError:
        return None, "not an entry: nested too deeply"
    except ValueError as exc:  # e.g. an integer past Python's digit limit
        return None, f"not JSON: {exc}"
    if not isinstance(entry, dict):
        return None, "an entry must be a JSON object"
    return entry, ""


def _check(entry: dict, prev: str, seq: int, key: bytes | None) -> str:
    if entry.get("seq") != seq or isinstance(entry.get("seq"), bool):
        return f"seq is {_short(entry.get('seq'))}, expected {seq}"
    if entry.get("prev") != prev:
        return f"prev is {_short(entry.get('prev'))}, but the previous entry's hash is {prev}"
    got = entry.get("hash")
    if not isinstance(got, str):
        return f"hash is {_short(got)}, not a string"
    if got.startswith(KEYED) and key is None:
        return f"the entry is keyed (HMAC): set {KEY_ENV} to check it"
    if got.startswith(PLAIN) and key is not None:
        return f"the entry is not keyed, but {KEY_ENV} is set: it may have been rewritten"
    try:
        want = entry_hash(entry, key)
    except (ValueError, UnicodeError, RecursionError) as exc:
        return f"the entry cannot be hashed: {type(exc).__name__}"
    if not hmac.compare_digest(got.encode("utf-8", "replace"), want.encode("ascii")):
        return f"hash {_short(got)} does not match the entry's content"
    return ""


@dataclass
class _Read:
    """What one pass over the log found: the good entries, and the first bad line."""

    entries: list[dict]
    line: int | None = None
    message: str = ""


def _read(path: Path, key: bytes | None) -> _Read:
    if path.exists() and not path.is_file():  # a device or a pipe would be read without end
        return _Read([], 1, "cannot read: not a regular file")
    try:
        data = path.read_bytes() if path.exists() else b""
    except OSError as exc:
        return _Read([], 1, f"cannot read: {exc.strerror or exc}")
    lines = data.split(b"\n")
    if lines[-1] == b"":
        lines.pop()  # the newline that ends the last entry
    out = _Read([])
    prev = GENESIS
    for lineno, raw in enumerate(lines, start=1):
        entry, problem = _decode(raw)
        if entry is not None:
            problem = _check(entry, prev, len(out.entries), key)
        if problem:
            out.line, out.message = lineno, problem
            return out
        out.entries.append(entry)
        prev = entry["hash"]
    return out


def verify_chain(path: str | Path, key: bytes | None = None) -> ChainReport:
    """Check every line of an audit file (UTF-8, JSON, seq, prev, its own hash or HMAC), then
    the head recorded outside it: the state file's last hash and count, and each confirmation
    record's. A missing log with no recorded head is an empty, valid chain. Never raises."""
    p = Path(path)
    got = _read(p, key)
    n = len(got.entries)
    keyed = key is not None
    head = {"entries": n, "hash": got.entries[-1]["hash"] if n else GENESIS}
    if got.line is not None:
        return ChainReport(False, n, got.line, got.message, keyed, head)
    line, problem = workstate.check_head(p.parent, [e["hash"] for e in got.entries], key)
    return ChainReport(not problem, n, line, problem, keyed, head)


class AuditLog:
    """An append-only chained log in `workdir/audit.jsonl`; safe to share between threads.
    Opening an existing log checks its chain and head first and refuses to extend a broken one.
    `key` defaults to CRF_AUDIT_KEY; a log is keyed or not from its first entry on."""

    _UNSET: Any = object()

    def __init__(self, workdir: str | Path, key: bytes | None = _UNSET):
        self.workdir = Path(workdir)
        self.path = self.workdir / FILENAME
        self.key = audit_key() if key is AuditLog._UNSET else key
        self._lock = threading.Lock()
        report = verify_chain(self.path, self.key)
        if not report.ok:
            where = f"{self.path}:{report.line}" if report.line else str(self.path)
            raise AuditError(f"{where}: broken audit chain: {report.message}")
        self._seq, self._prev = report.entries, report.head["hash"]

    @property
    def head(self) -> dict:
        """The last hash and the entry count, as the state file records them."""
        return {"entries": self._seq, "hash": self._prev}

    def append(self, kind: str, t_s: float | None = None, **data: Any) -> dict:
        """Append one entry of `kind` with `data`, then record the new head; returns the entry."""
        with self._lock:
            at = datetime.now(UTC).isoformat(timespec="milliseconds")
            entry = {"format": FORMAT, "seq": self._seq, "kind": kind, "at": at, "prev": self._prev}
            if t_s is not None:
                entry["t_s"] = round(float(t_s), 3)
            entry.update(data)
            entry["hash"] = entry_hash(entry, self.key)
            line = json.dumps(entry, sort_keys=True, ensure_ascii=False)
            with self.path.open("a", encoding="utf-8") as fh:
                fh.write(line + "\n")
                fh.flush()
            self._seq, self._prev = self._seq + 1, entry["hash"]
            workstate.record_head(self.workdir, self.head, self.key)
            return entry

    def record_confirmation(self, confirmation: dict) -> None:
        """Keep a confirmation record (with the head it was made at) in the state file."""
        with self._lock:
            workstate.record_confirmation(self.workdir, confirmation, self.key)

    def verify(self) -> ChainReport:
        return verify_chain(self.path, self.key)

    def entries(self) -> list[dict]:
        """Every entry up to the first line that breaks the chain, in order."""
        with self._lock:
            return _read(self.path, self.key).entries
