"""`crf bench speed` (relay part): the wall time of every relay synthesis while verifying the
unified mission and the avoid-northwest example on generated scenes (issue 17's bound: none
over 5 s; synthesis itself stops at counts - knots, windows, z3's rlimit - never at a clock)."""

from __future__ import annotations

import contextlib
import statistics
import time
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
MISSIONS = ("unified-sar.crf", "avoid-northwest.crf")
BOUND_S = 5.0


@contextlib.contextmanager
def _timed_syntheses(out: list[dict]):
    """Every synthesise_track the lowering calls, timed (wall and CPU) into `out`."""
    from verifier.lowering import flight

    inner = flight.synthesise_track

    def timed(req):
        w0, c0 = time.perf_counter(), time.process_time()
        res = inner(req)
        out.append({"wall_s": time.perf_counter() - w0, "cpu_s": time.process_time() - c0,
                    "status": res.status, "method": (res.stats or {}).get("method")})  # fmt: skip
        return res

    flight.synthesise_track = timed
    try:
        yield
    finally:
        flight.synthesise_track = inner


def relay_syntheses(scenes=range(15), missions=MISSIONS) -> dict:
    """Each mission verified on generate_scene(s) for s in scenes: per synthesis its wall and
    CPU seconds; the count, median, max and the number over BOUND_S."""
    from knowledge_base.generator import generate_scene
    from knowledge_base.kb import load_kb
    from verifier import verify

    kb = load_kb()
    runs: list[dict] = []
    for name in missions:
        text = (EXAMPLES / name).read_text()
        for seed in scenes:
            found: list[dict] = []
            with _timed_syntheses(found):
                verify(text, name, generate_scene(seed), kb)
            runs += [{"mission": name, "scene": seed, **r} for r in found]
    wall = [r["wall_s"] for r in runs] or [0.0]
    cpu = [r["cpu_s"] for r in runs] or [0.0]
    slowest = max(runs, key=lambda r: r["wall_s"], default=None)
    return {
        "syntheses": len(runs),
        "median_s": round(statistics.median(wall), 3),
        "max_s": round(max(wall), 3),
        "over_bound": sum(w > BOUND_S for w in wall),
        "bound_s": BOUND_S,
        "cpu_median_s": round(statistics.median(cpu), 3),
        "cpu_max_s": round(max(cpu), 3),
        "slowest": None if slowest is None else {k: slowest[k] for k in ("mission", "scene")},
        "statuses": sorted({r["status"] for r in runs}),
    }
