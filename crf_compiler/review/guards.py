"""What the review server checks before a request reaches a route: the Host header (against
DNS rebinding), the body size, and work-dir paths. Each refusal is the documented
`{"error": ...}` JSON body."""

from __future__ import annotations

from pathlib import Path

from fastapi.responses import JSONResponse

from crf_compiler.review.state import ReviewError

LOOPBACK = ("127.0.0.1", "localhost", "[::1]")
MAX_PATH_CHARS = 1024  # a work-dir file name longer than this is no file of ours
MAX_LENGTH_DIGITS = 18  # Content-Length digits; int() of more is needless work


def _refuse(status: int, message: str):
    return JSONResponse({"error": message}, status_code=status)


def _host_port(raw: str) -> tuple[str, int | None]:
    """`name[:port]` or `[v6][:port]` -> (name, port); the port is 80 when absent."""
    name, sep, port = raw.rpartition(":")
    if not sep or name.endswith(":") or (raw.startswith("[") and not name.endswith("]")):
        return raw, 80  # no port (a bare name, or a bare [v6] address)
    return name, int(port) if port.isdigit() and len(port) <= 5 else None


def _served_name(bound) -> set[str]:
    """The address the server is bound to, as a Host names it (not a wildcard: no page's
    name is 0.0.0.0, and accepting it would accept any)."""
    if bound is None or bound in ("0.0.0.0", "::"):
        return set()
    text = str(bound).lower()
    return {f"[{text}]" if ":" in text else text}


def host_check(app_inner, hosts: tuple[str, ...] = ()):
    """ASGI middleware: only requests whose Host header names this server, a loopback name (or
    one of `hosts`) with the port it serves on, reach the app; others get 421. A page on
    another origin that rebinds its DNS name to 127.0.0.1 still sends its own name, so it
    cannot read the GET endpoints."""
    names = {*LOOPBACK, *(h.lower() for h in hosts)}

    async def middleware(scope, receive, send):
        if scope["type"] in ("http", "websocket"):
            server = scope.get("server") or (None, None)
            raw = dict(scope.get("headers") or []).get(b"host", b"").decode("latin-1")
            name, port = _host_port(raw.strip().lower())
            if name not in names | _served_name(server[0]) or port != server[1]:
                shown = raw[:100] or "none"
                msg = f"Host {shown!r} is not this server (use http://127.0.0.1:{server[1]}/)"
                if scope["type"] == "websocket":
                    await send({"type": "websocket.close", "code": 1008})
                    return
                await _refuse(421, msg)(scope, receive, send)
                return
        await app_inner(scope, receive, send)

    return middleware


def size_limit(app_inner, limit_json: int, limit_audio: int):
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
            elif len(raw.lstrip(b"0")) > MAX_LENGTH_DIGITS or int(raw) > limit:
                problem = (413, f"the body is over the limit of {limit} bytes")
            if problem:
                await _refuse(*problem)(scope, receive, send)
                return
        await app_inner(scope, receive, send)

    return middleware


def inside(root: Path, name: str) -> Path:
    """The file `name` of the work dir `root`: 403 outside it, 404 when there is no such file
    (a name no file system accepts, a NUL byte or one too long, is no file either)."""
    if "\x00" in name or len(name) > MAX_PATH_CHARS:
        raise ReviewError(404, f"no file {name[:100]!r} in the work dir")
    base = root.resolve()
    try:
        target = (base / name).resolve()
        if not target.is_relative_to(base):
            raise ReviewError(403, f"{name!r} is outside the work dir")
        found = target.is_file()
    except (OSError, ValueError, RuntimeError):  # a name too long for the file system, a loop
        found = False
    if not found:
        raise ReviewError(404, f"no file {name!r} in the work dir")
    return target
