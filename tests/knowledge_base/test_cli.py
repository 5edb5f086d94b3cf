"""`crf scene generate|check|show` and the shared `--kb` option: outputs and exit codes."""

from __future__ import annotations

import shutil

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
