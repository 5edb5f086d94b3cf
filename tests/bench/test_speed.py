"""Speed benchmark and the `crf bench` subcommands' option handling."""

from __future__ import annotations

from click.testing import CliRunner

from crf_compiler.bench.speed import check_scaling
from crf_compiler.commands.bench import bench


def test_check_scaling_rows_grow_with_uavs_and_segments():
    rows = check_scaling(1, uavs=(3, 10), segments=(300, 900))
    assert [(r["uavs"], r["segments"] > 0) for r in rows] == [(3, True)] * 2 + [(10, True)] * 2
    assert rows[1]["segments"] > rows[0]["segments"]
    assert all(r["check_ms"] > 0 and r["ms_per_1000_segments"] > 0 for r in rows)


def test_mission_rejects_unknown_configuration_with_usage_exit(tmp_path):
    res = CliRunner().invoke(
        bench, ["mission", "--scenes", "1", "--out", str(tmp_path), "--configs", "full,nonsense"]
    )
    assert res.exit_code == 2
    assert "nonsense" in res.output and "no-feedback" in res.output


def test_mission_direct_only_with_tactics_says_why(tmp_path):
    res = CliRunner().invoke(
        bench, ["mission", "--scenes", "1", "--out", str(tmp_path), "--configs", "direct"]
    )
    assert res.exit_code == 2 and "LLM backend" in res.output


def test_mission_llm_backend_without_model_is_a_usage_error(tmp_path):
    res = CliRunner().invoke(bench, ["mission", "--out", str(tmp_path), "--backend", "openai"])
    assert res.exit_code == 2 and "--model" in res.output
