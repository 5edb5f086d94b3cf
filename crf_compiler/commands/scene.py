"""`crf scene`: generate scenes (the paper's Table 2), validate them and draw their maps."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import click

from knowledge_base.cli_support import (
    EXIT_USAGE,
    kb_option,
    load_kb_or_exit,
    load_scene_or_exit,
    selected_fleet,
)

log = logging.getLogger(__name__)


@click.group()
def scene() -> None:
    """Scenes: the disaster sites missions are planned and flown against (crf-scene/1)."""


@scene.command()
@click.option("--seed", type=click.IntRange(min=0), required=True, help="Seed (integer >= 0).")
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the scene here (default: stdout).",
)
@kb_option
def generate(seed: int, output: Path | None, kb_dir: Path | None) -> None:
    """A random feasible scene per the paper's Table 2; the same seed gives the same bytes.
    With --fleet (or --kb), one pad per fleet UAV in fleet order (15 at most)."""
    from knowledge_base.generator import generate_scene
    from knowledge_base.scene import scene_to_json

    uav_ids = None  # the paper's UAV1-3, without loading the KB
    if kb_dir is not None or selected_fleet() is not None:
        uav_ids = load_kb_or_exit(kb_dir).fleet_ids()
    try:
        text = scene_to_json(generate_scene(seed, uav_ids))
    except ValueError as exc:  # more UAVs than pads: a fleet the generator cannot lay out
        click.echo(f"error: {exc}", err=True)
        raise click.exceptions.Exit(EXIT_USAGE) from None
    if output is None:
        click.echo(text, nl=False)
        return
    try:
        output.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise click.UsageError(f"cannot write {output}: {exc.strerror or exc}") from None
    click.echo(f"wrote {output}", err=True)


@scene.command()
@click.argument("scene_file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@kb_option
@click.option("--format", "fmt", type=click.Choice(["human", "json"]), default="human")
def check(scene_file: Path, kb_dir: Path | None, fmt: str) -> None:
    """Validate a scene file (fields, feasibility, UAV ids against the fleet)."""
    kb = load_kb_or_exit(kb_dir)
    s = load_scene_or_exit(scene_file, kb)
    summary = {
        "scene": s.name,
        "valid": True,
        "digest": s.digest(),
        "obstacles": len(s.obstacles),
        "known_obstacles": len(s.known_obstacles()),
        "survivors": len(s.survivors),
        "wind_zones": len(s.wind_zones),
    }
    if fmt == "json":
        click.echo(json.dumps(summary))
    else:
        click.echo(
            f"{scene_file}: valid scene {s.name!r} ({summary['obstacles']} obstacles, "
            f"{summary['known_obstacles']} known; {summary['survivors']} survivors; "
            f"{summary['wind_zones']} wind zones)"
        )


@scene.command()
@click.argument("scene_file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="PNG to write (default: the scene file's name with .png).",
)
@click.option(
    "--extent",
    type=click.Choice(["area", "zone"]),
    default="area",
    help="Show the whole operating area or zoom on the zone.",
)
@click.option(
    "--known-only",
    is_flag=True,
    help="Draw only what a planner may see before flight (no hidden obstacles, survivors).",
)
@kb_option
def show(
    scene_file: Path, output: Path | None, extent: str, known_only: bool, kb_dir: Path | None
) -> None:
    """Draw a map of the scene: area, base, zone and sectors, obstacles, survivors, wind zones."""
    import matplotlib

    matplotlib.use("Agg")
    from knowledge_base.mapview import render_scene_png

    kb = load_kb_or_exit(kb_dir)
    s = load_scene_or_exit(scene_file, kb)
    out = output or scene_file.with_suffix(".png")
    try:
        render_scene_png(
            s,
            out,
            show_hidden=not known_only,
            extent=extent,
            base_area_radius_m=kb.limits.base_area_radius_m,
        )
    except OSError as exc:
        raise click.UsageError(f"cannot write {out}: {exc.strerror or exc}") from None
    click.echo(str(out))
