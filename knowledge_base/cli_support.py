"""Click helpers every command shares: `--kb DIR` with `--fleet NAME|FILE`, and clean loading of
the KB and of scenes."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any, NoReturn

import click

from knowledge_base.kb import FleetError, KBError, KnowledgeBase, load_kb
from knowledge_base.kb_model import fleet_order
from knowledge_base.scene import Scene, SceneError
from knowledge_base.scene_io import load_scene

EXIT_PROBLEMS = 1
EXIT_USAGE = 2
# Where `--fleet` keeps its value for the running command (click's ctx.meta is shared with
# nested contexts and meant for such helpers), so that `load_kb_or_exit` finds it.
FLEET_META = "crf.fleet"

kb_dir_option = click.option(
    "--kb",
    "kb_dir",
    type=click.Path(exists=True, file_okay=False, dir_okay=True, path_type=Path),
    default=None,
    help="Knowledge-base directory (default: the built-in one).",
)


def _keep_fleet(ctx: click.Context, _param: click.Parameter, value: str | None) -> str | None:
    if value is not None:
        ctx.meta[FLEET_META] = value
    return value


_fleet_option = click.option(
    "--fleet",
    metavar="NAME|FILE",
    default=None,
    expose_value=False,
    callback=_keep_fleet,
    help="The fleet: three (the paper's, default), six, nine, or a YAML file in fleet.yaml's "
    "format; it replaces the knowledge base's fleet.",
)


def kb_option(f: Any) -> Any:
    """`--kb DIR` (the command gets `kb_dir`) and `--fleet NAME|FILE` (read by
    `load_kb_or_exit` and `selected_fleet`, so a command's signature does not change)."""
    return kb_dir_option(_fleet_option(f))


def error_document(problems: list[str]) -> None:
    """Under `--format json`, a failing command's one JSON document on stdout, for tools:
    `{"error": the first problem, "problems": [every one]}` (the shape of the review API's
    errors); people still read the lines on stderr. Nothing in human mode."""
    ctx = click.get_current_context(silent=True)
    if ctx is not None and ctx.params.get("fmt") == "json" and problems:
        click.echo(json.dumps({"error": problems[0], "problems": list(problems)}))


def out_dir_or_exit(out_dir: str | Path, option: str = "--out") -> Path:
    """Create a command's output folder before any work (planning, flying), so that one that
    cannot be created or written stops the command at once: one line, exit 2."""
    path = Path(out_dir)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _out_dir_error(f"{option} {out_dir}: cannot create the folder: {exc.strerror or exc}")
    try:  # an existing folder may still refuse files: try one, as the command's writes would
        tempfile.TemporaryFile(dir=path).close()
    except OSError as exc:
        _out_dir_error(f"{option} {out_dir}: cannot write in the folder: {exc.strerror or exc}")
    return path


def _out_dir_error(message: str) -> NoReturn:
    click.echo(f"error: {message}", err=True)
    error_document([message])
    raise click.exceptions.Exit(EXIT_USAGE) from None


def selected_fleet() -> str | None:
    """The running command's `--fleet` value, None when not given (or outside a command)."""
    ctx = click.get_current_context(silent=True)
    return None if ctx is None else ctx.meta.get(FLEET_META)


def load_kb_or_exit(kb_dir: str | Path | None, fleet: str | Path | None = None) -> KnowledgeBase:
    """Load the KB for a command, with `fleet` (default: the command's `--fleet`).

    A bad KB prints every problem on stderr and exits with 1; a bad `--fleet` (an unknown
    name, a missing file, a file with problems) is a bad option: one line, exit 2."""
    fleet = selected_fleet() if fleet is None else fleet
    try:
        return load_kb(kb_dir, fleet=fleet)
    except FleetError as exc:
        click.echo(f"error: --fleet: {'; '.join(exc.problems)}", err=True)
        error_document([f"--fleet: {p}" for p in exc.problems])
        raise click.exceptions.Exit(EXIT_USAGE) from None
    except KBError as exc:
        prefix = f"{kb_dir}/" if kb_dir is not None else "knowledge_base/data/"
        for problem in exc.problems:
            click.echo(f"error: {prefix}{problem}", err=True)
        error_document([f"{prefix}{p}" for p in exc.problems])
        raise click.exceptions.Exit(EXIT_PROBLEMS) from None


def load_scene_or_exit(path: str | Path, kb: KnowledgeBase | None = None) -> Scene:
    """Load a scene for a command (its UAV ids checked against the KB's fleet when given);
    a bad scene prints every problem on stderr and exits with 1."""
    fleet: Any = fleet_order(kb.fleet) if kb is not None else None
    try:
        return load_scene(path, fleet_ids=fleet)
    except SceneError as exc:
        for problem in exc.problems:
            click.echo(f"error: {exc.file}: {problem}", err=True)
        error_document([f"{exc.file}: {p}" for p in exc.problems])
        if any("is not a fleet UAV" in p for p in exc.problems):
            click.echo(
                "hint: the scene has UAVs the fleet lacks: choose its fleet with --fleet NAME|FILE",
                err=True,
            )
        raise click.exceptions.Exit(EXIT_PROBLEMS) from None
