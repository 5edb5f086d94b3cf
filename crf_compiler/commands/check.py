"""`crf check` and `crf compile`: parse, resolve, lower and verify a mission; print diagnostics."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from crf_compiler.cli import EXIT_OK, EXIT_PROBLEMS, EXIT_UNPROVEN, EXIT_USAGE
from dsl.diagnostics import render_human, strict_json
from dsl.source import SourceError, read_source
from knowledge_base.cli_support import (
    error_document,
    kb_option,
    load_kb_or_exit,
    load_scene_or_exit,
)

_EXIT = {"valid": EXIT_OK, "invalid": EXIT_PROBLEMS, "unknown": EXIT_UNPROVEN}


def _read(path: Path) -> str:
    """The mission's text (UTF-8, at most dsl.source.MAX_SOURCE_BYTES), or one line, exit 2."""
    try:
        return read_source(path)
    except SourceError as exc:
        click.echo(f"error: cannot read {path}: {exc}", err=True)
        error_document([f"cannot read {path}: {exc}"])
        sys.exit(EXIT_PROBLEMS)  # the input has a problem, as for a scene or KB file


def run_verification(mission: Path, scene_file: Path | None, kb_dir: Path | None):
    from verifier import verify

    kb = load_kb_or_exit(kb_dir)
    scene = load_scene_or_exit(scene_file, kb) if scene_file is not None else None
    text = _read(mission)
    return text, verify(text, str(mission), scene, kb)


def report(v, text: str, fmt: str, verbose: bool) -> None:
    """Print a verification for people (diagnostics with source lines) or as JSON."""
    if fmt == "json":
        click.echo(strict_json(v.to_json()))  # NaN / inf become null: strict JSON for tools
        return
    shown = [d for d in v.diagnostics if verbose or d.code != "CRF-W602"]
    for d in shown:
        click.echo(render_human(d, text))
        click.echo()
    stats = v.stats()  # not to_json(): its plan digest costs ~25 ms
    parts = [f"verdict: {v.verdict}"]
    if v.plan is not None:
        parts.append(
            f"{stats.get('uavs', 0)} UAVs, {stats.get('segments', 0)} segments, "
            f"mission {v.plan.duration_s / 60:.1f} min"
        )
    errors = sum(d.is_error for d in v.diagnostics)
    warnings = sum(d.severity == "warning" for d in v.diagnostics)
    parts.append(f"{errors} error(s), {warnings} warning(s)")
    if v.verdict == "unverified":
        parts.append("not verified: give --scene to check the plan")
    click.echo("; ".join(parts))


def exit_code(v) -> int:
    if v.verdict == "unverified":
        return EXIT_PROBLEMS if v.errors else EXIT_UNPROVEN
    return _EXIT[v.verdict]


_common = [
    click.argument("mission", type=click.Path(exists=True, dir_okay=False, path_type=Path)),
    click.option(
        "--scene",
        "scene_file",
        type=click.Path(exists=True, dir_okay=False, path_type=Path),
        help="The scene to verify against (crf-scene/1 JSON).",
    ),
    kb_option,
    click.option(
        "--format",
        "fmt",
        type=click.Choice(["human", "json"]),
        default="human",
        help="Output for people, or one JSON document on stdout.",
    ),
    click.option("-v", "--verbose", is_flag=True, help="Also list provisional legs (CRF-W602)."),
]


def _with_common(f):
    for deco in reversed(_common):
        f = deco(f)
    return f


@click.command()
@_with_common
def check(
    mission: Path, scene_file: Path | None, kb_dir: Path | None, fmt: str, verbose: bool
) -> None:
    """Verify a mission. Exit 0 valid, 1 problems, 2 usage error, 3 not proven."""
    text, v = run_verification(mission, scene_file, kb_dir)
    report(v, text, fmt, verbose)
    sys.exit(exit_code(v))


@click.command("compile")
@_with_common
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Where to write the plan (crf-plan/1 JSON).",
)
def compile_cmd(
    mission: Path,
    scene_file: Path | None,
    kb_dir: Path | None,
    fmt: str,
    verbose: bool,
    output: Path,
) -> None:
    """Verify a mission and write its plan when it is valid."""
    if scene_file is None:
        click.echo("error: compile needs --scene", err=True)
        error_document(["compile needs --scene"])
        sys.exit(EXIT_USAGE)
    text, v = run_verification(mission, scene_file, kb_dir)
    report(v, text, fmt, verbose)
    if v.verdict == "valid" and v.plan is not None:
        try:
            output.write_text(v.plan.dumps(), encoding="utf-8")
        except OSError as exc:
            click.echo(f"error: cannot write {output}: {exc.strerror}", err=True)
            sys.exit(EXIT_USAGE)
        click.echo(f"wrote {output} ({v.plan.digest()})", err=True)
    sys.exit(exit_code(v))
