"""Exact theory on a linear Gaussian system (§V, eqs. 11-12, 19-20), seeded Monte Carlo.

The true model is known (built directly as an InnovationsModel) and the data
are simulated from it with ``x(0) = 0``, so the predictor's innovations are
exactly the simulated ones and, given the inputs, the score is exactly
``N(b I, I)``: ``W_U(N)`` is chi-square(d) under H0 and noncentral
chi-square with noncentrality ``b' I(N) b = N b' I_s b`` under a bias
present from the start.  Each run draws its own inputs; the probability
integral transform with the run's own information makes the runs comparable
(KS against the uniform law).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from monitoring import (
    detection_sample_size,
    input_gain,
    monitor,
    noncentrality,
    output_bias,
)
from systems import BURN_IN, inputs, linear_model, score_runs

N_SAMPLES = 160


@pytest.mark.parametrize("faults,d", [([output_bias("y")], 1),
                                      ([input_gain("b")], 1),
                                      ([output_bias("y"), input_gain("b")], 2)])
def test_null_distribution_is_chi_square(faults, d):
    model = linear_model(quadratic=True)
    W = score_runs(model, faults, 4000, np.random.default_rng(100 + d), N_SAMPLES).W
    ks = scipy.stats.kstest(W, scipy.stats.chi2(d).cdf)
    assert ks.pvalue > 0.01, ks
    # mean within 5 % of d (MC standard error sqrt(2 d / 4000) = 2.2 % of d for d = 1)
    assert abs(W.mean() / d - 1) < 0.05, W.mean()
    # The statistic monitor() reports is the same number.
    rng = np.random.default_rng(100 + d)
    u = inputs(N_SAMPLES, rng)
    y = model.simulate(u, rng=rng, noise=True)
    res = monitor(model, faults, y, u)
    assert res.statistic == pytest.approx(W[0], rel=1e-10)
    assert res.pvalue == pytest.approx(scipy.stats.chi2.sf(W[0], d), rel=1e-10)


@pytest.mark.parametrize("d", [1, 2])
def test_bias_from_start_gives_noncentral_chi_square(d):
    model = linear_model(quadratic=True)
    faults = [output_bias("y")] + ([input_gain("b")] if d == 2 else [])
    b = 0.25
    mc = score_runs(model, faults, 1500, np.random.default_rng(200 + d), N_SAMPLES, bias=b)
    W, infos = mc.W, mc.information
    dtheta = np.zeros(d)
    dtheta[0] = b
    N = N_SAMPLES - BURN_IN
    nc = np.array([noncentrality(dtheta, I / N) * N for I in infos])  # N dtheta' I_s dtheta
    pit = scipy.stats.ncx2.cdf(W, d, nc)
    ks = scipy.stats.kstest(pit, "uniform")
    assert ks.pvalue > 0.01, ks
    # Linear growth: the mean path's slope against the theoretical delta_s.
    t = np.arange(BURN_IN + 2, N_SAMPLES)
    mean_path = mc.paths.mean(axis=0)
    slope = np.polyfit(t, mean_path, 1)[0]
    delta_s = np.mean([noncentrality(dtheta, I / N) for I in infos])
    assert abs(slope / delta_s - 1) < 0.05, (slope, delta_s)


def test_detection_sample_size_meets_its_power():
    model = linear_model(quadratic=True)
    b, alpha, power = 0.15, 0.01, 0.8
    # I_s of the bias from one long record (the bias information per sample does not
    # depend on the inputs: d nu / d b is a deterministic step response).
    rng = np.random.default_rng(7)
    u = inputs(3000, rng)
    y = model.simulate(u, rng=rng, noise=True)
    Is = monitor(model, [output_bias("y")], y, u).information_per_sample
    dt = detection_sample_size(noncentrality(b, Is), df=1, alpha=alpha, power=power)
    n_star = dt.n_samples
    runs = 2000
    mc = score_runs(model, [output_bias("y")], runs, rng, BURN_IN + n_star, bias=b)
    rate = np.mean(mc.W > dt.threshold)
    se = np.sqrt(power * (1 - power) / runs)
    # The rule meets its power within Monte Carlo error: the rate is the theoretical power
    # at n_star (the bias information does not depend on the inputs, so every record has
    # the same noncentrality b^2 I(N)), and that is the target or just above.
    assert np.ptp(mc.information) < 1e-9 * mc.information.max()
    theory = scipy.stats.ncx2.sf(dt.threshold, 1, b * b * mc.information[0, 0, 0])
    assert theory == pytest.approx(dt.achieved_power, rel=1e-6)
    assert abs(rate - theory) < 3.5 * se, (rate, theory, n_star)
    assert rate > power - 3.5 * se
    # One sample fewer must fall short of the target (least N), in theory.
    assert scipy.stats.ncx2.sf(dt.threshold, 1, (n_star - 1) * dt.delta_s) < power
