"""The main job on built-in defaults, offline: a generated scene, the paper's unified mission
planned by the tactics planner, verified, flown in MuJoCo, with report and plots written."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.recall import auto_approve, make_program_replanner
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from knowledge_base.mapview import render_scene_png
from knowledge_base.scene import scene_to_json
from verifier import verify

log = logging.getLogger(__name__)

UNIFIED_INTENT = (
    "Map the disaster zone, then search it for survivors with thermal imaging, "
    "and keep a relay link to the base."
)


@dataclass
class DemoResult:
    out_dir: Path
    verdict: str
    mission_time_s: float | None = None
    metrics: dict = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)


def run_demo(
    out_dir: str | Path, *, seed: int = 7, kb=None, fly: bool = True, progress=lambda msg: None
) -> DemoResult:
    """Every phase of the pipeline in order; returns what was written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    kb = kb or load_kb()
    files: list[Path] = []

    progress(f"scene: generating seed {seed}")
    scene = generate_scene(seed, kb.fleet_ids())  # a pad per fleet UAV (the paper's: UAV1-3)
    (out / "scene.json").write_text(scene_to_json(scene), encoding="utf-8")
    render_scene_png(scene, out / "scene.png")
    files += [out / "scene.json", out / "scene.png"]

    progress("planning: grounding the intent and planning with the tactics planner")
    context = ContextPackage(UNIFIED_INTENT, world_state_from_scene(scene, kb), ())
    pkg = plan_mission(context, kb)
    pkg.write(out)
    files += [out / "mission.crf", out / "report.json", out / "package.json"]
    if not pkg.program:
        return DemoResult(out, pkg.status, files=files)

    progress("verifying the mission")
    v = verify(pkg.program, "mission.crf", scene, kb)
    if v.plan is not None:
        (out / "plan.json").write_text(v.plan.dumps(), encoding="utf-8")
        files.append(out / "plan.json")
        from runtime.planview import plan_png  # the runtime loads only when drawing

        files.append(plan_png(v.plan, scene, out / "plan.png", diagnostics=v.diagnostics))
    result = DemoResult(out, v.verdict, v.plan.duration_s if v.plan else None, files=files)
    if not fly or v.verdict != "valid":
        return result

    progress("flying the verified plan in MuJoCo")
    from runtime import simulate, write_outputs  # MuJoCo (the sim extra) only when flying

    refine = _refiner(pkg.program, scene, kb)
    sim = simulate(
        v.plan,
        scene,
        kb,
        seed=seed,
        replan=True,
        refine=refine,
        verification=v,
        new_program=make_program_replanner(pkg.program, scene, kb),
        approve=auto_approve,
    )  # unattended: the logged policy stands in
    result.files += write_outputs(sim, out)
    result.metrics = sim.metrics
    (out / "summary.json").write_text(
        json.dumps(
            {
                "scene": scene.name,
                "verdict": v.verdict,
                "plan_hash": v.plan.digest(),
                "planned_duration_s": round(v.plan.duration_s, 3),
                "metrics": sim.metrics,
            },
            indent=1,
        ),
        encoding="utf-8",
    )
    result.files.append(out / "summary.json")
    return result


def _refiner(program_text: str, scene, kb):
    """The run-time refinement hook (same program, more known world), when available."""
    try:
        from verifier.inflight.refine import make_refiner
    except ImportError:
        log.warning("run-time refinement is not available; provisional legs will be held")
        return None
    return make_refiner(program_text, "mission.crf", scene, kb)
