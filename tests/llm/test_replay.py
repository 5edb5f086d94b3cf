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


class LineSeparators:
    """A model whose answer holds the line separators str.splitlines splits on."""

    name = "separators"

    def complete(self, request):
        return LlmReply("one\u2028two\x85three\u2029four", "s")


def test_a_reply_with_unicode_line_separators_replays(tmp_path):
    path = tmp_path / "run.jsonl"
    req = make_request([("user", "a")])
    RecordingClient(LineSeparators(), path).complete(req)
    assert ReplayClient(path).complete(req).text == "one\u2028two\x85three\u2029four"


def test_replay_names_the_line_and_column_of_a_byte_that_is_not_utf8(tmp_path):
    path = tmp_path / "run.jsonl"
    RecordingClient(Counting(), path).complete(make_request([("user", "a")]))
    path.write_bytes(path.read_bytes() + b'{"key": "\xff"}\n')
    with pytest.raises(LlmConfigError, match=r"run.jsonl:2:10: not UTF-8 text \(byte 0xff\)$"):
        ReplayClient(path)


@pytest.mark.parametrize(
    ("line", "why"),
    [
        ("[1]", "expected a JSON object, got list"),
        ('{"format": "crf-llm-exchange/1", "key": "k", "reply": []}', "reply: expected an object"),
    ],
)
def test_replay_line_of_the_wrong_shape_says_what_is_wrong(tmp_path, line, why):
    path = tmp_path / "run.jsonl"
    path.write_text(line + "\n")
    with pytest.raises(LlmConfigError, match=rf"run.jsonl:1: not a recorded exchange: {why}$"):
        ReplayClient(path)


def test_a_record_file_that_cannot_be_created_is_a_config_error(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(LlmConfigError, match=r"record file .*file/sub/run.jsonl: Not a directory"):
        RecordingClient(Counting(), tmp_path / "file" / "sub" / "run.jsonl")


def test_plan_with_a_replay_file_that_is_not_utf8_is_one_line_exit_2(tmp_path):
    from click.testing import CliRunner

    from crf_compiler.cli import cli
    from knowledge_base.generator import generate_scene
    from knowledge_base.scene import scene_to_json

    scene = tmp_path / "s.json"
    scene.write_text(scene_to_json(generate_scene(7)))
    replay = tmp_path / "run.jsonl"
    replay.write_bytes(b"\xff\xfe\n")
    args = ["plan", "map the zone", "--scene", str(scene), "--out", str(tmp_path / "out")]
    result = CliRunner().invoke(cli, [*args, "--backend", "openai", "--replay", str(replay)])
    assert result.exit_code == 2, result.output
    assert result.stderr == f"crf plan: openai backend: {replay}:1:1: not UTF-8 text (byte 0xff)\n"
