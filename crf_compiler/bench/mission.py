"""`crf bench mission`: the unified mission over generated scenes, per configuration, in processes.

Configurations (the paper's Table 1 columns that can be run without human operators):
  no-feedback  the planner's first program, verified, flown with replan=False (the paper's B3);
               provisional legs are still refined after mapping (part of flying the plan)
  full         the pipeline's verified, repaired program, re-planned at run time; each refined
               plan, and any new program the planner offers in flight, is approved by a logged
               auto-approve policy standing in for the operator
  unverified   the first program flown even when the verifier rejects it (allow_invalid=True)
  direct       the paper's B2 (--no-kb): LLM backends only
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from dataclasses import dataclass, replace
from typing import Any

from crf_compiler.bench.floor import floor_s, plan_figures, survivor_times
from crf_compiler.bench.reach import shadowed

log = logging.getLogger(__name__)

CONFIGS = ("no-feedback", "full", "unverified", "direct")
OFFLINE_CONFIGS = ("no-feedback", "full", "unverified")
FILE = "mission.crf"


class BenchError(ValueError):
    """The benchmark's options do not fit together; the message names the option."""


@dataclass(frozen=True)
class SceneJob:
    """One scene's work: plan once, then fly every configuration (picklable for a process)."""

    index: int
    seed: int
    configs: tuple[str, ...]
    backend: Any  # crf_compiler.planning.factory.BackendOptions
    settings: Any = None  # runtime.params.SimSettings, None for the defaults
    use_embeddings: bool = True
    kb_dir: str | None = None  # another knowledge base (None: the built-in one)
    fleet: str | None = None  # knowledge_base.kb.load_kb(fleet=...): a shipped name or a file
    feedback: tuple[str, ...] = ()  # the operator's rejections, applied in order (crf plan's)


def parse_configs(text: str | None, backend_name: str) -> tuple[tuple[str, ...], list[str]]:
    """The configurations to run from a comma-separated list (None: all that apply), and a
    message per configuration skipped. Raises BenchError naming an unknown one."""
    wanted = [c.strip() for c in (text or ",".join(CONFIGS)).split(",") if c.strip()]
    unknown = [c for c in wanted if c not in CONFIGS]
    if unknown or not wanted:
        raise BenchError(
            f"--configs {text!r}: unknown configuration {', '.join(unknown) or '(none given)'}; "
            f"expected a comma-separated list of {', '.join(CONFIGS)}"
        )
    skipped = []
    if "direct" in wanted and backend_name == "tactics":
        wanted.remove("direct")
        skipped.append(
            "direct (the paper's B2, LLM-Direct) skipped: it needs an LLM backend "
            "(--backend openai or hf); the tactics planner cannot plan without the knowledge base"
        )
    if not wanted:
        raise BenchError("--configs: nothing left to run (" + "; ".join(skipped) + ")")
    return tuple(dict.fromkeys(wanted)), skipped


def _plan(scene, kb, opts, use_embeddings: bool, feedback: tuple[str, ...] = ()):
    """The solution package for the unified mission on this scene, with the operator's
    rejections applied in order by the pipeline (as `crf plan --feedback`), and the seconds it
    took."""
    from crf_compiler.bench.demo_run import UNIFIED_INTENT
    from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
    from crf_compiler.pipeline import plan_mission
    from crf_compiler.planning.factory import build_backend

    backend = build_backend(opts, kb)
    try:
        t0 = time.perf_counter()
        context = ContextPackage(UNIFIED_INTENT, world_state_from_scene(scene, kb), ())
        pkg = plan_mission(
            context,
            kb,
            backend=backend.planner,
            grounder=backend.grounder,
            use_embeddings=use_embeddings,
            feedback=feedback,
        )
        return pkg, time.perf_counter() - t0
    finally:
        backend.close()


def _final_stage(pkg) -> str:
    """The pipeline stage whose program the package keeps: "initial", or "feedback N" for the
    last rejection that was honoured (a rejection not honoured keeps the program before it)."""
    stage = "initial"
    for i, rev in enumerate(pkg.revisions, start=1):
        if rev.get("honoured"):
            stage = f"feedback {i}"
    return stage


def _first_program(pkg) -> str:
    """The planner's first program (round 0, primary candidate) of the kept stage, before any
    repair: with feedback, the first program written for the last honoured rejection."""
    stage = _final_stage(pkg)
    for attempt in pkg.attempts:
        if attempt.stage == stage and attempt.program_text.strip():
            return attempt.program_text
    return ""


def _unhonoured(pkg) -> list[str]:
    """One line per operator rejection the pipeline could not honour, saying why."""
    out = []
    for i, rev in enumerate(pkg.revisions, start=1):
        if not rev.get("honoured"):
            conflict, question = rev.get("conflict") or {}, rev.get("clarification") or {}
            why = conflict.get("message") or question.get("question") or rev.get("verdict")
            out.append(f"feedback {i} {rev.get('text')!r} not honoured ({why})")
    return out


def _forms(pkg) -> dict:
    """Planned mission time (s) of each form the planner first offered (e.g. sequential and
    pipelined) at the kept stage, None where that form did not verify."""
    out = {}
    stage = _final_stage(pkg)
    for a in pkg.attempts:
        if a.stage == stage and a.round == 0:
            ok = a.verdict == "valid" and a.duration_s is not None
            out[a.name] = round(a.duration_s, 1) if ok else None
    return out


def _refiner(program: str, scene, kb):
    try:
        from verifier.inflight.refine import make_refiner
    except ImportError:  # pragma: no cover - the refiner ships with the verifier
        log.warning("verifier.inflight.refine is not available: provisional legs will be held")
        return None
    return make_refiner(program, FILE, scene, kb)


def _empty_run(job: SceneJob, scene, config: str, plan_s: float) -> dict:
    return {
        "config": config,
        "scene_index": job.index,
        "seed": job.seed,
        "scene": scene.name,
        "flown": False,
        "success": False,
        "verdict": None,
        "mapping_coverage": 0.0,
        "search_coverage": 0.0,
        "survivors_found": 0,
        "survivors_total": len(getattr(scene, "survivors", ()) or ()),
        "mission_time_s": None,
        "plan_s": round(plan_s, 3),
        "verify_s": None,
        "sim_s": None,
        "replans": 0,
        "auto_approved": 0,
        "violation_codes": [],
        "decisions": {},
        "plan_digest": None,
        "note": "",
        # issue 15: the floor (scene and KB only), the ratio, the plan's timing, survivors' times
        "floor_s": None,
        "time_over_floor": None,
        "search_first_lane_s": None,
        "searcher_wait_s": None,
        "mapping_first_lane_s": None,
        "relay_airborne_s": None,
        "relay_endurance_frac": None,
        "first_survivor_s": None,
        "last_survivor_s": None,
        # survivors no plan under the program's wind margin can see once the zones are active
        "survivors_shadowed": [],
        "survivors_found_in_reach": 0,
    }


def _fly(run: dict, text: str, scene, kb, job: SceneJob, *, replan: bool, unverified: bool):
    """Verify `text`, fly it (when allowed) and fill the run's figures in place."""
    from runtime import simulate
    from verifier import verify

    t0 = time.perf_counter()
    v = verify(text, FILE, scene, kb)
    run["verify_s"] = round(time.perf_counter() - t0, 3)
    run["verdict"] = v.verdict
    if v.plan is None:
        run["note"] = f"no plan: the verifier says {v.verdict} before lowering finished"
        return None
    run["plan_digest"] = v.plan.digest()
    run["floor_s"] = round(floor_s(scene, kb), 1)
    run["survivors_shadowed"] = shadowed(scene, kb, v.rules.wind.margin_m if v.rules else 0.0)
    run.update(plan_figures(v.plan, kb))
    if v.verdict != "valid" and not unverified:
        codes = sorted({d.code for d in v.errors})
        run["note"] = f"not flown: the verifier rejected it ({', '.join(codes) or v.verdict})"
        return None
    from crf_compiler.planning.recall import auto_approve, make_program_replanner

    new_program = make_program_replanner(text, scene, kb, FILE) if replan else None
    t0 = time.perf_counter()
    sim = simulate(
        v.plan,
        scene,
        kb,
        seed=job.seed,
        replan=replan,
        refine=_refiner(text, scene, kb),
        allow_invalid=unverified,
        verification=v,
        settings=job.settings,
        new_program=new_program,
        approve=auto_approve if replan else None,
    )
    run["sim_s"] = round(time.perf_counter() - t0, 3)
    _fill(run, sim)
    found = {s["id"] for s in sim.metrics["survivors"]}
    run["survivors_found_in_reach"] = len(found - set(run["survivors_shadowed"]))
    return sim


def _fill(run: dict, sim) -> None:
    m = sim.metrics
    decisions = Counter(e["type"] for e in sim.trace_events if e.get("kind") == "decision")
    run.update(
        flown=True,
        success=bool(m["success"]),
        mapping_coverage=m["mapping_coverage"],
        search_coverage=m["search_coverage"],
        survivors_found=m["survivors_found"],
        survivors_total=m["survivors_total"],
        mission_time_s=m["mission_time_s"],
        replans=m["replans"],
        violation_codes=sorted({v["code"] for v in m["violations"]}),
        decisions=dict(sorted(decisions.items())),
    )
    run.update(survivor_times(m))
    if run.get("floor_s") and m["mission_time_s"] is not None:
        run["time_over_floor"] = round(m["mission_time_s"] / run["floor_s"], 4)


def _auto_approve(run: dict) -> None:
    """The operator stand-in: every refined plan the verifier accepted is approved, and so is
    every new program the planner offered in flight (counted in the decisions), logged."""
    run["auto_approved"] = run["replans"]
    if run["replans"]:
        log.info(
            "scene %s, %s: auto-approved %d refined plan(s) (operator stand-in)",
            run["scene"],
            run["config"],
            run["replans"],
        )


def _same_flight(run: dict, other: dict) -> bool:
    """A verified first program flown unverified is the same flight as no-feedback (same plan,
    seed, settings and replan flag; allow_invalid only marks the outputs): reuse it."""
    return other["flown"] and other["verdict"] == "valid" and other["plan_digest"] is not None


def _config_run(job, scene, kb, config, pkg, plan_s, first, done) -> dict:
    run = _empty_run(job, scene, config, plan_s)
    if job.feedback:
        run["feedback_honoured"] = [bool(rev.get("honoured")) for rev in pkg.revisions]
        unhonoured = _unhonoured(pkg)
        if unhonoured:  # a program from before a rejection is not what the operator asked
            run["note"] = "not flown: " + "; ".join(unhonoured)
            if config == "full":
                run["planned_forms"], run["chosen_form"] = _forms(pkg), pkg.candidate
            return run
    if config == "no-feedback":
        _fly(run, first, scene, kb, job, replan=False, unverified=False)
    elif config == "full":
        if not pkg.program:
            run["note"] = f"not flown: the pipeline ended {pkg.status} ({pkg.stopped})"
        else:
            _fly(run, pkg.program, scene, kb, job, replan=True, unverified=False)
            _auto_approve(run)
        run["planned_forms"], run["chosen_form"] = _forms(pkg), pkg.candidate
    elif config == "unverified":
        nf = done.get("no-feedback")
        if nf is not None and _same_flight(run, nf):
            run.update({k: v for k, v in nf.items() if k not in ("config", "note")})
            run["note"] = "the first program verified: same flight as no-feedback"
        else:
            _fly(run, first, scene, kb, job, replan=False, unverified=True)
    return run


def _direct_run(job, scene, kb) -> dict:
    direct = replace(job.backend, use_kb=False)
    pkg, plan_s = _plan(scene, kb, direct, job.use_embeddings, job.feedback)
    run = _empty_run(job, scene, "direct", plan_s)
    unhonoured = _unhonoured(pkg)
    if unhonoured:
        run["note"] = "not flown: " + "; ".join(unhonoured)
        return run
    if not pkg.program:
        run["note"] = f"not flown: the pipeline ended {pkg.status} ({pkg.stopped})"
        return run
    _fly(run, pkg.program, scene, kb, job, replan=True, unverified=False)
    _auto_approve(run)
    return run


def run_scene(job: SceneJob) -> list[dict]:
    """Plan the unified mission on scene generate_scene(job.seed), fly every configuration;
    one run row each. An internal error becomes a row that says so, never a lost scene."""
    from knowledge_base.generator import generate_scene
    from knowledge_base.kb import load_kb

    kb = load_kb(job.kb_dir, fleet=job.fleet)
    scene = generate_scene(job.seed, kb.fleet_ids())  # a pad per fleet UAV (default: UAV1-3)
    runs: dict[str, dict] = {}
    pkg, plan_s, first = None, 0.0, ""
    if any(c != "direct" for c in job.configs):
        pkg, plan_s = _plan(scene, kb, job.backend, job.use_embeddings, job.feedback)
        first = _first_program(pkg)
    for config in job.configs:
        try:
            if config == "direct":
                runs[config] = _direct_run(job, scene, kb)
            else:
                runs[config] = _config_run(job, scene, kb, config, pkg, plan_s, first, runs)
        except Exception as exc:  # noqa: BLE001 - reported in the results, not lost
            log.exception("scene %d, %s failed", job.seed, config)
            run = _empty_run(job, scene, config, plan_s)
            run["error"] = f"{type(exc).__name__}: {exc}"
            runs[config] = run
    return [runs[c] for c in job.configs]
