"""`crf scene generate|check|show` and the shared `--kb` option: outputs and exit codes."""

from __future__ import annotations

import shutil
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli
from knowledge_base.cli_support import kb_option, load_kb_or_exit
from knowledge_base.generator import generate_scene
from knowledge_base.kb import builtin_kb_dir
from knowledge_base.scene import scene_to_json
from tests.support.paths import DATA as TEST_DATA

DATA = TEST_DATA / "scenes"


@pytest.fixture()
def runner():
    return CliRunner()


def test_generate_writes_the_same_bytes(runner, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert runner.invoke(cli, ["scene", "generate", "--seed", "12", "-o", str(a)]).exit_code == 0
    assert runner.invoke(cli, ["scene", "generate", "--seed", "12", "-o", str(b)]).exit_code == 0
    assert a.read_bytes() == b.read_bytes() == scene_to_json(generate_scene(12)).encode()


def test_generate_to_stdout_and_usage_errors(runner):
    out = runner.invoke(cli, ["scene", "generate", "--seed", "3"])
    assert out.exit_code == 0 and out.output.startswith("{")
    assert runner.invoke(cli, ["scene", "generate"]).exit_code == 2
    assert runner.invoke(cli, ["scene", "generate", "--seed", "-4"]).exit_code == 2


def test_show_writes_a_png(runner, tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text(scene_to_json(generate_scene(5)))
    png = tmp_path / "map.png"
    result = runner.invoke(cli, ["scene", "show", str(scene), "-o", str(png)])
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    result = runner.invoke(
        cli,
        [
            "scene",
            "show",
            str(DATA / "good-example.json"),
            "-o",
            str(tmp_path / "k.png"),
            "--known-only",
            "--extent",
            "zone",
        ],
    )
    assert result.exit_code == 0, result.output


def test_bad_scene_exits_1_with_the_message(runner, tmp_path):
    bad = DATA / "bad" / "height-not-number.json"
    for sub in (["show", str(bad), "-o", str(tmp_path / "x.png")], ["check", str(bad)]):
        result = runner.invoke(cli, ["scene", *sub])
        assert result.exit_code == 1
        assert 'obstacles[2].height_m: expected a number, got "tall"' in result.output
        assert "Traceback" not in result.output


def test_missing_file_is_usage(runner):
    assert runner.invoke(cli, ["scene", "show", "no-such.json"]).exit_code == 2


def test_check_good_scene(runner):
    result = runner.invoke(
        cli, ["scene", "check", str(DATA / "good-example.json"), "--format", "json"]
    )
    assert result.exit_code == 0 and '"valid": true' in result.output


@click.command()
@kb_option
def _probe(kb_dir):
    kb = load_kb_or_exit(kb_dir)
    click.echo(f"{len(kb.fleet)} {kb.digest()}")


def test_kb_option(runner, tmp_path):
    assert runner.invoke(_probe, []).output.startswith("3 sha256:")
    assert runner.invoke(_probe, ["--kb", str(tmp_path / "none")]).exit_code == 2
    kb_dir = tmp_path / "kb"
    shutil.copytree(builtin_kb_dir(), kb_dir)
    fleet = kb_dir / "fleet.yaml"
    fleet.write_text(fleet.read_text().replace("max_speed: 10 m/s", "max_speed: fast", 1))
    result = runner.invoke(_probe, ["--kb", str(kb_dir)])
    assert result.exit_code == 1
    assert "fleet.yaml: UAV1.max_speed: expected a speed" in result.output


# --- under --format json a failing command still prints one JSON document on stdout ---

_BAD = DATA / "bad" / "height-not-number.json"
_BAD_PROBLEM = f'{_BAD}: obstacles[2].height_m: expected a number, got "tall"'


def _json_commands(scene: str, out: str) -> list[list[str]]:
    from tests.support.paths import EXAMPLES

    mission = str(EXAMPLES / "unified-sar.crf")
    return [
        ["check", mission, "--scene", scene],
        ["compile", mission, "--scene", scene, "-o", f"{out}/p.json"],
        ["scene", "check", scene],
        ["simulate", mission, "--scene", scene, "--out", out, "-q"],
        ["plan", "map the zone", "--scene", scene, "--out", out, "-q"],
    ]


def _error_document(result) -> dict:
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    import json

    doc = json.loads(result.stdout)  # one document, nothing else
    assert set(doc) == {"error", "problems"} and doc["error"] == doc["problems"][0]
    return doc


@pytest.mark.parametrize("index", range(5))
def test_a_bad_scene_under_format_json_is_an_error_document(runner, tmp_path, index):
    args = _json_commands(str(_BAD), str(tmp_path))[index]
    result = runner.invoke(cli, [*args, "--format", "json"])
    doc = _error_document(result)
    assert result.exit_code == 1 and _BAD_PROBLEM in doc["problems"]
    assert f"error: {_BAD_PROBLEM}\n" in result.stderr
    assert "Traceback" not in result.output


def test_a_bad_marks_file_for_plan_is_each_problem_named_and_exit_1(runner, tmp_path):
    marks = tmp_path / "marks.json"
    marks.write_text('{"marks": [{"kind": "avoid", "kind": "avoid"}]}')
    scene = str(DATA / "good-example.json")
    args = ["plan", "map the zone", "--scene", scene, "--annotations", str(marks)]
    result = runner.invoke(cli, [*args, "--out", str(tmp_path / "o"), "--format", "json"])
    problem = (
        f'{marks}: the document: the key "kind" is given twice in one object ("avoid", then '
        '"avoid")'
    )
    assert result.exit_code == 1
    assert result.stderr == f"error: {problem}\n"
    assert _error_document(result) == {"error": problem, "problems": [problem]}
    assert not (tmp_path / "o").exists()  # nothing planned, nothing written


@pytest.mark.parametrize(
    ("args", "code", "error"),
    [
        (["--fleet", "seven"], 2, "--fleet: unknown fleet 'seven'"),
        (["--kb", "KB"], 1, "KB/fleet.yaml: UAV1.max_speed: expected a speed"),
    ],
)
def test_a_bad_kb_or_fleet_under_format_json_is_an_error_document(
    runner, tmp_path, args, code, error
):
    kb_dir = tmp_path / "kb"
    shutil.copytree(builtin_kb_dir(), kb_dir)
    fleet = kb_dir / "fleet.yaml"
    fleet.write_text(fleet.read_text().replace("max_speed: 10 m/s", "max_speed: fast", 1))
    args = [str(kb_dir) if a == "KB" else a for a in args]
    good = str(DATA / "good-example.json")
    result = runner.invoke(cli, ["scene", "check", good, "--format", "json", *args])
    assert result.exit_code == code
    doc = _error_document(result)
    assert doc["error"].replace(str(kb_dir), "KB").startswith(error), doc


def test_unreadable_mission_and_missing_audit_log_under_format_json(runner, tmp_path):
    mission = tmp_path / "m.crf"
    mission.write_bytes(b"mission \xff")
    good = str(DATA / "good-example.json")
    result = runner.invoke(cli, ["check", str(mission), "--scene", good, "--format", "json"])
    assert result.exit_code == 1
    assert _error_document(result)["error"] == (
        f"cannot read {mission}: not UTF-8 text (byte 0xff at offset 8)"
    )
    result = runner.invoke(cli, ["audit", "verify", str(tmp_path), "--format", "json"])
    assert result.exit_code == 2
    assert _error_document(result)["error"] == f"{tmp_path}/audit.jsonl: no audit log there"


def _out_folder_args(command: str) -> list[str]:
    from tests.support.paths import EXAMPLES

    scene = ["--scene", str(DATA / "good-example.json")]
    return {
        "simulate": ["simulate", str(EXAMPLES / "unified-sar.crf"), *scene, "--format", "json"],
        "run": ["run", "map the zone", *scene, "--yes"],
        "plan": ["plan", "map the zone", *scene, "--format", "json"],
        "demo": ["demo", "--no-fly"],
    }[command]


@pytest.mark.parametrize("command", ["simulate", "run", "plan", "demo"])
def test_an_out_folder_that_cannot_be_created_stops_before_planning_or_flying(
    runner, tmp_path, command
):
    # it was a traceback from the first write: after the flight (simulate), after planning
    # (run --yes, plan), at once (demo)
    (tmp_path / "file").write_text("")
    out = tmp_path / "file" / "o"
    result = runner.invoke(cli, [*_out_folder_args(command), "--out", str(out), "-q"])
    assert result.exit_code == 2
    message = f"--out {out}: cannot create the folder: Not a directory"
    assert result.stderr == f"error: {message}\n"
    if command in ("simulate", "plan"):
        assert _error_document(result) == {"error": message, "problems": [message]}


@pytest.mark.skipif(not Path("/sys/kernel").is_dir(), reason="needs Linux's /sys")
@pytest.mark.parametrize("command", ["simulate", "plan"])
def test_an_out_folder_that_refuses_files_stops_before_planning_or_flying(runner, command):
    # /sys/kernel exists and refuses new files even to root; mkdir alone let it through and
    # the plan was lost at its first write
    result = runner.invoke(cli, [*_out_folder_args(command), "--out", "/sys/kernel", "-q"])
    assert result.exit_code == 2
    message = "--out /sys/kernel: cannot write in the folder: Permission denied"
    assert result.stderr == f"error: {message}\n"
    assert _error_document(result) == {"error": message, "problems": [message]}


@pytest.mark.parametrize("fmt", [["--format", "json"], ["--format=json"], []])
def test_a_usage_error_under_format_json_is_an_error_document(runner, tmp_path, fmt):
    missing = tmp_path / "none.crf"
    result = runner.invoke(cli, ["check", str(missing), *fmt])
    assert result.exit_code == 2
    message = f"Invalid value for 'MISSION': File '{missing}' does not exist."
    assert f"Error: {message}" in result.stderr
    if not fmt:  # for people: nothing on stdout
        assert result.stdout == ""
        return
    assert _error_document(result) == {"error": message, "problems": [message]}
