"""`crf fmt`: rewrite mission files in canonical form (`--check` only reports).

A file is only rewritten when its formatted text parses back to the same program (spans
aside): a formatter bug must never cost the user their mission. The write goes through a
temporary file in the same folder, so an interrupted run leaves the old file whole."""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import click

from crf_compiler.cli import EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE
from dsl import format_program, parse
from dsl.ast import strip_spans
from dsl.diagnostics import render_human
from dsl.source import SourceError, read_source


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--check", "check_only", is_flag=True, help="Report files that would change; write nothing."
)
def fmt(files: tuple[Path, ...], check_only: bool) -> None:
    """Rewrite mission files in canonical form."""
    # Every file is handled; the exit code is the worst one (0 < 1 problems < 2 errors).
    sys.exit(max(_fmt_file(path, check_only) for path in files))


def _fmt_file(path: Path, check_only: bool) -> int:
    try:
        text = read_source(path)
    except SourceError as exc:
        click.echo(f"error: cannot read {path}: {exc}", err=True)
        return EXIT_PROBLEMS  # the input has a problem, as for a scene or KB file
    result = parse(text, str(path))
    if result.program is None:
        for d in result.diagnostics:
            click.echo(render_human(d, text), err=True)
        return EXIT_PROBLEMS
    formatted = _checked_format(result.program, path)
    if formatted is None:
        return EXIT_USAGE
    if formatted == text:
        return EXIT_OK
    if check_only:
        click.echo(f"would reformat {path}")
        return EXIT_PROBLEMS
    try:
        _replace(path, formatted)
    except OSError as exc:
        click.echo(f"error: cannot write {path}: {exc.strerror or exc}", err=True)
        return EXIT_USAGE
    click.echo(f"reformatted {path}")
    return EXIT_OK


def _checked_format(program, path: Path) -> str | None:
    """The canonical text, or None (said in one line) when it would not read back the same."""
    try:
        formatted = format_program(program)
    except (ValueError, TypeError) as exc:
        click.echo(f"error: internal: cannot format {path} ({exc}); file left untouched", err=True)
        return None
    again = parse(formatted, str(path))
    if again.program is None or strip_spans(again.program) != strip_spans(program):
        click.echo(
            f"error: internal: the formatted text of {path} does not parse back to the "
            "same program; file left untouched",
            err=True,
        )
        return None
    return formatted


def _replace(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        shutil.copymode(path, tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
