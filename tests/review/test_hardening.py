"""Issue 20, items 6 and 7: the audit log and the review server, probed as an attacker would.
One test per finding; the server is a real uvicorn on 127.0.0.1, the logs are real files."""

from __future__ import annotations

import json

import httpx
import pytest
from click.testing import CliRunner

from crf_compiler.commands.audit import audit
from crf_compiler.commands.review import review
from crf_compiler.review.audit import AuditError, AuditLog, entry_hash, verify_chain
from crf_compiler.review.server import create_app
from crf_compiler.review.state import ReviewSession
from knowledge_base.kb import load_kb
from tests.review.test_server import TOKEN, ServerThread, make_app
from tests.support.review import FakePlanner, tiny_scene
from tests.support.runtime_plans import scene

AUTH = {"Authorization": f"Bearer {TOKEN}"}
KEY = "operator-audit-key"


@pytest.fixture(scope="module")
def kb():
    return load_kb()


def session_with_entries(workdir, kb, confirm=False) -> ReviewSession:
    """A session that logged a proposal, a rejection and a second proposal (and confirmed it)."""
    s = ReviewSession(tiny_scene(), kb, workdir, FakePlanner())
    s.propose("look")
    p2 = s.reject("p1", "higher")
    if confirm:
        s.confirm(p2.id, p2.plan_hash)
    return s


def verify(workdir, key=None):
    env = {"CRF_AUDIT_KEY": key or ""}
    r = CliRunner().invoke(audit, ["verify", str(workdir), "--format", "json"], env=env)
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    return r.exit_code, json.loads(r.output)


def log_lines(workdir) -> list[bytes]:
    return (workdir / "audit.jsonl").read_bytes().splitlines()


def write_lines(workdir, lines: list[bytes]) -> None:
    (workdir / "audit.jsonl").write_bytes(b"".join(line + b"\n" for line in lines))


# -- 6. the audit log ------------------------------------------------------------------------


def test_audit_non_utf8_byte_is_reported_with_its_line(tmp_path, kb):
    session_with_entries(tmp_path, kb)
    lines = log_lines(tmp_path)
    lines[1] = lines[1].replace(b'"higher"', b'"hi\xffgher"')
    write_lines(tmp_path, lines)
    code, doc = verify(tmp_path)
    assert code == 1 and doc["line"] == 2 and "not UTF-8" in doc["message"]
    r = CliRunner().invoke(audit, ["verify", str(tmp_path)])
    assert r.exit_code == 1 and f"{tmp_path / 'audit.jsonl'}:2:" in r.output


def test_audit_non_utf8_byte_server_refuses_to_start_without_a_traceback(tmp_path, kb):
    work = tmp_path / "work"
    work.mkdir()
    session_with_entries(work, kb)
    write_lines(work, [*log_lines(work)[:2], b"\xff\xfe"])
    with pytest.raises(AuditError, match=r"audit.jsonl:3: broken audit chain: not UTF-8"):
        AuditLog(work)
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(json.dumps(tiny_scene().to_dict()))
    r = CliRunner().invoke(review, ["--scene", str(scene_file), "--workdir", str(work)])
    assert r.exit_code == 2 and isinstance(r.exception, SystemExit)
    assert "audit.jsonl:3: broken audit chain: not UTF-8" in r.output


def test_audit_non_utf8_byte_while_serving_is_reported_not_fatal(tmp_path):
    app, session = make_app(tmp_path)
    session.propose("look")
    with ServerThread(app) as url, httpx.Client(base_url=url, timeout=30) as c:
        with (tmp_path / "audit.jsonl").open("ab") as fh:
            fh.write(b"\x80 not an entry\n")
        r = c.get("/api/audit")
        assert r.status_code == 200
        chain = r.json()["chain"]
        assert not chain["ok"] and chain["line"] == 2 and "not UTF-8" in chain["message"]
        assert len(r.json()["entries"]) == 1
        assert c.get("/api/session").status_code == 200


def test_audit_5000_digit_integer_is_reported_with_its_line(tmp_path, kb):
    session_with_entries(tmp_path, kb)
    lines = log_lines(tmp_path)
    lines[2] = lines[2].replace(b'"seq": 2', b'"seq": ' + b"9" * 5000)
    write_lines(tmp_path, lines)
    code, doc = verify(tmp_path)
    assert code == 1 and doc["line"] == 3 and "not JSON" in doc["message"]
    lines[2] = b"[" * 100_000
    write_lines(tmp_path, lines)
    code, doc = verify(tmp_path)
    assert code == 1 and doc["line"] == 3 and "deeply" in doc["message"]


def test_audit_deleting_the_last_entries_is_found(tmp_path, kb):
    session_with_entries(tmp_path, kb)
    assert verify(tmp_path)[0] == 0
    write_lines(tmp_path, log_lines(tmp_path)[:1])
    code, doc = verify(tmp_path)
    assert code == 1 and doc["line"] == 2 and "cut off the end" in doc["message"]


def test_audit_emptying_the_file_is_found(tmp_path, kb):
    session_with_entries(tmp_path, kb)
    (tmp_path / "audit.jsonl").write_bytes(b"")
    code, doc = verify(tmp_path)
    assert code == 1 and doc["line"] == 1 and "cut off the end" in doc["message"]
    (tmp_path / "audit.jsonl").unlink()
    code, doc = verify(tmp_path)
    assert code == 1 and doc["line"] == 1


def test_audit_deleting_the_head_record_is_found(tmp_path, kb):
    session_with_entries(tmp_path, kb)
    (tmp_path / "state.json").unlink()
    code, doc = verify(tmp_path)
    assert code == 1 and "no head recorded" in doc["message"]


def test_audit_confirmation_record_keeps_the_head(tmp_path, kb):
    s = session_with_entries(tmp_path, kb, confirm=True)
    head = s.confirmation["audit_head"]
    assert head == {"entries": 4, "hash": s.audit.entries()[3]["hash"]}
    s.audit.append("flight_start", id="p2")
    state = json.loads((tmp_path / "state.json").read_text())
    assert state["audit_head"]["entries"] == 5 and state["confirmations"][0]["audit_head"] == head
    # cut the log back before the confirmation and move the state's head to match: the
    # confirmation record still remembers where the log was when the operator confirmed
    lines = log_lines(tmp_path)[:2]
    write_lines(tmp_path, lines)
    state["audit_head"] = {"entries": 2, "hash": json.loads(lines[1])["hash"]}
    (tmp_path / "state.json").write_text(json.dumps(state))
    code, doc = verify(tmp_path)
    assert code == 1 and doc["line"] == 3 and "confirmation of p2" in doc["message"]


def rewrite(workdir, edit, key: bytes | None = None) -> None:
    """What a forger does: edit entry 2, recompute every later hash, move the head to match."""
    entries = [json.loads(line) for line in log_lines(workdir)]
    edit(entries[1])
    prev = entries[0]["prev"]
    for e in entries:
        e["prev"] = prev
        e["hash"] = prev = entry_hash(e, key)
    write_lines(workdir, [json.dumps(e, sort_keys=True).encode() for e in entries])
    state = json.loads((workdir / "state.json").read_text())
    state["audit_head"] = {"entries": len(entries), "hash": prev}
    (workdir / "state.json").write_text(json.dumps(state))


def test_audit_edit_with_every_later_hash_recomputed_needs_the_key(tmp_path, kb, monkeypatch):
    monkeypatch.setenv("CRF_AUDIT_KEY", KEY)
    session_with_entries(tmp_path, kb)
    code, doc = verify(tmp_path, KEY)
    assert code == 0 and doc["keyed"] and doc["head"]["hash"].startswith("hmac-sha256:")
    assert verify(tmp_path)[0] == 1  # a keyed log cannot be checked (nor extended) without it
    rewrite(tmp_path, lambda e: e.update(feedback="lower"))  # plain hashes
    code, doc = verify(tmp_path, KEY)
    assert code == 1 and doc["line"] == 1 and "not keyed" in doc["message"]
    rewrite(tmp_path, lambda e: e.update(feedback="lower"), key=b"a guessed key")
    code, doc = verify(tmp_path, KEY)
    assert code == 1 and doc["line"] == 1 and "does not match" in doc["message"]


def test_audit_keyed_head_cannot_be_moved_back(tmp_path, kb, monkeypatch):
    monkeypatch.setenv("CRF_AUDIT_KEY", KEY)
    session_with_entries(tmp_path, kb)
    lines = log_lines(tmp_path)[:2]
    write_lines(tmp_path, lines)
    state = json.loads((tmp_path / "state.json").read_text())
    state["audit_head"] = {"entries": 2, "hash": json.loads(lines[1])["hash"]}
    (tmp_path / "state.json").write_text(json.dumps(state))
    code, doc = verify(tmp_path, KEY)
    assert code == 1 and "HMAC does not match" in doc["message"]


def test_audit_unkeyed_chain_is_said_so(tmp_path, kb):
    session_with_entries(tmp_path, kb)
    r = CliRunner().invoke(audit, ["verify", str(tmp_path)], env={"CRF_AUDIT_KEY": ""})
    assert r.exit_code == 0 and "chain ok, 3 entries" in r.output and "unkeyed" in r.output
    r = CliRunner().invoke(audit, ["verify", str(tmp_path)], env={"CRF_AUDIT_KEY": "k"})
    assert r.exit_code == 1 and "not keyed" in r.output
    assert verify_chain(tmp_path / "audit.jsonl").ok


# -- 7. the review server --------------------------------------------------------------------


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("review")
    (workdir / "plan.png").write_bytes(b"\x89PNG")
    app, session = make_app(workdir)
    with ServerThread(app) as url, httpx.Client(base_url=url, timeout=30) as client:
        yield client, session
        # whatever came before, the server still answers
        assert client.get("/api/session").status_code == 200


def error_body(r: httpx.Response, *statuses: int) -> str:
    assert r.status_code in statuses, (r.status_code, r.text)
    doc = r.json()
    assert isinstance(doc.get("error"), str) and doc["error"], doc
    return doc["error"]


def test_non_ascii_bearer_token_is_401(server):
    client, _ = server
    headers = {"Authorization": "Bearer jéton-ü".encode()}
    r = client.post("/api/propose", json={"intent": "look"}, headers=headers)
    assert "bearer token" in error_body(r, 401)
    r = client.post("/api/propose", json={"intent": "look"}, headers={"Authorization": b"\xff"})
    error_body(r, 401)


def test_nul_byte_in_file_path_is_404_with_error_body(server):
    client, _ = server
    error_body(client.get("/api/files/x%00.png"), 404)
    error_body(client.get("/static/x%00.js"), 404)
    assert client.get("/api/files/plan.png").status_code == 200


def test_3000_segment_file_path_is_404_with_error_body(server):
    client, _ = server
    error_body(client.get("/api/files/" + "a/" * 3000 + "x.png"), 404)
    error_body(client.get("/api/files/" + "b" * 300 + ".png"), 404)
    error_body(client.get("/static/" + "a/" * 3000 + "x.js"), 404)
    error_body(client.get("/api/files/%2e%2e/%2e%2e/etc/passwd"), 403, 404)


def test_5000_digit_integer_body_is_400_with_error_body(server):
    client, _ = server
    body = b'{"t_s": ' + b"9" * 5000 + b"}"
    headers = {**AUTH, "Content-Type": "application/json"}
    r = client.post("/api/flight/pause", content=body, headers=headers)
    assert "digits" in error_body(r, 400)
    r = client.post("/api/propose", content=b'{"intent": "\xff"}', headers=headers)
    error_body(r, 400)


def test_100000_deep_body_is_400_with_error_body(server):
    client, _ = server
    headers = {**AUTH, "Content-Type": "application/json"}
    r = client.post("/api/propose", content=b"[" * 100_000, headers=headers)
    assert "deeply" in error_body(r, 400)


def test_foreign_host_header_is_refused(server):
    """DNS rebinding: a page on evil.example rebinds its name to 127.0.0.1; the browser then
    sends `Host: evil.example:PORT`, which this server does not answer."""
    client, _ = server
    port = client.base_url.port
    for path in ("/api/scene", "/api/session", "/api/audit", "/api/proposals", "/", "/x"):
        for host in (f"evil.example:{port}", "evil.example", f"127.0.0.1:{port + 1}", ""):
            error_body(client.get(path, headers={"Host": host}), 421)
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}", f"LOCALHOST:{port}"):
        assert client.get("/api/session", headers={"Host": host}).status_code == 200


def test_scene_sends_nothing_about_hidden_obstacles(tmp_path, kb):
    hidden = {
        "id": "obstacle-9",
        "kind": "cylinder",
        "center": [700, 100],
        "radius_m": 12,
        "height_m": 45,
        "label": "water tower",
    }
    landmark = {**hidden, "id": "obstacle-1", "center": [650, -50], "label": "old mill"}
    landmark["known"] = True
    sc = scene(obstacles=[hidden, landmark])
    session = ReviewSession(sc, kb, tmp_path, FakePlanner())
    with ServerThread(create_app(session, TOKEN)) as url:
        r = httpx.get(url + "/api/scene", timeout=30)
    doc = r.json()
    assert [o["id"] for o in doc["obstacles"]] == ["obstacle-1"]
    assert not any("hidden" in key for key in doc)
    assert "obstacle-9" not in r.text and "water tower" not in r.text


def test_every_error_response_has_the_error_body(server):
    client, _ = server
    error_body(client.get("/api/nowhere"), 404)
    error_body(client.delete("/api/scene"), 405)
    error_body(client.get("/api/proposals/p999"), 404)
    error_body(client.get("/api/flight"), 404)
    error_body(client.post("/api/propose", json={"intent": "look"}), 401)
    error_body(client.post("/api/propose", json={"nope": 1}, headers=AUTH), 422)
    error_body(client.post("/api/propose", content=b"{", headers=AUTH), 422)
    headers = {**AUTH, "Content-Type": "application/json"}
    r = client.post("/api/flight/pause", content=b'{"t_s": 1e400}', headers=headers)
    error_body(r, 422)


def test_a_body_that_is_not_json_names_line_and_column(server):
    client, _ = server
    headers = {**AUTH, "Content-Type": "application/json"}
    r = client.post("/api/propose", content=b'{"intent": "look",\n  oops}', headers=headers)
    assert error_body(r, 422) == (
        "bad request: body: not JSON at line 2 column 3: Expecting property name enclosed in "
        "double quotes"
    )


def test_a_nan_time_is_not_called_too_large(server):
    client, _ = server
    headers = {**AUTH, "Content-Type": "application/json"}
    r = client.post("/api/flight/pause", content=b'{"t_s": NaN}', headers=headers)
    assert error_body(r, 422) == "bad request: t_s: Input should be a finite number"


def test_a_polygon_mark_of_3000_points_is_refused_at_once(server):
    # the self-crossing test compares every pair of edges: 3,000 points took 4.6 s, the
    # 20,000 a 256 KiB body holds several minutes of a server thread
    import math

    client, session = server
    n = 3000
    ring = [
        [round(900 * math.cos(2 * math.pi * k / n)), round(900 * math.sin(2 * math.pi * k / n))]
        for k in range(n)
    ]
    body = {"intent": "look", "marks": [{"kind": "polygon", "vertices": ring}]}
    before = len(session.proposals)
    r = client.post("/api/propose", json=body, headers=AUTH)
    assert error_body(r, 422) == (
        "marks: marks[0].vertices: 3000 points, more than the 500 a mark may have"
    )
    assert r.elapsed.total_seconds() < 1.0 and len(session.proposals) == before


def test_a_missing_proposal_id_is_echoed_at_most_100_characters(server):
    client, _ = server
    r = client.get("/api/proposals/" + "a" * 60_000)
    assert error_body(r, 404) == f"no proposal {'a' * 100!r}"


@pytest.mark.parametrize("content_type", [None, "text/plain"])
def test_a_json_body_sent_without_the_json_content_type_says_so(server, content_type):
    client, _ = server
    headers = {**AUTH, **({"Content-Type": content_type} if content_type else {})}
    r = client.post("/api/propose", content=b'{"intent": "look"}', headers=headers)
    got = f"Content-Type {content_type!r}" if content_type else "no Content-Type"
    assert error_body(r, 422) == (
        f"bad request: body: send JSON with Content-Type: application/json (got {got})"
    )


def test_a_port_in_use_is_exit_2_naming_the_address(tmp_path):
    # uvicorn exits 3 when it cannot bind, the code `crf` gives "not proven"
    import socket

    scene_file = tmp_path / "scene.json"
    scene_file.write_text(json.dumps(tiny_scene().to_dict()))
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        args = ["--scene", str(scene_file), "--workdir", str(tmp_path / "w"), "--port", str(port)]
        r = CliRunner().invoke(review, args, env={"CRF_REVIEW_TOKEN": TOKEN})
    assert r.exit_code == 2, r.output
    assert r.stderr.endswith(
        f"error: cannot serve on 127.0.0.1:{port} (uvicorn's reason is above)\n"
    )


def test_audit_log_that_is_a_device_is_refused_without_reading_it(tmp_path):
    # a symlink to /dev/zero was read whole: a MemoryError traceback at `crf review` start
    (tmp_path / "audit.jsonl").symlink_to("/dev/zero")
    report = verify_chain(tmp_path / "audit.jsonl")
    assert (report.ok, report.line, report.message) == (False, 1, "cannot read: not a regular file")
    with pytest.raises(
        AuditError, match=r"audit.jsonl:1: broken audit chain: cannot read: not a regular file"
    ):
        AuditLog(tmp_path)
