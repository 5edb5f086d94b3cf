"""`crf plan "INTENT" --scene S --out DIR`: the LLM-CRF pipeline, writing the solution package."""

from __future__ import annotations

import json
import logging
import sys

import click

from crf_compiler.cli import EXIT_OK, EXIT_PROBLEMS, EXIT_UNPROVEN, EXIT_USAGE
from crf_compiler.commands.llm_options import backend_options, backend_options_from, quiet_option
from knowledge_base.cli_support import (
    error_document,
    kb_option,
    load_kb_or_exit,
    load_scene_or_exit,
    out_dir_or_exit,
)

EXIT_BY_STATUS = {
    "ok": EXIT_OK,
    "invalid": EXIT_PROBLEMS,
    "clarification": EXIT_PROBLEMS,
    "unknown": EXIT_UNPROVEN,
    "unverified": EXIT_UNPROVEN,
}


def _fail(message: str) -> None:
    click.echo(f"crf plan: {message}", err=True)
    error_document([message])
    sys.exit(EXIT_USAGE)


def _load_inputs(scene_path: str, kb_dir: str | None, annotations: str | None):
    """The KB, the scene and the marks, as every command loads them: a bad file prints each
    problem on a line of its own and exits 1 (a bad --fleet, 2)."""
    from crf_compiler.grounding.context import AnnotationError, load_annotations

    kb = load_kb_or_exit(kb_dir)
    scene = load_scene_or_exit(scene_path, kb)
    marks = ()
    if annotations:
        try:
            marks = load_annotations(annotations, (*scene.area.min, *scene.area.max))
        except AnnotationError as exc:
            for problem in exc.problems:
                click.echo(f"error: {problem}", err=True)
            error_document(exc.problems)
            sys.exit(EXIT_PROBLEMS)
    return kb, scene, marks


def _backend(opts, kb, progress=None):
    from crf_compiler.llm import LlmError
    from crf_compiler.planning.factory import BackendError, build_backend

    try:
        return build_backend(opts, kb, progress)
    except (BackendError, LlmError) as exc:  # a configuration error: say it, no traceback
        _fail(f"{opts.name} backend: {exc}")


def _print_human(pkg, out_dir: str) -> None:
    if pkg.clarification is not None:
        click.echo(f"question: {pkg.clarification.question}")
    else:
        click.echo(f"summary: {pkg.summary}")
        click.echo(f"verdict: {pkg.verdict} ({verdict_note(pkg)})")
        for line in stop_reason(pkg):
            click.echo(line)
        for d in pkg.report.get("diagnostics", [])[:10]:
            line = (d.get("span") or {}).get("line", "?")
            click.echo(f"  {d['code']} line {line}: {d['message']}")
    for i, rev in enumerate(pkg.revisions, start=1):
        state = "honoured" if rev.get("honoured") else "NOT honoured"
        click.echo(f"feedback {i} ({state}): {rev['text']}")
        if rev.get("conflict"):
            click.echo(f"  conflict: {rev['conflict']['message']}")
        if rev.get("clarification"):
            click.echo(f"  question: {rev['clarification']['question']}")
        for change in rev.get("changes", [])[:20]:
            click.echo(f"  {change}")
    click.echo(f"wrote {out_dir}/package.json", err=True)


def verdict_note(pkg) -> str:
    """`unified-sar, 2 attempt(s)`, or just the count when no candidate was kept."""
    count = f"{len(pkg.attempts)} attempt(s)"
    return f"{pkg.candidate}, {count}" if pkg.candidate else count


def stop_reason(pkg) -> list[str]:
    """Why planning stopped without a usable program, and what the last attempt was told."""
    if pkg.verdict == "valid" or pkg.clarification is not None:
        return []
    lines = [f"stopped: {pkg.stopped}"] if pkg.stopped else []
    last = pkg.attempts[-1] if pkg.attempts else None
    error = getattr(last, "error", None)
    if error and error not in (pkg.stopped or ""):
        lines.append(f"  last attempt: {error}")
    return lines


def _utterance(intent: str | None, audio: str | None, fmt: str):
    """The operator's words, and the transcript record when they were spoken."""
    if audio is None:
        if not intent:
            _fail("give the INTENT text or --audio FILE")
        return intent, None
    if intent:
        _fail("give either the INTENT text or --audio, not both")
    from crf_compiler.grounding.voice import VoiceError, transcribe

    try:
        heard = transcribe(audio)
    except VoiceError as exc:
        _fail(f"audio: {exc}")
    if not heard.text.strip():
        _fail(f"audio: nothing was heard in {audio}")
    click.echo(f"heard: {heard.text}", err=fmt == "json")
    record = {
        "file": str(audio),
        "transcript": heard.text,
        "language": heard.language,
        "duration_s": round(heard.duration_s, 3),
    }
    return heard.text, record


@click.command()
@click.argument("intent", required=False)
@click.option(
    "--scene",
    "scene_path",
    required=True,
    type=click.Path(exists=True, dir_okay=False),
    help="The scene (crf-scene/1 JSON).",
)
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Folder for mission.crf, report.json and package.json.",
)
@click.option("--feedback", multiple=True, help="Operator rejection, in order (repeatable).")
@click.option(
    "--annotations",
    type=click.Path(exists=True, dir_okay=False),
    help="Marks on the map (JSON).",
)
@click.option("--audio", type=click.Path(dir_okay=False), help="Spoken intent (speech to text).")
@click.option("--no-kb", is_flag=True, help="LLM backends: plan without the knowledge base.")
@kb_option
@backend_options
@click.option(
    "--grounder",
    "grounder_name",
    default="auto",
    show_default=True,
    type=click.Choice(["auto", "rules", "llm"]),
    help="Intent grounding (auto: the LLM for LLM backends, else rules).",
)
@click.option("--record", type=click.Path(dir_okay=False), help="Record LLM exchanges (JSONL).")
@click.option(
    "--replay", type=click.Path(dir_okay=False), help="Answer from a recording, no model."
)
@click.option(
    "--max-rounds",
    default=3,
    show_default=True,
    type=click.IntRange(0, 10),
    help="Repair rounds after the first attempt.",
)
@click.option("--format", "fmt", default="human", type=click.Choice(["human", "json"]))
@click.option(
    "--explain-grounding",
    is_flag=True,
    help="Show which words became which part of the Intention XML.",
)
@click.option(
    "--embeddings",
    is_flag=True,
    help="Find the nearest exemplar by sentence embeddings (needs torch; seconds to load) "
    "instead of lexical similarity.",
)
@quiet_option
@click.option("-v", "--verbose", is_flag=True)
def plan(
    intent,
    scene_path,
    out_dir,
    feedback,
    annotations,
    audio,
    no_kb,
    kb_dir,
    backend_opts,
    grounder_name,
    record,
    replay,
    max_rounds,
    fmt,
    explain_grounding,
    embeddings,
    quiet,
    verbose,
) -> None:
    """Ground INTENT, plan it, verify, repair, apply feedback; write the solution package."""
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING, stream=sys.stderr)
    from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
    from crf_compiler.llm import LlmError
    from crf_compiler.pipeline import plan_mission
    from crf_compiler.progress import reporter

    opts = backend_options_from(
        backend_opts, record=record, replay=replay, use_kb=not no_kb, grounder=grounder_name
    )
    kb, scene, marks = _load_inputs(scene_path, kb_dir, annotations)
    out_dir_or_exit(out_dir)  # before planning (an LLM's answers cost), not after
    progress = reporter("crf plan", quiet=quiet)
    chosen = _backend(opts, kb, progress)
    utterance, heard = _utterance(intent, audio, fmt)
    context = ContextPackage(utterance, world_state_from_scene(scene, kb), marks)
    try:
        with progress:
            pkg = plan_mission(
                context,
                kb,
                backend=chosen.planner,
                grounder=chosen.grounder,
                feedback=tuple(feedback),
                max_rounds=max_rounds,
                use_embeddings=embeddings,
                progress=progress,
            )
    except LlmError as exc:
        _fail(f"{opts.name} backend: {exc}")
    finally:
        chosen.close()
    if heard is not None:
        pkg.context["audio"] = heard
    ground_usage = getattr(chosen.grounder, "last_usage", None)
    if ground_usage:
        pkg.usage["ground"] = ground_usage
    try:
        pkg.write(out_dir)
    except OSError as exc:
        _fail(f"cannot write to {out_dir}: {exc.strerror}")
    if explain_grounding and pkg.intent is not None:
        from crf_compiler.grounding.explain import explain_grounding as explain

        click.echo("grounding:\n  " + "\n  ".join(explain(pkg.intent)), err=fmt == "json")
    if fmt == "json":
        click.echo(json.dumps(pkg.to_json(), indent=2))
    else:
        _print_human(pkg, out_dir)
    code = EXIT_BY_STATUS.get(pkg.status, EXIT_PROBLEMS)
    if code == EXIT_OK and not pkg.feedback_honoured:
        code = EXIT_PROBLEMS
    sys.exit(code)
