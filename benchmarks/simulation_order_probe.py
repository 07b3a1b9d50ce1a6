"""Is the state order what keeps enginebench's simulation fit below the peers' (#13)?

For each shared DaISy set (split and fit % as ``benchmarks/bench_simulation_fit.py``:
first two thirds identify, last third validates, simulation from a zero state) it prints the
order that ``identify(basis="linear", delays="auto", focus="simulation")`` chooses (the AIC of
the in-sample simulation error over the stable CVA orders) with its validation fits, and the
validation fits of the same identification with the order forced to each n = 1..15 (the
rest of the pipeline unchanged: delays, past lag, the G/D/x0 re-estimate on the simulation
error). Orders whose every output reaches the better peer (the figures recorded in
``tests/identification/test_simulation_fit_daisy.py``) are marked ``*``.

Then the order an inner hold-out would pick: each order identified on the first three quarters
of the identification data, scored by ``ln det`` of its simulation error's covariance on the
last quarter, the best refitted on all of it and validated as above (``holdout``).

It forces the order by replacing the private ``identification._pipeline._simulation_order``
(identify has no fixed-order option); a probe, not an API.

Run:  python benchmarks/simulation_order_probe.py [--sets dryer2,glassfurnace] [--max-order 15]
      (about a minute; output: benchmarks/simulation_order_probe.out.txt)
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "identification"))


def main() -> None:
    from test_simulation_fit_daisy import DAISY, LAYOUT, PEERS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", default=",".join(LAYOUT))
    ap.add_argument("--max-order", type=int, default=15)
    args = ap.parse_args()
    if not DAISY.is_dir():
        sys.exit(f"no DaISy data at {DAISY}")

    import identification._pipeline as pipeline
    from identification import fit_percent, identify

    chosen_by_aic = pipeline._simulation_order
    force: dict[str, int | None] = {"n": None}

    def forced(orders, advanced, selection, *args, **kw):
        if force["n"] is None:
            return chosen_by_aic(orders, advanced, selection, *args, **kw)
        return next((e for e in orders.estimates if e.order == force["n"]), None)

    pipeline._simulation_order = forced
    try:
        for name in args.sets.split(","):
            data = np.loadtxt(DAISY / f"{name}.dat")
            uc, yc = LAYOUT[name]
            u, y = data[:, uc], data[:, yc]
            nt = 2 * data.shape[0] // 3
            peers = np.array([p for p, _ in PEERS[name]])

            def fit(n: int | None, upto: int):
                """identify on the first ``upto`` samples with the order forced to ``n``."""
                force["n"] = n
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    return identify(y[:upto], u[:upto],
                                    output_names=[f"y{i + 1}" for i in range(len(yc))],
                                    input_names=[f"u{i + 1}" for i in range(len(uc))],
                                    basis="linear", delays="auto", focus="simulation")

            def run(n: int | None) -> tuple[int, np.ndarray]:
                res = fit(n, nt)
                ys = res.model.predict(y[nt:], u[nt:], horizon=np.inf)
                return res.order, np.asarray(fit_percent(y[nt:], ys))

            def row(label: str, fits: np.ndarray) -> str:
                mark = "*" if np.all(fits >= peers - 1e-9) else " "
                return f"  {label:12s}{mark} " + " ".join(f"{f:8.1f}" for f in fits)

            n0, f0 = run(None)
            print(f"{name}: better peer per output " + " ".join(f"{p:8.1f}" for p in peers))
            print(row(f"chosen n={n0}", f0))
            for n in range(1, args.max_order + 1):
                got, fits = run(n)
                if got == n:
                    print(row(f"n={n}", fits))
            ni = 3 * nt // 4
            scores = {}
            for n in range(1, args.max_order + 1):
                try:
                    res = fit(n, ni)
                except Exception:  # an order the shorter record cannot carry
                    continue
                if res.order != n:
                    continue
                e = y[ni:nt] - res.model.predict(y[ni:nt], u[ni:nt], horizon=np.inf)
                sign, ld = np.linalg.slogdet(e.T @ e / e.shape[0])
                if sign > 0 and np.isfinite(ld):
                    scores[n] = ld
            if scores:
                pick = min(scores, key=scores.get)
                print(row(f"holdout n={pick}", run(pick)[1]))
            else:
                print("  holdout      no order simulates the held-out quarter")
            print(flush=True)
    finally:
        pipeline._simulation_order = chosen_by_aic


if __name__ == "__main__":
    main()
