"""The openai client against a real HTTP server on loopback that plays scripted answers."""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from crf_compiler.llm import (
    LlmBadResponse,
    LlmConfigError,
    LlmHttpError,
    LlmTimeout,
    LlmUnavailable,
    generation_grammar,
    make_request,
)
from crf_compiler.llm.openai_client import OpenAIClient

BROKEN = (
    'mission "m"\n\nfleet {\n  UAV1 as inspector\n}\n\ntask mapping by UAV1 {\n  takeoff 100\n}\n'
)
FIXED = BROKEN.replace("takeoff 100\n", "takeoff 100 m\n")


def completion(text: str) -> dict:
    return {
        "id": "x",
        "model": "scripted",
        "choices": [
            {"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}
        ],
        "usage": {"prompt_tokens": 11, "completion_tokens": 7, "total_tokens": 18},
    }


class Script:
    """Answers in order: ("json", doc) | ("status", code) | ("raw", text) | ("sleep", s, doc)."""

    def __init__(self, answers: list[tuple]) -> None:
        self.answers = list(answers)
        self.requests: list[dict] = []
        self.headers: list[dict] = []


def serve(script: Script):
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:  # keep test output quiet
            pass

        def do_POST(self) -> None:
            body = self.rfile.read(int(self.headers["Content-Length"]))
            script.requests.append({"path": self.path, **json.loads(body)})
            script.headers.append(dict(self.headers))
            kind, *rest = script.answers.pop(0)
            if kind == "sleep":
                time.sleep(rest[0])
                kind, rest = "json", rest[1:]
            if kind == "status":
                payload, code = b'{"error": "boom"}', rest[0]
            elif kind == "raw":
                payload, code = rest[0].encode(), 200
            else:
                payload, code = json.dumps(rest[0]).encode(), 200
            self.send_response(code)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    return server


@pytest.fixture
def scripted():
    servers = []

    def start(answers):
        script = Script(answers)
        server = serve(script)
        servers.append(server)
        return script, f"http://127.0.0.1:{server.server_address[1]}/v1"

    yield start
    for s in servers:
        s.shutdown()
        s.server_close()


def client(url, sleeps=None, **kw):
    sleeps = [] if sleeps is None else sleeps
    return OpenAIClient(url, "m-test", sleep=sleeps.append, **kw)


REQ = make_request([("system", "be brief"), ("user", "plan")], max_tokens=64)


def test_broken_then_fixed_program_two_calls(scripted):
    script, url = scripted([("json", completion(BROKEN)), ("json", completion(FIXED))])
    c = client(url)
    first, second = c.complete(REQ), c.complete(REQ)
    assert (first.text, second.text) == (BROKEN, FIXED)
    assert first.usage.prompt_tokens == 11 and first.usage.completion_tokens == 7
    assert first.usage.total_tokens == 18 and first.latency_s >= 0
    assert script.requests[0]["path"] == "/v1/chat/completions"
    assert script.requests[0]["messages"][1] == {"role": "user", "content": "plan"}
    assert script.requests[0]["max_tokens"] == 64


def test_retries_500s_with_deterministic_backoff(scripted):
    script, url = scripted([("status", 500), ("status", 503), ("json", completion(FIXED))])
    sleeps: list[float] = []
    reply = client(url, sleeps, backoff_s=0.5).complete(REQ)
    assert reply.text == FIXED and reply.attempts == 3
    assert sleeps == [0.5, 1.0]
    assert len(script.requests) == 3


def test_gives_up_after_retries_with_status(scripted):
    _, url = scripted([("status", 500)] * 3)
    with pytest.raises(LlmHttpError, match="HTTP 500.*gave up after 3 attempts") as err:
        client(url, max_retries=2).complete(REQ)
    assert err.value.status == 500


def test_client_error_is_not_retried(scripted):
    script, url = scripted([("status", 400), ("json", completion(FIXED))])
    with pytest.raises(LlmHttpError, match="HTTP 400"):
        client(url).complete(REQ)
    assert len(script.requests) == 1


def test_garbage_json_is_a_typed_error(scripted):
    _, url = scripted([("raw", "<html>oops</html>"), ("json", {"choices": []})])
    with pytest.raises(LlmBadResponse, match="not JSON|choices"):
        client(url, max_retries=1).complete(REQ)


def test_garbage_then_good_answer_recovers(scripted):
    _, url = scripted([("json", {"nonsense": 1}), ("json", completion(FIXED))])
    assert client(url).complete(REQ).text == FIXED


def test_timeout_is_a_typed_error(scripted):
    _, url = scripted([("sleep", 1.0, completion(FIXED))])
    with pytest.raises(LlmTimeout, match="did not answer within 0.2 s"):
        client(url, timeout_s=0.2, max_retries=0).complete(REQ)


def test_server_down_is_a_typed_error():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again: nothing listens there
    sleeps: list[float] = []
    with pytest.raises(LlmUnavailable, match="cannot reach"):
        client(f"http://127.0.0.1:{port}/v1", sleeps, max_retries=2).complete(REQ)
    assert sleeps == [1.0, 2.0]


@pytest.mark.parametrize(
    ("mode", "field"), [("vllm", "structured_outputs"), ("llamacpp", "grammar"), ("none", None)]
)
def test_requests_carry_the_grammar_when_configured(scripted, mode, field):
    script, url = scripted([("json", completion(FIXED))])
    g = generation_grammar()
    req = make_request([("user", "plan")], grammar=g)
    reply = client(url, grammar_mode=mode).complete(req)
    sent = script.requests[0]
    if mode == "vllm":
        assert sent["structured_outputs"] == {"grammar": g.lark}
    elif mode == "llamacpp":
        assert sent["grammar"] == g.gbnf
    else:
        assert "grammar" not in sent and "structured_outputs" not in sent
    assert reply.constrained is (field is not None)


def test_api_key_from_env_only_and_never_shown(scripted, monkeypatch):
    monkeypatch.setenv("CRF_API_KEY", "sk-secret-123")
    script, url = scripted([("json", completion(FIXED)), ("status", 401)])
    c = client(url)
    c.complete(REQ)
    assert script.headers[0]["Authorization"] == "Bearer sk-secret-123"
    assert "sk-secret" not in repr(c)
    with pytest.raises(LlmHttpError) as err:
        c.complete(REQ)
    assert "sk-secret" not in str(err.value)


def test_bad_options_are_config_errors():
    with pytest.raises(LlmConfigError, match="grammar_mode"):
        OpenAIClient("http://127.0.0.1:1/v1", "m", grammar_mode="ollama")
    with pytest.raises(LlmConfigError, match="http://"):
        OpenAIClient("127.0.0.1:1", "m")
    with pytest.raises(LlmConfigError, match="model"):
        OpenAIClient("http://127.0.0.1:1/v1", "")
