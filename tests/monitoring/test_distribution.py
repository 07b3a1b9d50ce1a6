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

from _systems import inputs, linear_model
from monitoring import (
    FaultModel,
    detection_sample_size,
    input_gain,
    monitor,
    noncentrality,
    output_bias,
)
from monitoring._score import _information_obs, _score_obs

N_SAMPLES = 160
BURN_IN = 29


def _runs(model, faults, runs, seed, bias=0.0, n=N_SAMPLES):
    """Final W_U, final information and the W_U paths of ``runs`` seeded records."""
    rng = np.random.default_rng(seed)
    fm = FaultModel(model, faults, burn_in=BURN_IN)
    W = np.empty(runs)
    infos = np.empty((runs, fm.n_params, fm.n_params))
    paths = np.empty((runs, n))
    for r in range(runs):
        u = inputs(n, rng)
        y = model.simulate(u, rng=rng, noise=True) + bias
        ev = fm.evaluate(y, u)
        U = np.cumsum(_score_obs(ev), axis=0)
        info = np.cumsum(_information_obs(ev, "expected"), axis=0)
        W[r] = U[-1] @ np.linalg.solve(info[-1], U[-1])
        infos[r] = info[-1]
        sol = np.linalg.solve(info[BURN_IN + 2:], U[BURN_IN + 2:, :, None])[:, :, 0]
        paths[r, :BURN_IN + 2] = np.nan
        paths[r, BURN_IN + 2:] = np.sum(U[BURN_IN + 2:] * sol, axis=1)
    return W, infos, paths


@pytest.mark.parametrize("faults,d", [([output_bias("y")], 1),
                                      ([input_gain("b")], 1),
                                      ([output_bias("y"), input_gain("b")], 2)])
def test_null_distribution_is_chi_square(faults, d):
    model = linear_model(quadratic=True)
    W, _, _ = _runs(model, faults, runs=4000, seed=100 + d)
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
    W, infos, paths = _runs(model, faults, runs=1500, seed=200 + d, bias=b)
    dtheta = np.zeros(d)
    dtheta[0] = b
    N = N_SAMPLES - BURN_IN
    nc = np.array([noncentrality(dtheta, I / N) * N for I in infos])  # N dtheta' I_s dtheta
    pit = scipy.stats.ncx2.cdf(W, d, nc)
    ks = scipy.stats.kstest(pit, "uniform")
    assert ks.pvalue > 0.01, ks
    # Linear growth: the mean path's slope against the theoretical delta_s.
    t = np.arange(BURN_IN + 2, N_SAMPLES)
    mean_path = paths[:, t].mean(axis=0)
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
    hits = 0
    fm = FaultModel(model, [output_bias("y")], burn_in=BURN_IN)
    for r in range(runs):
        u = inputs(BURN_IN + n_star, rng)
        y = model.simulate(u, rng=rng, noise=True) + b
        ev = fm.evaluate(y, u)
        U = _score_obs(ev).sum()
        info = _information_obs(ev, "expected").sum()
        hits += U * U / info > dt.threshold
    rate = hits / runs
    se = np.sqrt(power * (1 - power) / runs)
    assert abs(rate - power) < 3.5 * se + 0.01, (rate, n_star)
    # One sample fewer must fall short of the target (least N), in theory.
    assert scipy.stats.ncx2.sf(dt.threshold, 1, (n_star - 1) * dt.delta_s) < power
