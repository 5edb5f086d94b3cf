"""`crf export`: a compiled plan as QGroundControl .plan files, one per UAV."""

from __future__ import annotations

from pathlib import Path

import click

from knowledge_base.cli_support import kb_option, load_kb_or_exit, load_scene_or_exit

EXIT_PROBLEMS = 1


@click.command("export")
@click.argument(
    "plan_path", metavar="PLAN.json", type=click.Path(exists=True, dir_okay=False, path_type=Path)
)
@click.option(
    "--scene",
    "scene_path",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
)
@click.option(
    "--qgc",
    "qgc_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder for the QGroundControl .plan files.",
)
@kb_option
def export(plan_path, scene_path, qgc_dir, kb_dir) -> None:
    """Write one QGroundControl .plan per UAV (takeoff, waypoints, land, geofence), placed on the
    Earth by the scene's geo_origin."""
    from runtime.params import limits_from_kb
    from runtime.plan_io import PlanFileError, load_plan
    from runtime.qgc import ExportError, export_qgc

    kb = load_kb_or_exit(kb_dir)
    scene = load_scene_or_exit(scene_path, kb)
    try:
        plan = load_plan(plan_path)
        files = export_qgc(plan, scene, qgc_dir, limits_from_kb(kb).cruise_speed_mps)
    except (PlanFileError, ExportError) as exc:
        click.echo(f"error: {exc}", err=True)
        raise click.exceptions.Exit(EXIT_PROBLEMS) from None
    for f in files:
        click.echo(str(f))
