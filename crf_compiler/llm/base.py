"""The contract every LLM client meets: messages in, a reply with token counts and latency out."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol, runtime_checkable

ROLES = ("system", "user", "assistant")


class LlmError(Exception):
    """Any failure of an LLM exchange; the message says what failed and where."""


class LlmUnavailable(LlmError):
    """The server cannot be reached (connection refused, DNS, reset)."""


class LlmTimeout(LlmError):
    """The server did not answer within the client's timeout."""


class LlmHttpError(LlmError):
    """The server answered with an HTTP error status."""

    def __init__(self, message: str, status: int, retry_after_s: float | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.retry_after_s = retry_after_s  # the server's Retry-After, in seconds, if it gave one


class LlmBadResponse(LlmError):
    """The server answered, but not with a chat completion we can read."""


class LlmConfigError(LlmError):
    """The client is configured wrongly (bad option, missing model directory, ...)."""


class ReplayMismatch(LlmError):
    """A replayed run asked for an exchange that was not recorded."""


@dataclass(frozen=True, slots=True)
class ChatMessage:
    """One chat turn."""

    role: str
    content: str

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise LlmConfigError(f"chat message role {self.role!r} is not one of {ROLES}")
        if not isinstance(self.content, str):
            raise LlmConfigError(f"chat message content must be a string, got {self.content!r}")

    def to_json(self) -> dict[str, str]:
        return {"role": self.role, "content": self.content}


@dataclass(frozen=True, slots=True)
class GenerationGrammar:
    """The generation grammar in the two dialects servers take: Lark and GBNF."""

    lark: str
    gbnf: str

    def digest(self) -> str:
        """A short stable hash of both texts (recorded with every exchange)."""
        h = hashlib.sha256(self.lark.encode() + b"\0" + self.gbnf.encode())
        return "sha256:" + h.hexdigest()[:16]


@dataclass(frozen=True, slots=True)
class Usage:
    """Token counts of one exchange (None where the server did not say)."""

    prompt_tokens: int | None = None
    completion_tokens: int | None = None

    @property
    def total_tokens(self) -> int | None:
        if self.prompt_tokens is None or self.completion_tokens is None:
            return None
        return self.prompt_tokens + self.completion_tokens


@dataclass(frozen=True, slots=True)
class LlmReply:
    """What one call returned: the text, why it stopped, token counts and latency."""

    text: str
    model: str
    usage: Usage = field(default_factory=Usage)
    latency_s: float = 0.0
    finish_reason: str | None = None
    attempts: int = 1
    constrained: bool = False

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["latency_s"] = round(self.latency_s, 4)
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> LlmReply:
        """Rebuild a reply from `to_json` output."""
        usage = data.get("usage") or {}
        return cls(
            text=str(data["text"]),
            model=str(data.get("model", "")),
            usage=Usage(usage.get("prompt_tokens"), usage.get("completion_tokens")),
            latency_s=float(data.get("latency_s", 0.0)),
            finish_reason=data.get("finish_reason"),
            attempts=int(data.get("attempts", 1)),
            constrained=bool(data.get("constrained", False)),
        )


@dataclass(frozen=True, slots=True)
class LlmRequest:
    """One call's inputs, in a form that can be hashed, recorded and replayed."""

    messages: tuple[ChatMessage, ...]
    grammar: GenerationGrammar | None = None
    max_tokens: int = 1024
    temperature: float = 0.0
    seed: int | None = 0
    # A JSON schema the answer must meet (grounding); canonical JSON text, so the request
    # stays hashable. Constrained where the server can (see OpenAIClient.body).
    json_schema: str | None = None

    def key(self) -> str:
        """A stable hash of everything that determines the answer."""
        return "sha256:" + hashlib.sha256(canonical_json(self.to_json()).encode()).hexdigest()

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "messages": [m.to_json() for m in self.messages],
            "grammar": self.grammar.digest() if self.grammar else None,
            "max_tokens": self.max_tokens,
            "temperature": self.temperature,
            "seed": self.seed,
        }
        if self.json_schema is not None:  # only when set: earlier recordings keep their keys
            out["json_schema"] = self.json_schema
        return out


@runtime_checkable
class LlmClient(Protocol):
    """A chat model. `grammar`, when given, constrains the answer where the backend can."""

    name: str

    def complete(self, request: LlmRequest) -> LlmReply:
        """Answer one request or raise an `LlmError`."""
        ...


def canonical_json(data: Any) -> str:
    """JSON with sorted keys and no spaces: the same bytes for the same value."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def make_request(
    messages: list[tuple[str, str]] | list[ChatMessage],
    *,
    grammar: GenerationGrammar | None = None,
    max_tokens: int = 1024,
    temperature: float = 0.0,
    seed: int | None = 0,
    json_schema: dict | str | None = None,
) -> LlmRequest:
    """Build a request from (role, content) pairs or ChatMessages, checking the options."""
    msgs = tuple(m if isinstance(m, ChatMessage) else ChatMessage(*m) for m in messages)
    if not msgs:
        raise LlmConfigError("an LLM request needs at least one message")
    if max_tokens < 1:
        raise LlmConfigError(f"max_tokens must be at least 1, got {max_tokens}")
    if temperature < 0:
        raise LlmConfigError(f"temperature must be >= 0, got {temperature}")
    if isinstance(json_schema, dict):
        json_schema = canonical_json(json_schema)
    return LlmRequest(msgs, grammar, max_tokens, float(temperature), seed, json_schema)
