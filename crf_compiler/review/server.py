"""The review server: FastAPI routes over a ReviewSession, bearer-token auth, size limits,
the page served as package data."""

from __future__ import annotations

import logging
import secrets
from importlib import resources
from pathlib import Path
from typing import Annotated

from fastapi import Depends, FastAPI, File, Request, UploadFile
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field

from crf_compiler.review.audit import verify_chain
from crf_compiler.review.mapdata import scene_for_map
from crf_compiler.review.state import ReviewError, ReviewSession

log = logging.getLogger(__name__)
MAX_JSON_BYTES = 256 * 1024
MAX_AUDIO_BYTES = 16 * 1024 * 1024
STATIC = resources.files("crf_compiler.review") / "static"


class ProposeBody(BaseModel):
    model_config = ConfigDict(extra="forbid")
    intent: str = Field(min_length=1, max_length=4000, description="The operator's request.")
    marks: list[dict] = Field(
        default_factory=list,
        max_length=50,
        description="Marks drawn on the map (point, circle, polygon).",
    )


class RejectBody(BaseModel):
    model_config = ConfigDict(extra="forbid")
    feedback: str = Field(min_length=1, max_length=4000, description="What to change.")


class ConfirmBody(BaseModel):
    model_config = ConfigDict(extra="forbid")
    plan_hash: str = Field(
        min_length=1, max_length=200, description="The hash of the plan the operator reviewed."
    )


class TimeBody(BaseModel):
    model_config = ConfigDict(extra="forbid")
    t_s: float = Field(ge=0, le=1e6, description="The playback time, seconds from start.")


def _size_limit(app_inner, limit_json: int, limit_audio: int):
    """ASGI middleware: a body over the limit is refused with 413 before it is read; a body
    without Content-Length is refused with 411."""

    async def middleware(scope, receive, send):
        if scope["type"] == "http" and scope["method"] in ("POST", "PUT", "PATCH"):
            headers = dict(scope.get("headers") or [])
            limit = limit_audio if scope["path"].endswith("/audio") else limit_json
            raw = headers.get(b"content-length")
            problem = None
            if raw is None:
                problem = (411, "a request body needs a Content-Length header")
            elif not raw.isdigit():
                problem = (400, "Content-Length is not a number")
            elif int(raw) > limit:
                problem = (413, f"the body is {int(raw)} bytes, the limit is {limit} bytes")
            if problem:
                resp = JSONResponse({"error": problem[1]}, status_code=problem[0])
                await resp(scope, receive, send)
                return
        await app_inner(scope, receive, send)

    return middleware


def _proposal_json(session: ReviewSession, prop) -> dict:
    return prop.to_json(session.scene, session.kb)


def create_app(session: ReviewSession, token: str, transcribe=None) -> FastAPI:
    """The review app over `session`; state-changing requests need `Authorization: Bearer token`.
    `transcribe(path) -> text` turns an uploaded audio file into an intent."""
    app = FastAPI(
        title="crf operator review",
        version="1",
        description="Propose, review, reject with feedback, confirm and fly verified UAV plans. "
        "See docs/review-api.md.",
    )
    bearer = HTTPBearer(auto_error=False)

    def auth(creds: HTTPAuthorizationCredentials | None = Depends(bearer)) -> None:  # noqa: B008
        if creds is None or not secrets.compare_digest(creds.credentials, token):
            raise ReviewError(401, "missing or wrong bearer token (CRF_REVIEW_TOKEN)")

    authed = [Depends(auth)]

    @app.exception_handler(ReviewError)
    async def _review_error(request: Request, exc: ReviewError):
        headers = {"WWW-Authenticate": "Bearer"} if exc.status == 401 else None
        return JSONResponse({"error": exc.message}, status_code=exc.status, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        problems = []
        for e in exc.errors():
            where = ".".join(str(p) for p in e.get("loc", ()) if p != "body") or "body"
            problems.append(f"{where}: {e.get('msg', 'invalid')}")
        return JSONResponse(
            {"error": "bad request: " + "; ".join(problems), "problems": problems}, status_code=422
        )

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def index() -> HTMLResponse:
        return HTMLResponse((STATIC / "index.html").read_text(encoding="utf-8"))

    app.mount("/static", StaticFiles(directory=str(STATIC)), name="static")

    @app.get("/api/scene", summary="The scene as the operator may see it before flight")
    def scene() -> dict:
        return scene_for_map(session.scene, session.kb)

    @app.get("/api/session", summary="Proposals, confirmation and flight at a glance")
    def snapshot() -> dict:
        return session.snapshot()

    @app.post("/api/propose", dependencies=authed, summary="Plan an intent (text and marks)")
    def propose(body: ProposeBody) -> dict:
        marks = _marks(session, body.marks)
        return _proposal_json(session, session.propose(body.intent, marks))

    @app.post("/api/propose/audio", dependencies=authed, summary="Plan a spoken intent")
    def propose_audio(audio: Annotated[UploadFile, File(description="WAV/MP3/OGG/FLAC")]) -> dict:
        text = _transcribe(session, audio, transcribe)
        out = _proposal_json(session, session.propose(text))
        out["heard"] = text
        return out

    @app.get("/api/proposals", summary="Every proposal, without plans")
    def proposals() -> list[dict]:
        return [
            p.to_json(session.scene, session.kb, with_plan=False)
            for p in session.proposals.values()
        ]

    @app.get("/api/proposals/{pid}", summary="One proposal with its plan")
    def proposal(pid: str) -> dict:
        return _proposal_json(session, session.get(pid))

    @app.post(
        "/api/proposals/{pid}/reject",
        dependencies=authed,
        summary="Reject with feedback; returns the new proposal",
    )
    def reject(pid: str, body: RejectBody) -> dict:
        return _proposal_json(session, session.reject(pid, body.feedback))

    @app.post(
        "/api/proposals/{pid}/confirm",
        dependencies=authed,
        summary="Confirm exactly the reviewed plan (409 if plan_hash differs)",
    )
    def confirm(pid: str, body: ConfirmBody) -> dict:
        return session.confirm(pid, body.plan_hash)

    @app.get("/api/flight", summary="The confirmed flight: state, refinements, trace, metrics")
    def flight() -> dict:
        return _flight(session).status(full=True)

    @app.post("/api/flight/abort", dependencies=authed, summary="Every UAV home from t_s")
    def abort(body: TimeBody) -> dict:
        f = _flight(session)
        f.abort(body.t_s)
        return f.status()

    @app.post("/api/flight/pause", dependencies=authed, summary="Hold the flight at t_s")
    def pause(body: TimeBody) -> dict:
        f = _flight(session)
        f.pause(body.t_s)
        return f.status()

    @app.post("/api/flight/resume", dependencies=authed, summary="Resume a paused flight")
    def resume() -> dict:
        f = _flight(session)
        f.resume()
        return f.status()

    @app.get("/api/audit", summary="The audit log's entries and whether its chain holds")
    def audit() -> dict:
        rep = verify_chain(session.audit.path)
        return {
            "entries": session.audit.entries(),
            "chain": {
                "ok": rep.ok,
                "entries": rep.entries,
                "line": rep.line,
                "message": rep.message,
            },
        }

    @app.get("/api/files/{name:path}", summary="A file of the work dir (never outside it)")
    def workfile(name: str) -> FileResponse:
        return FileResponse(_inside(Path(session.workdir), name))

    return _wrap(app)


def _wrap(app: FastAPI) -> FastAPI:
    inner = app.build_middleware_stack
    app.build_middleware_stack = lambda: _size_limit(inner(), MAX_JSON_BYTES, MAX_AUDIO_BYTES)
    return app


def _flight(session: ReviewSession):
    if session.flight is None:
        raise ReviewError(404, "no flight: confirm a proposal first")
    return session.flight


def _marks(session: ReviewSession, raw: list[dict]) -> tuple:
    from crf_compiler.context import AnnotationError, annotations_from_json

    area = session.scene.area
    try:
        return annotations_from_json(raw, (*area.min, *area.max))
    except AnnotationError as exc:
        raise ReviewError(422, "marks: " + "; ".join(exc.problems)) from None


def _inside(root: Path, name: str) -> Path:
    base = root.resolve()
    target = (base / name).resolve()
    if not target.is_relative_to(base):
        raise ReviewError(403, f"{name!r} is outside the work dir")
    if not target.is_file():
        raise ReviewError(404, f"no file {name!r} in the work dir")
    return target


def _transcribe(session: ReviewSession, audio: UploadFile, transcribe) -> str:
    uploads = Path(session.workdir) / "uploads"
    uploads.mkdir(exist_ok=True)
    suffix = Path(audio.filename or "audio").suffix.lower()
    if suffix not in (".wav", ".mp3", ".ogg", ".flac", ".m4a", ".webm"):
        raise ReviewError(
            415,
            f"audio: {suffix or 'no extension'} is not an audio file type "
            "(wav, mp3, ogg, flac, m4a, webm)",
        )
    path = uploads / f"{len(list(uploads.iterdir())) + 1:04d}{suffix}"
    data = audio.file.read(MAX_AUDIO_BYTES + 1)
    if len(data) > MAX_AUDIO_BYTES or not data:
        raise ReviewError(413 if data else 422, "audio: empty or too large")
    path.write_bytes(data)
    if transcribe is None:
        try:
            from crf_compiler.voice import VoiceError
            from crf_compiler.voice import transcribe as whisper
        except ImportError as exc:
            raise ReviewError(501, f"speech to text needs crf[voice] ({exc.name})") from None

        def transcribe(p):
            try:
                return whisper(p).text
            except VoiceError as exc:
                raise ReviewError(422, f"audio: {exc}") from None

    text = transcribe(path).strip()
    if not text:
        raise ReviewError(422, "audio: no speech was heard")
    return text
