"""`crf bench speed`: parse, lower, check, simulate and plan timings on a generated scene, and
how checking grows with UAVs (3, 10, 30) and segments; medians over repeats, and ratios."""

from __future__ import annotations

import logging
import os
import statistics
import time

from crf_compiler.bench.timing import median_ms

log = logging.getLogger(__name__)
FILE = "mission.crf"


def mission_phases(seed: int, repeats: int, settings=None, fly: bool = True) -> dict:
    """Medians in ms of each verifier phase on the unified mission of generate_scene(seed);
    the planner's time (once) and one flight's real-time factor."""
    from crf_compiler.bench.mission import _plan, _refiner
    from crf_compiler.planning.factory import BackendOptions
    from knowledge_base.generator import generate_scene
    from knowledge_base.kb import load_kb
    from verifier import verify

    kb = load_kb()
    scene = generate_scene(seed)
    pkg, plan_s = _plan(scene, kb, BackendOptions(), False)
    out: dict = {"seed": seed, "scene": scene.name, "plan_mission_s": round(plan_s, 2)}
    if not pkg.program:
        out["error"] = f"the planner gave no program ({pkg.status})"
        return out
    samples: dict[str, list[float]] = {}
    v = None
    for _ in range(repeats):
        v = verify(pkg.program, FILE, scene, kb)
        for phase, ms in v.timings_ms.items():
            samples.setdefault(phase, []).append(ms)
    out["verify_ms"] = {k: round(statistics.median(s), 1) for k, s in samples.items()}
    out["verdict"] = v.verdict
    if v.plan is not None:
        out["segments"] = v.plan.segment_count
        out["planned_duration_s"] = round(v.plan.duration_s, 1)
    if fly and v.plan is not None and v.verdict == "valid":
        from runtime import simulate

        t0 = time.perf_counter()
        sim = simulate(
            v.plan,
            scene,
            kb,
            seed=seed,
            replan=True,
            verification=v,
            settings=settings,
            refine=_refiner(pkg.program, scene, kb),
        )
        wall = time.perf_counter() - t0
        out["simulate_s"] = round(wall, 2)
        out["real_time_factor"] = round(sim.metrics["mission_time_s"] / wall, 1)
    return out


def check_scaling(repeats: int, uavs=(3, 10, 30), segments=(1_000, 10_000)) -> list[dict]:
    """verifier.checks.run on synthetic plans (crf_compiler.bench.synthetic): median ms, and ms per 1,000
    segments, for each number of UAVs and of segments."""
    from crf_compiler.bench.synthetic import bench_rules, bench_scene, swarm_plan
    from verifier.checks.run import check

    rows = []
    for n in uavs:
        scene, rules = bench_scene(n), bench_rules(n)
        for segs in segments:
            plan = swarm_plan(n, segs)
            ms = median_ms(lambda p=plan, r=rules, s=scene: check(p, r, s), repeats)
            count = plan.segment_count
            rows.append(
                {
                    "uavs": n,
                    "segments": count,
                    "check_ms": round(ms, 1),
                    "ms_per_1000_segments": round(1000 * ms / count, 2),
                }
            )
    return rows


def dense_ratio(repeats: int, plan=None, rules=None, scene=None, kb=None, label="3 UAVs") -> dict:
    """Exact checking against dense 0.1 s sampling of the same rules (SAMPLED_RULES of
    crf_compiler.bench.synthetic, both sides timed from the plan's waypoints): the ratio of
    their times and whether they find the same codes. Default: the 3-UAV benchmark plan."""
    from crf_compiler.bench.synthetic import (
        SAMPLED_RULES,
        bench_rules,
        bench_scene,
        dense_codes,
        exact_codes,
        three_uav_plan,
    )

    if plan is None:
        plan, rules, scene = three_uav_plan(), bench_rules(3), bench_scene(3)
    # Both sides: medians of several runs, alternating, in wall and in CPU time (on shared,
    # loaded cores the CPU time is the steadier of the two).
    exact_run = lambda: exact_codes(plan, rules, scene, kb)  # noqa: E731
    dense_run = lambda: dense_codes(plan, rules, scene)  # noqa: E731
    n_exact, n_dense = max(repeats, 9), max(repeats, 5)
    (exact_ms, exact_cpu), (dense_ms, dense_cpu) = _paired_medians(
        exact_run, n_exact, dense_run, n_dense
    )
    exact, dense = exact_run(), dense_run()
    return {
        "plan": label,
        "rules": list(SAMPLED_RULES),
        "uavs": len(plan.uavs),
        "segments": plan.segment_count,
        "repeats": {"exact": n_exact, "dense": n_dense},
        "exact_ms": round(exact_ms, 2),
        "dense_ms": round(dense_ms, 1),
        "dense_over_exact": round(dense_ms / exact_ms, 1),
        "exact_cpu_ms": round(exact_cpu, 2),
        "dense_cpu_ms": round(dense_cpu, 1),
        "dense_over_exact_cpu": round(dense_cpu / exact_cpu, 1),
        "exact_codes": sorted(exact),
        "dense_codes": sorted(dense),
        "same_codes": exact == dense,
        "exact_finds_all_dense": exact >= dense,
    }


def _paired_medians(a, n_a: int, b, n_b: int) -> tuple[tuple[float, float], ...]:
    """((wall ms, CPU ms) of a, of b): medians, after one warm-up each; the runs interleave so
    that a change of load touches both sides alike."""
    a(), b()
    samples: dict[int, list[tuple[float, float]]] = {0: [], 1: []}
    for i in range(max(n_a, n_b)):
        for side, fn, n in ((0, a, n_a), (1, b, n_b)):
            if i < n:
                w0, c0 = time.perf_counter(), time.process_time()
                fn()
                samples[side].append((time.perf_counter() - w0, time.process_time() - c0))
    return tuple(
        (1000 * statistics.median(w for w, _ in s), 1000 * statistics.median(c for _, c in s))
        for s in (samples[0], samples[1])
    )


def dense_ratios(seed: int, repeats: int) -> list[dict]:
    """dense_ratio on the unified mission (examples/unified-sar.crf on generate_scene(seed)),
    on the 30-UAV 10,000-segment plan and on the 3-UAV benchmark plan."""
    from pathlib import Path

    from crf_compiler.bench.synthetic import bench_rules, bench_scene, swarm_plan
    from knowledge_base.generator import generate_scene
    from knowledge_base.kb import load_kb
    from verifier import verify

    out = []
    path = Path(__file__).resolve().parents[2] / "examples" / "unified-sar.crf"
    kb, scene = load_kb(), generate_scene(seed)
    v = verify(path.read_text(), path.name, scene, kb)
    if v.plan is not None:
        label = f"unified mission on {scene.name}"
        out.append(dense_ratio(repeats, v.plan, v.rules, scene, kb, label))
    swarm = swarm_plan(30, 10_000)
    out.append(dense_ratio(repeats, swarm, bench_rules(30), bench_scene(30), None, "30 UAVs"))
    out.append(dense_ratio(repeats))
    return out


def _fresh_runs_s(argv: list[str], repeats: int) -> list[float]:
    """Wall seconds of `repeats` fresh Python processes running argv (output discarded)."""
    return [w for w, _ in _fresh_runs(argv, repeats)]


def _fresh_runs(argv: list[str], repeats: int, env=None) -> list[tuple[float, float]]:
    """(wall, CPU) seconds of `repeats` fresh Python processes running argv (with `env`, else
    this one's); CPU is the child's user + system time."""
    import resource
    import subprocess
    import sys

    samples = []
    for _ in range(repeats):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *argv], capture_output=True, check=False, env=env)
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        samples.append((wall, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime))
    return samples


def cold_check(seed: int, repeats: int = 5) -> dict:
    """A cold `crf check examples/unified-sar.crf --scene S` process against a bare
    `import numpy, z3, lark` one: medians of `repeats` fresh processes each, and their ratio
    (issue 17's target: <= 4x), in wall and in CPU time. Also with a bytecode cache: where
    PYTHONDONTWRITEBYTECODE is set (as in some sandboxes) every start compiles crf's ~130
    modules from source, which site-packages' compiled numpy, z3 and lark never do; the cache
    lives in a temporary directory (PYTHONPYCACHEPREFIX), the checkout is not touched."""
    import os
    import tempfile
    from pathlib import Path

    from knowledge_base.generator import generate_scene
    from knowledge_base.scene import scene_to_json

    mission = Path(__file__).resolve().parents[2] / "examples" / "unified-sar.crf"
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "scene.json"
        scene.write_text(scene_to_json(generate_scene(seed)), encoding="utf-8")
        argv = ["-m", "crf_compiler.cli", "check", str(mission), "--scene", str(scene)]
        cached = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        cached["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        _fresh_runs(argv, 1, cached)  # fills the cache
        runs: dict[str, list] = {"bare": [], "check": [], "cached": []}
        for _ in range(repeats):  # interleaved, so that all see the same load
            runs["bare"] += _fresh_runs(["-c", "import numpy, z3, lark"], 1)
            runs["check"] += _fresh_runs(argv, 1)
            runs["cached"] += _fresh_runs(argv, 1, cached)
    wall = {k: statistics.median(w for w, _ in v) for k, v in runs.items()}
    cpu = {k: statistics.median(u for _, u in v) for k, v in runs.items()}
    b, c, bc = wall["bare"], wall["check"], cpu["bare"]
    return {"repeats": repeats, "bare_imports_s": round(b, 3), "check_s": round(c, 3),
            "ratio": round(c / b, 1), "bare_imports_cpu_s": round(bc, 3),
            "check_cpu_s": round(cpu["check"], 3), "ratio_cpu": round(cpu["check"] / bc, 1),
            "bytecode_cached": {"check_s": round(wall["cached"], 3),
                                "ratio": round(wall["cached"] / b, 1),
                                "check_cpu_s": round(cpu["cached"], 3),
                                "ratio_cpu": round(cpu["cached"] / bc, 1)}}  # fmt: skip


def plan_command(seed: int, repeats: int) -> dict:
    """`crf plan` of the unified intent on generate_scene(seed) in fresh processes: the median
    wall seconds of `repeats` runs (issue 17's target: <= 8 s) and the load average then."""
    import tempfile
    from pathlib import Path

    from crf_compiler.bench.demo_run import UNIFIED_INTENT
    from knowledge_base.generator import generate_scene
    from knowledge_base.scene import scene_to_json

    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "scene.json"
        scene.write_text(scene_to_json(generate_scene(seed)), encoding="utf-8")
        argv = ["-m", "crf_compiler.cli", "plan", UNIFIED_INTENT, "--scene", str(scene),
                "--out", str(Path(tmp) / "out"), "--quiet"]  # fmt: skip
        samples = _fresh_runs_s(argv, repeats)
    return {"repeats": repeats, "median_s": round(statistics.median(samples), 2),
            "samples_s": [round(x, 2) for x in samples],
            "load_average_1min": round(os.getloadavg()[0], 2)}  # fmt: skip


def run_speed(
    seed: int = 0, repeats: int = 3, fly: bool = True, settings=None, relay: bool = True
) -> dict:
    """All speed figures, one document (with the load average at its end)."""
    from crf_compiler.bench.parse_speed import run as parse_run

    out = {"format": "crf-bench-speed/1", "repeats": repeats, "parse": parse_run(repeats)}
    out["mission"] = mission_phases(seed, repeats, settings, fly)
    out["check_scaling"] = check_scaling(repeats)
    base = out["check_scaling"][0]
    for r in out["check_scaling"]:
        r["ratio_to_3_uavs_1000"] = round(r["check_ms"] / base["check_ms"], 1)
    out["exact_vs_dense"] = dense_ratios(seed, repeats)
    out["cold_check"] = cold_check(seed, max(5, repeats))
    out["plan_command"] = plan_command(seed, repeats)
    from crf_compiler.bench.fleet_mission import nine_phases

    out["nine_uavs"] = nine_phases(repeats, fly)  # issue 18: the verifier and runtime at N
    if relay:
        from crf_compiler.bench.speed_relay import relay_syntheses

        out["relay_syntheses"] = relay_syntheses()
    out["load_average"] = [round(x, 2) for x in os.getloadavg()]
    return out
