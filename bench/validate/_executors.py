"""Where the replications run: this process, a local process pool, or dask.distributed.

Every executor calls the same :func:`bench.validate._replicate.replicate` on the same
:class:`Job` and returns the results in replication order, so the summaries are identical
whichever runs them.  ``dask`` starts a ``LocalCluster`` bound to 127.0.0.1 (``jobs`` worker
processes, one thread each) unless ``scheduler`` names the user's cluster; the job is scattered
to the workers once and each worker process keeps its open FMUs between replications.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

from ..distributed import EXECUTORS, connect, preflight
from ._replicate import Job, replicate

__all__ = ["EXECUTORS", "run_replications", "preflight"]

_POOL_JOB: Job | None = None  # the job of a local pool process (set by its initializer)


def _init_pool(job: Job) -> None:
    global _POOL_JOB
    from ..threads import THREAD_VARIABLES

    os.environ.update({name: "1" for name in THREAD_VARIABLES})
    _POOL_JOB = job


def _pool_replicate(r: int) -> dict[str, Any]:
    assert _POOL_JOB is not None
    return replicate(_POOL_JOB, r)


def run_replications(job: Job, replications: Sequence[int], *, executor: str = "local",
                     jobs: int = 1, scheduler: str | None = None,
                     on_done: Callable[[int], None] | None = None) -> list[dict[str, Any]]:
    """``[replicate(job, r) for r in replications]`` on ``executor``.

    Parameters
    ----------
    job : Job
    replications : sequence of int
    executor : {'local', 'dask'}
    jobs : int
        Worker processes (local: 1 runs in this process; dask: the LocalCluster's workers,
        ignored with ``scheduler``).
    scheduler : str, optional
        A dask scheduler address (``tcp://host:8786``).
    on_done : callable, optional
        Called with the number of replications done so far (progress).

    Raises
    ------
    BenchError
        An unknown executor, ``scheduler`` without dask, an unreachable scheduler, dask not
        installed.
    """
    if executor not in EXECUTORS or (scheduler is not None and executor != "dask") or \
            isinstance(jobs, bool) or int(jobs) != jobs or jobs < 1:
        preflight(executor, scheduler, jobs)
    reps = list(replications)
    tick = on_done or (lambda n: None)
    if executor == "dask":
        return _dask(job, reps, jobs, scheduler, tick)
    if jobs == 1 or len(reps) <= 1:
        out = []
        for r in reps:
            out.append(replicate(job, r))
            tick(len(out))
        return out
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=min(jobs, len(reps)), initializer=_init_pool,
                             initargs=(job,)) as pool:
        futures = [pool.submit(_pool_replicate, r) for r in reps]
        out = []
        try:
            for f in futures:
                out.append(f.result())
                tick(len(out))
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return out


def _dask(job: Job, reps: list[int], jobs: int, scheduler: str | None,
          tick: Callable[[int], None]) -> list[dict[str, Any]]:
    client, cluster = connect(scheduler, jobs)
    try:
        shared = client.scatter(job, broadcast=True, hash=False)
        futures = [client.submit(replicate, shared, r, key=f"enginebench-validate-{job.key}-{r}",
                                 pure=False) for r in reps]
        out = []
        for f in futures:
            out.append(f.result())
            tick(len(out))
        return out
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
