"""The intent corpus (tests/data/intents/) and its scorer, shared by the rules-grounder and
the LLM-grounder (replay) corpus tests so that both paths are measured the same way."""

from __future__ import annotations

import json
import re

import yaml

from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from knowledge_base.scene_io import scene_from_dict
from tests.support.paths import DATA

CORPUS = DATA / "intents"
ENTRIES = yaml.safe_load((CORPUS / "corpus.yaml").read_text(encoding="utf-8"))


def load_corpus_scene():
    return scene_from_dict(json.loads((CORPUS / "scene.json").read_text(encoding="utf-8")))


def program_problems(e: dict, pkg) -> list[str]:
    p, it = pkg.program, pkg.intent
    out = []
    if "task" in e and it.task_type != e["task"]:
        out.append(f"task {it.task_type} != {e['task']}")
    if "region" in e and e["region"] not in it.spatial_context.region:
        out.append(f"region {it.spatial_context.region!r} lacks {e['region']!r}")
    if "uavs" in e:
        tasked = sorted(set(re.findall(r"^task \w+ by (\w+)", p, re.M)))
        if tasked != sorted(e["uavs"]):
            out.append(f"UAVs {tasked} != {e['uavs']}")
    if "sensors" in e:
        used = sorted(set(re.findall(r"^\s*(?:scan|orbit) .* with (\w+)", p, re.M)))
        if used != sorted(e["sensors"]):
            out.append(f"sensors {used} != {e['sensors']}")
    if e.get("no_map") and re.search(r"^\s*scan .* with scene", p, re.M):
        out.append("maps first although the words say go straight there")
    if "relay_alt" in e and not re.search(rf"relay .* altitude {e['relay_alt']} m", p):
        out.append(f"relay not at {e['relay_alt']} m")
    out += [f"no {a!r}" for a in e.get("avoid", ()) if a not in p]
    out += [f"no {k} constraint" for k in e.get("has", ()) if not it.has(k)]
    if "priority" in e and it.priority != e["priority"]:
        out.append(f"priority {it.priority}")
    return out


def judge(e: dict, scene, kb, grounder=None) -> tuple[str, str]:
    """('ok' | 'wrong' | 'guessed' | 'asked', why); `grounder` None: the rules grounder."""
    ctx = ContextPackage(e["t"], world_state_from_scene(scene, kb))
    kwargs = {} if e.get("verify") else {"verify": None}  # parse-only keeps the run short
    pkg = plan_mission(ctx, kb, grounder=grounder, use_embeddings=False, **kwargs)
    if "ask" in e:
        if pkg.clarification is None:
            return "guessed", "planned where a question was due"
        q = pkg.clarification.question
        return ("ok", "") if e["ask"] in q else ("wrong", f"asked {q!r}")
    if pkg.clarification is not None:
        return "asked", pkg.clarification.question
    problems = program_problems(e, pkg)
    if e.get("verify") and pkg.verdict != "valid":
        problems.append(f"verdict {pkg.verdict}")
    return ("ok", "") if not problems else ("wrong", "; ".join(problems))


def score(results: list[tuple[dict, str, str]], label: str) -> float:
    """Print the accuracy line and every miss; returns the accuracy."""
    ok = sum(1 for _, verdict, _ in results if verdict == "ok")
    accuracy = ok / len(results)
    print(f"\nintent corpus ({label}): {ok}/{len(results)} = {100 * accuracy:.1f} %")
    for e, verdict, why in results:
        if verdict != "ok":
            print(f"  {verdict}: {e['t']!r}: {why}")
    return accuracy
