"""Builds a tiny random GPT-2 and a locally trained byte-level BPE tokenizer (no downloads)."""

from __future__ import annotations

from pathlib import Path

from tests.support.paths import EXAMPLES, LLM_DATA

SPEC_EXAMPLE = LLM_DATA / "unified_sar.crf"


def corpus_texts() -> list[str]:
    """Training text for the tokenizer: the example missions shipped with the project."""
    texts = [p.read_text(encoding="utf-8") for p in sorted(EXAMPLES.rglob("*.crf"))]
    texts.append(SPEC_EXAMPLE.read_text(encoding="utf-8"))
    return texts


def build_tiny_model(out_dir: Path, *, vocab_size: int = 400, seed: int = 0) -> Path:
    """Write a tiny GPT-2 model directory (config, weights, fast tokenizer) into `out_dir`."""
    import torch
    from tokenizers import ByteLevelBPETokenizer
    from transformers import GPT2Config, GPT2LMHeadModel, PreTrainedTokenizerFast

    bpe = ByteLevelBPETokenizer()
    bpe.train_from_iterator(
        corpus_texts(), vocab_size=vocab_size, min_frequency=1, special_tokens=["<|endoftext|>"]
    )
    tok = PreTrainedTokenizerFast(tokenizer_object=bpe._tokenizer, eos_token="<|endoftext|>")
    torch.manual_seed(seed)
    config = GPT2Config(
        vocab_size=len(tok),
        n_positions=2048,
        n_embd=32,
        n_layer=2,
        n_head=2,
        eos_token_id=tok.eos_token_id,
        bos_token_id=tok.eos_token_id,
    )
    model = GPT2LMHeadModel(config)
    out_dir.mkdir(parents=True, exist_ok=True)
    model.save_pretrained(out_dir)
    tok.save_pretrained(out_dir)
    return out_dir
