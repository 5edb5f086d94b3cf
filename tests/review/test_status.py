"""GET /api/status (the planner's stage and elapsed time, read while a proposal is planned on a
real uvicorn), the pipeline planner's stage reports, and why a proposal cannot be confirmed."""

from __future__ import annotations

import threading
import time

import httpx

from crf_compiler.review.planner import PipelinePlanner
from crf_compiler.review.server import create_app
from crf_compiler.review.state import Progress, ReviewSession
from tests.review.test_server import TOKEN, ServerThread
from tests.support.review import FakePlanner, tiny_scene

AUTH = {"Authorization": f"Bearer {TOKEN}"}


class Gated(FakePlanner):
    """FakePlanner that reports two stages and waits for `gate` before answering."""

    def __init__(self):
        super().__init__()
        self.gate, self.entered = threading.Event(), threading.Event()

    def __call__(self, intent, marks, feedback, progress):
        progress("grounding", "the request")
        progress("verifying", "candidate 1")
        self.entered.set()
        assert self.gate.wait(30)
        return super().__call__(intent, marks, feedback)


def test_status_shows_the_stage_and_elapsed_time_while_planning(tmp_path, kb):
    planner = Gated()
    session = ReviewSession(tiny_scene(), kb, tmp_path, planner)
    with ServerThread(create_app(session, TOKEN)) as url, httpx.Client(base_url=url) as c:
        assert c.get("/api/status").json() == {
            "planning": None,
            "last": None,
            "confirmed": None,
            "flight": None,
        }
        out = {}
        t = threading.Thread(
            target=lambda: out.update(
                r=c.post("/api/propose", json={"intent": "look"}, headers=AUTH, timeout=60)
            )
        )
        t.start()
        assert planner.entered.wait(10)
        time.sleep(0.3)
        st = c.get("/api/status").json()["planning"]
        assert st["kind"] == "propose" and st["intent"] == "look" and st["parent"] is None
        assert (st["stage"], st["detail"]) == ("verifying", "candidate 1")
        assert st["elapsed_s"] >= 0.3 and 0 <= st["stage_elapsed_s"] <= st["elapsed_s"]
        assert st["started_at"].endswith("Z")
        assert [s["stage"] for s in st["stages"]] == ["starting", "grounding", "verifying"]
        assert c.get("/api/session").json()["planning"]["stage"] == "verifying"
        planner.gate.set()
        t.join(30)
        assert out["r"].status_code == 200
        done = c.get("/api/status").json()
        assert done["planning"] is None
        assert done["last"]["id"] == "p1" and done["last"]["verdict"] == "valid"
        assert done["last"]["kind"] == "propose" and done["last"]["elapsed_s"] >= 0.3
        # a re-plan is reported as one, with the proposal it rejects
        planner.gate.clear()
        planner.entered.clear()
        t = threading.Thread(
            target=lambda: c.post(
                "/api/proposals/p1/reject", json={"feedback": "higher"}, headers=AUTH, timeout=60
            )
        )
        t.start()
        assert planner.entered.wait(10)
        st = c.get("/api/status").json()["planning"]
        assert st["kind"] == "reject" and st["parent"] == "p1"
        planner.gate.set()
        t.join(30)
        assert c.get("/api/status").json()["last"]["id"] == "p2"


def test_a_planner_crash_ends_the_planning_status(tmp_path, kb):
    session = ReviewSession(tiny_scene(), kb, tmp_path, FakePlanner())
    prop = session.propose("crash please")
    st = session.progress.to_json()
    assert st["planning"] is None and st["last"]["id"] == prop.id
    assert st["last"]["verdict"] == "invalid"
    assert "planner failed" in prop.not_confirmable()


def test_progress_stages_are_bounded_and_repeats_are_one_stage():
    p = Progress()
    p.stage("ignored before begin")
    assert p.to_json()["planning"] is None
    p.begin("propose", "x" * 500, None)
    for _ in range(3):
        p.stage("planning", "attempt 1")
    for i in range(400):
        p.stage("verifying", f"candidate {i}")
    st = p.to_json()["planning"]
    assert len(st["intent"]) == 200 and len(st["stages"]) == 200
    assert [s["stage"] for s in st["stages"][:3]] == ["starting", "planning", "verifying"]
    assert st["detail"] == "candidate 399"


def test_the_pipeline_planner_reports_its_stages(kb):
    seen = []
    planner = PipelinePlanner(tiny_scene(), kb, use_embeddings=False)
    draft = planner("map the zone", (), (), progress=lambda s, d="": seen.append((s, d)))
    assert draft.program
    stages = [s for s, _ in seen]
    assert stages[0] == "grounding" and "planning" in stages and "verifying" in stages
    assert ("planning", "the request, attempt 1") in seen
    # a progress callback that fails does not stop planning
    again = PipelinePlanner(tiny_scene(), kb, use_embeddings=False)

    def broken(stage, detail=""):
        raise RuntimeError("display gone")

    assert again("map the zone", (), (), progress=broken).program == draft.program


def test_why_a_proposal_cannot_be_confirmed(tmp_path, kb):
    session = ReviewSession(tiny_scene(), kb, tmp_path, FakePlanner())
    bad = session.propose("invalid please")
    doc = bad.to_json(session.scene, session.kb)
    assert doc["confirmable"] is False
    assert "only a valid plan" in doc["not_confirmable"] and "CRF-E301" in doc["not_confirmable"]
    good = session.propose("look")
    assert good.to_json(session.scene, session.kb)["not_confirmable"] == ""
    session.reject(good.id, "higher")
    assert good.not_confirmable() == "this proposal is rejected"
