"""How many BLAS / OpenMP threads the bench's linear algebra gets: one rule for every front end.

The command line, the scenario suite's pool workers and the pytest plugin all run numpy and
scipy on :func:`thread_count` threads (``--threads``, else ``$ENGINEBENCH_THREADS``, else
:data:`DEFAULT_THREADS`) inside :func:`thread_limit`.  One thread by default
(``benchmarks/bench_cli_threads.out.txt``, 2 CPUs): two threads gain nothing on an idle machine
(identify 2.7 s either way) and lose 1.6-3.4x when other jobs hold the CPUs (4.0 vs 2.5 s;
14.5 vs 4.2 s), so with OpenBLAS's default of one per CPU the time depended on luck.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator
from contextlib import contextmanager

from .errors import BenchError

__all__ = ["DEFAULT_THREADS", "THREADS_ENV", "THREAD_VARIABLES", "thread_count", "thread_limit"]

DEFAULT_THREADS = 1
THREADS_ENV = "ENGINEBENCH_THREADS"
#: Read by each BLAS / OpenMP runtime when it loads: a command that imports one late (scipy's
#: own OpenBLAS loads inside identify) gets the limit too, which threadpoolctl cannot give it.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                    "BLIS_NUM_THREADS")


def thread_count(option: int | None = None) -> int:
    """``option`` (``--threads``) if given, else ``$ENGINEBENCH_THREADS``, else 1.

    Raises
    ------
    BenchError
        ``$ENGINEBENCH_THREADS`` is not a positive integer (named, with its value).
    """
    if option is not None:
        return option
    text = os.environ.get(THREADS_ENV, "").strip()
    if not text:
        return DEFAULT_THREADS
    from ._cmdutil import positive_int

    try:
        return positive_int(text)
    except argparse.ArgumentTypeError as exc:
        raise BenchError(f"{THREADS_ENV}: {exc}") from None


@contextmanager
def thread_limit(n: int) -> Iterator[None]:
    """Every BLAS / OpenMP pool limited to ``n`` threads inside the block.

    threadpoolctl limits the pools already loaded (numpy's) and restores them afterwards; the
    :data:`THREAD_VARIABLES`, set for the block and restored, size the ones loaded inside it.
    """
    from threadpoolctl import threadpool_limits

    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update({name: str(n) for name in THREAD_VARIABLES})
    try:
        with threadpool_limits(limits=n):
            yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
