"""dask.distributed for the bench's Monte Carlo and suites: one place that checks the executor
options and connects (``enginebench validate`` and ``enginebench run`` with ``--executor dask``).

Without ``--scheduler``: a ``LocalCluster`` bound to 127.0.0.1 with ``jobs`` worker processes of
one thread each (BLAS limited to one thread); with it, the user's cluster, reached within
:data:`SCHEDULER_TIMEOUT` seconds or a one-line error.
"""

from __future__ import annotations

from typing import Any

from .errors import BenchError

__all__ = ["EXECUTORS", "SCHEDULER_TIMEOUT", "preflight", "connect"]

EXECUTORS: tuple[str, ...] = ("local", "dask")
#: Seconds to wait for a ``--scheduler`` before the one-line error.
SCHEDULER_TIMEOUT = 5.0


def preflight(executor: str, scheduler: str | None, jobs: int) -> None:
    """The executor's argument errors before any work: an unknown executor, ``scheduler``
    without dask, dask not installed, an unreachable scheduler (connected to and left)."""
    if executor not in EXECUTORS:
        raise BenchError(f"executor must be one of {', '.join(EXECUTORS)}; got {executor!r}")
    if scheduler is not None and executor != "dask":
        raise BenchError("--scheduler needs --executor dask")
    if isinstance(jobs, bool) or int(jobs) != jobs or jobs < 1:
        raise BenchError(f"jobs must be a positive integer; got {jobs!r}")
    if executor == "dask":
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise BenchError("--executor dask needs dask.distributed: pip install "
                             "'enginebench[dask]'") from None
        if scheduler is not None:
            client, _ = connect(scheduler, jobs)
            client.close()


def connect(scheduler: str | None, jobs: int) -> tuple[Any, Any]:
    """A dask ``Client`` (and its ``LocalCluster``, or None for the user's scheduler)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise BenchError("--executor dask needs dask.distributed: pip install "
                         "'enginebench[dask]'") from None
    import logging

    if scheduler is not None:
        try:
            return Client(scheduler, timeout=SCHEDULER_TIMEOUT, set_as_default=False), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise BenchError(f"--scheduler {scheduler}: cannot connect within "
                             f"{SCHEDULER_TIMEOUT:g} s ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else 'no answer'})") from None
    cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None,
                           silence_logs=logging.ERROR,
                           env={"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                                "MKL_NUM_THREADS": "1"})
    try:
        return Client(cluster, set_as_default=False), cluster
    except BaseException:
        cluster.close()
        raise
