"""`crf export`: a verified plan as QGroundControl .plan files, one per UAV. Only the plan that
a record proves valid (or that its mission, verified again, reproduces) on this scene and
knowledge base is written; anything else is refused with one line and exit 1."""

from __future__ import annotations

from pathlib import Path

import click

from knowledge_base.cli_support import kb_option, load_kb_or_exit, load_scene_or_exit

EXIT_PROBLEMS, EXIT_USAGE = 1, 2
_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


def _reverified(mission: Path, scene, kb):
    """A proof made now: the mission verified again on this scene and KB."""
    from dsl.source import SourceError, read_source
    from runtime.plan_io import PlanFileError, ProofRecord
    from verifier import verify

    try:
        text = read_source(mission)  # bounded: /dev/zero is refused, not read whole
    except SourceError as exc:
        raise PlanFileError(f"{mission}: cannot read: {exc}") from None
    v = verify(text, str(mission), scene, kb)
    digest = v.plan.digest() if v.plan is not None else "no plan"
    return ProofRecord("re-verification", v.verdict, digest, scene.digest(), kb.digest())


@click.command("export")
@click.argument("plan_path", metavar="PLAN.json", type=_FILE)
@click.option("--scene", "scene_path", required=True, type=_FILE)
@click.option(
    "--qgc",
    "qgc_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder for the QGroundControl .plan files and WARNINGS.txt.",
)
@click.option(
    "--record",
    "record_path",
    type=_FILE,
    help="The proof: `crf check --format json` for this plan, or a confirmation (hashes).",
)
@click.option(
    "--mission",
    "mission_path",
    type=_FILE,
    help="The proof made now: verify this mission again; it must give exactly PLAN.json.",
)
@kb_option
def export(plan_path, scene_path, qgc_dir, record_path, mission_path, kb_dir) -> None:
    """Write one QGroundControl .plan per UAV (delays, holds, speed changes, take-off, waypoints,
    land; fences; a rally point), placed on the Earth by the scene's geo_origin, and WARNINGS.txt
    (what a per-vehicle mission cannot carry). Needs a proof: --record or --mission."""
    from runtime.plan_io import PlanFileError, load_plan_and_hash, load_proof
    from runtime.qgc import ExportError, export_qgc

    if (record_path is None) == (mission_path is None):
        click.echo("error: give the proof: either --record RECORD.json or --mission MISSION.crf", err=True)  # fmt: skip
        raise click.exceptions.Exit(EXIT_USAGE)
    kb = load_kb_or_exit(kb_dir)
    scene = load_scene_or_exit(scene_path, kb)
    try:
        plan, file_hash = load_plan_and_hash(plan_path)
        if record_path is not None:
            proof = load_proof(record_path)
        else:
            proof = _reverified(mission_path, scene, kb)
        result = export_qgc(plan, scene, qgc_dir, proof, kb, file_hash=file_hash)
    except (PlanFileError, ExportError) as exc:
        click.echo(f"error: not exported: {exc}", err=True)
        raise click.exceptions.Exit(EXIT_PROBLEMS) from None
    for line in result.warnings:
        click.echo(line, err=True)
    for f in result.files:
        click.echo(str(f))
