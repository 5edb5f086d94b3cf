"""`crf audit verify DIR`: check a review work dir's audit chain (0 ok, 1 broken)."""

from __future__ import annotations

import json
from pathlib import Path

import click

EXIT_OK, EXIT_BROKEN, EXIT_USAGE = 0, 1, 2


@click.group("audit")
def audit() -> None:
    """The review audit log."""


@audit.command("verify")
@click.argument("workdir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--format", "fmt", default="human", type=click.Choice(["human", "json"]))
def verify(workdir: Path, fmt: str) -> None:
    """Check every entry of WORKDIR/audit.jsonl: its hash, and the previous entry's hash."""
    from crf_compiler.review.audit import FILENAME, verify_chain

    path = workdir / FILENAME
    if not path.is_file():
        click.echo(f"error: {path}: no audit log there", err=True)
        raise click.exceptions.Exit(EXIT_USAGE)
    try:
        rep = verify_chain(path)
    except (OSError, UnicodeDecodeError) as exc:
        click.echo(f"error: {path}: cannot read: {exc}", err=True)
        raise click.exceptions.Exit(EXIT_USAGE) from None
    if fmt == "json":
        doc = {"ok": rep.ok, "entries": rep.entries, "line": rep.line, "message": rep.message}
        click.echo(json.dumps(doc))
    elif rep.ok:
        click.echo(f"{path}: chain ok, {rep.entries} entries")
    else:
        click.echo(
            f"{path}:{rep.line}: broken chain: {rep.message} "
            f"({rep.entries} entries before it are intact)"
        )
    raise click.exceptions.Exit(EXIT_OK if rep.ok else EXIT_BROKEN)
