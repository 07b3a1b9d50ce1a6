"""Monte Carlo figures of the score statistic on a linear Gaussian system (§V, IX; eqs. 11-12, 19-20).

The true model is known (a 3-state, 1-output InnovationsModel with inputs a, b and their
squares; tests/support/systems.py), the data are simulated from it, and every figure is
printed next to its theoretical value:

* H0: W_U(N) ~ chi-square(d), d = 1 (bias), 1 (gain through b and b^2), 2 (both): KS p, mean;
* bias b from the start: W_U(N) ~ ncx2(d, N dtheta' I_s dtheta): KS p of the PIT, mean-path
  slope vs delta_s;
* the least detection sample size (eq. 20) and its Monte Carlo power;
* the projected test's level with the other fault present (each way round).

Run: python benchmarks/monitoring_theory_mc.py [--runs 4000] [--seed 0]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.stats  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# the shared test systems (tests/support/systems.py) are test code, not in the installed packages
sys.path.insert(0, str(ROOT / "tests" / "support"))

from monitoring import (  # noqa: E402
    detection_sample_size,
    input_gain,
    monitor,
    noncentrality,
    output_bias,
    quad_inv,
)
from monitoring import projected_statistics  # noqa: E402
from systems import BURN_IN, inputs, linear_model, score_runs  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4000)
    ap.add_argument("--samples", type=int, default=160)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    model = linear_model(quadratic=True)
    n = args.samples
    N = n - BURN_IN
    print(f"linear Gaussian system, {args.runs} runs of {n} samples (burn-in {BURN_IN})\n")
    print("H0: W_U(N) ~ chi2(d)")
    cases = [("bias", [output_bias("y")]), ("gain[b]", [input_gain("b")]),
             ("bias+gain", [output_bias("y"), input_gain("b")])]
    for label, faults in cases:
        d = len(faults)
        W = score_runs(model, faults, args.runs, rng, n).W
        ks = scipy.stats.kstest(W, scipy.stats.chi2(d).cdf)
        print(f"  {label:<10} d={d}: KS p = {ks.pvalue:.3f}   mean {W.mean():.4f} (theory {d}, "
              f"{100 * (W.mean() / d - 1):+.2f} %)   var {W.var():.3f} (theory {2 * d})")
    print("\nbias b = 0.25 from the start: W_U(N) ~ ncx2(d, N dtheta' I_s dtheta)")
    for label, faults in cases[::2]:
        d = len(faults)
        mc = score_runs(model, faults, args.runs // 2, rng, n, bias=0.25)
        W, infos, paths = mc.W, mc.information, mc.paths
        dt = np.zeros(d)
        dt[0] = 0.25
        nc = np.array([noncentrality(dt, I / N) * N for I in infos])
        ks = scipy.stats.kstest(scipy.stats.ncx2.cdf(W, d, nc), "uniform")
        t = np.arange(paths.shape[1])
        slope = np.polyfit(t, paths.mean(axis=0), 1)[0]
        ds = float(np.mean(nc / N))
        print(f"  {label:<10} d={d}: KS p (PIT) = {ks.pvalue:.3f}   mean {W.mean():.3f} "
              f"(theory {d + nc.mean():.3f})   slope {slope:.5f} vs delta_s {ds:.5f} "
              f"({100 * (slope / ds - 1):+.2f} %)")
    print("\ndetection sample size (eq. 20), bias b = 0.15, alpha = 0.01, power 0.8")
    u = inputs(3000, rng)
    y = model.simulate(u, rng=rng, noise=True)
    Is = monitor(model, [output_bias("y")], y, u).information_per_sample
    res = detection_sample_size(noncentrality(0.15, Is), df=1, alpha=0.01, power=0.8)
    runs = args.runs // 2
    hits = np.sum(score_runs(model, [output_bias("y")], runs, rng, BURN_IN + res.n_samples,
                             bias=0.15).W > res.threshold)
    se = np.sqrt(0.8 * 0.2 / runs)
    print(f"  I_s = {Is[0, 0]:.4f}, delta_s = {res.delta_s:.5f}, least N = {res.n_samples} "
          f"(mean path {res.mean_path:.1f}); MC power {hits / runs:.4f} +- {se:.4f} "
          f"(target 0.8)")
    print("\nisolation: bias 0.3 present, level of the clog's projected test (alpha 0.05)")
    thr = scipy.stats.chi2.isf(0.05, 1)
    runs = args.runs // 2
    mc = score_runs(model, [output_bias("y"), input_gain("b")], runs, rng, 200, bias=0.3)
    U, I = mc.U, mc.information
    Wp = projected_statistics(U, I, quad_inv(U, I))
    rej = np.sum(Wp > thr, axis=0)
    marg = np.sum(U[:, 1] ** 2 / I[:, 1, 1] > thr)
    se = np.sqrt(0.05 * 0.95 / runs)
    print(f"  projected: bias rejects {rej[0] / runs:.3f}, clog rejects {rej[1] / runs:.4f} "
          f"+- {se:.4f} (nominal 0.05); marginal clog test rejects {marg / runs:.3f}")
    print("isolation: clog gamma* = 0.9 present, level of the bias's projected test (alpha 0.05)")
    mc = score_runs(model, [output_bias("y"), input_gain("b")], runs, rng, 200, clog=0.9)
    U, I = mc.U, mc.information
    Wp = projected_statistics(U, I, quad_inv(U, I))
    rej = np.sum(Wp > thr, axis=0)
    marg = np.sum(U[:, 0] ** 2 / I[:, 0, 0] > thr)
    print(f"  projected: bias rejects {rej[0] / runs:.4f} +- {se:.4f} (nominal 0.05), clog "
          f"rejects {rej[1] / runs:.3f}; marginal bias test rejects {marg / runs:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
