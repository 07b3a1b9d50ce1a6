"""Delay estimation at the paper's size (run: python benchmarks/bench_delays.py).

14 inputs (7 white multi-level channels and their squares, as the paper's
baseline model, §III) with known delays 0..12, one output, N = 117,230
samples, the test regression with na = 10 AR lags and nb = 15 input lags
(lags 0..14, 221 coefficients).  Prints the wall time of
``estimate_delays`` (best and median of several runs, and its parts: the
lagged cross-products, the one Cholesky inverse, the tests) and whether every
delay came out exact.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.signal import lfilter

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from identification import estimate_delays  # noqa: E402
from identification._moments import lagged_moments  # noqa: E402
from identification._narx_design import check_narx_data, regressor_columns  # noqa: E402

DELAYS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 4)


def simulate(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    u = rng.choice([-1.0, -0.3, 0.4, 1.0], size=(n, 7))
    w = np.hstack([u, u ** 2])
    x = np.zeros(n)
    for j, d in enumerate(DELAYS):
        x[d:] += (0.4 + 0.03 * j) * w[:n - d, j]
        x[d + 1:] += -0.25 * w[:n - d - 1, j]
    noise = lfilter([1.0, 0.5], [1.0], rng.standard_normal(n))
    return lfilter([1.0], [1.0, -1.2, 0.5], x + noise), w


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=117_230)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--alpha", type=float, default=1e-4)
    args = ap.parse_args()
    y, w = simulate(args.n, np.random.default_rng(2026))
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        r = estimate_delays(y, w, na=10, nb=15, alpha=args.alpha)
        times.append(time.perf_counter() - t0)
    c = check_narx_data(y, w, na=10, nb=15, first_lag=0)
    t0 = time.perf_counter()
    lagged_moments(np.concatenate([c.y, c.w], axis=1), c.max_lag)
    t_mom = time.perf_counter() - t0
    print(f"estimate_delays: N={args.n}, 14 inputs, na=10, nb=15 "
          f"({len(regressor_columns(c).pairs) + 1} coefficients)")
    print(f"  wall time: best {min(times) * 1e3:.0f} ms, median {statistics.median(times) * 1e3:.0f}"
          f" ms over {args.repeat} runs (lagged cross-products alone: {t_mom * 1e3:.0f} ms)")
    print(f"  delays   : {r.delays}")
    print(f"  true     : {DELAYS}")
    print(f"  all exact: {r.delays == DELAYS}")


if __name__ == "__main__":
    main()
