"""Planner backends built from command-line options: tactics, openai, hf; recorded or replayed."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from crf_compiler.grounding.intent import PRIORITIES, TASK_TYPES
from crf_compiler.grounding.llm_grounder import LlmGrounder
from crf_compiler.grounding.rules import RulesGrounder
from crf_compiler.llm import LlmClient
from crf_compiler.llm.hf_client import HfClient  # torch is imported only when a model loads
from crf_compiler.llm.openai_client import GRAMMAR_MODES, OpenAIClient
from crf_compiler.llm.replay import RecordingClient, ReplayClient
from crf_compiler.llm.schema import SchemaClient
from crf_compiler.planning.llm_backend import LlmPlanner
from crf_compiler.planning.tactics import Policy, TacticsPlanner

log = logging.getLogger(__name__)

BACKENDS = ("tactics", "openai", "hf")
GROUNDERS = ("auto", "rules", "llm")
DEFAULT_TIMEOUT_S = 120.0
MAX_TIMEOUT_S = 86400.0  # a day: more is no timeout, and a socket refuses inf or 1e300
DEFAULT_MAX_TOKENS = 2048  # the program's budget: a 3-UAV unified mission is ~700 tokens
Progress = Callable[[str, str], None]


class BackendError(ValueError):
    """The backend options do not fit together; the message names the option."""


@dataclass(frozen=True, slots=True)
class BackendOptions:
    """What `crf plan` and the benchmarks say about the planner (defaults: offline tactics)."""

    name: str = "tactics"
    model: str | None = None  # openai: the model name; hf: the model directory
    base_url: str | None = None
    grammar_mode: str = "none"  # openai: none | vllm | llamacpp
    record: str | Path | None = None
    replay: str | Path | None = None
    use_kb: bool = True
    grounder: str = "auto"  # auto: llm for LLM backends, rules for tactics
    timeout_s: float = DEFAULT_TIMEOUT_S  # per request attempt
    seed: int = 0
    max_tokens: int = DEFAULT_MAX_TOKENS  # generate and repair answers (the program)
    max_retries: int = 3
    # tactics: offer the coordinated map-and-search form (Policy.coordinated_search); None
    # keeps the Policy's default
    coordinated_search: bool | None = None
    fleet_tiers: bool = False  # tactics: also the tier forms (Policy.fleet_tiers)


@dataclass
class Backend:
    """A planner, the grounder that goes with it, and the LLM client (None for tactics)."""

    planner: Any
    grounder: Any
    client: LlmClient | None = None

    def close(self) -> None:
        """Release the client's connections, if it holds any."""
        inner = getattr(self.client, "inner", self.client)
        close = getattr(inner, "close", None)
        if callable(close):
            close()


def check_options(opts: BackendOptions) -> None:
    """Raise BackendError naming the first option that does not fit."""
    if opts.name not in BACKENDS:
        raise BackendError(f"--backend {opts.name!r}: expected one of {', '.join(BACKENDS)}")
    if opts.grounder not in GROUNDERS:
        raise BackendError(f"--grounder {opts.grounder!r}: expected one of {', '.join(GROUNDERS)}")
    if opts.grammar_mode not in GRAMMAR_MODES:
        raise BackendError(f"--grammar-mode {opts.grammar_mode!r}: expected one of {GRAMMAR_MODES}")
    if opts.record and opts.replay:
        raise BackendError("give --record or --replay, not both")
    if not 0 < opts.timeout_s <= MAX_TIMEOUT_S:  # NaN too; a socket refuses inf or 1e300
        raise BackendError(
            f"--timeout {opts.timeout_s}: expected a number of seconds > 0 and at most "
            f"{MAX_TIMEOUT_S:g} (a day)"
        )
    if opts.max_tokens < 1:
        raise BackendError(f"--max-tokens {opts.max_tokens}: expected at least 1")
    if opts.max_retries < 0:
        raise BackendError(f"retries {opts.max_retries}: expected 0 or more")
    if opts.name == "tactics":
        _check_tactics(opts)
        return
    _check_no_tactics_options(opts)
    if opts.replay is None:
        _check_live(opts)


def _check_tactics(opts: BackendOptions) -> None:
    for flag, value in (
        ("--no-kb", not opts.use_kb),
        ("--model", opts.model),
        ("--base-url", opts.base_url),
        ("--record", opts.record),
        ("--replay", opts.replay),
        ("--grammar-mode", opts.grammar_mode != "none"),
        ("--grounder llm", opts.grounder == "llm"),
    ):
        if value:
            raise BackendError(f"{flag} needs an LLM backend (--backend openai or hf)")


def _check_no_tactics_options(opts: BackendOptions) -> None:
    flags = []
    if opts.coordinated_search is not None:
        flags.append("--coordinated/--no-coordinated")
    if opts.fleet_tiers:
        flags.append("--tiers")
    if flags:
        raise BackendError(
            f"{' and '.join(flags)} choose the tactics planner's forms; "
            f"the {opts.name} backend writes its own program"
        )


def _check_live(opts: BackendOptions) -> None:
    if not opts.model:
        what = "a model name" if opts.name == "openai" else "a model directory"
        raise BackendError(f"the {opts.name} backend needs --model ({what})")
    if opts.name == "openai" and not opts.base_url:
        raise BackendError("the openai backend needs --base-url (an OpenAI-compatible endpoint)")
    if opts.name == "hf" and opts.base_url:
        raise BackendError("--base-url is for the openai backend; hf runs a local model")
    if opts.name == "hf" and opts.grammar_mode != "none":
        raise BackendError("--grammar-mode is for the openai backend; hf always constrains")


def intent_schema() -> dict[str, Any]:
    """The JSON schema of the grounding answer (the keys the ground prompt asks for). Strict
    form: every key required, nothing else allowed, so OpenAI-style servers take it as is."""
    text = {"type": "string"}
    return {
        "type": "object",
        "properties": {
            "task_type": {"type": "string", "enum": list(TASK_TYPES)},
            "target": text,
            "priority": {"type": "string", "enum": list(PRIORITIES)},
            "constraints": {"type": "array", "items": text},
            "spatial_context": text,
        },
        "required": ["task_type", "target", "priority", "constraints", "spatial_context"],
        "additionalProperties": False,
    }


def make_client(opts: BackendOptions, progress: Progress | None = None) -> LlmClient:
    """The LLM client the options describe, wrapped for recording or replaced by a replay."""
    if opts.replay is not None:
        return ReplayClient(opts.replay)
    if opts.name == "openai":
        client: LlmClient = OpenAIClient(
            str(opts.base_url),
            str(opts.model),
            grammar_mode=opts.grammar_mode,
            timeout_s=opts.timeout_s,
            max_retries=opts.max_retries,
            progress=progress,
        )
    else:
        client = HfClient(str(opts.model))
    return RecordingClient(client, opts.record) if opts.record is not None else client


def build_backend(opts: BackendOptions, kb: Any, progress: Progress | None = None) -> Backend:
    """The planner and grounder for these options (raises BackendError or LlmConfigError).
    `progress(stage, detail)` hears each exchange with the model and each wait to retry."""
    check_options(opts)
    if opts.name == "tactics":
        policy = Policy(fleet_tiers=opts.fleet_tiers)
        if opts.coordinated_search is not None:
            policy = replace(policy, coordinated_search=opts.coordinated_search)
        return Backend(TacticsPlanner(kb, policy), RulesGrounder(kb))
    client = make_client(opts, progress)
    name = opts.name if opts.use_kb else f"{opts.name}-direct"
    planner = LlmPlanner(
        client,
        kb,
        use_kb=opts.use_kb,
        name=name,
        seed=opts.seed,
        program_max_tokens=opts.max_tokens,
        progress=progress,
    )
    if opts.grounder == "rules":
        grounder: Any = RulesGrounder(kb)
    else:  # the grounding answer is JSON: constrain it to the schema where the server can
        ground_client = SchemaClient(client, intent_schema())
        grounder = LlmGrounder(ground_client, kb, name=f"llm({opts.name})", seed=opts.seed)
    log.info("backend %s, grounder %s", planner.name, grounder.name)
    return Backend(planner, grounder, client)
