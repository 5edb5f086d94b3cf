"""LLM clients (OpenAI-compatible HTTP, local transformers, record/replay) behind one protocol."""

from crf_compiler.llm.base import (
    ChatMessage,
    GenerationGrammar,
    LlmBadResponse,
    LlmClient,
    LlmConfigError,
    LlmError,
    LlmHttpError,
    LlmReply,
    LlmRequest,
    LlmTimeout,
    LlmUnavailable,
    ReplayMismatch,
    Usage,
    make_request,
)
from crf_compiler.llm.grammar import generation_grammar, in_generation_language

__all__ = [
    "ChatMessage",
    "GenerationGrammar",
    "LlmBadResponse",
    "LlmClient",
    "LlmConfigError",
    "LlmError",
    "LlmHttpError",
    "LlmReply",
    "LlmRequest",
    "LlmTimeout",
    "LlmUnavailable",
    "ReplayMismatch",
    "Usage",
    "generation_grammar",
    "in_generation_language",
    "make_request",
]
