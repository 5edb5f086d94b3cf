"""Bad inputs and outputs of `crf plan-show`, `crf scene show`, `crf export --mission` and
`crf simulate`: one line naming the file (and the field), a documented exit code, never a
traceback or a file written somewhere else than asked. No flight: each stops before it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli
from knowledge_base.generator import generate_scene
from knowledge_base.scene import scene_to_json
from tests.support.paths import EXAMPLES
from verifier import verify

UNIFIED = EXAMPLES / "unified-sar.crf"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory, kb):
    """A scene file and the unified mission's valid plan on it."""
    d = tmp_path_factory.mktemp("inputs")
    scene = generate_scene(7)
    (d / "s.json").write_text(scene_to_json(scene), encoding="utf-8")
    v = verify(UNIFIED.read_text(encoding="utf-8"), str(UNIFIED), scene, kb)
    assert v.verdict == "valid"
    (d / "p.json").write_text(v.plan.dumps(), encoding="utf-8")
    return d


def _run(args: list[str]):
    result = CliRunner().invoke(cli, [str(a) for a in args])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    return result


def _not_utf8_mission(tmp_path: Path) -> Path:
    data = UNIFIED.read_bytes()
    path = tmp_path / "m.crf"
    path.write_bytes(data[:50] + b"\xc3\x28" + data[50:])
    return path


def test_plan_show_of_a_mission_that_is_not_utf8_is_one_line_exit_1(files, tmp_path):
    mission = _not_utf8_mission(tmp_path)
    result = _run(["plan-show", mission, "--scene", files / "s.json", "-o", tmp_path / "x.png"])
    assert result.exit_code == 1
    assert (
        result.stderr == f"error: cannot read {mission}: not UTF-8 text (byte 0xc3 at offset 50)\n"
    )


def test_plan_show_of_dev_zero_is_refused_without_reading_it_whole(files, tmp_path):
    result = _run(["plan-show", "/dev/zero", "--scene", files / "s.json", "-o", tmp_path / "x.png"])
    assert result.exit_code == 1
    assert result.stderr == "error: /dev/zero: not a plan: larger than 64 MiB\n"


def test_plan_show_of_a_plan_with_a_bad_field_names_it_exit_1(files, tmp_path):
    doc = json.loads((files / "p.json").read_text(encoding="utf-8"))
    doc["uavs"]["UAV2"]["waypoints"][3]["t_s"] = "soon"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc), encoding="utf-8")
    result = _run(["plan-show", bad, "--scene", files / "s.json", "-o", tmp_path / "x.png"])
    assert result.exit_code == 1  # the input has a problem (spec/cli.md), as for export
    assert result.stderr == (
        f"error: {bad}: not a crf-plan/1 plan: uavs.UAV2.waypoints[3].t_s: expected a number, "
        'got "soon"\n'
    )


def test_plan_show_to_a_folder_that_does_not_exist_is_one_line_exit_2(files, tmp_path):
    out = tmp_path / "missing" / "x.png"
    result = _run(["plan-show", files / "p.json", "--scene", files / "s.json", "-o", out])
    assert result.exit_code == 2
    assert result.stderr == f"error: cannot write {out}: No such file or directory\n"


@pytest.mark.parametrize("name", ["map", "map.json"])
def test_plan_show_writes_a_png_at_exactly_the_path_given(files, tmp_path, name):
    out = tmp_path / name
    result = _run(["plan-show", files / "p.json", "--scene", files / "s.json", "-o", out])
    assert result.exit_code == 0, result.output
    assert result.stdout == f"wrote {out}\n"
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert [p.name for p in tmp_path.iterdir()] == [name]  # not map.png beside it


@pytest.mark.parametrize("name", ["map", "map.json"])
def test_scene_show_writes_a_png_at_exactly_the_path_given(files, tmp_path, name):
    out = tmp_path / name
    result = _run(["scene", "show", files / "s.json", "-o", out])
    assert result.exit_code == 0, result.output
    assert result.stdout == f"{out}\n"
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert [p.name for p in tmp_path.iterdir()] == [name]


def test_export_with_dev_zero_as_mission_is_refused_without_reading_it_whole(files, tmp_path):
    args = ["export", files / "p.json", "--scene", files / "s.json", "--qgc", tmp_path / "q"]
    result = _run([*args, "--mission", "/dev/zero"])
    assert result.exit_code == 1
    assert result.stderr == "error: not exported: /dev/zero: cannot read: larger than 1 MiB\n"


@pytest.mark.parametrize(
    ("mission", "why"),
    [
        ("/dev/zero", "larger than 1 MiB"),
        ("NOT_UTF8", "not UTF-8 text (byte 0xc3 at offset 50)"),
    ],
)
def test_simulate_a_mission_that_is_not_text_names_the_file_exit_1(files, tmp_path, mission, why):
    path = _not_utf8_mission(tmp_path) if mission == "NOT_UTF8" else Path(mission)
    args = ["simulate", path, "--scene", files / "s.json", "--out", tmp_path / "o", "-q"]
    result = _run(args)
    assert result.exit_code == 1
    assert result.stderr == f"error: {path}: cannot read: {why}\n"


@pytest.mark.parametrize("command", [["simulate", UNIFIED, "--out", "o"], ["review"]])
def test_a_negative_simulation_seed_is_a_usage_error_before_any_work(files, command, monkeypatch):
    uvicorn = pytest.importorskip("uvicorn")
    monkeypatch.setattr(uvicorn, "run", lambda *a, **k: pytest.fail("the server started"))
    result = _run([*command, "--scene", files / "s.json", "--seed", "-1"])
    assert result.exit_code == 2
    assert "Invalid value for '--seed': -1 is not in the range x>=0." in result.stderr


@pytest.mark.parametrize(
    ("value", "why"),
    [
        ("nan", "nan is not a finite number of seconds"),
        ("inf", "inf is not a finite number of seconds"),
        ("-5", "-5.0 is not in the range x>=0."),
    ],
)
def test_an_abort_time_that_is_never_reached_is_a_usage_error(files, tmp_path, value, why):
    # NaN was taken and never reached: the flight went on without the abort asked for
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    args = ["simulate", "--plan", bad, "--scene", files / "s.json", "--out", tmp_path / "o"]
    result = _run([*args, "--abort-at", value])
    assert result.exit_code == 2
    assert f"Invalid value for '--abort-at': {why}" in result.stderr
