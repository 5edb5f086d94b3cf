"""The bench commands refuse bad options before any scene is generated or flown: a negative
--seed (scene seeds are >= 0) and an --out folder that cannot be created are one line, exit 2."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli

BENCHES = {
    "mission": ["bench", "mission", "--scenes", "1", "--configs", "full", "--workers", "1"],
    "fleets": ["bench", "fleets", "--fleets", "three", "--scenes", "1", "--workers", "1"],
    "verifier": ["bench", "verifier", "--no-fly", "--workers", "1"],
    "speed": ["bench", "speed", "--no-fly", "--repeats", "1"],
}


def _run(args):
    result = CliRunner().invoke(cli, [str(a) for a in args])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    return result


@pytest.mark.parametrize("name", sorted(BENCHES))
def test_a_negative_seed_is_a_usage_error(tmp_path, name):
    out = [] if name in ("verifier", "speed") else ["--out", tmp_path / "o"]
    result = _run([*BENCHES[name], *out, "--seed", "-1"])
    assert result.exit_code == 2
    assert "Invalid value for '--seed': -1 is not in the range x>=0." in result.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name", ["mission", "fleets", "verifier"])
def test_an_out_folder_that_cannot_be_created_stops_the_bench_at_once(tmp_path, name):
    (tmp_path / "file").write_text("")
    out = tmp_path / "file" / "o"
    result = _run([*BENCHES[name], "--out", out])
    assert result.exit_code == 2
    assert result.stderr.endswith(
        f"error: --out {out}: cannot create the folder: Not a directory\n"
    )
