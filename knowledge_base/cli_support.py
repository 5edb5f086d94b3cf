"""Click helpers every command shares: `--kb DIR` and clean loading of the KB and of scenes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from knowledge_base.kb import KBError, KnowledgeBase, load_kb
from knowledge_base.scene import Scene, SceneError
from knowledge_base.scene_io import load_scene

EXIT_PROBLEMS = 1

kb_option = click.option(
    "--kb",
    "kb_dir",
    type=click.Path(exists=True, file_okay=False, dir_okay=True, path_type=Path),
    default=None,
    help="Knowledge-base directory (default: the built-in one).",
)


def load_kb_or_exit(kb_dir: str | Path | None) -> KnowledgeBase:
    """Load the KB for a command: a bad KB prints every problem on stderr and exits with 1."""
    try:
        return load_kb(kb_dir)
    except KBError as exc:
        prefix = f"{kb_dir}/" if kb_dir is not None else "knowledge_base/data/"
        for problem in exc.problems:
            click.echo(f"error: {prefix}{problem}", err=True)
        raise click.exceptions.Exit(EXIT_PROBLEMS) from None


def load_scene_or_exit(path: str | Path, kb: KnowledgeBase | None = None) -> Scene:
    """Load a scene for a command (its UAV ids checked against the KB's fleet when given);
    a bad scene prints every problem on stderr and exits with 1."""
    fleet: Any = sorted(kb.fleet) if kb is not None else None
    try:
        return load_scene(path, fleet_ids=fleet)
    except SceneError as exc:
        for problem in exc.problems:
            click.echo(f"error: {exc.file}: {problem}", err=True)
        raise click.exceptions.Exit(EXIT_PROBLEMS) from None
