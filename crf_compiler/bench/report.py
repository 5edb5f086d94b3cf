"""The mission benchmark's Markdown table (the paper's Table 1 layout) and its plots."""

from __future__ import annotations

from pathlib import Path

from crf_compiler.bench.aggregate import CAUSE_ORDER

HEADINGS = {
    "no-feedback": "Ours w/o Feedback (B3)",
    "full": "Ours (Full)",
    "unverified": "Unverified",
    "direct": "LLM-Direct (B2)",
}
# (metric key, row label, scale, decimals): rows of the table, as the paper's Table 1.
TABLE_ROWS = (
    ("msr", "Mission Success Rate (%)", 100.0, 1),
    ("mapping_coverage", "Mapping Coverage (%)", 100.0, 1),
    ("search_coverage", "Search Coverage (%)", 100.0, 1),
    ("survivors_found", "Survivors Found (%)", 100.0, 1),
    ("survivors_in_reach", "Survivors found of those in reach (%)", 100.0, 1),
    ("mission_time_s", "Total Mission Time (s)", 1.0, 0),
    ("floor_s", "Physical floor (s)", 1.0, 0),
    ("time_over_floor", "Mission time / floor", 1.0, 2),
    ("searcher_wait_s", "Searcher's wait before its first lane (s)", 1.0, 0),
    ("relay_endurance_frac", "Relay airborne / usable endurance (%)", 100.0, 1),
    ("first_survivor_s", "Time to first survivor found (s)", 1.0, 0),
    ("last_survivor_s", "Time to last survivor found (s)", 1.0, 0),
    ("plan_s", "Planning time (s)", 1.0, 1),
    ("verify_s", "Verification time (s)", 1.0, 2),
    ("replans", "Re-plans in flight", 1.0, 1),
)


def _cell(stat: dict, scale: float, decimals: int, with_std: bool) -> str:
    if stat["mean"] is None:
        return "n/a"
    mean = f"{stat['mean'] * scale:.{decimals}f}"
    if not with_std:
        return mean
    cell = f"{mean} ± {stat['std'] * scale:.{decimals}f}"
    if stat.get("median") is not None:
        cell += f" (median {stat['median'] * scale:.{decimals}f})"
    return cell


def markdown_table(rows: list[dict], scenes: int) -> str:
    """Rows are metrics, columns configurations; means ± standard deviations over the runs."""
    head = "| Metric | " + " | ".join(HEADINGS.get(r["config"], r["config"]) for r in rows) + " |"
    lines = [head, "|---|" + "---|" * len(rows)]
    for key, label, scale, dec in TABLE_ROWS:
        cells = [_cell(r[key], scale, dec, key != "msr") for r in rows]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for cause in CAUSE_ORDER:
        cells = [str(r["failures"][cause]) for r in rows]
        lines.append(f"| Failures: {cause} (runs) | " + " | ".join(cells) + " |")
    lines.append("| Runs flown / runs | " + " | ".join(f"{r['flown']} / {r['runs']}" for r in rows))
    lines[-1] += " |"
    note = (
        f"\nMeans ± standard deviations over {scenes} generated scenes. Coverage and survivors "
        "count runs that did not fly as 0; mission time and re-plans are over the runs flown. "
        "A failed run may have several causes. The paper's NASA-TLX row needs human operators "
        "and is not measured.\n"
    )
    return "\n".join(lines) + "\n" + note


def forms_table(runs: list[dict]) -> str:
    """The planned mission time of each form the planner offered on the `full` runs: mean over
    the scenes where it verified, how often it verified, and how often it was chosen."""
    full = [r for r in runs if r.get("config") == "full" and r.get("planned_forms")]
    names = sorted({n for r in full for n in r["planned_forms"]})
    if not names:
        return ""
    lines = ["| Form offered | Planned time (min) | Verified | Chosen |", "|---|---|---|---|"]
    for n in names:
        times = [r["planned_forms"][n] for r in full if r["planned_forms"].get(n) is not None]
        mean = f"{sum(times) / len(times) / 60:.1f}" if times else "n/a"
        chosen = sum(1 for r in full if r.get("chosen_form") == n)
        lines.append(f"| {n} | {mean} | {len(times)} / {len(full)} | {chosen} |")
    return "\n".join(lines) + "\n"


def write_plots(rows: list[dict], runs: list[dict], out_dir: Path) -> list[Path]:
    """Success rate per configuration, and per-run coverage and mission time (PNG, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    configs = [r["config"] for r in rows]
    labels = [HEADINGS.get(c, c) for c in configs]
    files = []
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.bar(labels, [100.0 * (r["msr"]["mean"] or 0.0) for r in rows], color="#4477aa")
    ax.set_ylabel("mission success rate (%)")
    ax.set_ylim(0, 100)
    ax.tick_params(axis="x", labelsize=8)
    fig.tight_layout()
    files.append(out_dir / "msr.png")
    fig.savefig(files[-1], dpi=100)
    plt.close(fig)

    panels = (
        ("search_coverage", "search coverage (%)", 100.0),
        ("survivors", "survivors found (%)", 100.0),
        ("mission_time_s", "mission time (s)", 1.0),
        ("time_over_floor", "mission time / floor", 1.0),
        ("relay_endurance_frac", "relay airborne / usable (%)", 100.0),
    )
    fig, axes = plt.subplots(1, len(panels), figsize=(11, 3.5))
    for ax, (key, title, scale) in zip(axes, panels, strict=True):
        data = [[v * scale for v in _values(runs, c, key)] for c in configs]
        for i, vals in enumerate(data):
            ax.scatter([i] * len(vals), vals, s=14, alpha=0.7)
        means = [sum(v) / len(v) if v else float("nan") for v in data]
        ax.plot(range(len(configs)), means, "k_", markersize=20)
        ax.set_xticks(range(len(configs)), labels, fontsize=7, rotation=15)
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    files.append(out_dir / "runs.png")
    fig.savefig(files[-1], dpi=100)
    plt.close(fig)
    return files


def _values(runs: list[dict], config: str, key: str) -> list[float]:
    out = []
    for r in runs:
        if r["config"] != config:
            continue
        if key == "survivors":
            if r["survivors_total"]:
                out.append(r["survivors_found"] / r["survivors_total"])
        elif key in ("mission_time_s", "time_over_floor", "relay_endurance_frac"):
            if r["flown"] and r.get(key) is not None:
                out.append(r[key])
        else:
            out.append(r[key])
    return out
