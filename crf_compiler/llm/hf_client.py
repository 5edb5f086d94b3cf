"""A local transformers model, decoding constrained by the generation grammar through llguidance."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from crf_compiler.llm.base import LlmConfigError, LlmError, LlmReply, LlmRequest, Usage

log = logging.getLogger(__name__)


def _import_stack() -> tuple[Any, Any, Any, Any]:
    """torch, transformers, llguidance and numpy, or a clear error naming the extra."""
    try:
        import llguidance
        import llguidance.hf
        import numpy
        import torch
        import transformers
    except ImportError as exc:
        raise LlmConfigError(
            f"the hf backend needs the optional package {exc.name!r}: pip install 'crf[llm]'"
        ) from exc
    return torch, transformers, llguidance, numpy


class HfClient:
    """Greedy (temperature 0) or seeded sampling from a local causal LM directory.

    With a grammar (or a JSON schema) in the request, every step masks the logits with llguidance's token
    bitmask for the Lark generation grammar, so the answer is a sentence of that grammar
    unless the token budget runs out first (finish_reason "length").
    """

    name = "hf"

    def __init__(
        self,
        model_dir: str | Path,
        *,
        clock: Callable[[], float] = time.perf_counter,
        threads: int | None = None,
    ) -> None:
        path = Path(model_dir)
        if not (path / "config.json").is_file():
            raise LlmConfigError(f"hf model directory {path} has no config.json")
        torch, transformers, llguidance, np = _import_stack()
        if threads:
            torch.set_num_threads(threads)
        self._torch, self._llg, self._np = torch, llguidance, np
        self.model_dir = path
        self.tokenizer = transformers.AutoTokenizer.from_pretrained(path, local_files_only=True)
        if not getattr(self.tokenizer, "is_fast", False):
            raise LlmConfigError(f"{path}: grammar-constrained decoding needs a fast tokenizer")
        self.model = transformers.AutoModelForCausalLM.from_pretrained(path, local_files_only=True)
        self.model.eval()
        self.n_vocab = int(self.model.config.vocab_size)
        self.eos_id = self.tokenizer.eos_token_id
        if self.eos_id is None:
            raise LlmConfigError(f"{path}: the tokenizer has no end-of-sequence token")
        self._ll_tokenizer = llguidance.hf.from_tokenizer(self.tokenizer, n_vocab=self.n_vocab)
        self._grammars: dict[str, str] = {}
        self._clock = clock

    def prompt_text(self, request: LlmRequest) -> str:
        """The prompt as the model sees it: its chat template, else plain role-tagged turns."""
        msgs = [m.to_json() for m in request.messages]
        if getattr(self.tokenizer, "chat_template", None):
            return self.tokenizer.apply_chat_template(
                msgs, tokenize=False, add_generation_prompt=True
            )
        turns = [f"{m['role']}:\n{m['content']}\n" for m in msgs]
        return "".join(turns) + "assistant:\n"

    def complete(self, request: LlmRequest) -> LlmReply:
        """Generate one answer (constrained when the request carries a grammar)."""
        start = self._clock()
        prompt_ids = self.tokenizer(self.prompt_text(request))["input_ids"]
        limit = getattr(self.model.config, "n_positions", None) or getattr(
            self.model.config, "max_position_embeddings", 1 << 30
        )
        if len(prompt_ids) + request.max_tokens > limit:
            keep = limit - request.max_tokens
            if keep < 1:
                raise LlmConfigError(f"max_tokens {request.max_tokens} exceeds the context {limit}")
            log.warning("prompt of %d tokens cut to its last %d", len(prompt_ids), keep)
            prompt_ids = prompt_ids[-keep:]
        matcher = self._matcher(request)
        out_ids, finish = self._decode(prompt_ids, request, matcher)
        text = self.tokenizer.decode(out_ids, skip_special_tokens=True)
        return LlmReply(
            text=text,
            model=str(self.model_dir.name),
            usage=Usage(len(prompt_ids), len(out_ids)),
            latency_s=self._clock() - start,
            finish_reason=finish,
            constrained=matcher is not None,
        )

    def _matcher(self, request: LlmRequest) -> Any:
        """The llguidance matcher for the request's grammar, else its JSON schema, else None."""
        if request.grammar is not None:
            key, kind, text = request.grammar.digest(), "lark", request.grammar.lark
        elif request.json_schema is not None:
            key, kind, text = request.json_schema, "json_schema", request.json_schema
        else:
            return None
        if key not in self._grammars:
            self._grammars[key] = self._llg.grammar_from(kind, text)
        matcher = self._llg.LLMatcher(self._ll_tokenizer, self._grammars[key], log_level=0)
        if matcher.is_error():
            raise LlmConfigError(
                f"generation grammar rejected by llguidance: {matcher.get_error()}"
            )
        return matcher

    def _decode(
        self, prompt_ids: list[int], request: LlmRequest, matcher: Any
    ) -> tuple[list[int], str]:
        torch = self._torch
        gen = torch.Generator().manual_seed(request.seed or 0)
        inputs = torch.tensor([prompt_ids], dtype=torch.long)
        cache, out = None, []
        with torch.no_grad():
            for _ in range(request.max_tokens):
                result = self.model(input_ids=inputs, cache=cache, use_cache=True)
                cache = result.cache
                logits = result.logits[0, -1, : self.n_vocab].float()
                if matcher is not None:
                    logits = self._mask(logits, matcher)
                token = self._pick(logits, request.temperature, gen)
                if token == self.eos_id:
                    return out, "stop"
                if matcher is not None and not matcher.consume_token(token):
                    raise LlmError(f"llguidance refused token {token}: {matcher.get_error()}")
                out.append(token)
                if matcher is not None and matcher.is_stopped():
                    return out, "stop"
                inputs = torch.tensor([[token]], dtype=torch.long)
        return out, "length"

    def _mask(self, logits: Any, matcher: Any) -> Any:
        """Set every token the grammar forbids next to -inf (bitmask unpacked with numpy)."""
        np = self._np
        bits = np.unpackbits(
            np.frombuffer(matcher.compute_bitmask(), dtype=np.uint8), bitorder="little"
        )
        allowed = self._torch.from_numpy(bits[: self.n_vocab].astype(bool))
        if not bool(allowed.any()):
            raise LlmError(f"the grammar allows no token here: {matcher.get_error() or 'dead end'}")
        return logits.masked_fill(~allowed, float("-inf"))

    def _pick(self, logits: Any, temperature: float, gen: Any) -> int:
        if temperature <= 0:
            return int(self._torch.argmax(logits))
        probs = self._torch.softmax(logits / temperature, dim=-1)
        return int(self._torch.multinomial(probs, 1, generator=gen))
