"""`crf bench`: benchmarks that print figures (medians over repeats)."""

from __future__ import annotations

import json

import click

from crf_compiler.commands.llm_options import backend_options, backend_options_from, quiet_option
from knowledge_base.cli_support import (
    error_document,
    kb_dir_option,
    kb_option,
    load_kb_or_exit,
    out_dir_or_exit,
    selected_fleet,
)


@click.group()
def bench() -> None:
    """Benchmarks: parser and verifier speed, the paper's mission experiment, fault injection."""


@bench.command("parse")
@click.option("--repeats", type=click.IntRange(min=1), default=5, show_default=True)
@click.option("--format", "fmt", type=click.Choice(["human", "json"]), default="human")
def parse_cmd(repeats: int, fmt: str) -> None:
    """Parse the example missions and a generated 1,000-task program."""
    from crf_compiler.bench.parse_speed import run

    r = run(repeats)
    if fmt == "json":
        click.echo(json.dumps(r, indent=2))
        return
    click.echo(
        f"examples: {r['examples']} files, {r['examples_total_ms']} ms "
        f"({r['per_example_ms']} ms each, median of {repeats})"
    )
    click.echo(
        f"1,000-task program ({r['big_lines']} lines): parse {r['big_parse_ms']} ms "
        f"({r['big_lines_per_s']} lines/s), format {r['big_format_ms']} ms"
    )


def _spinner(command: str, quiet: bool):
    """A live stage line with elapsed time on stderr (plain lines off a terminal)."""
    from crf_compiler.progress import reporter

    return reporter(command, quiet=quiet)


def _usage_error(message: str) -> None:
    from crf_compiler.cli import EXIT_USAGE

    click.echo(f"error: {message}", err=True)
    error_document([message])
    raise SystemExit(EXIT_USAGE)


@bench.command("mission")
@click.option("--scenes", type=click.IntRange(min=1), default=10, show_default=True)
@click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Scene i is seed + i."
)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
@backend_options
@click.option(
    "--configs",
    help="Comma-separated: no-feedback,full,unverified,direct (default: all that apply).",
)
@click.option(
    "--feedback",
    multiple=True,
    metavar="TEXT",
    help="An operator rejection applied to every scene's plan, in order (repeatable), as "
    "crf plan --feedback does; its runs fly only when every rejection was honoured.",
)
@click.option(
    "--coordinated/--no-coordinated",
    "coordinated",
    default=None,
    help="tactics: offer (or not) the coordinated map-and-search form, the mapper and searcher "
    "cell by cell as a team (Policy.coordinated_search); it is chosen when it verifies "
    "fastest. Default: the planner's policy.",
)
@click.option(
    "--tiers",
    is_flag=True,
    help="tactics: also offer the tier forms to a fleet of one-searcher teams (six UAVs): the "
    "zone's full-width rows shared among the teams (Policy.fleet_tiers, off by default).",
)
@click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True)
@click.option(
    "--executor",
    type=click.Choice(["local", "dask"]),
    default="local",
    show_default=True,
    help="local: a process pool here; dask: a Dask cluster (--scheduler), else a LocalCluster.",
)
@click.option("--scheduler", help="Dask scheduler address (host:port), with --executor dask.")
@click.option("--format", "fmt", type=click.Choice(["human", "json"]), default="human")
@quiet_option
@kb_option
def mission_cmd(
    scenes,
    seed,
    out_dir,
    backend_opts,
    configs,
    feedback,
    coordinated,
    tiers,
    workers,
    executor,
    scheduler,
    fmt,
    quiet,
    kb_dir,
) -> None:
    """The unified mission over generated scenes, per configuration (the paper's Table 1);
    with --fleet, scenes with a pad per fleet UAV."""
    import logging
    from pathlib import Path

    from crf_compiler.bench.executors import ExecutorError
    from crf_compiler.bench.mission import BenchError
    from crf_compiler.bench.runner import run_mission_bench
    from crf_compiler.planning.factory import BackendError
    from knowledge_base.generator import pads
    from knowledge_base.kb import fleet_names

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    opts = backend_options_from(backend_opts, coordinated_search=coordinated, fleet_tiers=tiers)
    if any(not text.strip() for text in feedback):
        _usage_error("--feedback: an empty rejection; say what to change, e.g. 'avoid sector B'")
    kb = load_kb_or_exit(kb_dir)  # a bad --kb or --fleet stops here, not in every worker
    out_dir_or_exit(out_dir)
    try:
        pads(kb.fleet_ids())
    except ValueError as exc:
        _usage_error(str(exc))
    fleet = selected_fleet()
    if fleet is not None and fleet not in fleet_names():
        fleet = str(Path(fleet).resolve())  # a file: the same one from every worker's directory
    try:
        doc = run_mission_bench(
            out_dir,
            scenes=scenes,
            seed=seed,
            backend=opts,
            configs=configs,
            workers=workers,
            executor=executor,
            scheduler=scheduler,
            show_progress=fmt == "human" and not quiet,
            kb_dir=str(Path(kb_dir).resolve()) if kb_dir is not None else None,
            fleet=fleet,
            feedback=tuple(feedback),
        )
    except (BenchError, BackendError, ExecutorError) as exc:
        _usage_error(str(exc))
    for msg in doc["skipped"]:
        click.echo(msg, err=True)
    if fmt == "json":
        click.echo(json.dumps({k: v for k, v in doc.items() if k != "runs"}, indent=1))
        return
    click.echo((Path(out_dir) / "table.md").read_text(encoding="utf-8"))
    click.echo(
        f"{scenes} scenes in {doc['wall_s']} s on {doc['executor']}; wrote "
        + ", ".join(doc["files"])
    )


@bench.command("fleets")
@click.option("--fleets", default="three,six,nine", show_default=True, help="Comma-separated.")
@click.option("--scenes", type=click.IntRange(min=1), default=10, show_default=True)
@click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Scene i is seed + i."
)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
@click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True)
@click.option("--format", "fmt", type=click.Choice(["human", "json"]), default="human")
@quiet_option
@kb_dir_option  # its own --fleets, not the one --fleet of the other commands
def fleets_cmd(fleets, scenes, seed, out_dir, workers, fmt, quiet, kb_dir) -> None:
    """Fleet scaling: the unified mission (configuration full) flown on the same scenes with
    each fleet; mission time, success, coverage and survivors side by side."""
    import logging
    from pathlib import Path

    from crf_compiler.bench.fleet_scaling import run_fleet_scaling

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    names = tuple(n.strip() for n in fleets.split(",") if n.strip())
    if not names:
        _usage_error("--fleets: name at least one fleet")
    for name in names:
        load_kb_or_exit(kb_dir, fleet=name)  # a bad name stops here, not after an hour of flying
    out_dir_or_exit(out_dir)
    doc = run_fleet_scaling(
        out_dir,
        fleets=names,
        scenes=scenes,
        seed=seed,
        workers=workers,
        show_progress=fmt == "human" and not quiet,
        kb_dir=str(Path(kb_dir).resolve()) if kb_dir is not None else None,
    )
    if fmt == "json":
        click.echo(json.dumps(doc, indent=1))
        return
    click.echo(Path(doc["files"][1]).read_text(encoding="utf-8"))
    click.echo("wrote " + ", ".join(doc["files"]))


@bench.command("verifier")
@click.option("--scenes", type=click.IntRange(min=1), default=1, show_default=True)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--out", "out_dir", type=click.Path(file_okay=False), help="Write results.json.")
@click.option(
    "--no-fly", is_flag=True, help="Verifier only: skip the flights that tell real faults."
)
@click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True)
@click.option("--format", "fmt", type=click.Choice(["human", "json"]), default="human")
@quiet_option
def verifier_cmd(scenes, seed, out_dir, no_fly, workers, fmt, quiet) -> None:
    """Fault injection: per LLM-style fault, how often the verifier catches it, and whether the
    simulation shows it was real (recall, escapes, false alarms)."""
    import logging
    from pathlib import Path

    from crf_compiler.bench.verifier_bench import run_verifier_bench
    from crf_compiler.planning.factory import BackendOptions

    logging.basicConfig(level=logging.ERROR, format="%(levelname)s %(name)s: %(message)s")
    if out_dir:
        out_dir_or_exit(out_dir)
    with _spinner("crf bench verifier", quiet) as say:
        say(
            "fault injection", f"{scenes} scene(s), {'verifier only' if no_fly else 'with flights'}"
        )
        doc = run_verifier_bench(scenes, seed, BackendOptions(), fly=not no_fly, workers=workers)
    if out_dir:
        out = Path(out_dir)
        (out / "results.json").write_text(json.dumps(doc, indent=1), encoding="utf-8")
        (out / "table.md").write_text(doc["table"], encoding="utf-8")
    if fmt == "json":
        click.echo(json.dumps(doc["rows"], indent=1))
        return
    click.echo(doc["table"])
    if no_fly:
        click.echo("(--no-fly: 'real', 'escapes' and 'false alarms' need the flights)")
    click.echo(f"seeds {doc['seeds']}, {doc['wall_s']} s")


@bench.command("speed")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--repeats", type=click.IntRange(min=1), default=3, show_default=True)
@click.option("--no-fly", is_flag=True, help="Skip the flight (no real-time factor).")
@click.option("--format", "fmt", type=click.Choice(["human", "json"]), default="human")
@quiet_option
def speed_cmd(seed, repeats, no_fly, fmt, quiet) -> None:
    """Phase timings (parse, resolve, lower, check, plan, simulate) and check scaling."""
    import logging

    from crf_compiler.bench.speed import run_speed

    logging.basicConfig(level=logging.ERROR, format="%(levelname)s %(name)s: %(message)s")
    with _spinner("crf bench speed", quiet) as say:
        say("timing", f"{repeats} repeat(s) per phase{'' if no_fly else ', then a flight'}")
        r = run_speed(seed, repeats, fly=not no_fly)
    if fmt == "json":
        click.echo(json.dumps(r, indent=1))
        return
    m, p = r["mission"], r["parse"]
    click.echo(f"parse: {p['per_example_ms']} ms per example; 1,000 tasks {p['big_parse_ms']} ms")
    click.echo(
        f"unified mission on {m['scene']}: plan_mission {m['plan_mission_s']} s; "
        f"verify phases (median of {repeats}, ms): {m.get('verify_ms')}; "
        f"{m.get('segments')} segments"
    )
    if "real_time_factor" in m:
        click.echo(f"simulate: {m['simulate_s']} s wall, {m['real_time_factor']}x real time")
    for row in r["check_scaling"]:
        click.echo(
            f"check {row['uavs']:>2} UAVs, {row['segments']:>6} segments: "
            f"{row['check_ms']} ms ({row['ms_per_1000_segments']} ms / 1000 segments, "
            f"{row['ratio_to_3_uavs_1000']}x the 3-UAV 1,000-segment plan)"
        )
    for d in r["exact_vs_dense"]:
        click.echo(
            f"exact checks vs dense 0.1 s sampling of {', '.join(d['rules'])} on {d['plan']} "
            f"({d['uavs']} UAVs, {d['segments']} segments): {d['exact_ms']} ms vs "
            f"{d['dense_ms']} ms = {d['dense_over_exact']}x (CPU time "
            f"{d['dense_over_exact_cpu']}x); same codes: {d['same_codes']} "
            f"(exact {d['exact_codes']}, sampling {d['dense_codes']})"
        )
    cc, pc = r["cold_check"], r["plan_command"]
    click.echo(
        f"cold crf check (unified mission): {cc['check_s']} s vs bare import numpy, z3, lark "
        f"{cc['bare_imports_s']} s = {cc['ratio']}x (median of {cc['repeats']} fresh processes; "
        f"CPU time {cc['check_cpu_s']} s vs {cc['bare_imports_cpu_s']} s = {cc['ratio_cpu']}x)"
    )
    if "bytecode_cached" in cc:
        bc = cc["bytecode_cached"]
        click.echo(
            f"  with a bytecode cache: {bc['check_s']} s = {bc['ratio']}x (CPU time "
            f"{bc['check_cpu_s']} s = {bc['ratio_cpu']}x)"
        )
    click.echo(
        f"crf plan (unified intent): median {pc['median_s']} s of {pc['repeats']} fresh "
        f"processes {pc['samples_s']}; load average {pc['load_average_1min']}"
    )
    if "nine_uavs" in r:
        n = r["nine_uavs"]
        click.echo(
            f"nine UAVs (crf_compiler.bench.fleet_mission, scene seed {n['seed']}, "
            f"{n['segments']} segments, {n['verdict']}): verify phases (median, ms) "
            f"{n['verify_ms']}; cold crf check --fleet nine {n['cold_check_s']} s"
        )
        for kind, f in n.get("flight", {}).items():
            click.echo(
                f"  flight {kind}: {f['simulate_s']} s wall, {f['real_time_factor']}x real time; "
                f"success {f['success']}, {f['violations']} violation(s), {f['replans']} "
                f"replan(s), {f['failsafes']} failsafe(s)"
            )
    if "relay_syntheses" in r:
        rs = r["relay_syntheses"]
        click.echo(
            f"relay syntheses ({rs['syntheses']}, unified + avoid-northwest, scenes 0-14): median "
            f"{rs['median_s']} s, max {rs['max_s']} s, {rs['over_bound']} over {rs['bound_s']:g} s "
            f"(CPU median {rs['cpu_median_s']} s, max {rs['cpu_max_s']} s)"
        )
    click.echo(f"load average at the end: {r['load_average']}")
