"""Outliers in the per-sample gradient (§X, Figs. 5-6).

Five gross outliers (random sign, 40 innovation standard deviations) are
injected into H0 data: they are flagged at their samples, the plain
statistic jumps at them, and the robust (Huber, flagged samples down-weighted)
statistic stays chi-square(d) over seeded runs.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from monitoring import huber_kappa, input_gain, monitor, output_bias
from systems import inputs, linear_model

FAULTS = [output_bias("y", name="bias"), input_gain("b", name="clog")]


def _contaminated(model, rng, n, k=5, size=40.0):
    u = inputs(n, rng)
    y = model.simulate(u, rng=rng, noise=True)
    at = np.sort(rng.choice(np.arange(60, n - 10), size=k, replace=False))
    y[at, 0] += size * np.sqrt(model.R[0, 0]) * rng.choice([-1.0, 1.0], size=k)
    return y, u, at


def test_outliers_flagged_at_their_samples_and_plain_statistic_jumps():
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(10)
    y, u, at = _contaminated(model, rng, 1000)
    res = monitor(model, FAULTS, y, u, robust=True)
    flagged = res.outliers.flagged
    assert set(at) <= set(flagged.tolist())
    # Everything flagged is an injected sample or its echo through the predictor.
    for f in flagged:
        assert np.any((f >= at) & (f <= at + 6)), (f, at)
    # The plain statistic jumps at the outliers (Fig. 5); the robust one does not.
    jumps = np.abs(np.diff(res.W_U))
    assert np.all(np.nanmax(np.stack([jumps[a - 1:a + 3] for a in at]), axis=1) > 5)
    assert res.W_U[-1] > scipy.stats.chi2.isf(0.001, 2)
    assert res.W_robust[-1] < scipy.stats.chi2.isf(0.001, 2)
    # ... over the whole path (Fig. 5 without the steps): the robust statistic never leaves
    # its chi-square(2) 0.999 bound and does not step at the outliers, the plain one does.
    assert np.nanmax(res.W_robust) < scipy.stats.chi2.isf(0.001, 2)
    assert np.nanmax(res.W_U) > 2 * scipy.stats.chi2.isf(0.001, 2)
    rjumps = np.abs(np.diff(res.W_robust))
    assert np.all(np.nanmax(np.stack([rjumps[a - 1:a + 3] for a in at]), axis=1) < 2)
    # z is the standardised per-sample score: ~N(0, 1) on clean samples.
    clean = np.setdiff1d(np.arange(res.burn_in, 1000), flagged)
    z = res.outliers.z[clean]
    assert abs(z.std() - 1) < 0.1


def test_robust_statistic_stays_chi_square_with_outliers():
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(11)
    runs, n = 400, 600
    plain = np.empty(runs)
    rob = np.empty(runs)
    for r in range(runs):
        y, u, _ = _contaminated(model, rng, n)
        res = monitor(model, FAULTS, y, u, robust=True)
        plain[r] = res.statistic
        rob[r] = res.W_robust[-1]
    assert scipy.stats.kstest(rob, scipy.stats.chi2(2).cdf).pvalue > 0.01
    assert abs(rob.mean() / 2 - 1) < 0.15
    assert scipy.stats.kstest(plain, scipy.stats.chi2(2).cdf).pvalue < 1e-6
    assert plain.mean() > 3 * 2


def test_huber_kappa_by_quadrature():
    # kappa(c) = E[min(Z^2, c^2)], checked by numerical integration.
    from scipy.integrate import quad
    for c in (0.5, 1.345, 2.0, 4.0):
        ref = quad(lambda z: min(z * z, c * c) * scipy.stats.norm.pdf(z), -12, 12,
                   points=[-c, c], limit=200)[0]
        assert huber_kappa(c) == pytest.approx(ref, rel=1e-9)
