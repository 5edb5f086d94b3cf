"""Mission benchmark figures: per-run rows to per-configuration means, deviations and failures."""

from __future__ import annotations

import math
import statistics
from collections import Counter

# The paper's B3 failure breakdown (wind zones, lost links, path-finding), from violation codes.
CAUSES = {
    "CRF-E307": "wind zones",
    "CRF-E401": "lost links",
    "CRF-E402": "lost links",
    "CRF-E301": "path-finding",
    "CRF-E308": "path-finding",
}
CAUSE_ORDER = (
    "wind zones",
    "lost links",
    "path-finding",
    "other violations",
    "objectives unmet",
    "not flown",
    "internal error",
)
METRICS = (
    "msr",
    "mapping_coverage",
    "search_coverage",
    "survivors_found",
    "survivors_in_reach",
    "mission_time_s",
    "floor_s",
    "time_over_floor",
    "searcher_wait_s",
    "relay_endurance_frac",
    "first_survivor_s",
    "last_survivor_s",
    "plan_s",
    "verify_s",
    "replans",
)


def failure_causes(run: dict) -> list[str]:
    """Why a run failed (empty for a success): its violations' causes, or why nothing flew."""
    if run["success"]:
        return []
    if run.get("error"):
        return ["internal error"]
    if not run["flown"]:
        return ["not flown"]
    causes = []
    for code in run["violation_codes"]:
        cause = CAUSES.get(code, "other violations" if code.startswith("CRF-E") else None)
        if cause and cause not in causes:
            causes.append(cause)
    return causes or ["objectives unmet"]


def _stat(values: list[float]) -> dict:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return {"mean": None, "std": None, "n": 0}
    std = statistics.stdev(vals) if len(vals) > 1 else 0.0
    return {"mean": round(statistics.fmean(vals), 4), "std": round(std, 4), "n": len(vals)}


def run_values(run: dict) -> dict:
    """The metric values of one run (fractions in 0..1; times in s; None when not measured)."""
    total = run["survivors_total"]
    in_reach = total - len(run.get("survivors_shadowed") or ())
    return {
        "msr": 1.0 if run["success"] else 0.0,
        "mapping_coverage": run["mapping_coverage"],
        "search_coverage": run["search_coverage"],
        "survivors_found": (run["survivors_found"] / total) if total else None,
        "survivors_in_reach": (run.get("survivors_found_in_reach", 0) / in_reach)
        if in_reach
        else None,
        "mission_time_s": run["mission_time_s"] if run["flown"] else None,
        "floor_s": run.get("floor_s"),
        "time_over_floor": run.get("time_over_floor") if run["flown"] else None,
        "searcher_wait_s": run.get("searcher_wait_s"),
        "relay_endurance_frac": run.get("relay_endurance_frac"),
        "first_survivor_s": run.get("first_survivor_s") if run["flown"] else None,
        "last_survivor_s": run.get("last_survivor_s") if run["flown"] else None,
        "plan_s": run["plan_s"],
        "verify_s": run["verify_s"],
        "replans": run["replans"] if run["flown"] else None,
    }


def config_row(config: str, runs: list[dict]) -> dict:
    """One configuration's row of results.json: every metric's mean and standard deviation
    over its runs, the success count and the failure breakdown."""
    values = [run_values(r) for r in runs]
    row = {"config": config, "runs": len(runs), "successes": sum(r["success"] for r in runs)}
    for m in METRICS:
        row[m] = _stat([v[m] for v in values])
    for m in ("mission_time_s", "time_over_floor", "relay_endurance_frac"):
        vals = [v[m] for v in values if v[m] is not None and math.isfinite(v[m])]
        row[m]["median"] = round(statistics.median(vals), 4) if vals else None
    counts = Counter(c for r in runs for c in failure_causes(r))
    row["failures"] = {c: counts.get(c, 0) for c in CAUSE_ORDER}
    row["flown"] = sum(r["flown"] for r in runs)
    return row


def summarise(configs: list[str], runs: list[dict]) -> list[dict]:
    """Rows in configuration order, each over the runs of that configuration."""
    return [config_row(c, [r for r in runs if r["config"] == c]) for c in configs]
