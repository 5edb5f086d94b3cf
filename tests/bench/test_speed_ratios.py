"""`crf bench speed`'s exact-vs-sampling comparison and relay-synthesis timing (shapes and
verdicts only: the figures themselves live in the benchmark, not in tests)."""

from __future__ import annotations

from crf_compiler.bench.speed import dense_ratio
from crf_compiler.bench.speed_relay import relay_syntheses


def test_dense_ratio_reports_medians_in_wall_and_cpu_time_with_identical_codes():
    d = dense_ratio(1)
    assert d["same_codes"] and d["exact_codes"]  # the 3-UAV fault plan breaks rules
    assert d["repeats"]["dense"] >= 5 and d["repeats"]["exact"] >= 9
    assert d["exact_ms"] > 0 and d["dense_cpu_ms"] > 0 and d["dense_over_exact_cpu"] > 0


def test_relay_syntheses_are_counted_per_mission_and_scene():
    r = relay_syntheses(scenes=range(1), missions=("unified-sar.crf",))
    assert r["syntheses"] == 1 and r["statuses"] == ["ok"]
    assert r["max_s"] >= r["median_s"] > 0 and r["over_bound"] in (0, 1)
    assert r["slowest"] == {"mission": "unified-sar.crf", "scene": 0}
