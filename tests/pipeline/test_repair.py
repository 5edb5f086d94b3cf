"""The repair loop with scripted planners, and the `crf plan` command."""

from __future__ import annotations

import json

import pytest

from crf_compiler.cli import main
from crf_compiler.grounding.context import ContextPackage, world_state_from_scene
from crf_compiler.pipeline import plan_mission
from crf_compiler.planning.backend import PlanAttempt
from crf_compiler.planning.repair import concise_diagnostics, make_checker, repair_loop
from knowledge_base.generator import generate_scene
from knowledge_base.scene import scene_to_json

GOOD = """mission "hover"

fleet {
  UAV1 as inspector
}

task look by UAV1 {
  takeoff 60 m
  hold 30 s
  return
}
"""
BROKEN = GOOD.replace("takeoff 60 m", "takeoff 60")  # a quantity without its unit: CRF-E001


class ScriptedPlanner:
    """Returns the scripted programs in order and records what it was told."""

    name = "scripted"

    def __init__(self, *programs: str):
        self.programs = list(programs)
        self.calls: list[tuple[list | None, str | None]] = []

    def plan(self, context, intent, knowledge, exemplar, diagnostics=None, previous=None):
        self.calls.append((diagnostics, previous))
        text = self.programs[min(len(self.calls) - 1, len(self.programs) - 1)]
        if text is None:
            return PlanAttempt("", error="no code block in the answer")
        return PlanAttempt(text, {"analyze": "scripted"}, "scripted plan")


@pytest.fixture(scope="module")
def scene():
    return generate_scene(7)


def context(scene, kb, text="map the zone"):
    return ContextPackage(text, world_state_from_scene(scene, kb))


def test_broken_program_is_repaired_with_its_diagnostics(scene, kb):
    planner = ScriptedPlanner(BROKEN, GOOD)
    pkg = plan_mission(context(scene, kb), kb, backend=planner, verify=None, use_embeddings=False)
    assert [a.verdict for a in pkg.attempts] == ["invalid", "unverified"]
    first = pkg.attempts[0]
    assert first.diagnostics[0]["code"] == "CRF-E001"
    fed, previous = planner.calls[1]
    assert previous == BROKEN
    assert fed[0]["code"] == "CRF-E001" and fed[0]["line"] == 8 and fed[0]["message"]
    assert pkg.attempts[1].fed_back == fed
    assert pkg.program == GOOD and pkg.status == "unverified"
    doc = pkg.to_json()
    assert [a["round"] for a in doc["attempts"]] == [0, 1]


def test_repair_rounds_are_bounded(scene, kb):
    variants = [BROKEN.replace('"hover"', f'"hover{i}"') for i in range(10)]
    planner = ScriptedPlanner(*variants)
    pkg = plan_mission(
        context(scene, kb), kb, backend=planner, verify=None, max_rounds=2, use_embeddings=False
    )
    assert len(pkg.attempts) == 3 and all(a.verdict == "invalid" for a in pkg.attempts)
    assert pkg.status == "invalid" and "after 2 repair round" in pkg.stopped
    assert pkg.report_document()["verdict"] == "invalid"


def test_a_planner_that_repeats_itself_stops_the_loop(scene, kb):
    planner = ScriptedPlanner(BROKEN)
    pkg = plan_mission(context(scene, kb), kb, backend=planner, verify=None, use_embeddings=False)
    assert len(pkg.attempts) == 1 and "repeated" in pkg.stopped


def test_no_program_is_an_attempt_too(scene, kb):
    planner = ScriptedPlanner(None, GOOD)
    pkg = plan_mission(context(scene, kb), kb, backend=planner, verify=None, use_embeddings=False)
    assert pkg.attempts[0].error == "no code block in the answer"
    assert planner.calls[1][0][0]["code"] == "no-program"
    assert pkg.program == GOOD


def test_concise_diagnostics_keep_errors_first(scene, kb):
    check = make_checker(scene, kb, None)
    out = check(BROKEN, "m.crf")
    assert out.verdict == "invalid"
    (d,) = concise_diagnostics(out.diagnostics)
    assert set(d) >= {"code", "line", "message"}
    result = repair_loop(lambda fb, prev: PlanAttempt(GOOD), check, 0)
    assert result.chosen.verdict == "unverified"  # without a verifier never "valid"


def _write_scene(tmp_path, scene):
    p = tmp_path / "scene.json"
    p.write_text(scene_to_json(scene))
    return p


def test_cli_clarification_writes_the_package(tmp_path, scene, capsys):
    sp = _write_scene(tmp_path, scene)
    code = main(["plan", "please do something", "--scene", str(sp), "--out", str(tmp_path / "o")])
    assert code == 1
    doc = json.loads((tmp_path / "o" / "package.json").read_text())
    assert doc["status"] == "clarification" and doc["clarification"]["question"]
    assert not (tmp_path / "o" / "mission.crf").exists()
    assert "question:" in capsys.readouterr().out


def test_cli_bad_inputs_exit_without_traceback(tmp_path, scene, capsys):
    # a bad marks file is input with problems (1), a missing scene a usage error (2)
    sp = _write_scene(tmp_path, scene)
    marks = tmp_path / "marks.json"
    marks.write_text('{"marks": [{"kind": "circle", "center": [0, 0], "radius_m": "big"}]}')
    code = main(
        [
            "plan",
            "search the marked area",
            "--scene",
            str(sp),
            "--out",
            str(tmp_path / "o"),
            "--annotations",
            str(marks),
        ]
    )
    err = capsys.readouterr().err
    assert code == 1 and "marks[0].radius_m: expected a number" in err
    assert "Traceback" not in err
    code = main(
        [
            "plan",
            "map the zone",
            "--scene",
            str(tmp_path / "missing.json"),
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert code == 2 and "Traceback" not in capsys.readouterr().err


@pytest.mark.slow
def test_cli_unified_mission_with_the_verifier(tmp_path, scene):
    """End to end with the real verifier: every candidate verified, the fastest valid kept."""
    sp = _write_scene(tmp_path, scene)
    out = tmp_path / "o"
    code = main(
        [
            "plan",
            "map the zone, then search it for survivors with thermal, keep a relay link",
            "--scene",
            str(sp),
            "--out",
            str(out),
            "--format",
            "json",
        ]
    )
    doc = json.loads((out / "package.json").read_text())
    report = json.loads((out / "report.json").read_text())
    assert (out / "mission.crf").read_text() == doc["program"]
    assert report["verdict"] == doc["verdict"]
    valid = [a for a in doc["attempts"] if a["verdict"] == "valid"]
    if valid:
        assert code == 0
        best = min(valid, key=lambda a: a["duration_s"])
        assert doc["candidate"] == best["candidate"]
    else:
        assert code == 1


def test_a_verifier_crash_is_unknown_never_valid(scene, kb):
    def crashing_verify(text, filename, scene, kb):
        raise RuntimeError("internal bug")

    check = make_checker(scene, kb, crashing_verify)
    out = check(GOOD, "m.crf")
    assert out.verdict == "unknown" and out.diagnostics[0].code == "CRF-U901"
    assert "internal bug" in out.diagnostics[0].message
