"""`crf demo`: the main job on built-in defaults, offline."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from crf_compiler.cli import EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE
from crf_compiler.commands.llm_options import quiet_option
from knowledge_base.cli_support import kb_option, load_kb_or_exit, out_dir_or_exit


@click.command()
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("crf-demo"),
    show_default=True,
    help="Where to write everything.",
)
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=7,
    show_default=True,
    help="Scene generator seed (also the simulation's).",
)
@click.option("--no-fly", is_flag=True, help="Plan and verify only; skip the MuJoCo flight.")
@quiet_option
@kb_option
def demo(out_dir: Path, seed: int, no_fly: bool, quiet: bool, kb_dir: Path | None) -> None:
    """Generate a scene, plan the paper's unified mission offline, verify it, fly it, report."""
    from crf_compiler.bench.demo_run import run_demo
    from crf_compiler.progress import reporter
    from knowledge_base.generator import pads

    kb = load_kb_or_exit(kb_dir)
    out_dir_or_exit(out_dir)
    try:
        pads(kb.fleet_ids())  # the generated scene needs a pad per fleet UAV
    except ValueError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_USAGE)
    # run_demo's phases: scene, planning, verifying, and flying unless --no-fly
    with reporter("crf demo", quiet=quiet, total=3 if no_fly else 4) as progress:
        r = run_demo(
            out_dir, seed=seed, kb=kb, fly=not no_fly, progress=lambda msg: progress(*_phase(msg))
        )
    click.echo(f"verdict: {r.verdict}")
    if r.mission_time_s is not None:
        click.echo(f"planned mission time: {r.mission_time_s / 60:.1f} min")
    m = r.metrics
    if m:
        click.echo(
            f"flown: success={m.get('success')}, mission time {m.get('mission_time_s', 0) / 60:.1f} min, "
            f"mapping {100 * m.get('mapping_coverage', 0):.1f} %, "
            f"search {100 * m.get('search_coverage', 0):.1f} %, survivors "
            f"{m.get('survivors_found')}/{m.get('survivors_total')}, "
            f"violations {len(m.get('violations', []))}, re-plans {m.get('replans')}"
        )
    click.echo("wrote:")
    for f in r.files:
        click.echo(f"  {f}")
    ok = r.verdict == "valid" and (no_fly or m.get("success"))
    sys.exit(EXIT_OK if ok else EXIT_PROBLEMS)


def _phase(message: str) -> tuple[str, str]:
    """`scene: generating seed 7` -> ("scene", "generating seed 7")."""
    stage, sep, detail = message.partition(": ")
    return (stage, detail) if sep else (message, "")
