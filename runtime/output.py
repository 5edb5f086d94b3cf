"""Write a simulation's outputs into a folder: metrics.json, trace.jsonl and plots."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from runtime.flight import SimResult

log = logging.getLogger(__name__)


def write_trace(result: SimResult, path: Path) -> None:
    """The trace as JSON lines (header, decimated states, events, decisions, violations, end)."""
    with path.open("w", encoding="utf-8") as fh:
        for line in result.trace_events:
            fh.write(json.dumps(line, sort_keys=True, separators=(",", ":")) + "\n")


def write_outputs(result: SimResult, out_dir: str | Path, *, plots: bool = True) -> list[Path]:
    """Write metrics.json, trace.jsonl and (optionally) the PNG plots; return the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics = out / "metrics.json"
    metrics.write_text(
        json.dumps(result.metrics, indent=1, sort_keys=True) + "\n", encoding="utf-8"
    )
    trace = out / "trace.jsonl"
    write_trace(result, trace)
    files = [metrics, trace]
    if plots:
        from runtime.plots import write_plots

        files += write_plots(result, out)
    if result.marks:
        note = out / "UNVERIFIED.txt"
        note.write_text("\n".join(result.marks) + "\n", encoding="utf-8")
        files.append(note)
    log.info("wrote %s", ", ".join(str(f) for f in files))
    return files
