"""The planner backend options every planning command takes (`plan`, `run`, `review`,
`bench mission`), as one click decorator, and the `-q/--quiet` flag for progress output.

The decorated command receives one `backend_opts` dict (keys: name, model, base_url,
grammar_mode, timeout_s, max_tokens) instead of six arguments; `backend_options_from` turns it
into a `BackendOptions` with whatever else the command knows (record, replay, grounder ...).
"""

from __future__ import annotations

import functools
from typing import Any

import click

# Kept here (not imported from the factory) so `--help` never imports the LLM stack.
BACKENDS = ("tactics", "openai", "hf")
GRAMMAR_MODES = ("none", "json", "vllm", "llamacpp")
DEFAULT_TIMEOUT_S = 120.0
DEFAULT_MAX_TOKENS = 2048
_KEYS = {
    "backend": "name",
    "model": "model",
    "base_url": "base_url",
    "grammar_mode": "grammar_mode",
    "timeout_s": "timeout_s",
    "max_tokens": "max_tokens",
}

_OPTIONS = (
    click.option(
        "--backend",
        default="tactics",
        show_default=True,
        type=click.Choice(BACKENDS),
        help="The planner: the built-in offline tactics, an OpenAI-compatible server, or a "
        "local transformers model.",
    ),
    click.option("--model", help="openai: the model name; hf: the model directory."),
    click.option("--base-url", help="openai: the endpoint, e.g. http://127.0.0.1:8000/v1."),
    click.option(
        "--grammar-mode",
        default="none",
        show_default=True,
        type=click.Choice(GRAMMAR_MODES),
        help="openai: the constraints the server takes. vllm: the program grammar as EBNF "
        "(structured_outputs) and the grounding JSON schema (response_format); llamacpp: "
        "GBNF (grammar) and json_schema; json: only the JSON schema (hosted OpenAI, Ollama); "
        "none: nothing, answers are parsed and repaired.",
    ),
    click.option(
        "--timeout",
        "timeout_s",
        default=DEFAULT_TIMEOUT_S,
        show_default=True,
        type=click.FloatRange(min=0, min_open=True),
        help="openai: seconds to wait for each request attempt (3 retries follow a failure).",
    ),
    click.option(
        "--max-tokens",
        default=DEFAULT_MAX_TOKENS,
        show_default=True,
        type=click.IntRange(min=1),
        help="LLM backends: the token budget of each program (generate and repair answers).",
    ),
)


def backend_options(command: Any) -> Any:
    """Add --backend, --model, --base-url, --grammar-mode, --timeout, --max-tokens to a click
    command; it gets them as one `backend_opts` dict."""

    @functools.wraps(command)
    def wrapped(*args: Any, **kwargs: Any) -> Any:
        kwargs["backend_opts"] = {new: kwargs.pop(old) for old, new in _KEYS.items()}
        return command(*args, **kwargs)

    for option in reversed(_OPTIONS):
        wrapped = option(wrapped)
    return wrapped


def quiet_option(command: Any) -> Any:
    """`-q/--quiet`: no progress on stderr (results and errors are still printed)."""
    return click.option("-q", "--quiet", is_flag=True, help="No progress output on stderr.")(
        command
    )


def backend_options_from(backend_opts: dict[str, Any], **more: Any) -> Any:
    """A `BackendOptions` from the decorator's dict and any further fields."""
    from crf_compiler.planning.factory import BackendOptions

    return BackendOptions(**backend_opts, **more)


def build_or_exit(opts: Any, kb: Any, command: str, progress: Any = None) -> Any:
    """`build_backend`, or exit 2 with the configuration error (no traceback)."""
    from crf_compiler.cli import EXIT_USAGE
    from crf_compiler.llm import LlmError
    from crf_compiler.planning.factory import BackendError, build_backend

    try:
        return build_backend(opts, kb, progress)
    except (BackendError, LlmError) as exc:
        click.echo(f"crf {command}: {opts.name} backend: {exc}", err=True)
        raise SystemExit(EXIT_USAGE) from None
