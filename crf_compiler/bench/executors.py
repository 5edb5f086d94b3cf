"""Where the mission benchmark's scenes run: this machine's process pool, or a Dask cluster.

Each scene job is independent and deterministic (its seed, configuration and settings fix its
plan and flight), so the executor changes how long a sweep takes, never what it finds."""

from __future__ import annotations

import multiprocessing
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

from crf_compiler.bench.mission import SceneJob, run_scene

EXECUTORS = ("local", "dask")
CONNECT_TIMEOUT_S = 20  # how long to try a remote scheduler before saying it cannot be reached


class ExecutorError(ValueError):
    """A bad executor choice or an unreachable scheduler, said in one line."""


def run_jobs(
    jobs: list[SceneJob], *, executor: str = "local", workers: int = 2, scheduler: str | None = None
) -> Iterator[list[dict]]:
    """Yield each job's runs as the job finishes (in completion order)."""
    if executor == "local":
        yield from _local(jobs, workers)
    elif executor == "dask":
        yield from _dask(jobs, workers, scheduler)
    else:
        raise ExecutorError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")


def _local(jobs: list[SceneJob], workers: int) -> Iterator[list[dict]]:
    if workers <= 1:
        for job in jobs:
            yield run_scene(job)
        return
    ctx = multiprocessing.get_context("spawn")  # no solver or MuJoCo state shared by fork
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        for fut in as_completed([pool.submit(run_scene, job) for job in jobs]):
            yield fut.result()


def _dask(jobs: list[SceneJob], workers: int, scheduler: str | None) -> Iterator[list[dict]]:
    """On the cluster at `scheduler` (host:port), else on a LocalCluster of `workers` processes
    with one thread each (OMPL and z3 hold the GIL; MuJoCo state must not be shared)."""
    try:  # an optional extra: only a Dask sweep needs it
        from distributed import Client, LocalCluster
        from distributed import as_completed as dask_completed
    except ImportError:
        raise ExecutorError("the dask executor needs `pip install crf[cluster]`") from None
    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
        else:
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
    except OSError as exc:
        raise ExecutorError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
    except ValueError as exc:  # distributed parses the address itself: `host:xx`, `a:b:c`
        raise ExecutorError(
            f"--scheduler {scheduler!r} is not a Dask scheduler address (host:port): {exc}"
        ) from None
    try:
        # pure=False: two jobs with equal fields are still two runs to make
        futures = [client.submit(run_scene, job, pure=False) for job in jobs]
        for fut in dask_completed(futures):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def describe(executor: str, workers: int, scheduler: str | None) -> str:
    if executor == "dask":
        return f"dask ({scheduler})" if scheduler else f"dask (LocalCluster, {workers} workers)"
    return f"local ({workers} worker(s))"
