"""A client wrapper that asks for answers meeting a JSON schema (used for grounding requests)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from crf_compiler.llm.base import LlmClient, LlmReply, LlmRequest, canonical_json


class SchemaClient:
    """Adds `schema` to every request that carries no grammar, then asks `inner`.

    The grounder builds plain chat requests; wrapping its client here constrains its answers
    (where the server can) without the grounder knowing about server dialects. Wrap outside a
    RecordingClient or ReplayClient so the recorded key includes the schema.
    """

    def __init__(self, inner: LlmClient, schema: dict[str, Any]) -> None:
        self.inner = inner
        self.schema = canonical_json(schema)
        self.name = inner.name

    def complete(self, request: LlmRequest) -> LlmReply:
        """Ask the wrapped client with the schema attached (a request's own schema wins)."""
        if request.grammar is None and request.json_schema is None:
            request = replace(request, json_schema=self.schema)
        return self.inner.complete(request)

    def close(self) -> None:
        """Close the wrapped client, if it holds connections."""
        close = getattr(self.inner, "close", None)
        if callable(close):
            close()
