"""`crf fmt`: rewrite mission files in canonical form (`--check` only reports)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from crf_compiler.cli import EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE
from dsl import format_program, parse
from dsl.diagnostics import render_human


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--check", "check_only", is_flag=True, help="Report files that would change; write nothing.")
def fmt(files: tuple[Path, ...], check_only: bool) -> None:
    """Rewrite mission files in canonical form."""
    status = EXIT_OK
    for path in files:
        try:
            text = path.read_text()
        except OSError as exc:
            click.echo(f"{path}: cannot read: {exc.strerror}", err=True)
            sys.exit(EXIT_USAGE)
        result = parse(text, str(path))
        if result.program is None:
            for d in result.diagnostics:
                click.echo(render_human(d, text), err=True)
            status = EXIT_PROBLEMS
            continue
        formatted = format_program(result.program)
        if formatted == text:
            continue
        if check_only:
            click.echo(f"would reformat {path}")
            status = EXIT_PROBLEMS
        else:
            path.write_text(formatted)
            click.echo(f"reformatted {path}")
    sys.exit(status)
