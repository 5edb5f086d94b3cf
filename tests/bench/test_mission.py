"""Mission benchmark: configurations, failure causes, aggregation, the Table 1 layout, a real run."""

from __future__ import annotations

import json

import pytest

from crf_compiler.bench.aggregate import CAUSE_ORDER, failure_causes, summarise
from crf_compiler.bench.mission import OFFLINE_CONFIGS, BenchError, parse_configs
from crf_compiler.bench.report import HEADINGS, TABLE_ROWS, forms_table, markdown_table


def _run(config, *, success=False, flown=True, codes=(), found=1, total=2, t=500.0, error=None):
    run = {
        "config": config,
        "scene_index": 0,
        "seed": 0,
        "scene": "s",
        "flown": flown,
        "success": success,
        "verdict": "valid",
        "mapping_coverage": 1.0 if flown else 0.0,
        "search_coverage": 0.9 if flown else 0.0,
        "survivors_found": found,
        "survivors_total": total,
        "mission_time_s": t if flown else None,
        "plan_s": 30.0,
        "verify_s": 2.0,
        "sim_s": 10.0,
        "replans": 1,
        "violation_codes": list(codes),
        "floor_s": 1600.0,
        "time_over_floor": t / 1600.0 if flown else None,
        "searcher_wait_s": 180.0 if flown else None,
        "relay_endurance_frac": 0.85 if flown else None,
        "first_survivor_s": 400.0 if flown and found else None,
        "last_survivor_s": 450.0 if flown and found else None,
    }
    if error:
        run["error"] = error
    return run


def test_configs_default_skips_direct_for_tactics_with_a_message():
    chosen, skipped = parse_configs(None, "tactics")
    assert chosen == OFFLINE_CONFIGS
    assert len(skipped) == 1 and "LLM backend" in skipped[0]
    chosen, skipped = parse_configs(None, "openai")
    assert "direct" in chosen and not skipped


def test_configs_unknown_and_empty_are_named():
    with pytest.raises(BenchError, match="bogus"):
        parse_configs("full,bogus", "tactics")
    with pytest.raises(BenchError, match="nothing left"):
        parse_configs("direct", "tactics")


def test_failure_causes_follow_the_papers_breakdown():
    assert failure_causes(_run("full", success=True)) == []
    assert failure_causes(_run("full", codes=["CRF-E307", "CRF-E401"])) == [
        "wind zones",
        "lost links",
    ]
    assert failure_causes(_run("full", codes=["CRF-E308", "CRF-E301"])) == ["path-finding"]
    assert failure_causes(_run("full", codes=["CRF-E304"])) == ["other violations"]
    assert failure_causes(_run("full")) == ["objectives unmet"]
    assert failure_causes(_run("full", flown=False)) == ["not flown"]
    assert failure_causes(_run("full", flown=False, error="X: y")) == ["internal error"]


def test_summarise_means_stds_and_counts():
    runs = [
        _run("full", success=True, found=2, t=400.0),
        _run("full", codes=["CRF-E402"], t=600.0),
        _run("no-feedback", flown=False),
    ]
    rows = summarise(["no-feedback", "full"], runs)
    nf, full = rows
    assert full["msr"]["mean"] == 0.5 and full["successes"] == 1
    assert full["mission_time_s"] == {
        "mean": 500.0,
        "std": pytest.approx(141.4214),
        "n": 2,
        "median": 500.0,
    }
    assert full["survivors_found"]["mean"] == 0.75
    assert full["failures"]["lost links"] == 1
    assert nf["mission_time_s"]["n"] == 0 and nf["flown"] == 0
    assert nf["search_coverage"]["mean"] == 0.0 and nf["failures"]["not flown"] == 1


def _check_table(table: str, configs) -> None:
    first = table.split("\n\n")[0]  # the Table 1 layout; the forms table follows it
    lines = [ln for ln in first.splitlines() if ln.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header == ["Metric"] + [HEADINGS[c] for c in configs]
    labels = [ln.strip("|").split("|")[0].strip() for ln in lines[2:]]
    want = [label for _, label, _, _ in TABLE_ROWS]
    want += [f"Failures: {c} (runs)" for c in CAUSE_ORDER] + ["Runs flown / runs"]
    assert labels == want
    for ln in lines[2:]:
        assert len(ln.strip("|").split("|")) == 1 + len(configs)


def test_table_has_every_row_and_column():
    runs = [_run(c, success=(c == "full")) for c in OFFLINE_CONFIGS]
    table = markdown_table(summarise(list(OFFLINE_CONFIGS), runs), 1)
    _check_table(table, OFFLINE_CONFIGS)
    assert "100.0" in table and "n/a" not in table


def test_forms_table_gives_each_forms_planned_time():
    a = {**_run("full"), "planned_forms": {"sequential": 3000.0, "pipelined": 2400.0},
         "chosen_form": "pipelined"}  # fmt: skip
    b = {**_run("full"), "planned_forms": {"sequential": 3120.0, "pipelined": None},
         "chosen_form": "sequential"}  # fmt: skip
    table = forms_table([a, b, _run("no-feedback")])
    assert "| pipelined | 40.0 | 1 / 2 | 1 |" in table
    assert "| sequential | 51.0 | 2 / 2 | 1 |" in table
    assert forms_table([_run("full")]) == ""


def test_two_scene_run_writes_results_table_and_plots(tmp_path):
    """The real thing: 2 generated scenes, every offline configuration, flown in MuJoCo with a
    coarser physics step (about 80 s here: planning alone takes 30-60 s per scene)."""
    from crf_compiler.bench.runner import run_mission_bench
    from runtime.params import SimSettings

    fast = SimSettings(physics_dt_s=0.02, monitor_rate_hz=5.0, sensor_rate_hz=5.0)
    doc = run_mission_bench(
        tmp_path,
        scenes=2,
        seed=0,
        workers=2,
        settings=fast,
        use_embeddings=False,
        show_progress=False,
    )
    assert doc["configs"] == list(OFFLINE_CONFIGS) and doc["skipped"]
    _check_table((tmp_path / "table.md").read_text(), OFFLINE_CONFIGS)
    saved = json.loads((tmp_path / "results.json").read_text())
    assert [r["config"] for r in saved["rows"]] == list(OFFLINE_CONFIGS)
    assert len(saved["runs"]) == 6 and all(r["runs"] == 2 for r in saved["rows"])
    assert not any(r.get("error") for r in saved["runs"]), [r.get("error") for r in saved["runs"]]
    assert all(r["flown"] or r["note"] for r in saved["runs"])
    # scenes 0 and 1 hide no survivor behind a wind zone: every find is one in reach
    flown = [r for r in saved["runs"] if r["flown"]]
    assert flown and all(r["survivors_shadowed"] == [] for r in flown)
    assert all(r["survivors_found_in_reach"] == r["survivors_found"] for r in flown)
    for name in ("msr.png", "runs.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
