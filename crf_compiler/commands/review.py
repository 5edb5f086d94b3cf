"""`crf review --scene S [--port P] [--workdir DIR]`: the operator review server on localhost."""

from __future__ import annotations

import logging
import os
import secrets
import sys
from pathlib import Path

import click

from crf_compiler.commands.llm_options import backend_options, backend_options_from, build_or_exit
from knowledge_base.cli_support import kb_option, load_kb_or_exit, load_scene_or_exit

EXIT_USAGE = 2


def build_app(scene, kb, workdir: Path, token: str, seed: int = 0, hosts: tuple = (), backend=None):
    """The review app with the pipeline planner (the tactics backend, or `backend`: a
    factory.Backend) and the MuJoCo flight; `hosts`: names besides the loopback ones that a
    request's Host header may give."""
    from crf_compiler.review.flight import FlightRunner
    from crf_compiler.review.planner import PipelinePlanner
    from crf_compiler.review.server import create_app
    from crf_compiler.review.state import ReviewSession

    planner = PipelinePlanner(
        scene,
        kb,
        backend=getattr(backend, "planner", None),
        grounder=getattr(backend, "grounder", None),
    )
    session = ReviewSession(scene, kb, workdir, planner, seed=seed, flight_factory=FlightRunner)
    return create_app(session, token, hosts=hosts)


def _host_names(host: str) -> tuple[str, ...]:
    """The Host names to accept besides the loopback ones: the bound address, unless it is a
    wildcard (then only loopback names: no DNS name can be trusted to be this machine)."""
    if host in ("0.0.0.0", "::", ""):
        return ()
    return (f"[{host}]" if ":" in host and not host.startswith("[") else host,)


@click.command("review")
@click.option(
    "--scene",
    "scene_path",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="The scene.",
)
@click.option("--port", default=8765, show_default=True, type=click.IntRange(0, 65535))
@click.option(
    "--host",
    default="127.0.0.1",
    show_default=True,
    help="Interface to bind; anything but localhost exposes the server.",
)
@click.option(
    "--workdir",
    default="review-work",
    show_default=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Audit log, uploads and flight outputs.",
)
@click.option(
    "--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Simulation seed."
)
@click.option("-v", "--verbose", is_flag=True)
@backend_options
@kb_option
def review(scene_path, port, host, workdir, seed, verbose, backend_opts, kb_dir) -> None:
    """Serve the operator review page for SCENE. State-changing requests need the bearer token
    from CRF_REVIEW_TOKEN, or the one printed at start."""
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING, stream=sys.stderr)
    try:
        import uvicorn
    except ImportError:
        click.echo("error: crf review needs the review extra: pip install 'crf[review]'", err=True)
        raise click.exceptions.Exit(EXIT_USAGE) from None
    from crf_compiler.review.audit import AuditError

    kb = load_kb_or_exit(kb_dir)
    scene = load_scene_or_exit(scene_path, kb)
    chosen = build_or_exit(backend_options_from(backend_opts), kb, "review")
    token = os.environ.get("CRF_REVIEW_TOKEN") or secrets.token_urlsafe(24)
    try:
        workdir.mkdir(parents=True, exist_ok=True)
        app = build_app(scene, kb, workdir, token, seed, _host_names(host), chosen)
    except (OSError, AuditError) as exc:
        click.echo(f"error: work dir {workdir}: {exc}", err=True)
        raise click.exceptions.Exit(EXIT_USAGE) from None
    if host not in ("127.0.0.1", "localhost", "::1"):
        click.echo(f"warning: binding {host}: the page is reachable from other machines", err=True)
    if not os.environ.get("CRF_AUDIT_KEY"):
        click.echo("note: CRF_AUDIT_KEY is not set: the audit chain is unkeyed", err=True)
    shown = "(from CRF_REVIEW_TOKEN)" if os.environ.get("CRF_REVIEW_TOKEN") else token
    click.echo(f"crf review: http://{host}:{port}/#token={token}", err=True)
    click.echo(f"token: {shown}; work dir: {workdir}", err=True)
    try:
        uvicorn.run(app, host=host, port=port, log_level="info" if verbose else "warning")
    except SystemExit as exc:  # uvicorn exits 3 when it cannot bind: a configuration error
        if exc.code in (0, None):
            raise
        click.echo(f"error: cannot serve on {host}:{port} (uvicorn's reason is above)", err=True)
        raise click.exceptions.Exit(EXIT_USAGE) from None
