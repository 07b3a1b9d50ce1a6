"""Per-seed figures of identification under output feedback without reference excitation.

The truth case of tests/support/systems.py with the delays of
``FEEDBACK_DELAYS`` (u1 acts after 13 samples) and ``u1(t) = -0.07 y(t)``
exactly (no reference; the actuator limit is never reached): for seeds 0..9
at N = 117,230, ``identify`` with its defaults (``refine="auto"``: the
prediction-error refinement runs because u1 is a function of y) -- order
(and the order CVA alone chose), delays exact or not, u1's delay by the Wald
tests and by the likelihood step, the decisive and the smallest earlier
p-value, the Markov-parameter H2 error, the fresh one-step variance against
the true 0.25, and the time.  The same loop as the slow test
``test_truth_recovery_feedback_without_reference_117k_ten_seeds``.

Run:  python benchmarks/bench_feedback_no_reference.py [--seeds K]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# the shared test systems (tests/support/systems.py) are test code, not in the installed packages
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "support"))

from identification import identify  # noqa: E402
from systems import FEEDBACK_DELAYS, simulate_truth, truth_system  # noqa: E402

NAMES = [f"u{j}" for j in range(1, 8)] + [f"u{j}sq" for j in range(1, 8)]
N_FULL = 117230
GAIN = 0.07


def h2_error(model, truth, n_lags: int = 300) -> float:
    he, ht = model.impulse_response(n_lags), truth.impulse_response(n_lags)
    return float(np.linalg.norm(he - ht) / np.linalg.norm(ht))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..K-1 (K >= 1)")
    args = ap.parse_args()
    tm = truth_system(delays=FEEDBACK_DELAYS)
    true_delays = dict(zip(NAMES, [b + 1 for b in FEEDBACK_DELAYS]))
    fresh = simulate_truth(N_FULL, rng=1000, feedback_gain=GAIN, reference=False, model=tm)
    print(f"u1 = -{GAIN} y, no reference, u1 acting after 13 samples; N = {N_FULL}; "
          f"Wald level 0.01 / 19 = {0.01 / 19:.2g}")
    if args.seeds < 1:
        ap.error(f"--seeds: expected at least 1; got {args.seeds}")
    for seed in range(args.seeds):
        tc = simulate_truth(N_FULL, rng=seed, feedback_gain=GAIN, reference=False, model=tm)
        t0 = time.perf_counter()
        r = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES)
        dt = time.perf_counter() - t0
        nu = r.model.innovations(fresh.y, fresh.u)[500:]
        fd = r.refinement.delay_tests["u1"]
        ml = dict(r.refinement.delay_likelihood["u1"])
        print(f"seed {seed}: order {r.order} (CVA alone {r.refinement.cva_order}), delays exact "
              f"{r.delays == true_delays}, u1 test delay {fd.delay} ML {min(ml, key=ml.get)} "
              f"(p {fd.tests[-1].pvalue:.2g}, earlier min p "
              f"{min(t.pvalue for t in fd.tests[:-1]):.2g}), H2 {h2_error(r.model, tm):.4f}, "
              f"var ratio {nu.var() / 0.25:.4f}, {dt:.1f} s, refine {r.timings['refine']:.1f} s",
              flush=True)
    print(f"max |u1| over the last seed: {np.max(np.abs(tc.u[:, 0])):.2f} (limit 3)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
