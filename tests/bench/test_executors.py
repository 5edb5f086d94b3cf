"""Sweeps on Dask: the same runs as the local process pool, only elsewhere."""

from __future__ import annotations

import json

import pytest

from crf_compiler.bench.executors import ExecutorError, run_jobs
from crf_compiler.bench.runner import run_mission_bench

WALL_CLOCK = ("plan_s", "verify_s", "sim_s")  # how long a run took, not what it found


def _fast():
    from runtime.params import SimSettings

    return SimSettings(physics_dt_s=0.02, monitor_rate_hz=5.0, sensor_rate_hz=5.0)


def _findings(doc: dict) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK} for r in doc["runs"]]


def _summary(doc: dict) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK} for r in doc["rows"]]


@pytest.mark.slow  # two full plans and flights, about 2 min here
def test_dask_sweep_writes_the_same_results_as_the_local_pool(tmp_path):
    pytest.importorskip("distributed")
    common = dict(scenes=1, seed=3, configs="no-feedback", settings=_fast(),
                  use_embeddings=False, show_progress=False)  # fmt: skip
    local = run_mission_bench(tmp_path / "local", workers=1, **common)
    dask = run_mission_bench(tmp_path / "dask", workers=1, executor="dask", **common)
    assert dask["executor"] == "dask (LocalCluster, 1 workers)"
    assert local["runs"] and not any(r.get("error") for r in local["runs"])
    assert _findings(dask) == _findings(local)
    assert _summary(dask) == _summary(local)
    saved = json.loads((tmp_path / "dask" / "results.json").read_text())
    assert _findings(saved) == _findings(local)


def test_an_unknown_executor_is_named():
    with pytest.raises(ExecutorError, match="'ray'"):
        list(run_jobs([], executor="ray"))


def test_an_unreachable_scheduler_is_one_line(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("crf_compiler.bench.executors.CONNECT_TIMEOUT_S", 2)
    with pytest.raises(ExecutorError, match="cannot reach the Dask scheduler"):
        list(run_jobs([None], executor="dask", scheduler="tcp://127.0.0.1:9"))


def test_a_scheduler_address_that_does_not_parse_is_one_line():
    # distributed's ValueError from int("xx") was a traceback
    pytest.importorskip("distributed")
    with pytest.raises(ExecutorError) as err:
        list(run_jobs([None], executor="dask", scheduler="garbage:xx"))
    assert str(err.value) == (
        "--scheduler 'garbage:xx' is not a Dask scheduler address (host:port): "
        "invalid literal for int() with base 10: 'xx'"
    )
