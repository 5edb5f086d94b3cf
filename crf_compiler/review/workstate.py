"""The work dir's state file, `DIR/state.json`: the audit log's head (last hash and entry
count) and the confirmation records, kept outside the log so that entries cut off its end, or
an emptied log, are found. With an audit key the whole file carries an HMAC, so the head cannot
be moved back to match a shortened log without the key."""

from __future__ import annotations

import hashlib
import hmac
import json
import os
from pathlib import Path

FORMAT = "crf-review-state/1"
FILENAME = "state.json"
MAX_BYTES = 16 * 1024 * 1024  # far above any real state; a bound on what is read


def _mac(doc: dict, key: bytes) -> str:
    from crf_compiler.review.audit import KEYED, canonical

    body = canonical({k: v for k, v in doc.items() if k != "mac"})
    return KEYED + hmac.new(key, body, hashlib.sha256).hexdigest()


def load(workdir: Path, key: bytes | None) -> tuple[dict | None, str]:
    """The state document (None when there is none yet), or why it cannot be trusted."""
    path = Path(workdir) / FILENAME
    if not path.exists():
        return None, ""
    try:
        with path.open("rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        return None, f"{FILENAME}: cannot read: {exc.strerror or exc}"
    if len(data) > MAX_BYTES:
        return None, f"{FILENAME}: larger than {MAX_BYTES} bytes"
    try:
        doc = json.loads(data.decode("utf-8"))
    except (ValueError, RecursionError) as exc:  # not UTF-8, not JSON, too deep, too long
        return None, f"{FILENAME}: not a state file ({type(exc).__name__})"
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        return None, f"{FILENAME}: not a {FORMAT} document"
    mac = doc.get("mac")
    if key is None and mac is not None:
        return None, f"{FILENAME} is keyed (HMAC): set CRF_AUDIT_KEY to check it"
    if key is not None:
        if not isinstance(mac, str):
            return None, f"{FILENAME} has no HMAC, but CRF_AUDIT_KEY is set: it may be rewritten"
        try:
            want = _mac(doc, key)
        except (ValueError, UnicodeError, RecursionError):
            return None, f"{FILENAME}: cannot be hashed"
        if not hmac.compare_digest(mac.encode("utf-8", "replace"), want.encode("ascii")):
            return None, f"{FILENAME}: its HMAC does not match (edited, or another key)"
    return doc, ""


def _save(workdir: Path, doc: dict, key: bytes | None) -> None:
    doc = {k: v for k, v in doc.items() if k != "mac"}
    doc["format"] = FORMAT
    if key is not None:
        doc["mac"] = _mac(doc, key)
    path = Path(workdir) / FILENAME
    tmp = path.with_name(FILENAME + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1, sort_keys=True, ensure_ascii=False), "utf-8")
    os.replace(tmp, path)  # a crash leaves the old state or the new one, never half of one


def _current(workdir: Path, key: bytes | None) -> dict:
    doc, _ = load(workdir, key)
    return doc or {"confirmations": []}


def record_head(workdir: Path, head: dict, key: bytes | None) -> None:
    """Record the log's head after an append."""
    doc = _current(workdir, key)
    doc["audit_head"] = dict(head)
    _save(workdir, doc, key)


def record_confirmation(workdir: Path, confirmation: dict, key: bytes | None) -> None:
    """Add a confirmation record (it carries the head it was made at)."""
    doc = _current(workdir, key)
    confs = doc.get("confirmations")
    doc["confirmations"] = [*(confs if isinstance(confs, list) else []), dict(confirmation)]
    _save(workdir, doc, key)


def _head_of(raw) -> tuple[int, str] | None:
    if not isinstance(raw, dict):
        return None
    n, h = raw.get("entries"), raw.get("hash")
    if type(n) is not int or n < 0 or not isinstance(h, str):
        return None
    return n, h


def _against(hashes: list[str], head: tuple[int, str], what: str) -> tuple[int | None, str]:
    """Where the log disagrees with a recorded head (line, problem), or (None, "")."""
    n, h = head
    have = len(hashes)
    if n > have:
        return have + 1, (
            f"the log ends after {have} entries, but {what} records {n}: "
            "entries were cut off the end"
        )
    if n and hashes[n - 1] != h:
        return n, f"entry {n} is not the one {what} records ({h})"
    return None, ""


def check_head(workdir: Path, hashes: list[str], key: bytes | None) -> tuple[int | None, str]:
    """Check a chain whose entries' hashes are `hashes` against the recorded head and every
    confirmation record: (first bad line or None, problem), ("" when it holds)."""
    doc, problem = load(workdir, key)
    if problem:
        return None, problem
    if doc is None:
        if hashes:
            return None, f"no head recorded ({FILENAME} is missing): a shortened log would pass"
        return None, ""
    head = _head_of(doc.get("audit_head", {"entries": 0, "hash": ""}))
    if head is None:
        return None, f"{FILENAME}: audit_head is not {{entries, hash}}"
    line, problem = _against(hashes, head, f"the head in {FILENAME}")
    if problem:
        return line, problem
    if len(hashes) > head[0]:
        return head[0] + 1, (
            f"{len(hashes) - head[0]} entries after the head recorded in {FILENAME} "
            f"(entry {head[0]}): appended behind the server's back"
        )
    confs = doc.get("confirmations", [])
    for conf in confs if isinstance(confs, list) else []:
        at = _head_of(conf.get("audit_head") if isinstance(conf, dict) else None)
        if at is None:
            return None, f"{FILENAME}: a confirmation record without an audit_head"
        line, problem = _against(hashes, at, f"the confirmation of {conf.get('id')}")
        if problem:
            return line, problem
    return None, ""
