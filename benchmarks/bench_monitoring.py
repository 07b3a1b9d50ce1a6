"""Timings of the monitoring package at the paper's size (run: python benchmarks/bench_monitoring.py).

A 7-state innovations model with 14 inputs (7 raw channels and their squares,
as the paper's baseline model, §III), one output, 117,230 samples, two fault
parameters (afr bias, fpw gain).  Prints:

* lti_states, one 7-state pass;
* batch scoring: innovations + derivative filters + cumulative U, I and the
  joint/marginal/projected W_U series (``monitor`` with defaults), and the
  pages one more such call faults in;
* the full ``monitor`` with window, GLR (L = 200) and the robust statistic;
* the streaming monitor, per-sample ``update`` and chunked ``update_many``.

Each timed figure is the best of several calls after one untimed warm-up call
(which loads the compiled kernels).

The figures measure the computation, not the allocator. One batch scoring
allocates and frees n-sample arrays of several MB each; with glibc's default
(dynamic) thresholds malloc hands that memory back to the kernel when it is
freed (``munmap`` of large blocks, trimming the top of the heap), so *every*
call, not only the first, faults its pages in again (about 3,750 pages, 15 MB,
per call): about 43 ms instead of 35 ms on the 2-core machine. A warm-up and a
best-of cannot remove a cost paid on each call, so :func:`keep_freed_memory`
sets glibc's ``M_MMAP_THRESHOLD`` to 32 MiB (its largest) and
``M_TRIM_THRESHOLD`` to 256 MiB with ``mallopt`` before timing, in this
process: the same as starting it with ``MALLOC_MMAP_THRESHOLD_=33554432
MALLOC_TRIM_THRESHOLD_=268435456``, without re-executing itself (those
variables, when set, are left to act instead). A long-running monitor that
scores batch after batch reuses its freed memory the same way;
``--default-malloc`` keeps glibc's defaults, to see the page-fault cost a
one-off call pays. Elsewhere than glibc nothing is set and the first output
line says so.
"""

from __future__ import annotations

import os

# Single-threaded BLAS for the setup (simulation): on 2 shared cores OpenBLAS threads make one
# small matmul cost ~40 ms.  The monitoring hot path itself calls no BLAS.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import ctypes  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from identification import Basis, InnovationsModel, lti_states  # noqa: E402
from monitoring import StreamingMonitor, input_gain, monitor, output_bias  # noqa: E402

CHANNELS = ("TPS", "VIgnition", "fpw", "maf", "map", "rpm", "SA")

# glibc <malloc.h> mallopt parameters and the values set (see the module docstring)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD = 32 * 2 ** 20  # glibc's largest allowed on 64-bit (DEFAULT_MMAP_THRESHOLD_MAX)
TRIM_THRESHOLD = 256 * 2 ** 20
_MALLOC_ENV = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")


def keep_freed_memory() -> str:
    """Stop glibc's malloc returning freed arrays to the kernel between calls; say what is in effect."""
    if any(v in os.environ for v in _MALLOC_ENV):
        return "glibc malloc thresholds from the environment: " + ", ".join(
            f"{v}={os.environ[v]}" for v in _MALLOC_ENV if v in os.environ)
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError, TypeError):
        return "not glibc: malloc thresholds not set (figures may include page faults)"
    if mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) != 1 or mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD) != 1:
        return "mallopt refused the thresholds: glibc defaults (figures may include page faults)"
    return (f"glibc mallopt: M_MMAP_THRESHOLD = {MMAP_THRESHOLD >> 20} MiB, "
            f"M_TRIM_THRESHOLD = {TRIM_THRESHOLD >> 20} MiB (freed memory kept)")


def engine_like_model(seed: int = 0) -> InnovationsModel:
    """A stable random 7-state model over the paper's 14 inputs (channels + squares)."""
    rng = np.random.default_rng(seed)
    n, p = 7, 1
    basis = Basis.polynomial(list(CHANNELS), degree=2)
    m = basis.n_terms
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    poles = np.array([0.95, 0.8, 0.5])
    blocks = np.zeros((n, n))
    blocks[0, 0] = poles[0]
    for i, (r, th) in enumerate([(0.9, 0.3), (0.7, 1.0), (0.6, 2.0)]):
        j = 1 + 2 * i
        blocks[j:j + 2, j:j + 2] = r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    phi = q @ blocks @ q.T
    return InnovationsModel(
        Phi=phi, G=rng.standard_normal((n, m)) * 0.1, H=rng.standard_normal((p, n)),
        A=np.zeros((p, m)), K=rng.standard_normal((n, p)) * 0.1, R=np.array([[0.01]]),
        output_names=("afr",), basis=basis,
        input_delays=tuple(int(v) for v in rng.integers(0, 6, m)),
        term_offset=np.ones(m), term_scale=np.full(m, 2.0), output_offset=np.array([14.7]),
        sample_time=0.01)


def best_of(f, repeat: int) -> float:
    """Best wall time of ``repeat`` calls of ``f`` after one untimed warm-up call."""
    f()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=117_230)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--default-malloc", action="store_true",
                    help="keep glibc's malloc thresholds (each call then re-faults its pages)")
    args = ap.parse_args(argv)
    allocator = ("glibc defaults (--default-malloc)" if args.default_malloc
                 else keep_freed_memory())
    model = engine_like_model()
    rng = np.random.default_rng(1)
    n = args.samples
    u = 1.0 + 0.3 * rng.standard_normal((n, len(CHANNELS)))
    y = model.simulate(u, rng=rng, noise=True)
    faults = [output_bias("afr", name="bias"), input_gain("fpw", name="clog")]
    drive = rng.standard_normal((n, 7))
    t_lti = best_of(lambda: lti_states(model.Phi, drive), args.repeat)
    t_batch = best_of(lambda: monitor(model, faults, y, u), 4 * args.repeat)
    # the allocator's share made visible: pages faulted in by one more (warm) call
    flt = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    monitor(model, faults, y, u)
    flt = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - flt
    t_full = best_of(lambda: monitor(model, faults, y, u, window=500, glr_window=200,
                                     robust=True), max(1, args.repeat // 2))
    sm = StreamingMonitor(model, faults, window=500)
    yl = y[:, 0].tolist()
    ul = u.tolist()
    t0 = time.perf_counter()
    upd = sm.update
    for i in range(n):
        upd(yl[i], ul[i])
    t_stream = time.perf_counter() - t0
    sm2 = StreamingMonitor(model, faults, window=500)
    t_many = best_of(lambda: StreamingMonitor(model, faults, window=500).update_many(y, u), 1)
    del sm2
    print(f"allocator                       : {allocator}")
    print(f"samples                         : {n}  (7 states, 14 inputs, 2 faults)")
    print(f"lti_states, one 7-state pass    : {t_lti * 1e3:8.2f} ms")
    print(f"batch scoring (monitor default) : {t_batch * 1e3:8.2f} ms   target < 50 ms")
    print(f"  page faults in one warm call  : {flt:8d}   (0 = freed memory reused)")
    print(f"monitor + window + GLR(200) + robust: {t_full * 1e3:8.2f} ms")
    print(f"streaming update (per sample)   : {n / t_stream:10.0f} samples/s  target >= 100000")
    print(f"streaming update_many (chunk)   : {n / t_many:10.0f} samples/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
