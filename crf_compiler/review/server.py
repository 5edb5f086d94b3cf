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
from starlette.exceptions import HTTPException as StarletteHTTPException

from crf_compiler.grounding.context import MAX_MARKS
from crf_compiler.review.guards import host_check, inside, size_limit
from crf_compiler.review.mapdata import scene_for_map
from crf_compiler.review.state import ReviewError, ReviewSession

log = logging.getLogger(__name__)
MAX_JSON_BYTES = 256 * 1024
MAX_AUDIO_BYTES = 16 * 1024 * 1024
STATIC = resources.files("crf_compiler.review") / "static"
FASTAPI_PARSE_ERROR = "There was an error parsing the body"  # FastAPI's 400 detail
BODY_UNREADABLE = (
    "bad request: the body is not JSON this server reads (nested too deeply, a number with "
    "too many digits, or not UTF-8)"
)


class ProposeBody(BaseModel):
    model_config = ConfigDict(extra="forbid")
    intent: str = Field(min_length=1, max_length=4000, description="The operator's request.")
    marks: list[dict] = Field(
        default_factory=list,
        max_length=MAX_MARKS,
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
    t_s: float = Field(
        ge=0, le=1e6, allow_inf_nan=False, description="The playback time, seconds from start."
    )


def _proposal_json(session: ReviewSession, prop) -> dict:
    return prop.to_json(session.scene, session.kb)


# Long by design: every route is a closure over this session and token, each a few lines.
def create_app(
    session: ReviewSession, token: str, transcribe=None, hosts: tuple[str, ...] = ()
) -> FastAPI:
    """The review app over `session`; state-changing requests need `Authorization: Bearer token`.
    `transcribe(path) -> text` turns an uploaded audio file into an intent. Requests must name
    this server in their Host header: a loopback name or one of `hosts`, with the port served."""
    app = FastAPI(
        title="crf operator review",
        version="1",
        description="Propose, review, reject with feedback, confirm and fly verified UAV plans. "
        "See docs/review-api.md.",
    )
    bearer = HTTPBearer(auto_error=False)

    def auth(creds: HTTPAuthorizationCredentials | None = Depends(bearer)) -> None:  # noqa: B008
        # bytes: compare_digest refuses a str with non-ASCII characters
        given = creds.credentials.encode("utf-8") if creds is not None else b""
        if creds is None or not secrets.compare_digest(given, token.encode("utf-8")):
            raise ReviewError(401, "missing or wrong bearer token (CRF_REVIEW_TOKEN)")

    authed = [Depends(auth)]

    @app.exception_handler(ReviewError)
    async def _review_error(request: Request, exc: ReviewError):
        headers = {"WWW-Authenticate": "Bearer"} if exc.status == 401 else None
        return JSONResponse({"error": exc.message}, status_code=exc.status, headers=headers)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException):
        # FastAPI's own refusals (unknown route, wrong method, a body that is not JSON) in the
        # documented {"error": ...} shape
        message = exc.detail if isinstance(exc.detail, str) else "bad request"
        if exc.status_code == 400 and message == FASTAPI_PARSE_ERROR:
            message = BODY_UNREADABLE
        elif exc.status_code == 404 and message == "Not Found":
            message = f"not found: {request.url.path[:200]}"
        return JSONResponse({"error": message}, status_code=exc.status_code, headers=exc.headers)

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception):
        log.error("internal error on %s %s", request.method, request.url.path, exc_info=exc)
        return JSONResponse({"error": f"internal error: {type(exc).__name__}"}, status_code=500)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        problems = []
        not_json = _not_json_type(request.headers.get("content-type"))
        for e in exc.errors():
            if e.get("type") == "json_invalid":  # FastAPI's loc is (body, offset): say where
                problems.append(_not_json(exc.body, e))
                continue
            if not_json and tuple(e.get("loc", ())) == ("body",):
                problems.append(not_json)  # the body was never parsed: not "not an object"
                continue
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

    @app.get("/api/status", summary="What the planner is doing now: stage and elapsed time")
    def planning_status() -> dict:
        out = session.progress.to_json()
        fl = session.flight
        out["confirmed"] = session.confirmation["id"] if session.confirmation else None
        out["flight"] = (
            {"id": fl.proposal.id, "state": fl.state, "generation": fl.generation}
            if fl is not None
            else None
        )
        return out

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
        return {"entries": session.audit.entries(), "chain": session.audit.verify().to_json()}

    @app.get("/api/files/{name:path}", summary="A file of the work dir (never outside it)")
    def workfile(name: str) -> FileResponse:
        return FileResponse(inside(Path(session.workdir), name))

    return _wrap(app, hosts)


def _wrap(app: FastAPI, hosts: tuple[str, ...]) -> FastAPI:
    """The guards run outside FastAPI: the Host check first, then the size limit, so a request
    they refuse is never read or routed."""
    inner = app.build_middleware_stack

    def build():
        return host_check(size_limit(inner(), MAX_JSON_BYTES, MAX_AUDIO_BYTES), hosts)

    app.build_middleware_stack = build
    return app


def _not_json_type(content_type: str | None) -> str | None:
    """Why FastAPI did not read the body as JSON, for a body it refused (None when it did)."""
    media = (content_type or "").split(";")[0].strip().lower()
    if media == "application/json" or media.endswith("+json"):
        return None
    got = f"Content-Type {content_type[:100]!r}" if content_type else "no Content-Type"
    return f"body: send JSON with Content-Type: application/json (got {got})"


def _not_json(doc, error: dict) -> str:
    """`body: not JSON at line L column C: why` for FastAPI's json_invalid error."""
    offset = error.get("loc", (None, None))[-1]
    why = (error.get("ctx") or {}).get("error", "invalid")
    if not isinstance(doc, str) or not isinstance(offset, int):
        return f"body: not JSON: {why}"
    line = doc.count("\n", 0, offset) + 1
    column = offset - (doc.rfind("\n", 0, offset) + 1) + 1
    return f"body: not JSON at line {line} column {column}: {why}"


def _flight(session: ReviewSession):
    if session.flight is None:
        raise ReviewError(404, "no flight: confirm a proposal first")
    return session.flight


def _marks(session: ReviewSession, raw: list[dict]) -> tuple:
    from crf_compiler.grounding.context import AnnotationError, annotations_from_json

    area = session.scene.area
    try:
        return annotations_from_json(raw, (*area.min, *area.max))
    except AnnotationError as exc:
        raise ReviewError(422, "marks: " + "; ".join(exc.problems)) from None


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
            from crf_compiler.grounding.voice import VoiceError
            from crf_compiler.grounding.voice import transcribe as whisper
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
