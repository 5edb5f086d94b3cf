"""Run the mission benchmark's scenes in worker processes and write results, table and plots."""

from __future__ import annotations

import json
import logging
import os
import platform
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from crf_compiler.bench.aggregate import summarise
from crf_compiler.bench.executors import describe, run_jobs
from crf_compiler.bench.mission import SceneJob, parse_configs
from crf_compiler.bench.report import forms_table, markdown_table, write_plots

log = logging.getLogger(__name__)


def _progress(enabled: bool):
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    return Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        disable=not enabled,
    )


def _execute(jobs: list[SceneJob], show_progress: bool, **where) -> list[dict]:
    runs: list[dict] = []
    with _progress(show_progress) as bar:
        task = bar.add_task("scenes", total=len(jobs))
        for job_runs in run_jobs(jobs, **where):
            runs += job_runs
            bar.advance(task)
    return runs


def run_mission_bench(
    out_dir: str | Path,
    *,
    scenes: int = 10,
    seed: int = 0,
    backend: Any = None,
    configs: str | None = None,
    workers: int = 2,
    executor: str = "local",
    scheduler: str | None = None,
    settings: Any = None,
    use_embeddings: bool = True,
    show_progress: bool = True,
    kb_dir: str | None = None,
    fleet: str | None = None,
    feedback: tuple[str, ...] = (),
) -> dict:
    """The unified mission over scenes generate_scene(seed + i), i < scenes, for each
    configuration; writes results.json, table.md, msr.png and runs.png into out_dir and
    returns the results document. `executor` is "local" (a process pool) or "dask" (the
    cluster at `scheduler`, else a LocalCluster). Raises BenchError / BackendError /
    ExecutorError on bad options. `kb_dir` and `fleet` choose the knowledge base and fleet as
    knowledge_base.kb.load_kb does (each worker loads it; scenes get a pad per fleet UAV).
    `feedback`: the operator's rejections, applied to every scene's plan in order as `crf plan
    --feedback` does; the backend's `coordinated_search` offers the coordinated form."""
    from crf_compiler.planning.factory import BackendOptions, check_options

    opts = backend or BackendOptions()
    check_options(opts)
    chosen, skipped = parse_configs(configs, opts.name)
    for msg in skipped:
        log.warning("%s", msg)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [
        SceneJob(i, seed + i, chosen, opts, settings, use_embeddings, kb_dir, fleet, feedback)
        for i in range(scenes)
    ]
    load_before = _load_average()
    t0 = time.perf_counter()
    where = {"executor": executor, "workers": max(1, workers), "scheduler": scheduler}
    runs = _execute(jobs, show_progress, **where)
    wall_s = time.perf_counter() - t0
    order = {c: k for k, c in enumerate(chosen)}
    runs.sort(key=lambda r: (order[r["config"]], r["scene_index"]))
    rows = summarise(list(chosen), runs)
    doc = {
        "format": "crf-bench-mission/1",
        "scenes": scenes,
        "seed": seed,
        "seeds": [j.seed for j in jobs],
        "backend": opts.name,
        **({"kb": str(kb_dir)} if kb_dir is not None else {}),
        **({"fleet": str(fleet)} if fleet is not None else {}),
        "configs": list(chosen),
        "feedback": list(feedback),
        "coordinated_search": _coordinated(opts),
        "fleet_tiers": opts.fleet_tiers,
        "skipped": skipped,
        "workers": workers,
        "executor": describe(executor, max(1, workers), scheduler),
        "settings": asdict(settings) if settings is not None else "runtime defaults",
        "machine": {"python": platform.python_version(), "cpu": platform.machine()},
        "wall_s": round(wall_s, 1),
        "load_average": {"start": load_before, "end": _load_average()},
        "rows": rows,
        "runs": runs,
    }
    (out / "results.json").write_text(json.dumps(doc, indent=1), encoding="utf-8")
    forms = forms_table(runs)
    table = markdown_table(rows, scenes) + _settings_line(doc) + (f"\n{forms}" if forms else "")
    (out / "table.md").write_text(table, encoding="utf-8")
    doc["files"] = [str(out / "results.json"), str(out / "table.md")]
    doc["files"] += [str(p) for p in write_plots(rows, runs, out)]
    return doc


def _load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages (None where the platform has none)."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def _coordinated(opts: Any) -> bool | None:
    """Whether the tactics planner offered the coordinated form (None: an LLM backend)."""
    from crf_compiler.planning.tactics import Policy

    if opts.name != "tactics":
        return None
    chosen = opts.coordinated_search
    return Policy().coordinated_search if chosen is None else chosen


def _settings_line(doc: dict) -> str:
    """The run's planner settings under the table: the forms offered and the feedback."""
    parts = []
    if doc["coordinated_search"] is not None:
        offered = "offered" if doc["coordinated_search"] else "not offered"
        parts.append(f"coordinated form {offered}")
    if doc.get("fleet_tiers"):
        parts.append("tier forms offered")
    if doc["feedback"]:
        parts.append("operator feedback, in order: " + "; ".join(repr(f) for f in doc["feedback"]))
    else:
        parts.append("no operator feedback")
    return "\nPlanner settings: " + ", ".join(parts) + ".\n"
