"""`crf bench verifier`: inject LLM-style faults into valid missions and plans; per fault kind,
how often the verifier catches it and how often the simulation shows it was real."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

from crf_compiler.bench.faults import PLAN_FAULT_KINDS, PROGRAM_FAULTS, obstacle_fault
from crf_compiler.bench.mission import FILE, _plan, _refiner

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FaultJob:
    """One scene's fault run (picklable)."""

    seed: int
    backend: object
    settings: object = None
    fly: bool = True
    use_embeddings: bool = True


def _flight(plan, text, scene, kb, job: FaultJob, verification=None) -> dict:
    """Fly as the `unverified` configuration does; the figures that tell a real fault."""
    from runtime import simulate

    sim = simulate(
        plan,
        scene,
        kb,
        seed=job.seed,
        replan=False,
        refine=_refiner(text, scene, kb),
        allow_invalid=verification is None,
        verification=verification,
        settings=job.settings,
    )
    m = sim.metrics
    return {
        "success": bool(m["success"]),
        "codes": sorted({v["code"] for v in m["violations"] if v["code"].startswith("CRF-E")}),
        "unmet": sorted(o["objective"] for o in m.get("objectives", []) if not o["met"]),
        "returned": all(m.get("returned", {}).values()),
    }


def real_problem(faulty: dict, clean: dict) -> bool:
    """Did the faulty flight show something the clean flight of the same scene did not: a new
    violation code, a lost success, an objective newly unmet, or a UAV that did not return?"""
    return bool(
        set(faulty["codes"]) - set(clean["codes"])
        or (clean["success"] and not faulty["success"])
        or set(faulty["unmet"]) - set(clean["unmet"])
        or (clean["returned"] and not faulty["returned"])
    )


def _case(kind, desc, expected, verdict, codes, flight, clean) -> dict:
    caught = verdict != "valid"
    real = None if flight is None or clean is None else real_problem(flight, clean)
    return {
        "kind": kind,
        "description": desc,
        "verdict": verdict,
        "codes": codes,
        "caught": caught,
        "expected_code": bool(set(codes) & set(expected)),
        "flown": flight is not None,
        "real": real,
        "flight": flight,
    }


def run_fault_scene(job: FaultJob) -> dict:
    """A valid mission for scene generate_scene(seed), its clean flight, and every fault."""
    from knowledge_base.generator import generate_scene
    from knowledge_base.kb import load_kb
    from verifier import verify
    from verifier.check import check

    kb = load_kb()
    scene = generate_scene(job.seed)
    pkg, _ = _plan(scene, kb, job.backend, job.use_embeddings)
    base = verify(pkg.program, FILE, scene, kb) if pkg.program else None
    if base is None or base.verdict != "valid":
        return {"seed": job.seed, "scene": scene.name, "skipped": "no valid mission", "cases": []}
    clean = _flight(base.plan, pkg.program, scene, kb, job, base) if job.fly else None
    cases = []
    for fault in PROGRAM_FAULTS:
        text = fault.inject(pkg.program)
        if text is None:
            log.info("seed %d: %s does not apply to this program", job.seed, fault.kind)
            continue
        v = verify(text, FILE, scene, kb)
        codes = sorted({d.code for d in v.errors})
        flight = _flight(v.plan, text, scene, kb, job) if job.fly and v.plan is not None else None
        cases.append(
            _case(fault.kind, fault.description, fault.expected, v.verdict, codes, flight, clean)
        )
    moved = obstacle_fault(base.plan, scene)
    if moved is not None:
        plan, desc = moved
        report = check(plan, base.rules, scene, kb)
        codes = sorted({d.code for d in report.diagnostics if d.is_error})
        flight = _flight(plan, pkg.program, scene, kb, job) if job.fly else None
        cases.append(
            _case(PLAN_FAULT_KINDS[0], desc, ("CRF-E301",), report.verdict, codes, flight, clean)
        )
    return {"seed": job.seed, "scene": scene.name, "clean": clean, "cases": cases}


def summarise_faults(scenes: list[dict]) -> list[dict]:
    """Per fault kind: injected, caught (recall), with the expected code, flown, real,
    escapes (passed the verifier, real in flight) and false alarms (caught, flown, not real)."""
    kinds = [f.kind for f in PROGRAM_FAULTS] + list(PLAN_FAULT_KINDS)
    rows = []
    for kind in kinds:
        cs = [c for s in scenes for c in s["cases"] if c["kind"] == kind]
        n = len(cs)
        caught = sum(c["caught"] for c in cs)
        rows.append(
            {
                "kind": kind,
                "injected": n,
                "caught": caught,
                "recall": round(caught / n, 3) if n else None,
                "expected_code": sum(c["expected_code"] for c in cs),
                "flown": sum(c["flown"] for c in cs),
                "real": sum(bool(c["real"]) for c in cs),
                "escapes": sum((not c["caught"]) and bool(c["real"]) for c in cs),
                "false_alarms": sum(c["caught"] and c["real"] is False for c in cs),
            }
        )
    return rows


def fault_table(rows: list[dict]) -> str:
    """The per-kind figures as a Markdown table."""
    head = (
        "| Fault | Injected | Caught (recall) | Expected code | Flown | Real in flight "
        "| Escapes | False alarms |\n|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for r in rows:
        recall = "n/a" if r["recall"] is None else f"{r['caught']} ({100 * r['recall']:.0f}%)"
        lines.append(
            f"| {r['kind']} | {r['injected']} | {recall} | {r['expected_code']} | {r['flown']} "
            f"| {r['real']} | {r['escapes']} | {r['false_alarms']} |"
        )
    return "\n".join(lines) + "\n"


def run_verifier_bench(
    scenes: int,
    seed: int,
    backend,
    *,
    fly: bool = True,
    workers: int = 2,
    settings=None,
    use_embeddings: bool = True,
) -> dict:
    """Every fault on scenes seed..seed+scenes-1; the cases, the per-kind rows and a table."""
    from crf_compiler.bench.runner import _progress

    jobs = [FaultJob(seed + i, backend, settings, fly, use_embeddings) for i in range(scenes)]
    t0 = time.perf_counter()
    results = []
    with _progress(True) as bar:
        task = bar.add_task("fault scenes", total=len(jobs))
        if workers <= 1 or len(jobs) == 1:
            for job in jobs:
                results.append(run_fault_scene(job))
                bar.advance(task)
        else:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                for res in pool.map(run_fault_scene, jobs):
                    results.append(res)
                    bar.advance(task)
    rows = summarise_faults(results)
    return {
        "format": "crf-bench-verifier/1",
        "seeds": [j.seed for j in jobs],
        "fly": fly,
        "wall_s": round(time.perf_counter() - t0, 1),
        "rows": rows,
        "scenes": results,
        "table": fault_table(rows),
    }
