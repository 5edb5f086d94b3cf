"""`crf run "INTENT" --scene S --out DIR`: plan, review in the terminal (confirm, or type
feedback that re-plans), then fly the confirmed plan and report."""

from __future__ import annotations

import json
import sys
from datetime import UTC, datetime
from pathlib import Path

import click

from crf_compiler.cli import EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE
from crf_compiler.commands.llm_options import (
    backend_options,
    backend_options_from,
    build_or_exit,
    quiet_option,
)
from knowledge_base.cli_support import (
    kb_option,
    load_kb_or_exit,
    load_scene_or_exit,
    out_dir_or_exit,
)


def _show(pkg) -> None:
    click.echo("=" * 72)
    if pkg.clarification is not None:
        click.echo(f"question: {pkg.clarification.question}")
        return
    click.echo(f"summary: {pkg.summary}")
    click.echo(f"verdict: {pkg.verdict}")
    from crf_compiler.commands.plan import stop_reason

    for line in stop_reason(pkg):
        click.echo(line)
    click.echo("-" * 72)
    click.echo(pkg.program.rstrip())
    click.echo("-" * 72)
    for d in pkg.report.get("diagnostics", []):
        if d.get("severity") == "info":
            continue
        line = (d.get("span") or {}).get("line", "?")
        click.echo(f"  {d['code']} line {line}: {d['message']}")
    for rev in pkg.revisions[-1:]:
        for change in rev.get("changes", [])[:20]:
            click.echo(f"  changed: {change}")
        if rev.get("conflict"):
            click.echo(f"  feedback not honoured: {rev['conflict']['message']}")


def _ask(valid: bool) -> str:
    prompt = (
        "confirm and fly? [y] yes, [q] quit, or type feedback to re-plan"
        if valid
        else "not valid: type feedback to re-plan, or [q] quit"
    )
    try:
        return click.prompt(prompt, default="q" if not valid else "y", show_default=False).strip()
    except (click.Abort, EOFError):
        return "q"


@click.command()
@click.argument("intent")
@click.option(
    "--scene",
    "scene_file",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option("--yes", is_flag=True, help="Accept the first valid plan without asking.")
@click.option("--feedback", multiple=True, help="Operator feedback applied before review.")
@click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Simulation seed."
)
@click.option("--no-replan", is_flag=True, help="Ignore wind alerts in flight (the paper's B3).")
@backend_options
@quiet_option
@kb_option
def run(
    intent: str,
    scene_file: Path,
    out_dir: Path,
    yes: bool,
    feedback: tuple[str, ...],
    seed: int,
    no_replan: bool,
    backend_opts: dict,
    quiet: bool,
    kb_dir: Path | None,
) -> None:
    """Plan INTENT, review it here, fly what was confirmed, and report."""
    from crf_compiler.grounding.context import ContextPackage, world_state_from_scene

    kb = load_kb_or_exit(kb_dir)
    scene = load_scene_or_exit(scene_file, kb)
    out_dir_or_exit(out_dir)  # before planning and flying, not after
    notes = list(feedback)
    context = ContextPackage(intent, world_state_from_scene(scene, kb), ())
    opts = backend_options_from(backend_opts)
    while True:
        pkg = _plan(context, kb, opts, tuple(notes), quiet)
        _show(pkg)
        valid = pkg.clarification is None and pkg.verdict == "valid"
        answer = "y" if (yes and valid) else ("q" if yes else _ask(valid))
        if answer.lower() in ("q", "quit"):
            try:
                pkg.write(out_dir)
            except OSError as exc:
                click.echo(f"error: cannot write to {out_dir}: {exc.strerror}", err=True)
                sys.exit(EXIT_USAGE)
            click.echo(f"not flown; the last proposal is in {out_dir}")
            sys.exit(EXIT_PROBLEMS)
        if answer.lower() in ("y", "yes") and valid:
            break
        notes.append(answer)
    _fly(pkg, scene, kb, out_dir, seed, not no_replan, "--yes" if yes else "operator")


def _plan(context, kb, opts, notes: tuple[str, ...], quiet: bool):
    """One planning pass with the chosen backend, progress on stderr; an LLM failure exits 2."""
    from crf_compiler.llm import LlmError
    from crf_compiler.pipeline import plan_mission
    from crf_compiler.progress import reporter

    progress = reporter("crf run", quiet=quiet)
    chosen = build_or_exit(opts, kb, "run", progress)
    try:
        with progress:
            return plan_mission(
                context,
                kb,
                backend=chosen.planner,
                grounder=chosen.grounder,
                feedback=notes,
                progress=progress,
            )
    except LlmError as exc:
        click.echo(f"crf run: {opts.name} backend: {exc}", err=True)
        sys.exit(EXIT_USAGE)
    finally:
        chosen.close()


def _ask_operator(change) -> tuple[bool, str]:
    """A new program in flight needs the operator's confirmation: show it, ask."""
    click.echo(f"\nthe planner offers a new program: {change.summary}", err=True)
    click.echo(change.program_text, err=True)
    try:
        ok = click.confirm("fly the new program?", default=False, err=True)
    except click.Abort:
        return False, "operator (no answer)"
    return ok, "operator"


def _fly(pkg, scene, kb, out_dir: Path, seed: int, replan: bool, confirmed_by: str) -> None:
    """Verify the confirmed program again (what flies is what was reviewed), fly, report."""
    from runtime import simulate, write_outputs
    from verifier import verify

    pkg.write(out_dir)
    v = verify(pkg.program, "mission.crf", scene, kb)
    reviewed = pkg.report.get("plan_hash")
    if v.verdict != "valid" or (reviewed and reviewed != v.plan.digest()):
        click.echo("error: the plan to fly is not the plan that was reviewed", err=True)
        sys.exit(EXIT_PROBLEMS)
    confirmation = {
        "confirmed_by": confirmed_by,
        "at": datetime.now(UTC).isoformat(timespec="seconds"),
        "hashes": {**v.plan.hashes, "plan": v.plan.digest()},
    }
    (out_dir / "confirmation.json").write_text(json.dumps(confirmation, indent=1), encoding="utf-8")
    (out_dir / "plan.json").write_text(v.plan.dumps(), encoding="utf-8")
    refine = None
    try:
        from verifier.inflight.refine import make_refiner

        refine = make_refiner(pkg.program, "mission.crf", scene, kb)
    except ImportError:
        pass
    from crf_compiler.planning.recall import auto_approve, make_program_replanner

    new_program = make_program_replanner(pkg.program, scene, kb) if replan else None
    approve = auto_approve if confirmed_by == "--yes" else _ask_operator
    click.echo("flying the confirmed plan in MuJoCo ...", err=True)
    sim = simulate(
        v.plan,
        scene,
        kb,
        seed=seed,
        replan=replan,
        refine=refine,
        verification=v,
        new_program=new_program,
        approve=approve,
    )
    files = write_outputs(sim, out_dir)
    m = sim.metrics
    click.echo(
        f"success={m.get('success')}; mission time {m.get('mission_time_s', 0):.0f} s; "
        f"search coverage {100 * m.get('search_coverage', 0):.1f} %; survivors "
        f"{m.get('survivors_found')}/{m.get('survivors_total')}; "
        f"violations {len(m.get('violations', []))}"
    )
    for f in files:
        click.echo(f"  {f}")
    sys.exit(EXIT_OK if m.get("success") else EXIT_PROBLEMS)
