"""`crf explain CODE`: what a diagnostic code means, why it matters, an example and its fix."""

from __future__ import annotations

import sys

import click

from crf_compiler.cli import EXIT_OK, EXIT_USAGE
from dsl.codes import CODES
from dsl.codes import explain as explain_code


@click.command()
@click.argument("code", required=False)
@click.option("--all", "show_all", is_flag=True, help="List every code.")
def explain(code: str | None, show_all: bool) -> None:
    """Explain a diagnostic code (e.g. CRF-E401 or E401)."""
    if show_all or code is None:
        for info in CODES.values():
            click.echo(f"{info.code}  {info.severity:<7}  {info.title}")
        sys.exit(EXIT_OK)
    text = explain_code(code)
    if text is None:
        click.echo(f"unknown code {code!r}; `crf explain --all` lists them", err=True)
        sys.exit(EXIT_USAGE)
    click.echo(text)
