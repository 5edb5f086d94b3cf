"""A client for any OpenAI-compatible chat completions endpoint (vLLM, llama.cpp, Ollama, hosted)."""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable
from dataclasses import replace
from email.utils import parsedate_to_datetime
from typing import Any

import httpx

from crf_compiler.llm.base import (
    LlmBadResponse,
    LlmConfigError,
    LlmError,
    LlmHttpError,
    LlmReply,
    LlmRequest,
    LlmTimeout,
    LlmUnavailable,
    Usage,
)

log = logging.getLogger(__name__)

GRAMMAR_MODES = ("none", "json", "vllm", "llamacpp")
API_KEY_ENV = "CRF_API_KEY"
RETRYABLE_STATUS = frozenset({408, 409, 425, 429, 500, 502, 503, 504})
# A server may ask for any wait in Retry-After; beyond this we wait this long and try anyway,
# so a misconfigured proxy cannot stall planning for hours.
RETRY_AFTER_CAP_S = 60.0


class OpenAIClient:
    """Chat completions over HTTP with retries, typed errors and optional grammar constraints.

    `grammar_mode` says what constraints the server takes:
      `vllm`      the generation grammar as EBNF (the GBNF twin) in `structured_outputs.grammar`,
                  a JSON schema as `response_format` (json_schema). The EBNF form goes straight
                  to vLLM's default xgrammar backend: vLLM converts Lark text with its own
                  limited converter, which our Lark grammar (regex terminals, `~` ranges) fails.
      `llamacpp`  the GBNF twin as `grammar`, a JSON schema as `json_schema`.
      `json`      only JSON schemas, as `response_format` (hosted OpenAI, Ollama); no grammar.
      `none`      nothing: the caller parses and repairs.
    Retryable failures are retried with exponential backoff, or after the server's
    Retry-After (seconds or an HTTP date, capped at `retry_after_cap_s`). `progress(stage,
    detail)`, when given, hears each wait before a retry. The API key comes only from the
    CRF_API_KEY environment variable and is never logged.
    """

    name = "openai"

    def __init__(
        self,
        base_url: str,
        model: str,
        *,
        grammar_mode: str = "none",
        timeout_s: float = 120.0,
        max_retries: int = 3,
        backoff_s: float = 1.0,
        retry_after_cap_s: float = RETRY_AFTER_CAP_S,
        sleep: Callable[[float], None] = time.sleep,
        clock: Callable[[], float] = time.perf_counter,
        transport: httpx.BaseTransport | None = None,
        progress: Callable[[str, str], None] | None = None,
    ) -> None:
        if grammar_mode not in GRAMMAR_MODES:
            raise LlmConfigError(f"grammar_mode {grammar_mode!r} is not one of {GRAMMAR_MODES}")
        if not base_url.startswith(("http://", "https://")):
            raise LlmConfigError(f"base URL {base_url!r} must start with http:// or https://")
        if not model:
            raise LlmConfigError("the openai backend needs a model name (--model)")
        if max_retries < 0 or backoff_s < 0 or timeout_s <= 0:
            raise LlmConfigError("max_retries and backoff_s must be >= 0 and timeout_s > 0")
        self.base_url = base_url.rstrip("/")
        self.model = model
        self.grammar_mode = grammar_mode
        self.timeout_s = timeout_s
        self.max_retries = max_retries
        self.backoff_s = backoff_s
        self.retry_after_cap_s = max(0.0, retry_after_cap_s)
        self.progress = progress
        self._sleep = sleep
        self._clock = clock
        self._api_key = os.environ.get(API_KEY_ENV) or None
        self._http = httpx.Client(timeout=timeout_s, transport=transport)

    def __repr__(self) -> str:
        key = "set" if self._api_key else "unset"
        return (
            f"OpenAIClient(base_url={self.base_url!r}, model={self.model!r}, "
            f"grammar_mode={self.grammar_mode!r}, api_key={key})"
        )

    @property
    def url(self) -> str:
        """The chat completions endpoint."""
        return f"{self.base_url}/chat/completions"

    def close(self) -> None:
        """Release the HTTP connection pool."""
        self._http.close()

    def body(self, request: LlmRequest) -> dict[str, Any]:
        """The JSON body sent for `request` (grammar placed per `grammar_mode`)."""
        body: dict[str, Any] = {
            "model": self.model,
            "messages": [m.to_json() for m in request.messages],
            "max_tokens": request.max_tokens,
            "temperature": request.temperature,
        }
        if request.seed is not None:
            body["seed"] = request.seed
        if request.grammar is not None and self.grammar_mode == "vllm":
            body["structured_outputs"] = {"grammar": request.grammar.gbnf}
        elif request.grammar is not None and self.grammar_mode == "llamacpp":
            body["grammar"] = request.grammar.gbnf
        if request.json_schema is not None and self.grammar_mode in ("vllm", "json"):
            body["response_format"] = {
                "type": "json_schema",
                "json_schema": {
                    "name": "answer",
                    "schema": json.loads(request.json_schema),
                    "strict": True,
                },
            }
        elif request.json_schema is not None and self.grammar_mode == "llamacpp":
            body["json_schema"] = json.loads(request.json_schema)
        return body

    def is_constrained(self, request: LlmRequest) -> bool:
        """Whether `body(request)` carries a constraint the server enforces."""
        if request.grammar is not None and self.grammar_mode in ("vllm", "llamacpp"):
            return True
        return request.json_schema is not None and self.grammar_mode != "none"

    def complete(self, request: LlmRequest) -> LlmReply:
        """Send one request, retrying transient failures with exponential backoff."""
        body = self.body(request)
        constrained = self.is_constrained(request)
        last: LlmError | None = None
        for attempt in range(self.max_retries + 1):
            if attempt:
                delay = self._delay(attempt, last)
                log.info("retrying %s in %.1f s after: %s", self.url, delay, last)
                self._say(
                    "retry",
                    f"attempt {attempt + 1} of {self.max_retries + 1} in {delay:.1f} s "
                    f"after: {_snippet(str(last), 120)}",
                )
                self._sleep(delay)
            start = self._clock()
            try:
                data = self._post(body)
                reply = _parse_completion(data, self.model, self.url)
            except (LlmUnavailable, LlmTimeout, LlmBadResponse) as exc:
                last = exc
                continue
            except LlmHttpError as exc:
                if exc.status not in RETRYABLE_STATUS:
                    raise
                last = exc
                continue
            latency = self._clock() - start
            return _with(reply, latency_s=latency, attempts=attempt + 1, constrained=constrained)
        assert last is not None
        raise _gave_up(last, self.max_retries + 1)

    def _delay(self, attempt: int, last: LlmError | None) -> float:
        """The server's Retry-After when it gave one (capped), else exponential backoff."""
        asked = getattr(last, "retry_after_s", None)
        if asked is not None:
            return min(asked, self.retry_after_cap_s)
        return self.backoff_s * 2 ** (attempt - 1)

    def _say(self, stage: str, detail: str) -> None:
        if self.progress is None:
            return
        try:
            self.progress(stage, detail)
        except Exception:  # noqa: BLE001 - reporting must never break a request
            log.debug("progress callback failed", exc_info=True)

    def _post(self, body: dict[str, Any]) -> Any:
        headers = {"Content-Type": "application/json"}
        if self._api_key:
            headers["Authorization"] = f"Bearer {self._api_key}"
        try:
            resp = self._http.post(self.url, json=body, headers=headers)
        except httpx.TimeoutException as exc:
            raise LlmTimeout(f"{self.url} did not answer within {self.timeout_s:g} s") from exc
        except httpx.TransportError as exc:
            raise LlmUnavailable(f"cannot reach {self.url}: {type(exc).__name__}") from exc
        if resp.status_code >= 400:
            raise LlmHttpError(
                f"{self.url} answered HTTP {resp.status_code}: {_snippet(resp.text)}",
                resp.status_code,
                retry_after(resp.headers.get("Retry-After")),
            )
        try:
            return resp.json()
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise LlmBadResponse(
                f"{self.url} answered with something that is not JSON: {_snippet(resp.text)}"
            ) from exc


def _parse_completion(data: Any, model: str, url: str) -> LlmReply:
    """Read a chat completion document; anything else is an LlmBadResponse naming the field."""
    if not isinstance(data, dict):
        raise LlmBadResponse(f"{url}: expected a JSON object, got {type(data).__name__}")
    if "error" in data and "choices" not in data:
        raise LlmBadResponse(f"{url}: server reported an error: {_snippet(str(data['error']))}")
    choices = data.get("choices")
    if not isinstance(choices, list) or not choices:
        raise LlmBadResponse(f"{url}: `choices` missing or empty in the answer")
    first = choices[0]
    message = first.get("message") if isinstance(first, dict) else None
    content = message.get("content") if isinstance(message, dict) else None
    if not isinstance(content, str):
        raise LlmBadResponse(f"{url}: `choices[0].message.content` is not a string")
    usage = data.get("usage") if isinstance(data.get("usage"), dict) else {}
    return LlmReply(
        text=content,
        model=str(data.get("model") or model),
        usage=Usage(
            _int_or_none(usage.get("prompt_tokens")), _int_or_none(usage.get("completion_tokens"))
        ),
        finish_reason=first.get("finish_reason"),
    )


def retry_after(value: str | None, now: float | None = None) -> float | None:
    """Seconds to wait from a Retry-After header: delay-seconds or an HTTP date (RFC 9110);
    None when absent or unreadable. A date in the past means 0."""
    if value is None or not value.strip():
        return None
    text = value.strip()
    try:
        seconds = float(text)
    except ValueError:
        try:
            when = parsedate_to_datetime(text)
        except (TypeError, ValueError, IndexError):
            return None
        if when is None or when.tzinfo is None:
            return None
        seconds = when.timestamp() - (time.time() if now is None else now)
    if seconds != seconds:  # NaN
        return None
    return max(0.0, seconds)


def _int_or_none(value: Any) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _snippet(text: str, limit: int = 200) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit] + "..."


def _with(reply: LlmReply, **changes: Any) -> LlmReply:
    return replace(reply, **changes)


def _gave_up(exc: LlmError, attempts: int) -> LlmError:
    """The last error again, saying how many attempts were made."""
    message = f"{exc} (gave up after {attempts} attempts)"
    if isinstance(exc, LlmHttpError):
        return LlmHttpError(message, exc.status, exc.retry_after_s)
    return type(exc)(message)
