"""The benchmark's plans: the exact checks find every code dense 0.1 s sampling finds."""

from __future__ import annotations

from crf_compiler.bench.synthetic import (
    SAMPLED_CODES,
    bench_rules,
    bench_scene,
    dense_codes,
    per_check_ms,
    three_uav_plan,
)
from verifier.checks.run import check


def test_three_uav_bench_plan_exact_covers_dense_sampling():
    plan, rules, scene = three_uav_plan(), bench_rules(3), bench_scene(3)
    assert plan.segment_count > 300 and plan.duration_s > 2500
    rep = check(plan, rules, scene)
    exact = {c for c in rep.codes() if c in SAMPLED_CODES}
    assert dense_codes(plan, rules, scene) <= exact
    assert set(per_check_ms(plan, rules, scene)) >= {"mapping", "separation", "cover"}
