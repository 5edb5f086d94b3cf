"""`crf bench fleets` (issue 18): the per-fleet figures, their ratios to the first fleet on the
scenes both flew, and the command's handling of a bad fleet name."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from crf_compiler.bench.fleet_scaling import fleet_row, markdown
from crf_compiler.cli import cli


def _run(seed: int, time_s: float | None, success: bool = True, found: int = 3) -> dict:
    return {
        "seed": seed,
        "flown": time_s is not None,
        "success": success,
        "mission_time_s": time_s,
        "mapping_coverage": 1.0,
        "search_coverage": 0.99 if success else 0.5,
        "survivors_found": found,
        "survivors_total": 4,
        "survivors_shadowed": ["survivor-4"],  # behind a wind zone: not found
        "survivors_found_in_reach": found,
        "chosen_form": "teams",
        "planned_forms": {"teams": time_s - 100.0 if time_s else None, "sequential": 3000.0},
    }


def test_ratio_is_taken_on_the_scenes_both_fleets_flew() -> None:
    three = [_run(0, 3000.0), _run(1, 2800.0), _run(2, 3200.0)]
    # scene 2 was not flown by the larger fleet: it must not enter either ratio
    six = [_run(0, 1500.0), _run(1, 1680.0), _run(2, None, success=False, found=0)]
    row = fleet_row("six", 6, six, three)
    assert row["scenes_compared"] == 2
    assert row["time_ratio_of_medians"] == pytest.approx(1590.0 / 2900.0, abs=1e-3)
    assert row["median_time_ratio"] == pytest.approx((0.5 + 0.6) / 2, abs=1e-3)
    assert (row["successes"], row["flown"], row["runs"]) == (2, 2, 3)
    assert row["survivors_found"] == pytest.approx(6 / 12)
    assert row["survivors_in_reach"] == 0.6667  # 6 of the 9 not shadowed
    assert row["median_mission_time_s"] == 1590.0
    assert row["median_planned_time_s"] == 1490.0
    assert row["chosen_forms"] == {"teams": 3}


def test_the_reference_fleet_has_no_ratio_and_the_table_says_so() -> None:
    three = [_run(0, 3000.0)]
    rows = [fleet_row("three", 3, three, None), fleet_row("six", 6, [_run(0, 1650.0)], three)]
    assert rows[0]["time_ratio_of_medians"] is None
    table = markdown(rows, scenes=1, seed=0)
    assert "| three | 3 | 1/1 | 100.0 | 99.0 | 75.0 | 100.0 | 3000 | - | - |" in table
    assert "| six | 6 | 1/1 | 100.0 | 99.0 | 75.0 | 100.0 | 1650 | 0.55x | 0.55x |" in table


def test_an_unknown_fleet_stops_before_anything_flies(tmp_path) -> None:
    res = CliRunner().invoke(
        cli, ["bench", "fleets", "--fleets", "three,twelve", "--out", str(tmp_path / "o")]
    )
    assert res.exit_code == 2, res.output
    assert "twelve" in res.output
    assert not (tmp_path / "o").exists()
