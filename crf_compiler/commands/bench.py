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
