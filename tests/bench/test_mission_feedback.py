"""`crf bench mission --feedback ... --coordinated`: the operator's rejections reach every
scene's plan through the pipeline, and the run's settings enter results.json and table.md."""

from __future__ import annotations

import json

from click.testing import CliRunner

from crf_compiler.bench import mission
from crf_compiler.cli import cli
from crf_compiler.planning.factory import BackendError, BackendOptions, build_backend, check_options
from crf_compiler.planning.tactics import Policy

AVOID_NW = "avoid the north-west quadrant"


def test_feedback_reaches_the_flown_program_and_the_settings(tmp_path, monkeypatch):
    flown: list[str] = []

    def fly_nothing(run, text, scene, kb, job, *, replan, unverified):
        flown.append(text)  # what the bench would fly; the flight itself is not under test
        run["note"] = "not flown in this test"

    monkeypatch.setattr(mission, "_fly", fly_nothing)
    out = tmp_path / "b"
    args = ["bench", "mission", "--scenes", "1", "--seed", "3", "--configs", "no-feedback,full"]
    args += ["--workers", "1", "--feedback", AVOID_NW, "--coordinated", "--out", str(out), "-q"]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    # both configurations fly a program written for the rejection (sector B is the scene's NW)
    assert len(flown) == 2
    assert all("avoid sector B" in text for text in flown), flown
    doc = json.loads((out / "results.json").read_text())
    assert doc["feedback"] == [AVOID_NW] and doc["coordinated_search"] is True
    full = next(r for r in doc["runs"] if r["config"] == "full")
    assert full["feedback_honoured"] == [True]
    assert "whole-zone" in full["planned_forms"]  # the forms offered after the rejection
    table = (out / "table.md").read_text()
    assert "coordinated form offered" in table and repr(AVOID_NW) in table


def test_an_unhonoured_rejection_is_not_flown():
    class Package:
        revisions = [{"text": "fly lower", "honoured": False, "conflict": {"message": "E304"}}]
        attempts = ()
        candidate = None

    job = mission.SceneJob(0, 0, ("full",), BackendOptions(), feedback=("fly lower",))

    class Scene:
        name, survivors = "s", ()

    run = mission._config_run(job, Scene(), None, "full", Package(), 1.0, "", {})
    assert not run["flown"] and run["feedback_honoured"] == [False]
    assert run["note"].startswith("not flown: feedback 1 'fly lower' not honoured (E304)")


def test_coordinated_option_sets_the_tactics_policy_and_is_refused_for_llm_backends(kb):
    assert build_backend(
        BackendOptions(coordinated_search=True), kb
    ).planner.policy.coordinated_search
    off = BackendOptions(coordinated_search=False)
    assert not build_backend(off, kb).planner.policy.coordinated_search
    default = build_backend(BackendOptions(), kb).planner.policy
    assert default.coordinated_search == Policy().coordinated_search
    try:
        check_options(BackendOptions("openai", replay="r.jsonl", coordinated_search=True))
    except BackendError as exc:
        assert "--coordinated" in str(exc)
    else:
        raise AssertionError("an LLM backend took --coordinated")


def test_empty_feedback_is_a_usage_error(tmp_path):
    args = ["bench", "mission", "--scenes", "1", "--feedback", " ", "--out", str(tmp_path)]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 2 and "--feedback" in result.output
