"""Review server API: the whole flow and every error path, through FastAPI's TestClient."""

from __future__ import annotations

import json
import time

import pytest
from fastapi.testclient import TestClient

from crf_compiler.review.audit import verify_chain
from crf_compiler.review.flight import FlightRunner
from crf_compiler.review.server import create_app
from crf_compiler.review.state import ReviewSession
from tests.support.review import FakePlanner, tiny_scene

TOKEN = "test-token-123"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture()
def env(tmp_path, kb):
    planner = FakePlanner()
    session = ReviewSession(tiny_scene(), kb, tmp_path, planner, flight_factory=FlightRunner)
    client = TestClient(create_app(session, TOKEN, transcribe=lambda p: "map the zone"))
    return client, session, planner, tmp_path


def wait_flight(client, timeout_s=60):
    for _ in range(int(timeout_s * 10)):
        f = client.get("/api/flight").json()
        if f["state"] in ("done", "failed"):
            return f
        time.sleep(0.1)
    raise AssertionError("the flight did not finish")


def kinds(session):
    return [e["kind"] for e in session.audit.entries()]


def test_whole_flow_propose_reject_confirm_fly(env):
    client, session, planner, workdir = env
    r = client.post("/api/propose", json={"intent": "look east"}, headers=AUTH)
    assert r.status_code == 200, r.text
    p1 = r.json()
    assert p1["id"] == "p1" and p1["verdict"] == "valid" and p1["confirmable"]
    assert p1["plan_hash"].startswith("sha256:") and p1["plan"]["format"] == "crf-plan/1"
    assert set(p1["hashes"]) == {"program", "scene", "kb", "plan"}
    r = client.post("/api/proposals/p1/reject", json={"feedback": "fly higher"}, headers=AUTH)
    p2 = r.json()
    assert r.status_code == 200 and p2["id"] == "p2" and p2["parent"] == "p1"
    assert p2["plan_hash"] != p1["plan_hash"]
    assert "- takeoff 30 m" in [c.strip() for c in p2["changes"]] or any(
        c.startswith("-") and "30 m" in c for c in p2["changes"]
    )
    assert any(c.startswith("+") and "40 m" in c for c in p2["changes"])
    assert planner.calls[-1][2] == ("fly higher",)
    assert client.get("/api/proposals/p1").json()["state"] == "rejected"
    # the old plan's hash does not confirm the new proposal
    r = client.post("/api/proposals/p2/confirm", json={"plan_hash": p1["plan_hash"]}, headers=AUTH)
    assert r.status_code == 409 and "not the plan" in r.json()["error"]
    r = client.post("/api/proposals/p2/confirm", json={"plan_hash": p2["plan_hash"]}, headers=AUTH)
    assert r.status_code == 200, r.text
    assert r.json()["hashes"] == p2["hashes"]
    f = wait_flight(client)
    assert f["state"] == "done", f
    assert f["states"] and f["metrics"]["mission_time_s"] > 0
    assert kinds(session) == [
        "proposal",
        "rejection",
        "proposal",
        "confirmation",
        "flight_start",
        "flight_end",
    ]
    audit = client.get("/api/audit").json()
    assert audit["chain"]["ok"] and len(audit["entries"]) == 6
    assert audit["entries"][3]["hashes"]["plan"] == p2["plan_hash"]
    # a second confirmation is refused
    r = client.post("/api/proposals/p2/confirm", json={"plan_hash": p2["plan_hash"]}, headers=AUTH)
    assert r.status_code == 409


def test_abort_and_pause_fly_again_and_are_logged(env):
    client, session, _, _ = env
    p = client.post("/api/propose", json={"intent": "look"}, headers=AUTH).json()
    client.post("/api/proposals/p1/confirm", json={"plan_hash": p["plan_hash"]}, headers=AUTH)
    first = wait_flight(client)
    assert client.post("/api/flight/pause", json={"t_s": 30}, headers=AUTH).status_code == 200
    assert client.post("/api/flight/resume", headers=AUTH).status_code == 200
    assert client.post("/api/flight/resume", headers=AUTH).status_code == 409
    r = client.post("/api/flight/abort", json={"t_s": 30.0}, headers=AUTH)
    assert r.status_code == 200
    second = wait_flight(client)
    assert second["generation"] == first["generation"] + 1 and second["abort_s"] == 30.0
    decisions = [e for e in second["events"] if e.get("type") == "failsafe_return"]
    assert decisions and decisions[0]["reason"] == "abort command"
    assert second["metrics"]["mission_time_s"] < first["metrics"]["mission_time_s"]
    assert client.post("/api/flight/abort", json={"t_s": 40}, headers=AUTH).status_code == 409
    assert {"pause", "resume", "abort"} <= set(kinds(session))


def test_only_a_valid_plan_can_be_confirmed(env):
    client, session, _, _ = env
    p = client.post("/api/propose", json={"intent": "an invalid plan"}, headers=AUTH).json()
    assert p["verdict"] == "invalid" and not p["confirmable"]
    assert p["report"]["diagnostics"][0]["span"]["line"] == 9
    r = client.post("/api/proposals/p1/confirm", json={"plan_hash": p["plan_hash"]}, headers=AUTH)
    assert r.status_code == 409 and "only a valid plan" in r.json()["error"]
    assert session.confirmation is None and "confirmation" not in kinds(session)


@pytest.mark.parametrize(
    "method,path,body",
    [
        ("post", "/api/propose", {"intent": "x"}),
        ("post", "/api/proposals/p1/reject", {"feedback": "x"}),
        ("post", "/api/proposals/p1/confirm", {"plan_hash": "sha256:x"}),
        ("post", "/api/flight/abort", {"t_s": 1}),
    ],
)
@pytest.mark.parametrize("headers", [{}, {"Authorization": "Bearer wrong"}, {"Authorization": "x"}])
def test_state_changes_need_the_token(env, method, path, body, headers):
    client, session, planner, _ = env
    r = getattr(client, method)(path, json=body, headers=headers)
    assert r.status_code == 401 and "token" in r.json()["error"]
    assert planner.calls == [] and session.audit.entries() == []


def test_bad_requests_get_a_clear_4xx_and_change_nothing(env):
    client, session, planner, _ = env
    h = {**AUTH, "Content-Type": "application/json"}
    cases = [
        (client.post("/api/propose", content=b"{not json", headers=h), 422, "json"),
        (client.post("/api/propose", json={"intent": ""}, headers=AUTH), 422, "intent"),
        (client.post("/api/propose", json={"intnet": "x"}, headers=AUTH), 422, "intnet"),
        (
            client.post(
                "/api/propose", json={"intent": "x", "marks": [{"kind": "blob"}]}, headers=AUTH
            ),
            422,
            "marks[0].kind",
        ),
        (
            client.post(
                "/api/propose",
                json={"intent": "x", "marks": [{"kind": "point", "center": [5000, 0]}]},
                headers=AUTH,
            ),
            422,
            "outside",
        ),
        (client.post("/api/propose", content=b"x" * 300_000, headers=h), 413, "limit"),
        (client.post("/api/proposals/p9/reject", json={"feedback": "x"}, headers=AUTH), 404, "p9"),
        (
            client.post("/api/proposals/p9/confirm", json={"plan_hash": "x"}, headers=AUTH),
            404,
            "p9",
        ),
        (client.get("/api/proposals/nope"), 404, "nope"),
        (client.get("/api/flight"), 404, "confirm"),
        (client.post("/api/flight/abort", json={"t_s": -1}, headers=AUTH), 422, "t_s"),
        (client.get("/api/files/..%2F..%2Fetc%2Fpasswd"), 403, "outside"),
        (client.get("/api/files/%2Fetc%2Fpasswd"), 403, "outside"),
        (client.get("/api/files/missing.txt"), 404, "missing"),
    ]
    for r, status, word in cases:
        assert r.status_code == status, (r.status_code, r.text)
        assert word in r.json()["error"].lower() or word in r.json()["error"], r.text
    assert planner.calls == [] and session.proposals == {}
    assert session.audit.entries() == []


def test_rejecting_twice_and_empty_feedback_are_refused(env):
    client, session, _, _ = env
    client.post("/api/propose", json={"intent": "look"}, headers=AUTH)
    r = client.post("/api/proposals/p1/reject", json={"feedback": "   "}, headers=AUTH)
    assert r.status_code == 422
    assert client.post("/api/proposals/p1/reject", json={"feedback": "a"}, headers=AUTH).is_success
    r = client.post("/api/proposals/p1/reject", json={"feedback": "b"}, headers=AUTH)
    assert r.status_code == 409 and "rejected" in r.json()["error"]
    assert len(session.proposals) == 2


def test_a_planner_crash_is_a_proposal_with_an_error_not_a_500(env):
    client, _, _, _ = env
    r = client.post("/api/propose", json={"intent": "crash please"}, headers=AUTH)
    assert r.status_code == 200
    p = r.json()
    assert p["status"] == "error" and "planner exploded" in p["summary"] and not p["confirmable"]


def test_audio_intent_and_bad_uploads(env):
    client, session, planner, workdir = env
    r = client.post(
        "/api/propose/audio", files={"audio": ("say.wav", b"RIFF....", "audio/wav")}, headers=AUTH
    )
    assert r.status_code == 200 and r.json()["heard"] == "map the zone"
    assert planner.calls[-1][0] == "map the zone"
    assert (workdir / "uploads" / "0001.wav").read_bytes() == b"RIFF...."
    r = client.post(
        "/api/propose/audio", files={"audio": ("x.exe", b"MZ", "audio/wav")}, headers=AUTH
    )
    assert r.status_code == 415
    assert len(session.proposals) == 1


def test_files_inside_the_work_dir_are_served(env):
    client, _, _, _ = env
    client.post("/api/propose", json={"intent": "look"}, headers=AUTH)
    r = client.get("/api/files/audit.jsonl")
    assert r.status_code == 200 and json.loads(r.text.splitlines()[0])["kind"] == "proposal"


def test_the_page_the_scene_and_openapi(env):
    client, _, _, _ = env
    page = client.get("/")
    assert page.status_code == 200 and 'id="map"' in page.text
    assert client.get("/static/app.js").status_code == 200
    sc = client.get("/api/scene").json()
    assert sc["zone"]["radius_m"] == 250 and sc["limits"]["relay_link_m"] > 0
    paths = client.get("/openapi.json").json()["paths"]
    for p in (
        "/api/propose",
        "/api/proposals/{pid}/reject",
        "/api/proposals/{pid}/confirm",
        "/api/audit",
    ):
        assert p in paths


def test_tampering_with_the_log_is_found(env):
    client, session, _, workdir = env
    client.post("/api/propose", json={"intent": "look"}, headers=AUTH)
    client.post("/api/proposals/p1/reject", json={"feedback": "higher"}, headers=AUTH)
    path = workdir / "audit.jsonl"
    assert verify_chain(path).ok
    lines = path.read_text().splitlines()
    entry = json.loads(lines[1])
    entry["feedback"] = "lower"
    lines[1] = json.dumps(entry, sort_keys=True)
    path.write_text("\n".join(lines) + "\n")
    rep = client.get("/api/audit").json()["chain"]
    assert not rep["ok"] and rep["line"] == 2
