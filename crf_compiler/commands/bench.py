"""`crf bench`: benchmarks that print figures (medians over repeats)."""

from __future__ import annotations

import json

import click


@click.group()
def bench() -> None:
    """Benchmarks: parser and verifier speed, the paper's mission experiment, fault injection."""


@bench.command("parse")
@click.option("--repeats", type=click.IntRange(min=1), default=5, show_default=True)
@click.option("--format", "fmt", type=click.Choice(["human", "json"]), default="human")
def parse_cmd(repeats: int, fmt: str) -> None:
    """Parse the example missions and a generated 1,000-task program."""
    from crf_compiler.bench.parse_speed import run

    r = run(repeats)
    if fmt == "json":
        click.echo(json.dumps(r, indent=2))
        return
    click.echo(f"examples: {r['examples']} files, {r['examples_total_ms']} ms "
               f"({r['per_example_ms']} ms each, median of {repeats})")
    click.echo(f"1,000-task program ({r['big_lines']} lines): parse {r['big_parse_ms']} ms "
               f"({r['big_lines_per_s']} lines/s), format {r['big_format_ms']} ms")


def _usage_error(message: str) -> None:
    from crf_compiler.cli import EXIT_USAGE

    click.echo(f"error: {message}", err=True)
    raise SystemExit(EXIT_USAGE)


@bench.command("mission")
@click.option("--scenes", type=click.IntRange(min=1), default=10, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True, help="Scene i is seed + i.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
@click.option(
    "--backend", type=click.Choice(["tactics", "openai", "hf"]), default="tactics", show_default=True
)
@click.option("--model", help="Model name (openai) or model directory (hf).")
@click.option("--base-url", help="OpenAI-compatible endpoint (openai backend).")
@click.option(
    "--configs",
    help="Comma-separated: no-feedback,full,unverified,direct (default: all that apply).",
)
@click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True)
@click.option("--format", "fmt", type=click.Choice(["human", "json"]), default="human")
def mission_cmd(scenes, seed, out_dir, backend, model, base_url, configs, workers, fmt) -> None:
    """The unified mission over generated scenes, per configuration (the paper's Table 1)."""
    import logging

    from crf_compiler.backends import BackendError, BackendOptions
    from crf_compiler.bench.mission import BenchError
    from crf_compiler.bench.runner import run_mission_bench

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    opts = BackendOptions(backend, model, base_url)
    try:
        doc = run_mission_bench(
            out_dir, scenes=scenes, seed=seed, backend=opts, configs=configs, workers=workers,
            show_progress=fmt == "human",
        )
    except (BenchError, BackendError) as exc:
        _usage_error(str(exc))
    for msg in doc["skipped"]:
        click.echo(msg, err=True)
    if fmt == "json":
        click.echo(json.dumps({k: v for k, v in doc.items() if k != "runs"}, indent=1))
        return
    from pathlib import Path

    click.echo((Path(out_dir) / "table.md").read_text(encoding="utf-8"))
    click.echo(f"{scenes} scenes in {doc['wall_s']} s with {workers} worker(s); wrote "
               + ", ".join(doc["files"]))
