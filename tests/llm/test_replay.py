"""Record and replay: a run with a model can be reproduced without it."""

from __future__ import annotations

import pytest

from crf_compiler.llm import LlmConfigError, LlmReply, ReplayMismatch, Usage, make_request
from crf_compiler.llm.replay import RecordingClient, ReplayClient


class Counting:
    """A fake model that numbers its answers (the only stand-in: no network, no weights)."""

    name = "counting"

    def __init__(self) -> None:
        self.calls = 0

    def complete(self, request):
        self.calls += 1
        return LlmReply(
            f"answer {self.calls} to {request.messages[-1].content}",
            "c",
            Usage(3, 2),
            latency_s=0.01,
        )


def test_record_then_replay_gives_the_same_replies(tmp_path):
    path = tmp_path / "run.jsonl"
    rec = RecordingClient(Counting(), path)
    reqs = [make_request([("user", q)]) for q in ("a", "b", "a")]
    recorded = [rec.complete(r) for r in reqs]
    assert len(path.read_text().splitlines()) == 3
    replay = ReplayClient(path)
    assert [replay.complete(r) for r in reqs] == recorded
    assert replay.remaining() == 0


def test_replay_refuses_an_unrecorded_request(tmp_path):
    path = tmp_path / "run.jsonl"
    RecordingClient(Counting(), path).complete(make_request([("user", "a")]))
    replay = ReplayClient(path)
    with pytest.raises(ReplayMismatch, match="no recorded exchange.*'b'"):
        replay.complete(make_request([("user", "b")]))
    with pytest.raises(ReplayMismatch):  # same question, other options: another request
        replay.complete(make_request([("user", "a")], temperature=0.7))


def test_replay_reports_a_corrupt_line(tmp_path):
    path = tmp_path / "run.jsonl"
    RecordingClient(Counting(), path).complete(make_request([("user", "a")]))
    path.write_text(path.read_text() + "{not json\n")
    with pytest.raises(LlmConfigError, match=r"run.jsonl:2: not a recorded exchange"):
        ReplayClient(path)
    with pytest.raises(LlmConfigError, match="does not exist"):
        ReplayClient(tmp_path / "missing.jsonl")
