"""Review server on a real uvicorn at 127.0.0.1 (ephemeral port), and `crf audit verify`."""

from __future__ import annotations

import json
import socket
import threading
import time

import httpx
import pytest
import uvicorn
from click.testing import CliRunner

from crf_compiler.commands.audit import audit
from crf_compiler.review.flight import FlightRunner
from crf_compiler.review.server import create_app
from crf_compiler.review.state import ReviewSession
from knowledge_base.kb import load_kb
from tests.support.review import FakePlanner, tiny_scene

TOKEN = "real-server-token"


class ServerThread:
    """uvicorn in a thread on an ephemeral port of 127.0.0.1."""

    def __init__(self, app):
        sock = socket.socket()
        sock.bind(("127.0.0.1", 0))
        self.port = sock.getsockname()[1]
        sock.close()
        self.server = uvicorn.Server(
            uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="warning")
        )
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self):
        self.thread.start()
        for _ in range(200):
            if self.server.started:
                return f"http://127.0.0.1:{self.port}"
            time.sleep(0.05)
        raise RuntimeError("uvicorn did not start")

    def __exit__(self, *exc):
        self.server.should_exit = True
        self.thread.join(10)


def make_app(workdir):
    session = ReviewSession(
        tiny_scene(), load_kb(), workdir, FakePlanner(), flight_factory=FlightRunner
    )
    return create_app(session, TOKEN), session


@pytest.fixture()
def served(tmp_path):
    app, session = make_app(tmp_path)
    with ServerThread(app) as url:
        yield url, session, tmp_path


def test_real_server_flow_and_errors(served):
    url, session, workdir = served
    auth = {"Authorization": f"Bearer {TOKEN}"}
    with httpx.Client(base_url=url, timeout=60) as c:
        assert c.post("/api/propose", json={"intent": "look"}).status_code == 401
        p1 = c.post("/api/propose", json={"intent": "look"}, headers=auth).json()
        p2 = c.post("/api/proposals/p1/reject", json={"feedback": "higher"}, headers=auth).json()
        bad = c.post("/api/proposals/p2/confirm", json={"plan_hash": p1["plan_hash"]}, headers=auth)
        assert bad.status_code == 409
        ok = c.post("/api/proposals/p2/confirm", json={"plan_hash": p2["plan_hash"]}, headers=auth)
        assert ok.status_code == 200
        r = c.post(
            "/api/propose",
            content=b"[" * 400_000,
            headers={**auth, "Content-Type": "application/json"},
        )
        assert r.status_code == 413
        for _ in range(600):
            f = c.get("/api/flight").json()
            if f["state"] != "simulating":
                break
            time.sleep(0.1)
        assert f["state"] == "done"
        entries = c.get("/api/audit").json()["entries"]
    assert [e["kind"] for e in entries][:4] == ["proposal", "rejection", "proposal", "confirmation"]


def test_audit_verify_command(tmp_path):
    app, session = make_app(tmp_path)
    session.propose("look")
    session.reject("p1", "higher")
    runner = CliRunner()
    r = runner.invoke(audit, ["verify", str(tmp_path)])
    assert r.exit_code == 0 and "3 entries" in r.output
    path = tmp_path / "audit.jsonl"
    lines = path.read_text().splitlines()
    del lines[1]  # drop the rejection: the chain breaks at the next entry
    path.write_text("\n".join(lines) + "\n")
    r = runner.invoke(audit, ["verify", str(tmp_path), "--format", "json"])
    doc = json.loads(r.output)
    assert r.exit_code == 1 and doc["line"] == 2 and not doc["ok"]
    r = runner.invoke(audit, ["verify", str(tmp_path / "nowhere")])
    assert r.exit_code == 2
