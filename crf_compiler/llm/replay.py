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
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def complete(self, request: LlmRequest) -> LlmReply:
        """Ask the wrapped client, then record the exchange (failures are not recorded)."""
        reply = self.inner.complete(request)
        line = {
            "format": RECORD_FORMAT,
            "key": request.key(),
            "request": request.to_json(),
            "reply": reply.to_json(),
        }
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(canonical_json(line) + "\n")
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
    out = []
    for lineno, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not raw.strip():
            continue
        try:
            data = json.loads(raw)
            if data.get("format") != RECORD_FORMAT:
                raise ValueError(f"format is {data.get('format')!r}, expected {RECORD_FORMAT!r}")
            out.append((str(data["key"]), LlmReply.from_json(data["reply"])))
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise LlmConfigError(f"{path}:{lineno}: not a recorded exchange: {exc}") from exc
    log.debug("loaded %d recorded exchanges from %s", len(out), path)
    return out
