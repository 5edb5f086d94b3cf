"""`crf bench verifier`: inject LLM-style faults into valid missions and plans; per fault kind,
how often the verifier catches it and how often the simulation shows it was real."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

from crf_compiler.bench.faults import (
    PLAN_FAULT_CODES,
    PLAN_FAULT_KINDS,
    PLAN_FAULTS,
    PROGRAM_FAULTS,
)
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


# Runtime decisions that take UAVs off their plan (a failsafe, or a launch it cancelled).
OFF_PLAN = ("failsafe_hold", "failsafe_return", "relay_escort", "launch_cancelled")


def _flight(plan, text, scene, kb, job: FaultJob, verification, allow_invalid=False) -> dict:
    """Fly as the `unverified` configuration does; the figures that tell a real fault. The
    verification record gives the monitor and the objectives the program's rules, so a faulty
    flight is judged by the same rules as the clean one (its verdict need not be valid)."""
    from runtime import simulate

    sim = simulate(
        plan,
        scene,
        kb,
        seed=job.seed,
        replan=False,
        refine=_refiner(text, scene, kb),
        allow_invalid=allow_invalid,
        verification=verification,
        settings=job.settings,
    )
    m = sim.metrics
    decisions = [e for e in sim.trace_events if e["kind"] == "decision"]
    off = [e for e in decisions if e["type"] in OFF_PLAN]
    off_plan_s: dict[str, float] = {}
    off_plan_why: dict[str, str] = {}
    for e in off:
        for u in e.get("uavs", ()):
            off_plan_s.setdefault(u, e["t_s"])
            off_plan_why.setdefault(u, e.get("reason", e["type"]))
    return {
        "success": bool(m["success"]),
        "codes": sorted({v["code"] for v in m["violations"] if v["code"].startswith("CRF-E")}),
        "unmet": sorted(
            f"{o['objective']} ({o['sensor']})" for o in m.get("objectives", []) if not o["met"]
        ),
        "returned": all(m.get("returned", {}).values()),
        "failsafes": sorted({e["reason"] for e in off if e.get("reason")}),
        "off_plan_s": off_plan_s,  # uav -> when it stopped flying its plan
        "off_plan_why": off_plan_why,
        "refined_s": [e["t_s"] for e in decisions if e["type"] == "replan"],
    }


def real_problem(faulty: dict, clean: dict) -> bool:
    """Did the faulty flight show something the clean flight of the same scene did not: a new
    violation code, a lost success, an objective newly unmet, a UAV that did not return, or a
    failsafe for a new reason (the runtime taking UAVs off a plan it could not fly)?"""
    return bool(
        set(faulty["codes"]) - set(clean["codes"])
        or (clean["success"] and not faulty["success"])
        or set(faulty["unmet"]) - set(clean["unmet"])
        or (clean["returned"] and not faulty["returned"])
        or set(faulty.get("failsafes", ())) - set(clean.get("failsafes", ()))
    )


def fault_moments(diagnostics) -> list[tuple[float, tuple[str, ...]]]:
    """(when, UAVs) of each error the verifier placed in time: the start of its window, and the
    UAVs its counterexample names."""
    out = []
    for d in diagnostics:
        c = d.counterexample
        if not d.is_error or c is None or not c.positions:
            continue
        t = c.window_s[0] if c.window_s is not None else c.t_s
        if t is not None:
            out.append((round(float(t), 3), tuple(sorted(c.positions))))
    return sorted(out)


def reached(moments, flight: dict) -> bool | None:
    """Did the flight fly, still on plan, any moment the verifier flagged (every UAV it names
    on its plan then)? None when the verifier placed no error in time."""
    if not moments:
        return None
    off = flight.get("off_plan_s", {})
    return any(all(off.get(u, math.inf) > t for u in uavs) for t, uavs in moments)


def outcome(caught: bool, real, reach, flight: dict | None, clean: dict | None, moments) -> str:
    """What the flight says of the case: real | escape | not reached (the runtime took the UAVs
    off their plan before any flagged moment) | handled in flight (a refined, re-verified plan
    was adopted before the first flagged moment flown) | masked (both flights failed, the faulty
    one no worse: the clean flight cannot tell) | false alarm | no effect; or not flown."""
    if real is None or flight is None or clean is None:
        return "not flown"
    if real:
        return "real" if caught else "escape"
    if reach is False:
        return "not reached"
    off = flight.get("off_plan_s", {})
    flown = [t for t, uavs in moments if all(off.get(u, math.inf) > t for u in uavs)]
    if flown and any(t <= min(flown) for t in flight.get("refined_s", ())):
        return "handled in flight"
    if not clean["success"] and not flight["success"]:
        return "masked"
    return "false alarm" if caught else "no effect"


def _note(result: str, moments, flight: dict | None, clean: dict | None) -> str:
    """Why a case that did not show in flight did not: the first flagged moment and when its
    UAVs left their plan, or what the clean flight failed."""
    if result == "masked" and clean is not None:
        return f"the clean flight failed too: {', '.join(clean['codes'] + clean['unmet'])}"
    if result not in ("not reached", "handled in flight") or not moments or flight is None:
        return ""
    t, uavs = moments[0]
    off, why = flight.get("off_plan_s", {}), flight.get("off_plan_why", {})
    if result == "not reached":
        left = "; ".join(f"{u} at {off[u]:.1f} s: {why.get(u, '?')}" for u in uavs if u in off)
        return f"first flagged at {t:.1f} s ({', '.join(uavs)}); off plan before it: {left}"
    first = min(flight["refined_s"])
    return f"first flagged at {t:.1f} s ({', '.join(uavs)}); refined plan adopted at {first:.1f} s"


def _case(kind, desc, expected, verdict, diagnostics, flight, clean) -> dict:
    codes = sorted({d.code for d in diagnostics if d.is_error or d.code == "CRF-U901"})
    caught = verdict != "valid"
    real = None if flight is None or clean is None else real_problem(flight, clean)
    moments = fault_moments(diagnostics)
    reach = None if flight is None else reached(moments, flight)
    result = outcome(caught, real, reach, flight, clean, moments)
    return {
        "kind": kind,
        "description": desc,
        "verdict": verdict,
        "codes": codes,
        "caught": caught,
        "expected_code": bool(set(codes) & set(expected)),
        "flown": flight is not None,
        "real": real,
        "reached": reach,
        "outcome": result,
        "note": _note(result, moments, flight, clean),
        "flight": flight,
    }


def run_fault_scene(job: FaultJob) -> dict:
    """A valid mission for scene generate_scene(seed), its clean flight, and every fault."""
    from knowledge_base.generator import generate_scene
    from knowledge_base.kb import load_kb
    from verifier import verify
    from verifier.checks.run import check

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
        fly = job.fly and v.plan is not None
        flight = _flight(v.plan, text, scene, kb, job, v, allow_invalid=True) if fly else None
        cases.append(
            _case(fault.kind, fault.description, fault.expected, v.verdict, v.errors, flight, clean)
        )
    for kind in PLAN_FAULT_KINDS:
        moved = PLAN_FAULTS[kind](base.plan, scene)
        if moved is None:
            log.info("seed %d: %s does not apply to this plan", job.seed, kind)
            continue
        plan, desc = moved
        report = check(plan, base.rules, scene, kb, flyable=True)
        # the clean record (its rules; its digest is not this plan's, so the flight is marked)
        flight = _flight(plan, pkg.program, scene, kb, job, base, True) if job.fly else None
        diags = [d for d in report.diagnostics if d.is_error or d.code == "CRF-U901"]
        expected = PLAN_FAULT_CODES[kind]
        cases.append(_case(kind, desc, expected, report.verdict, diags, flight, clean))
    return {"seed": job.seed, "scene": scene.name, "clean": clean, "cases": cases}


def summarise_faults(scenes: list[dict]) -> list[dict]:
    """Per fault kind: injected, caught (recall), with the expected code, flown, real, escapes
    (passed the verifier, real in flight); of the caught ones flown but not real: not reached
    (taken off plan before the flagged moment), handled in flight (a refined plan first),
    masked (the clean flight failed too) and false alarms (nothing shown though flown)."""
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
                "not_reached": sum(c["caught"] and c["outcome"] == "not reached" for c in cs),
                "handled": sum(c["caught"] and c["outcome"] == "handled in flight" for c in cs),
                "masked": sum(c["caught"] and c["outcome"] == "masked" for c in cs),
                "false_alarms": sum(c["caught"] and c["outcome"] == "false alarm" for c in cs),
            }
        )
    return rows


def fault_table(rows: list[dict]) -> str:
    """The per-kind figures as a Markdown table."""
    head = (
        "| Fault | Injected | Caught (recall) | Expected code | Flown | Real in flight "
        "| Escapes | Not reached | Handled in flight | Masked (clean failed too) | False alarms |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for r in rows:
        recall = "n/a" if r["recall"] is None else f"{r['caught']} ({100 * r['recall']:.0f}%)"
        lines.append(
            f"| {r['kind']} | {r['injected']} | {recall} | {r['expected_code']} | {r['flown']} "
            f"| {r['real']} | {r['escapes']} | {r['not_reached']} | {r['handled']} "
            f"| {r['masked']} | {r['false_alarms']} |"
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
