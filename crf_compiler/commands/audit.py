"""`crf audit verify DIR`: check a review work dir's audit chain and its recorded head
(0 ok, 1 broken, 2 nothing to check). With CRF_AUDIT_KEY set, every hash must be the key's HMAC."""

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
    """Check every entry of WORKDIR/audit.jsonl (its hash, the previous entry's hash) and the
    head kept in WORKDIR/state.json and the confirmation records (nothing cut off the end)."""
    from crf_compiler.review.audit import FILENAME, KEY_ENV, audit_key, verify_chain
    from crf_compiler.review.workstate import FILENAME as STATE
    from knowledge_base.cli_support import error_document

    path = workdir / FILENAME
    if not path.is_file() and not (workdir / STATE).is_file():
        click.echo(f"error: {path}: no audit log there", err=True)
        error_document([f"{path}: no audit log there"])
        raise click.exceptions.Exit(EXIT_USAGE)
    rep = verify_chain(path, audit_key())
    if fmt == "json":
        click.echo(json.dumps(rep.to_json()))
    elif rep.ok:
        keyed = (
            "keyed (HMAC-SHA256)"
            if rep.keyed
            else f"unkeyed: whoever can write the file can rewrite the chain (set {KEY_ENV})"
        )
        head = ", the head matches state.json" if rep.entries else ""
        click.echo(f"{path}: chain ok, {rep.entries} entries{head}; {keyed}")
    elif rep.line:
        click.echo(
            f"{path}:{rep.line}: broken chain: {rep.message} "
            f"(the {rep.line - 1} entries before it hold)"
        )
    else:
        click.echo(f"{path}: broken chain: {rep.message}")
    raise click.exceptions.Exit(EXIT_OK if rep.ok else EXIT_BROKEN)
