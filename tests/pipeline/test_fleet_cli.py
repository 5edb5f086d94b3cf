"""`--fleet NAME|FILE` on the commands: generated scenes with a pad per UAV, the example mission
checked and compiled on a six- and a nine-UAV fleet, and a bad `--fleet` said in one line with
exit 2 on every command that takes it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli
from knowledge_base.kb import load_kb
from tests.support.paths import EXAMPLES

UNIFIED = EXAMPLES / "unified-sar.crf"


@pytest.fixture(scope="module")
def runner():
    return CliRunner()


@pytest.fixture(scope="module")
def scenes(tmp_path_factory, runner):
    """Seed 7's scene for the paper's fleet, six and nine UAVs (`crf scene generate`)."""
    out = tmp_path_factory.mktemp("fleet-scenes")
    paths = {}
    for name in ("three", "six", "nine"):
        path = out / f"{name}.json"
        args = ["scene", "generate", "--seed", "7", "-o", str(path)]
        result = runner.invoke(cli, [*args, "--fleet", name] if name != "three" else args)
        assert result.exit_code == 0, result.output
        paths[name] = path
    return paths


def test_generate_lays_a_pad_per_fleet_uav(scenes, runner):
    uavs = {n: json.loads(p.read_text())["uavs"] for n, p in scenes.items()}
    assert [u["id"] for u in uavs["six"]] == [f"UAV{i}" for i in range(1, 7)]
    assert [u["position"] for u in uavs["nine"]][3:] == [
        [-20, -25, 0], [-20, 0, 0], [-20, 25, 0], [20, -25, 0], [20, 0, 0], [20, 25, 0],
    ]  # fmt: skip
    assert uavs["nine"][:6] == uavs["six"] and uavs["six"][:3] == uavs["three"]
    # the paper's fleet named on the command line changes nothing
    again = runner.invoke(cli, ["scene", "generate", "--seed", "7", "--fleet", "paper"])
    assert again.exit_code == 0 and again.stdout == scenes["three"].read_text()


def test_scene_check_takes_the_fleet(scenes, runner):
    ok = runner.invoke(cli, ["scene", "check", str(scenes["nine"]), "--fleet", "nine"])
    assert ok.exit_code == 0, ok.output
    wrong = runner.invoke(cli, ["scene", "check", str(scenes["nine"]), "--fleet", "six"])
    assert wrong.exit_code == 1
    assert "uavs[6].id: 'UAV7' is not a fleet UAV" in wrong.stderr and "--fleet" in wrong.stderr
    missing = runner.invoke(cli, ["scene", "check", str(scenes["six"])])
    assert missing.exit_code == 1 and "hint:" in missing.stderr


@pytest.mark.parametrize("name", ["six", "nine"])
def test_the_example_mission_is_valid_on_a_larger_fleet(scenes, runner, name):
    """A program may use a subset of the fleet: its fleet block binds the UAVs it flies."""
    args = ["check", str(UNIFIED), "--scene", str(scenes[name]), "--fleet", name]
    result = runner.invoke(cli, [*args, "--format", "json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["verdict"] == "valid"


def test_compile_records_the_fleets_digest(scenes, runner, tmp_path, kb):
    plan = tmp_path / "plan.json"
    args = ["compile", str(UNIFIED), "--scene", str(scenes["six"]), "--fleet", "six"]
    result = runner.invoke(cli, [*args, "-o", str(plan)])
    assert result.exit_code == 0, result.output
    recorded = json.loads(plan.read_text())["hashes"]["kb"]
    assert recorded == load_kb(fleet="six").digest() != kb.digest()


def test_a_fleet_file_works_like_a_name(scenes, runner, tmp_path):
    from knowledge_base.kb import builtin_kb_dir

    mine = tmp_path / "my-fleet.yaml"
    mine.write_text((Path(str(builtin_kb_dir())) / "fleets" / "six.yaml").read_text())
    out = runner.invoke(cli, ["scene", "generate", "--seed", "7", "--fleet", str(mine)])
    assert out.exit_code == 0 and out.stdout == scenes["six"].read_text()


def _one_line_exit_2(result, *needles: str) -> None:
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(("error: --fleet", "crf plan: --fleet")), lines
    for needle in needles:
        assert needle in lines[0]


def _commands(scene: str, out: str) -> list[list[str]]:
    mission = str(UNIFIED)
    return [
        ["check", mission, "--scene", scene],
        ["compile", mission, "--scene", scene, "-o", f"{out}/p.json"],
        ["simulate", mission, "--scene", scene, "--out", out],
        ["plan", "map the zone", "--scene", scene, "--out", out],
        ["run", "map the zone", "--scene", scene, "--out", out, "--yes"],
        ["demo", "--out", out, "--no-fly"],
        ["review", "--scene", scene],
        ["bench", "mission", "--out", out, "--scenes", "1"],
        ["scene", "generate", "--seed", "1"],
        ["scene", "check", scene],
        ["scene", "show", scene, "-o", f"{out}/s.png"],
        ["plan-show", f"{out}/none.json", "--scene", scene],
        ["export", f"{out}/none.json", "--scene", scene, "--qgc", out, "--mission", mission],
    ]


@pytest.mark.parametrize("index", range(len(_commands("s", "o"))))
def test_an_unknown_fleet_is_one_line_and_exit_2(scenes, runner, tmp_path, index):
    (tmp_path / "none.json").write_text("{}")
    args = _commands(str(scenes["three"]), str(tmp_path))[index]
    result = runner.invoke(cli, [*args, "--fleet", "seven"])
    _one_line_exit_2(result, "unknown fleet 'seven'", "six", "nine")


def test_a_bad_fleet_file_is_one_line_naming_file_and_field(scenes, runner, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("UAV1:\n  role: medic\n  max_speed: 10 m/s\n  payload: [scene]\n")
    for args in (["check", str(UNIFIED), "--scene", str(scenes["three"])], ["scene", "generate"]):
        args = [*args, "--seed", "1"] if args[0] == "scene" else args
        result = runner.invoke(cli, [*args, "--fleet", str(bad)])
        _one_line_exit_2(result, f"{bad}: UAV1.role: expected one of", f"{bad}: UAV1.duty: missing")


def test_more_uavs_than_pads_is_a_clear_error(runner, tmp_path):
    lines = []
    for i in range(1, 17):
        lines += [f"UAV{i}:", "  role: relay", "  max_speed: 10 m/s", "  payload: [comms]"]
        lines += ["  duty: relay", "  duty_band: [30 m, 120 m]"]
    big = tmp_path / "sixteen.yaml"
    big.write_text("\n".join(lines) + "\n")
    result = runner.invoke(cli, ["scene", "generate", "--seed", "1", "--fleet", str(big)])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert result.stderr.strip() == (
        "error: the fleet has 16 UAVs; the generator lays at most 15 pads "
        "(spec/scene-format.md, base station): write the scene's uavs by hand"
    )
