"""Record every LLM exchange to JSONL, and replay a recording without the model."""

from __future__ import annotations

import json
import logging
from collections import defaultdict, deque
from pathlib import Path

from crf_compiler.llm.base import (
    LlmClient,
    LlmConfigError,
    LlmReply,
    LlmRequest,
    ReplayMismatch,
    canonical_json,
)

log = logging.getLogger(__name__)

RECORD_FORMAT = "crf-llm-exchange/1"


class RecordingClient:
    """Wraps a client and appends each exchange (request, reply) as one JSON line."""

    def __init__(self, inner: LlmClient, path: str | Path) -> None:
        self.inner = inner
        self.path = Path(path)
        self.name = f"record({inner.name})"
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise LlmConfigError(f"record file {path}: {exc.strerror or exc}") from None

    def complete(self, request: LlmRequest) -> LlmReply:
        """Ask the wrapped client, then record the exchange (failures are not recorded)."""
        reply = self.inner.complete(request)
        line = {
            "format": RECORD_FORMAT,
            "key": request.key(),
            "request": request.to_json(),
            "reply": reply.to_json(),
        }
        try:
            with self.path.open("a", encoding="utf-8") as fh:
                fh.write(canonical_json(line) + "\n")
        except OSError as exc:
            raise LlmConfigError(f"record file {self.path}: {exc.strerror or exc}") from None
        return reply


class ReplayClient:
    """Answers requests from a recording; the same request asked twice gets the next answer.

    An exchange that was not recorded raises ReplayMismatch naming the request, so a replay
    never silently diverges from the recorded run.
    """

    name = "replay"

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._answers: dict[str, deque[LlmReply]] = defaultdict(deque)
        for key, reply in _read_records(self.path):
            self._answers[key].append(reply)

    def complete(self, request: LlmRequest) -> LlmReply:
        """The recorded reply for this exact request."""
        key = request.key()
        queue = self._answers.get(key)
        if not queue:
            last = request.messages[-1].content
            preview = " ".join(last.split())[:80]
            raise ReplayMismatch(
                f"{self.path}: no recorded exchange left for request {key[:19]}... "
                f"(last message starts: {preview!r})"
            )
        return queue.popleft()

    def remaining(self) -> int:
        """How many recorded exchanges have not been replayed yet."""
        return sum(len(q) for q in self._answers.values())


def _read_records(path: Path) -> list[tuple[str, LlmReply]]:
    if not path.is_file():
        raise LlmConfigError(f"replay file {path} does not exist")
    try:
        data_bytes = path.read_bytes()
    except OSError as exc:
        raise LlmConfigError(f"replay file {path}: cannot read: {exc.strerror or exc}") from None
    out = []
    # Split on the bytes \n and \r only: a recorded reply may hold U+2028 or U+0085, which
    # str.splitlines would also split on (canonical_json writes them unescaped).
    for lineno, line in enumerate(data_bytes.splitlines(), start=1):
        try:
            raw = line.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise LlmConfigError(
                f"{path}:{lineno}:{exc.start + 1}: not UTF-8 text (byte 0x{line[exc.start]:02x})"
            ) from None
        if not raw.strip():
            continue
        try:
            data = json.loads(raw)
            if not isinstance(data, dict):
                raise ValueError(f"expected a JSON object, got {type(data).__name__}")
            if data.get("format") != RECORD_FORMAT:
                raise ValueError(f"format is {data.get('format')!r}, expected {RECORD_FORMAT!r}")
            if not isinstance(data.get("reply"), dict):
                raise ValueError("reply: expected an object")
            out.append((str(data["key"]), LlmReply.from_json(data["reply"])))
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise LlmConfigError(f"{path}:{lineno}: not a recorded exchange: {exc}") from exc
    log.debug("loaded %d recorded exchanges from %s", len(out), path)
    return out
