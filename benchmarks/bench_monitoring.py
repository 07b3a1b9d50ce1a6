"""Timings of the monitoring package at the paper's size (run: python benchmarks/bench_monitoring.py).

A 7-state innovations model with 14 inputs (7 raw channels and their squares,
as the paper's baseline model, §III), one output, 117,230 samples, two fault
parameters (afr bias, fpw gain).  Prints:

* lti_states, one 7-state pass;
* batch scoring: innovations + derivative filters + cumulative U, I and the
  joint/marginal/projected W_U series (``monitor`` with defaults);
* the full ``monitor`` with window, GLR (L = 200) and the robust statistic;
* the streaming monitor, per-sample ``update`` and chunked ``update_many``.
"""

from __future__ import annotations

import os

# Single-threaded BLAS for the setup (simulation): on 2 shared cores OpenBLAS threads make one
# small matmul cost ~40 ms.  The monitoring hot path itself calls no BLAS.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from identification import Basis, InnovationsModel, lti_states  # noqa: E402
from monitoring import StreamingMonitor, input_gain, monitor, output_bias  # noqa: E402

CHANNELS = ("TPS", "VIgnition", "fpw", "maf", "map", "rpm", "SA")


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
    args = ap.parse_args(argv)
    model = engine_like_model()
    rng = np.random.default_rng(1)
    n = args.samples
    u = 1.0 + 0.3 * rng.standard_normal((n, len(CHANNELS)))
    y = model.simulate(u, rng=rng, noise=True)
    faults = [output_bias("afr", name="bias"), input_gain("fpw", name="clog")]
    drive = rng.standard_normal((n, 7))
    t_lti = best_of(lambda: lti_states(model.Phi, drive), args.repeat)
    t_batch = best_of(lambda: monitor(model, faults, y, u), 4 * args.repeat)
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
    print(f"samples                         : {n}  (7 states, 14 inputs, 2 faults)")
    print(f"lti_states, one 7-state pass    : {t_lti * 1e3:8.2f} ms")
    print(f"batch scoring (monitor default) : {t_batch * 1e3:8.2f} ms   target < 50 ms")
    print(f"monitor + window + GLR(200) + robust: {t_full * 1e3:8.2f} ms")
    print(f"streaming update (per sample)   : {n / t_stream:10.0f} samples/s  target >= 100000")
    print(f"streaming update_many (chunk)   : {n / t_many:10.0f} samples/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
