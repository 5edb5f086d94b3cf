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
    """Answers in order: ("json", doc) | ("status", code[, headers]) | ("raw", text) |
    ("sleep", s, doc). Each request's arrival time is kept (time.monotonic)."""

    def __init__(self, answers: list[tuple]) -> None:
        self.answers = list(answers)
        self.requests: list[dict] = []
        self.headers: list[dict] = []
        self.arrivals: list[float] = []


def serve(script: Script):
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:  # keep test output quiet
            pass

        def do_POST(self) -> None:
            body = self.rfile.read(int(self.headers["Content-Length"]))
            script.arrivals.append(time.monotonic())
            script.requests.append({"path": self.path, **json.loads(body)})
            script.headers.append(dict(self.headers))
            kind, *rest = script.answers.pop(0)
            if kind == "sleep":
                time.sleep(rest[0])
                kind, rest = "json", rest[1:]
            extra = {}
            if kind == "status":
                payload, code = b'{"error": "boom"}', rest[0]
                extra = rest[1] if len(rest) > 1 else {}
            elif kind == "raw":
                payload, code = rest[0].encode(), 200
            else:
                payload, code = json.dumps(rest[0]).encode(), 200
            self.send_response(code)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            for name, value in extra.items():
                self.send_header(name, value)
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
    if mode == "vllm":  # EBNF (the GBNF twin): vLLM passes `::=` grammars to xgrammar as is
        assert sent["structured_outputs"] == {"grammar": g.gbnf}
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


# --- Retry-After, JSON schemas, progress -------------------------------------------------


def test_retry_after_seconds_is_honoured_with_a_real_wait(scripted):
    script, url = scripted([("status", 429, {"Retry-After": "1"}), ("json", completion(FIXED))])
    heard: list[tuple[str, str]] = []
    c = OpenAIClient(url, "m-test", backoff_s=0.0, progress=lambda *a: heard.append(a))
    reply = c.complete(REQ)
    waited = script.arrivals[1] - script.arrivals[0]
    assert reply.text == FIXED and reply.attempts == 2
    assert 1.0 <= waited < 2.5, waited  # the server's second, not the 0 s backoff
    assert heard and heard[0][0] == "retry" and "attempt 2 of 4 in 1.0 s" in heard[0][1]
    assert "HTTP 429" in heard[0][1]


def test_retry_after_http_date_is_honoured(scripted):
    from email.utils import formatdate

    when = formatdate(time.time() + 2.0, usegmt=True)  # whole seconds: 1-2 s from now
    script, url = scripted([("status", 503, {"Retry-After": when}), ("json", completion(FIXED))])
    OpenAIClient(url, "m-test", backoff_s=0.0).complete(REQ)
    waited = script.arrivals[1] - script.arrivals[0]
    assert 0.9 <= waited < 3.0, waited


def test_retry_after_is_capped(scripted):
    script, url = scripted([("status", 429, {"Retry-After": "3600"}), ("json", completion(FIXED))])
    sleeps: list[float] = []
    OpenAIClient(url, "m-test", sleep=sleeps.append, retry_after_cap_s=2.5).complete(REQ)
    assert sleeps == [2.5]


def test_retry_after_parsing():
    from crf_compiler.llm.openai_client import retry_after

    assert retry_after("7") == 7.0 and retry_after(" 0.5 ") == 0.5
    assert retry_after("Wed, 21 Oct 2015 07:28:00 GMT") == 0.0  # in the past: go now
    assert retry_after("Wed, 21 Oct 2015 07:28:10 GMT", now=1445412480.0) == 10.0
    assert retry_after(None) is None and retry_after("soon") is None and retry_after("") is None
    assert retry_after("-3") == 0.0


def test_gave_up_error_keeps_the_retry_after(scripted):
    _, url = scripted([("status", 429, {"Retry-After": "0"})] * 2)
    with pytest.raises(LlmHttpError, match="gave up after 2 attempts") as err:
        client(url, max_retries=1).complete(REQ)
    assert err.value.retry_after_s == 0.0


SCHEMA = {"type": "object", "properties": {"a": {"type": "string"}}, "required": ["a"]}


@pytest.mark.parametrize("mode", ["vllm", "json", "llamacpp", "none"])
def test_json_schema_reaches_the_server_in_its_dialect(scripted, mode):
    script, url = scripted([("json", completion('{"a": "x"}'))])
    req = make_request([("user", "ground")], json_schema=SCHEMA)
    reply = client(url, grammar_mode=mode).complete(req)
    sent = script.requests[0]
    if mode in ("vllm", "json"):
        assert sent["response_format"] == {
            "type": "json_schema",
            "json_schema": {"name": "answer", "schema": SCHEMA, "strict": True},
        }
        assert "json_schema" not in sent
    elif mode == "llamacpp":
        assert sent["json_schema"] == SCHEMA and "response_format" not in sent
    else:
        assert "response_format" not in sent and "json_schema" not in sent
    assert reply.constrained is (mode != "none")


def test_json_mode_sends_no_grammar(scripted):
    script, url = scripted([("json", completion(FIXED))])
    req = make_request([("user", "plan")], grammar=generation_grammar())
    reply = client(url, grammar_mode="json").complete(req)
    assert "structured_outputs" not in script.requests[0] and "grammar" not in script.requests[0]
    assert reply.constrained is False


def test_schema_changes_the_request_key_only_when_set():
    plain = make_request([("user", "x")])
    assert "json_schema" not in plain.to_json()
    with_schema = make_request([("user", "x")], json_schema=SCHEMA)
    assert with_schema.key() != plain.key()
    assert with_schema == make_request([("user", "x")], json_schema=dict(SCHEMA))
