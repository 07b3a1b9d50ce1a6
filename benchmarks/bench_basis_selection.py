"""Basis selection by leaps and bounds with AIC/BIC (run: python benchmarks/bench_basis_selection.py).

A NARX system with known nonlinear terms (TPS, fpw^2, TPS*rpm) among the
candidate groups of ``Basis.polynomial(channels, degree=3, cross=True)`` on
5-level random inputs, each group a term with ``nb = 3`` lags.  Over
``--seeds`` simulations it prints

* how often AIC's choice contains the true terms, how many spurious groups
  it adds per null group, and the rate its theory predicts for one spurious
  group with ``q`` lag coefficients, ``P(chi2_q > 2q)`` (the LR statistic of
  a null group is chi2_q; AIC adds it when that exceeds its penalty 2q);
* how often BIC's choice is exactly the true set (theory: the spurious rate
  ``P(chi2_q > q ln n)`` is tiny);
* the time of the exact selections, and leaps and bounds against brute force
  on 15 groups (same answer, time, subsets evaluated).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# the shared test systems (tests/support/systems.py) are test code, not in the installed packages
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "support"))

from identification import (  # noqa: E402
    best_subsets_brute_force,
    fit_narx,
    leaps_and_bounds,
    narx_design,
)
from systems import NARX_TRUE_TERMS, simulate_narx_selection  # noqa: E402

TRUE = set(NARX_TRUE_TERMS)

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--channels", type=int, default=5,
                    help="5 -> 25 candidate groups, 6 -> 33 (AIC then takes ~1 min per seed)")
    ap.add_argument("--nb", type=int, default=3)
    args = ap.parse_args()
    q = args.nb
    aic_has_true = bic_exact = 0
    spurious = []
    t_aic, t_bic = [], []
    n_null = None
    for seed in range(args.seeds):
        y, w, names = simulate_narx_selection(seed, args.n, args.channels)
        n_null = len(names) - len(TRUE)
        t0 = time.perf_counter()
        a = fit_narx(y, w, na=2, nb=q, criterion="aic", names=names)
        t_aic.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        b = fit_narx(y, w, na=2, nb=q, criterion="bic", names=names)
        t_bic.append(time.perf_counter() - t0)
        sel = set(a.selected_names)
        aic_has_true += TRUE <= sel
        spurious.append(len(sel - TRUE))
        bic_exact += set(b.selected_names) == TRUE
    n_eff = args.n - max(2, q)
    p_aic = stats.chi2.sf(2 * q, q)
    p_bic = stats.chi2.sf(q * np.log(n_eff), q)
    rate = sum(spurious) / (args.seeds * n_null)
    se = np.sqrt(p_aic * (1 - p_aic) / (args.seeds * n_null))
    print(f"Basis selection: {args.seeds} seeds, N={args.n}, {n_null + len(TRUE)} candidate "
          f"groups ({n_null} null), nb=q={q}, true terms {sorted(TRUE)}")
    print(f"  AIC choice contains the true terms : {aic_has_true}/{args.seeds}")
    print(f"  AIC spurious groups per seed       : mean {np.mean(spurious):.2f} "
          f"(min {min(spurious)}, max {max(spurious)})")
    print(f"  AIC spurious rate per null group   : {rate:.4f}   theory P(chi2_{q} > {2 * q}) = "
          f"{p_aic:.4f} (+- {se:.4f} binomial s.e.)")
    print(f"  BIC choice exactly the true set    : {bic_exact}/{args.seeds}   "
          f"(theory per null group P(chi2_{q} > {q} ln n) = {p_bic:.2e})")
    print(f"  time per exact selection           : AIC median {statistics.median(t_aic):.2f} s "
          f"(max {max(t_aic):.2f}), BIC median {statistics.median(t_bic):.2f} s")

    # leaps and bounds vs brute force on 15 groups (the first 15 candidate terms; 1000
    # samples, as brute force refits 2^15 models by lstsq on the raw columns)
    y, w, names = simulate_narx_selection(0, 1000, args.channels)
    G = 15
    d = narx_design(y, w[:, :G], na=2, nb=q, names=names[:G], intercept=False)
    labels = ["AR" if g < 0 else names[g] for g in d.groups]
    for crit in ("aic", None):
        t0 = time.perf_counter()
        lb = leaps_and_bounds(d.X, d.target, labels, forced=["AR"], criterion=crit)
        t_lb = time.perf_counter() - t0
        t0 = time.perf_counter()
        bf = best_subsets_brute_force(d.X, d.target, labels, forced=["AR"], criterion=crit)
        t_bf = time.perf_counter() - t0
        same = lb.subsets == bf.subsets and lb.chosen == bf.chosen
        worst = max(abs(a[0] - b[0]) / b[0] for a, b in zip(lb.rss, bf.rss))
        print(f"  15 groups, criterion={crit!s:<4}, full table: leaps {t_lb * 1e3:7.0f} ms, "
              f"{lb.n_evaluated:6d} subsets | brute force {t_bf * 1e3:7.0f} ms, "
              f"{bf.n_evaluated} | same subsets: {same}, max rel RSS diff {worst:.1e}")


if __name__ == "__main__":
    main()
