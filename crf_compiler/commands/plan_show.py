"""`crf plan-show`: a plan (or a mission, verified first) drawn on the scene map."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from crf_compiler.cli import EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE
from dsl.source import SourceError, read_source
from knowledge_base.cli_support import kb_option, load_kb_or_exit, load_scene_or_exit


@click.command("plan-show")
@click.argument("source", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "--scene",
    "scene_file",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="PNG to write (default: SOURCE with .png).",
)
@kb_option
def plan_show(source: Path, scene_file: Path, output: Path | None, kb_dir: Path | None) -> None:
    """Draw PLAN.json (crf-plan/1), or a MISSION.crf after verifying it, on the scene map;
    violations are marked where they happen."""
    from runtime.plan_io import PlanFileError, load_plan
    from runtime.planview import plan_png

    kb = load_kb_or_exit(kb_dir)
    scene = load_scene_or_exit(scene_file, kb)
    diagnostics = ()
    if source.suffix == ".crf":
        from verifier import verify

        try:
            text = read_source(source)
        except SourceError as exc:
            click.echo(f"error: cannot read {source}: {exc}", err=True)
            sys.exit(EXIT_PROBLEMS)
        v = verify(text, str(source), scene, kb)
        if v.plan is None:
            click.echo(
                f"error: {source} has no plan: {v.verdict}; run `crf check` for details", err=True
            )
            sys.exit(EXIT_PROBLEMS)
        plan, diagnostics = v.plan, v.diagnostics
    else:
        try:
            plan = load_plan(source)  # bounded, strict JSON, errors name the field
        except PlanFileError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(EXIT_PROBLEMS)
    out = output or source.with_suffix(".png")
    try:
        plan_png(plan, scene, out, diagnostics=diagnostics)
    except OSError as exc:
        click.echo(f"error: cannot write {out}: {exc.strerror or exc}", err=True)
        sys.exit(EXIT_USAGE)
    click.echo(f"wrote {out}")
    sys.exit(EXIT_OK)
