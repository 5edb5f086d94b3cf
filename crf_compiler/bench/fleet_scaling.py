"""Fleet scaling (issue 18): the unified mission, configuration `full`, flown on the same
generated scenes with several fleets; one table and one plot that compare them."""

from __future__ import annotations

import json
import math
import statistics
from collections import Counter
from pathlib import Path
from typing import Any

from crf_compiler.bench.runner import run_mission_bench
from knowledge_base.kb import PAPER_FLEET_NAMES, load_kb

DEFAULT_FLEETS = ("three", "six", "nine")


def _median(values: list[float]) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return round(statistics.median(vals), 1) if vals else None


def _mean(values: list[float]) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return round(statistics.fmean(vals), 4) if vals else None


def _times(runs: list[dict]) -> dict[int, float]:
    """Mission time per scene seed, flown runs only."""
    return {r["seed"]: r["mission_time_s"] for r in runs if r["flown"] and r["mission_time_s"]}


def _planned(run: dict) -> float | None:
    """The planned time of the form the planner chose, when it verified."""
    return (run.get("planned_forms") or {}).get(run.get("chosen_form"))


def fleet_row(fleet: str, uavs: int, runs: list[dict], reference: list[dict] | None) -> dict:
    """One fleet's figures over its runs; the time ratio is against `reference` (the first
    fleet's runs) on the scenes both flew, as a ratio of medians and a median of ratios."""
    n = len(runs)
    found = sum(r["survivors_found"] for r in runs)
    total = sum(r["survivors_total"] for r in runs)
    in_reach = total - sum(len(r.get("survivors_shadowed") or ()) for r in runs)
    found_in_reach = sum(r.get("survivors_found_in_reach", 0) for r in runs)
    times = _times(runs)
    row = {
        "fleet": fleet,
        "uavs": uavs,
        "runs": n,
        "successes": sum(r["success"] for r in runs),
        "flown": sum(r["flown"] for r in runs),
        "mapping_coverage": _mean([r["mapping_coverage"] for r in runs]),
        "search_coverage": _mean([r["search_coverage"] for r in runs]),
        "survivors_found": round(found / total, 4) if total else None,
        "survivors_in_reach": round(found_in_reach / in_reach, 4) if in_reach else None,
        "median_mission_time_s": _median(list(times.values())),
        "median_planned_time_s": _median([_planned(r) for r in runs]),
        "time_ratio_of_medians": None,
        "median_time_ratio": None,
        "chosen_forms": dict(sorted(Counter(r.get("chosen_form") or "-" for r in runs).items())),
    }
    if reference is not None:
        ref = _times(reference)
        both = sorted(set(ref) & set(times))
        if both:
            mine = statistics.median(times[s] for s in both)
            theirs = statistics.median(ref[s] for s in both)
            row["time_ratio_of_medians"] = round(mine / theirs, 3)
            row["median_time_ratio"] = round(statistics.median(times[s] / ref[s] for s in both), 3)
            row["scenes_compared"] = len(both)
    return row


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100.0 * v:.1f}"


def _num(v: float | None, fmt: str = "{:.0f}") -> str:
    return "-" if v is None else fmt.format(v)


def markdown(rows: list[dict], scenes: int, seed: int) -> str:
    """The fleet-scaling table (README form)."""
    head = (
        f"Unified mission, configuration `full`, generated scenes {seed}-{seed + scenes - 1}, "
        "flown with refinement.\n\n"
        "| fleet | UAVs | success | mapping % | search % | survivors % | in reach % "
        "| median time (s) | time vs first fleet (ratio of medians) | median of per-scene ratios |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = [
        f"| {r['fleet']} | {r['uavs']} | {r['successes']}/{r['runs']} "
        f"| {_pct(r['mapping_coverage'])} | {_pct(r['search_coverage'])} "
        f"| {_pct(r['survivors_found'])} | {_pct(r['survivors_in_reach'])} "
        f"| {_num(r['median_mission_time_s'])} "
        f"| {_num(r['time_ratio_of_medians'], '{:.2f}x')} "
        f"| {_num(r['median_time_ratio'], '{:.2f}x')} |"
        for r in rows
    ]
    return head + "\n".join(lines) + "\n"


def write_plot(rows: list[dict], per_fleet: dict[str, list[dict]], path: Path) -> Path:
    """Mission time per scene for each fleet (points, median bar) and success per fleet."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_t, ax_s) = plt.subplots(1, 2, figsize=(9, 3.5))
    labels = [f"{r['fleet']} ({r['uavs']})" for r in rows]
    for i, r in enumerate(rows):
        times = list(_times(per_fleet[r["fleet"]]).values())
        ax_t.scatter([i] * len(times), times, s=14, alpha=0.7)
        if r["median_mission_time_s"] is not None:
            ax_t.plot([i], [r["median_mission_time_s"]], "k_", markersize=24)
    ax_t.set_xticks(range(len(rows)), labels)
    ax_t.set_ylabel("mission time (s)")
    ax_t.set_title("mission time per scene (bar: median)", fontsize=9)
    ax_s.bar(labels, [100.0 * r["successes"] / max(1, r["runs"]) for r in rows], color="#4477aa")
    ax_s.set_ylim(0, 100)
    ax_s.set_ylabel("mission success (%)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def run_fleet_scaling(
    out_dir: str | Path,
    *,
    fleets: tuple[str, ...] = DEFAULT_FLEETS,
    scenes: int = 10,
    seed: int = 0,
    workers: int = 2,
    executor: str = "local",
    scheduler: str | None = None,
    show_progress: bool = True,
    kb_dir: str | None = None,
) -> dict:
    """Run the mission benchmark (config `full`) for each fleet into out_dir/<fleet>/ and write
    fleets.json, fleets.md and fleets.png comparing them (the first fleet is the reference)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    per_fleet: dict[str, list[dict]] = {}
    rows: list[dict] = []
    for name in fleets:
        kb = load_kb(kb_dir, fleet=name)
        doc: dict[str, Any] = run_mission_bench(
            out / Path(name).stem,
            scenes=scenes,
            seed=seed,
            configs="full",
            workers=workers,
            executor=executor,
            scheduler=scheduler,
            show_progress=show_progress,
            kb_dir=kb_dir,
            fleet=None if name in PAPER_FLEET_NAMES else name,
        )
        per_fleet[name] = doc["runs"]
        reference = per_fleet[fleets[0]] if name != fleets[0] else None
        rows.append(fleet_row(name, len(kb.fleet), doc["runs"], reference))
    summary = {
        "format": "crf-bench-fleets/1",
        "scenes": scenes,
        "seed": seed,
        "fleets": list(fleets),
        "rows": rows,
    }
    (out / "fleets.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
    (out / "fleets.md").write_text(markdown(rows, scenes, seed), encoding="utf-8")
    write_plot(rows, per_fleet, out / "fleets.png")
    summary["files"] = [str(out / f) for f in ("fleets.json", "fleets.md", "fleets.png")]
    return summary
