"""The backend options on every planning command, against a real HTTP server on loopback:
the options in --help, a `crf run` with the openai backend, Retry-After waits measured,
--timeout and --max-tokens reaching the requests, per-stage progress on stderr, the reason
printed when planning stops, and a comma label through a server that enforces the grammar
with xgrammar (as vLLM's default backend would)."""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli as crf_main
from crf_compiler.commands.llm_options import GRAMMAR_MODES
from crf_compiler.llm.openai_client import GRAMMAR_MODES as CLIENT_MODES
from knowledge_base.generator import generate_scene
from knowledge_base.scene import scene_to_json
from tests.llm.test_planner_openai import FIXED, GROUND_OK, REASONING, Script, stage_of

OPTIONS = ("--backend", "--model", "--base-url", "--grammar-mode", "--timeout", "--max-tokens")
PLANNING = (["plan"], ["run"], ["review"], ["bench", "mission"])
QUIET = (["plan"], ["run"], ["demo"], ["simulate"], ["bench", "mission"], ["bench", "speed"])


class Faults:
    """Before the scripted answer: per request number, an HTTP status with headers, or a
    delay. Arrival times and stages are kept."""

    def __init__(self, script: Script, faults: dict[int, tuple] | None = None) -> None:
        self.script, self.faults = script, dict(faults or {})
        self.arrivals: list[tuple[float, str]] = []
        self.lock = threading.Lock()

    def handle(self, body: dict) -> tuple[int, dict, bytes]:
        with self.lock:
            n = len(self.arrivals)
            self.arrivals.append((time.monotonic(), stage_of(body)))
            fault = self.faults.pop(n, None)
        if fault and fault[0] == "status":
            return fault[1], fault[2], b'{"error": "busy"}'
        if fault and fault[0] == "sleep":
            time.sleep(fault[1])
        return 200, {}, json.dumps(self.script.answer(body)).encode()


@pytest.fixture
def loopback():
    holder: dict[str, Faults] = {}

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:
            pass

        def do_POST(self) -> None:
            body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
            code, headers, payload = holder["faults"].handle(body)
            try:
                self.send_response(code)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(payload)))
                for name, value in headers.items():
                    self.send_header(name, value)
                self.end_headers()
                self.wfile.write(payload)
            except (BrokenPipeError, ConnectionResetError):  # the client timed out: fine
                pass

    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=httpd.serve_forever, args=(0.05,), daemon=True).start()

    def use(faults: Faults) -> str:
        holder["faults"] = faults
        return f"http://127.0.0.1:{httpd.server_address[1]}/v1"

    yield use
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "scene.json"
    path.write_text(scene_to_json(generate_scene(7)), encoding="utf-8")
    return path


def invoke(args, **kw):
    return CliRunner().invoke(crf_main, args, catch_exceptions=False, **kw)


def openai_args(url, *extra):
    return ["--backend", "openai", "--base-url", url, "--model", "scripted-7b", *extra]


@pytest.mark.parametrize("command", PLANNING, ids=" ".join)
def test_every_planning_command_takes_the_backend_options(command):
    result = invoke([*command, "--help"])
    assert result.exit_code == 0, result.output
    for option in OPTIONS:
        assert option in result.output, f"crf {' '.join(command)} has no {option}"
    assert "vllm" in result.output and "llamacpp" in result.output


@pytest.mark.parametrize("command", QUIET, ids=" ".join)
def test_long_commands_take_quiet(command):
    result = invoke([*command, "--help"])
    assert "-q, --quiet" in result.output


def test_the_grammar_modes_agree():
    assert GRAMMAR_MODES == CLIENT_MODES


def test_run_plans_with_the_openai_backend(loopback, scene_file, tmp_path):
    script = Script(ground=[GROUND_OK], generate=[FIXED], **REASONING)
    url = loopback(Faults(script))
    out = tmp_path / "run"
    result = invoke(
        ["run", "Map sector B.", "--scene", str(scene_file), "--out", str(out)]
        + openai_args(url, "--grammar-mode", "vllm", "--max-tokens", "900"),
        input="q\n",
    )
    assert result.exit_code == 1, result.output  # planned and shown, then not flown (q)
    assert "verdict: valid" in result.stdout and 'mission "map-sector-b"' in result.stdout
    pkg = json.loads((out / "package.json").read_text())
    assert pkg["backend"] == "openai" and pkg["grounder"] == "llm(openai)"
    assert script.stages()[:2] == ["ground", "analyze"]
    (gen,) = script.bodies("generate")
    assert gen["max_tokens"] == 900 and "::=" in gen["structured_outputs"]["grammar"]
    ground = script.bodies("ground")[0]
    assert ground["response_format"]["json_schema"]["schema"]["required"][0] == "task_type"
    assert "generate: round 1" in result.stderr  # progress per stage on stderr


def test_plan_honours_retry_after_and_says_so(loopback, scene_file, tmp_path):
    script = Script(ground=[GROUND_OK], generate=[FIXED], **REASONING)
    faults = Faults(script, {1: ("status", 429, {"Retry-After": "1"})})  # the analyze request
    url = loopback(faults)
    result = invoke(
        ["plan", "Map sector B.", "--scene", str(scene_file), "--out", str(tmp_path / "p")]
        + openai_args(url)
    )
    assert result.exit_code == 0, result.output
    (t_busy, s_busy), (t_again, s_again) = faults.arrivals[1:3]
    assert s_busy == s_again == "analyze"
    assert 1.0 <= t_again - t_busy < 2.5  # the server's second, not the 1 s backoff doubled
    assert (
        "analyze: attempt 2 of 4 in 1.0 s after:" in result.stderr and "HTTP 429" in result.stderr
    )


def test_timeout_and_max_tokens_reach_the_requests(loopback, scene_file, tmp_path):
    script = Script(ground=[GROUND_OK], generate=[FIXED], **REASONING)
    faults = Faults(script, {0: ("sleep", 1.5)})  # the grounding request is slow once
    url = loopback(faults)
    t0 = time.monotonic()
    result = invoke(
        ["plan", "Map sector B.", "--scene", str(scene_file), "--out", str(tmp_path / "p")]
        + openai_args(url, "--timeout", "0.4", "--max-tokens", "1234")
    )
    assert result.exit_code == 0, result.output
    assert "did not answer within 0.4 s" in result.stderr
    t_first, t_retry = faults.arrivals[0][0], faults.arrivals[1][0]
    assert 1.3 <= t_retry - t_first < 1.5 + 1.0  # 0.4 s timeout + 1 s backoff, not 1.5 s
    assert [b["max_tokens"] for b in script.bodies("generate")] == [1234]
    assert all(b["max_tokens"] < 1234 for s in ("analyze", "tactics") for b in script.bodies(s))
    assert time.monotonic() - t0 < 30


def test_the_reason_is_printed_when_planning_stops(loopback, scene_file, tmp_path):
    script = Script(
        ground=[GROUND_OK],
        generate=["I am sorry, I cannot plan missions."],
        repair=["Sure! The UAVs should fly around the zone."],
        **REASONING,
    )
    url = loopback(Faults(script))
    result = invoke(
        ["plan", "Map sector B.", "--scene", str(scene_file), "--out", str(tmp_path / "p")]
        + openai_args(url, "--max-rounds", "1")
    )
    assert result.exit_code == 1
    assert "verdict: invalid (2 attempt(s))" in result.stdout
    assert "(, " not in result.stdout
    assert "stopped: no usable program after 1 repair round(s)" in result.stdout
    assert "last attempt: no program found in the answer" in result.stdout


def test_progress_names_stage_attempt_and_elapsed_and_quiet_silences_it(
    loopback, scene_file, tmp_path
):
    script = Script(ground=[GROUND_OK], generate=[FIXED], **REASONING)
    url = loopback(Faults(script))
    args = ["plan", "Map sector B.", "--scene", str(scene_file)] + openai_args(url)
    loud = invoke(args + ["--out", str(tmp_path / "a")])
    assert loud.exit_code == 0, loud.output
    lines = [ln for ln in loud.stderr.splitlines() if ln.startswith("crf plan: [")]
    stages = [ln.split("] ", 1)[1].split(":")[0] for ln in lines]
    for stage in ("grounding", "planning", "analyze", "generate", "verifying"):
        assert stage in stages, loud.stderr
    assert any("attempt 1 of 4" in ln for ln in lines)
    assert all(ln.split("]")[0].endswith(" s") for ln in lines)  # elapsed on every line
    quiet = invoke(args + ["--out", str(tmp_path / "b"), "-q"])
    assert quiet.exit_code == 0 and "crf plan: [" not in quiet.stderr


def test_bench_mission_takes_the_options(tmp_path):
    result = invoke(
        ["bench", "mission", "--out", str(tmp_path), "--backend", "openai", "--timeout", "0"]
    )
    assert result.exit_code == 2 and "--timeout" in result.output


def test_a_comma_label_through_a_server_that_enforces_the_grammar(loopback, tmp_path):
    """A stand-in for vLLM: it compiles the grammar it is sent with xgrammar and refuses (400)
    an answer the grammar does not accept; the program names "apartment block, grey roof"."""
    xgr = pytest.importorskip("xgrammar")
    from tests.llm.test_xgrammar import COMMA_PROGRAM, EOS, VOCAB

    compiler = xgr.GrammarCompiler(xgr.TokenizerInfo(VOCAB, stop_token_ids=[EOS]), max_threads=1)
    ground = json.dumps(
        {
            "task_type": "inspect",
            "target": 'object "apartment block, grey roof"',
            "priority": "normal",
            "constraints": [],
            "spatial_context": "the apartment block",
        }
    )
    script = Script(ground=[ground], generate=[COMMA_PROGRAM], **REASONING)
    checked: list[bool] = []

    class Enforcing(Faults):
        def handle(self, body):
            grammar = (body.get("structured_outputs") or {}).get("grammar")
            if grammar is not None:
                matcher = xgr.GrammarMatcher(compiler.compile_grammar(grammar))
                text = script.answers["generate"][0]
                checked.append(matcher.accept_string(text) and matcher.accept_token(EOS))
                if not checked[-1]:
                    return 400, {}, b'{"error": "answer outside the grammar"}'
            return super().handle(body)

    scene3 = tmp_path / "scene3.json"
    scene3.write_text(scene_to_json(generate_scene(3)), encoding="utf-8")
    url = loopback(Enforcing(script))
    result = invoke(
        ["plan", "Inspect the apartment block, grey roof.", "--scene", str(scene3)]
        + ["--out", str(tmp_path / "p")]
        + openai_args(url, "--grammar-mode", "vllm")
    )
    assert checked == [True], result.output
    assert result.exit_code == 0, result.output
    pkg = json.loads((tmp_path / "p" / "package.json").read_text())
    assert pkg["intent"]["target"]["label"] == "apartment block, grey roof"
    assert 'orbit object "apartment block, grey roof"' in pkg["program"]
    assert pkg["verdict"] == "valid"


def test_review_plans_with_the_chosen_backend(loopback, kb):
    """`crf review --backend openai ...` builds this backend; the review planner uses its
    planner and grounder (and reports its stages)."""
    from crf_compiler.planning.factory import BackendOptions, build_backend
    from crf_compiler.review.planner import PipelinePlanner

    script = Script(ground=[GROUND_OK], generate=[FIXED], **REASONING)
    url = loopback(Faults(script))
    opts = BackendOptions("openai", "scripted-7b", url, "vllm")
    chosen = build_backend(opts, kb)
    planner = PipelinePlanner(
        generate_scene(7), kb, chosen.planner, use_embeddings=False, grounder=chosen.grounder
    )
    heard: list[str] = []
    draft = planner("Map sector B.", (), (), progress=lambda stage, detail: heard.append(stage))
    chosen.close()
    assert draft.status == "ok" and draft.program == FIXED
    assert script.stages()[0] == "ground" and "generate" in script.stages()
    assert heard[:2] == ["grounding", "planning"] and "verifying" in heard
