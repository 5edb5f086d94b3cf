"""`crf simulate`: verify a mission (or take a compiled plan) and fly it in MuJoCo."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import click

from crf_compiler.commands.llm_options import quiet_option
from knowledge_base.cli_support import (
    error_document,
    kb_option,
    load_kb_or_exit,
    load_scene_or_exit,
    out_dir_or_exit,
)

EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE = 0, 1, 2


def _error(message: str, code: int = EXIT_PROBLEMS):
    """One line on stderr (and the error document under --format json), then exit `code`."""
    click.echo(f"error: {message}", err=True)
    error_document([message])
    return click.exceptions.Exit(code)


def _finite(param: click.Parameter, value: float | None) -> float | None:
    """A time that can be reached: FloatRange lets NaN (never reached: no abort) and inf by."""
    if value is not None and not math.isfinite(value):
        raise click.BadParameter(f"{value} is not a finite number of seconds", param=param)
    return value


def _verified_plan(mission: Path, scene, kb, wind_alerts: bool = True):
    """Run the verifier on a mission file: (plan, record, refine hook) or exit 1 with its verdict."""
    try:
        from verifier import verify
    except ImportError:
        click.echo(
            "error: verifier.verify is not available in this build; use --plan PLAN.json", err=True
        )
        raise click.exceptions.Exit(EXIT_USAGE) from None
    from dsl.source import SourceError, read_source

    try:
        text = read_source(mission)  # bounded, UTF-8, not binary: as `crf check` reads it
    except SourceError as exc:
        raise _error(f"{mission}: cannot read: {exc}") from None
    res = verify(text, str(mission), scene, kb)
    if getattr(res, "plan", None) is None:
        verdict = getattr(getattr(res, "report", None), "verdict", "invalid")
        raise _error(f"{mission}: no plan to fly (verdict: {verdict}); run `crf check` for details")
    return res.plan, res, _refiner(text, str(mission), scene, kb, wind_alerts)


def _refiner(text: str, filename: str, scene, kb, wind_alerts: bool):
    """The in-flight refine hook for this mission (refined plans are verified and hashed)."""
    from verifier.inflight.refine import make_refiner

    return make_refiner(text, filename, scene, kb, wind_alerts=wind_alerts)


def _replanner(mission: Path, scene, kb):
    """The planner's hook for a new program in flight (a recall under the relay's cover)."""
    from crf_compiler.planning.recall import make_program_replanner

    return make_program_replanner(mission.read_text(encoding="utf-8"), scene, kb, str(mission))


def _auto_approve_policy():
    from crf_compiler.planning.recall import auto_approve

    return auto_approve


@click.command("simulate")
@click.argument(
    "mission", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path)
)
@click.option(
    "--scene",
    "scene_path",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "--plan",
    "plan_path",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Fly a compiled plan (crf-plan/1) instead of verifying MISSION.",
)
@click.option(
    "--record",
    "record_path",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="With --plan: the verification record (JSON: verdict, plan_digest).",
)
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0))
@click.option("--no-replan", is_flag=True, help="Ignore wind alerts (the paper's B3).")
@click.option(
    "--allow-invalid",
    is_flag=True,
    help="Fly a plan without a valid verification, for experiments; every output says so.",
)
@click.option(
    "--abort-at",
    "abort_s",
    type=click.FloatRange(min=0),
    default=None,
    callback=lambda _ctx, param, value: _finite(param, value),
    help="Send every UAV home at this time [s].",
)
@click.option(
    "--auto-approve",
    is_flag=True,
    help="Unattended run: a new program the planner offers in flight (when the confirmed one "
    "cannot be refined) is approved by a logged policy instead of an operator.",
)
@click.option("--no-plots", is_flag=True, help="Write metrics and trace only.")
@click.option("--format", "fmt", type=click.Choice(["human", "json"]), default="human")
@quiet_option
@kb_option
def simulate(
    mission,
    scene_path,
    out_dir,
    plan_path,
    record_path,
    seed,
    no_replan,
    allow_invalid,
    abort_s,
    auto_approve,
    no_plots,
    fmt,
    quiet,
    kb_dir,
) -> None:
    """Fly MISSION (verified first) or --plan PLAN.json over SCENE; write metrics, trace and plots
    into --out. Exit 0 when the mission succeeded, 1 when it failed or may not fly."""
    from crf_compiler.progress import reporter
    from runtime import write_outputs

    if (mission is None) == (plan_path is None):
        raise _error("give either MISSION or --plan PLAN.json", EXIT_USAGE)
    kb = load_kb_or_exit(kb_dir)
    scene = load_scene_or_exit(scene_path, kb)
    out_dir_or_exit(out_dir)  # before the flight, not after it
    with reporter("crf simulate", quiet=quiet, total=3) as progress:
        res = _fly(
            progress,
            mission,
            plan_path,
            record_path,
            scene,
            kb,
            seed,
            no_replan,
            allow_invalid,
            abort_s,
            auto_approve,
        )
        progress("writing", "metrics and trace" + ("" if no_plots else ", plots"))
        files = write_outputs(res, out_dir, plots=not no_plots)
    m = res.metrics
    if fmt == "json":
        click.echo(json.dumps(m, sort_keys=True))
    else:
        _human(m, files)
    raise click.exceptions.Exit(EXIT_OK if m["success"] else EXIT_PROBLEMS)


def _fly(
    progress,
    mission,
    plan_path,
    record_path,
    scene,
    kb,
    seed,
    no_replan,
    allow_invalid,
    abort_s,
    auto_approve,
):
    """Verify MISSION (or load --plan) and fly it; a plan that may not fly exits 1."""
    from runtime import PlanRejected
    from runtime import simulate as run_sim
    from runtime.plan_io import PlanFileError, load_plan, load_record

    try:
        refine = new_program = None  # a compiled plan without its mission: neither
        if plan_path is not None:
            progress("loading", str(plan_path))
            plan = load_plan(plan_path)
            record = load_record(record_path) if record_path else None
        else:
            progress("verifying", str(mission))
            plan, record, refine = _verified_plan(mission, scene, kb, not no_replan)
            new_program = _replanner(mission, scene, kb) if auto_approve else None
        progress("flying", f"MuJoCo, seed {seed}")
        return run_sim(
            plan,
            scene,
            kb,
            seed=seed,
            replan=not no_replan,
            refine=refine,
            allow_invalid=allow_invalid,
            verification=record,
            abort_s=abort_s,
            new_program=new_program,
            approve=_auto_approve_policy() if auto_approve else None,
        )
    except (PlanFileError, PlanRejected, ValueError) as exc:
        raise _error(str(exc)) from None


def _human(m: dict, files) -> None:
    mark = "  [UNVERIFIED]" if m.get("marks") else ""
    click.echo(
        f"mission {'succeeded' if m['success'] else 'FAILED'}{mark}: {m['mission_time_s']:.1f} s, "
        f"mapping {m['mapping_coverage']:.1%}, search {m['search_coverage']:.1%}, "
        f"survivors {m['survivors_found']}/{m['survivors_total']}, replans {m['replans']}"
    )
    for v in m["violations"][:20]:
        click.echo(f"  {v['code']} t={v['t_s']:.1f} s {v['uav']}: {v['message']}")
    if len(m["violations"]) > 20:
        click.echo(f"  ... {len(m['violations']) - 20} more in metrics.json")
    click.echo("wrote " + ", ".join(str(f) for f in files), err=True)
    sys.stdout.flush()
