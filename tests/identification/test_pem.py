"""Tests of the prediction-error refinement (identification/_pem.py).

Oracles: an explicit least-squares regression on the lagged signals filtered
by ``1 / D`` with :func:`scipy.signal.lfilter` (the profiled cost, built
without the lagged-moment machinery of ``_Design``); the predictor
``sum_i N_i / D v_i`` computed with ``lfilter`` (for the realization and the
covariance); a central-difference Jacobian of that residual (for the
covariance and the stationarity of the optimum); known ARMAX truths, whose
common-denominator predictor is ``D = C``, ``N_w = B``, ``N_y = C - A``;
Monte Carlo of the Wald statistic under the null.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from identification import IdentificationError
from identification._order import one_step_innovations
from identification._pem import (fed_back_delay, fit_common_denominator, numerator_lags, realize,
                                 sweep_orders)

# ARMAX truth of order 2: A y = B1 w1 + B2 w2 + C e
A2 = np.array([1.0, -1.2, 0.5])
C2 = np.array([1.0, -0.5, 0.2])
B1 = np.array([0.0, 1.0, 0.4])
B2 = np.array([0.0, -0.5, 0.8])
SIGMA = 0.5


def _armax(rng, n_samples, a, bs, c, sigma=SIGMA):
    """``y = sum_j B_j / A w_j + C / A e`` with white unit inputs ``w`` and white ``e``."""
    w = rng.standard_normal((n_samples, len(bs)))
    y = scipy.signal.lfilter(c, a, sigma * rng.standard_normal(n_samples))
    for j, b in enumerate(bs):
        y = y + scipy.signal.lfilter(b, a, w[:, j])
    return y, w


def _closed_loop(rng, n_samples, a, b1, b2, c, gain, k, delay, sigma=SIGMA):
    """``A y = B1 w1 + B2 w2 + gain q^-delay u + C e`` with ``u = -k y`` (no excitation).

    Returns ``y`` and ``w = [w1, w2, u]``.
    """
    w = rng.standard_normal((n_samples, 2))
    den = np.zeros(max(len(a), delay + 1))
    den[: len(a)] += a
    den[delay] += gain * k
    assert np.max(np.abs(np.roots(den))) < 0.95  # the closed loop is stable
    y = (scipy.signal.lfilter(c, den, sigma * rng.standard_normal(n_samples))
         + scipy.signal.lfilter(b1, den, w[:, 0]) + scipy.signal.lfilter(b2, den, w[:, 1]))
    return y, np.column_stack([w, -k * y])


def _burn(lags, burn_in, order):
    return max(burn_in, max((max(lg) for lg in lags if lg), default=0), order)


def _brute_profiled(y, w, den, lags, burn):
    """Explicit regression of ``y(t)`` on ``f_i(t - l)``, ``f = lfilter([1], den, v)``, rows ``t >= burn``."""
    v = np.column_stack([w, y])
    f = scipy.signal.lfilter([1.0], den, v, axis=0)
    n = y.size
    x = np.column_stack([f[burn - lag: n - lag, i] for i, lg in enumerate(lags) for lag in lg])
    b = np.linalg.lstsq(x, y[burn:], rcond=None)[0]
    r = y[burn:] - x @ b
    return float(r @ r) / r.size, b


def _predict(y, w, den, lags, coefs):
    """``sum_i N_i / D v_i`` from zero initial state, by ``lfilter``."""
    v = np.column_stack([w, y])
    yhat = np.zeros(y.size)
    for i, (lg, c) in enumerate(zip(lags, coefs)):
        if not lg:
            continue
        num = np.zeros(max(lg) + 1)
        num[list(lg)] = c
        yhat += scipy.signal.lfilter(num, den, v[:, i])
    return yhat


def _split(theta, n, lags):
    den = np.concatenate([[1.0], theta[:n]])
    coefs, pos = [], n
    for lg in lags:
        coefs.append(theta[pos: pos + len(lg)])
        pos += len(lg)
    return den, coefs


# ------------------------------------------------------------------ 1. exact moments
@pytest.mark.parametrize("layout", ["plain", "feedthrough", "aliased", "long", "empty"])
def test_profiled_cost_equals_explicit_regression(layout):
    # max_iter=0: the cost of the initial denominator with the numerators at their LS optimum,
    # computed from lagged moments (derived channels for lags > order) == explicit regression.
    rng = np.random.default_rng(11)
    n, m = 3, 2
    roots = rng.uniform(0.2, 0.8, n) * np.exp(1j * rng.uniform(-np.pi, np.pi, n))
    den = np.real(np.poly(np.concatenate([roots[:1], [roots[1], np.conj(roots[1])]])))
    y = scipy.signal.lfilter([1.0], [1.0, -0.6], rng.standard_normal(4000))
    w = rng.standard_normal((4000, m))
    lags = {"plain": numerator_lags(n, m),
            "feedthrough": numerator_lags(n, m, feedthrough=[True, False]),
            "aliased": numerator_lags(n, m, aliased=[1], extra_lags=5),
            "long": numerator_lags(n, m, long=[0], aliased=[1], extra_lags=9),
            "empty": numerator_lags(n, m, aliased=[1])}[layout]
    fit = fit_common_denominator(y, w, den, lags, burn_in=7, max_iter=0)
    burn = _burn(lags, 7, n)
    rv, b = _brute_profiled(y, w, den, lags, burn)
    assert fit.n_effective == y.size - burn
    np.testing.assert_allclose(fit.residual_variance, rv, rtol=1e-9)
    np.testing.assert_allclose(np.concatenate(fit.numerators), b, rtol=1e-7, atol=1e-10)
    np.testing.assert_array_equal(fit.denominator, den)
    assert fit.n_iterations == 0 and not fit.rank_deficient


# ------------------------------------------------------------------ 2. truth recovery
def test_recovers_armax_truth():
    # Predictor of A y = B1 w1 + B2 w2 + C e: D = C, N_wj = B_j, N_y = C - A; the
    # innovation variance is sigma^2.
    rng = np.random.default_rng(2)
    y, w = _armax(rng, 20000, A2, [B1, B2], C2)
    fit = fit_common_denominator(y, w, [1.0, -0.2, 0.0], numerator_lags(2, 2), burn_in=30)
    assert fit.converged and not fit.rank_deficient
    truth = np.concatenate([C2[1:], B1[1:], B2[1:], (C2 - A2)[1:]])
    est = np.concatenate([fit.denominator[1:], *fit.numerators])
    se = np.sqrt(np.diag(fit.covariance))
    assert np.all(np.abs(est - truth) < 4.0 * se), (est, truth, se)
    assert np.all(se < 0.02)
    assert abs(fit.residual_variance / SIGMA**2 - 1.0) < 0.03


def test_covariance_is_gauss_newton_of_numeric_jacobian():
    # sigma^2 (J^T J)^-1 with J the central-difference Jacobian of the residual y - yhat(theta)
    # over the scored rows, theta = [a, b].
    rng = np.random.default_rng(3)
    y, w = _armax(rng, 4000, A2, [B1, B2], C2)
    lags = numerator_lags(2, 2, feedthrough=[True, False])
    fit = fit_common_denominator(y, w, [1.0, -0.2, 0.0], lags, burn_in=20)
    burn = y.size - fit.n_effective
    theta = np.concatenate([fit.denominator[1:], *fit.numerators])

    def resid(th):
        den, coefs = _split(th, 2, lags)
        return (y - _predict(y, w, den, lags, coefs))[burn:]

    h = 1e-6
    jac = np.column_stack([(resid(theta + h * e) - resid(theta - h * e)) / (2 * h)
                           for e in np.eye(theta.size)])
    cov = fit.residual_variance * np.linalg.inv(jac.T @ jac)
    np.testing.assert_allclose(fit.covariance, cov, rtol=1e-6, atol=1e-9 * np.max(np.abs(cov)))


# ------------------------------------------------------------------ 3. realization
@pytest.mark.parametrize("feedthrough", [False, True])
def test_realization_reproduces_predictor(feedthrough):
    # The innovations model of realize(fit), run by one_step_innovations from zero state, gives
    # the same one-step errors as y - sum N_i / D v_i (lfilter, zero initial state).
    rng = np.random.default_rng(4)
    b1 = np.array([0.7, 1.0, 0.4]) if feedthrough else B1
    y, w = _armax(rng, 5000, A2, [b1, B2], C2)
    lags = numerator_lags(2, 2, feedthrough=[feedthrough, False])
    fit = fit_common_denominator(y, w, [1.0, -0.2, 0.0], lags, burn_in=20)
    est = realize(fit)
    nu = one_step_innovations(est, y[:, None], w)[:, 0]
    r = y - _predict(y, w, fit.denominator, fit.lags, fit.numerators)
    burn = y.size - fit.n_effective
    np.testing.assert_allclose(nu[burn:], r[burn:], atol=1e-8 * np.std(y))
    np.testing.assert_allclose(np.mean(r[burn:] ** 2), fit.residual_variance, rtol=1e-9)
    np.testing.assert_allclose(est.R, [[fit.residual_variance]])
    expected_a = [fit.numerators[0][0] if feedthrough else 0.0, 0.0]
    np.testing.assert_allclose(est.A, [expected_a], rtol=1e-12, atol=0.0)
    if feedthrough:
        assert abs(est.A[0, 0] - 0.7) < 0.05
    # predictor poles are the roots of D
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(est.Phi - est.K @ est.H)),
                               np.sort_complex(np.roots(fit.denominator)), atol=1e-10)


def test_realize_rejects_lags_past_order():
    rng = np.random.default_rng(5)
    y, w = _armax(rng, 2000, A2, [B1, B2], C2)
    fit = fit_common_denominator(y, w, [1.0, -0.2, 0.0], numerator_lags(2, 2, long=[0], extra_lags=2),
                                 burn_in=20, max_iter=0)
    with pytest.raises(IdentificationError, match="lag 3 > order 2"):
        realize(fit)


# ------------------------------------------------------------------ 4. descent and stationarity
def test_step_descends_and_optimum_is_stationary():
    rng = np.random.default_rng(6)
    y, w = _armax(rng, 5000, A2, [B1, B2], C2)
    lags = numerator_lags(2, 2)
    start = np.array([1.0, -0.2, 0.0])
    c0 = fit_common_denominator(y, w, start, lags, burn_in=20, max_iter=0).residual_variance
    c1 = fit_common_denominator(y, w, start, lags, burn_in=20, max_iter=1).residual_variance
    assert c1 < c0 * (1 - 1e-3)
    fit = fit_common_denominator(y, w, start, lags, burn_in=20)
    burn = y.size - fit.n_effective

    def profiled(a):
        return _brute_profiled(y, w, np.concatenate([[1.0], a]), lags, burn)[0]

    # one-dimensional Newton distance to the profiled minimum along each a_k: ~0 at the optimum,
    # of the size of the start's error away from it.
    a_opt, a_start = fit.denominator[1:], start[1:]
    h = 1e-4
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        dist = []
        for a in (a_opt, a_start):
            cp, cz, cm = profiled(a + e), profiled(a), profiled(a - e)
            dist.append(abs((cp - cm) / (2 * h) / ((cp - 2 * cz + cm) / h**2)))
        se = np.sqrt(fit.covariance[k, k])
        assert dist[0] < 1e-3 * se, (k, dist, se)
        assert dist[1] > 0.05
    np.testing.assert_allclose(profiled(a_opt), fit.residual_variance, rtol=1e-9)
    # from a far start: the cost never increases with more iterations, and the same optimum is reached
    far = [fit_common_denominator(y, w, [1.0, -1.5, 0.8], lags, burn_in=20, max_iter=k,
                                  covariance=False) for k in range(8)]
    costs = [f.residual_variance for f in far]
    assert all(c_next <= c for c, c_next in zip(costs, costs[1:])) and costs[1] < costs[0]
    again = fit_common_denominator(y, w, [1.0, -1.5, 0.8], lags, burn_in=20)
    np.testing.assert_allclose(again.denominator, fit.denominator, atol=1e-5)
    np.testing.assert_allclose(again.residual_variance, fit.residual_variance, rtol=1e-9)


# ------------------------------------------------------------------ 5. Wald tests
def test_wald_null_is_uniform_and_alternative_is_rejected():
    # A third white input with no effect: its coefficients are truly zero, so over Monte Carlo
    # seeds the Wald p-values are U(0, 1); B1's lag-2 coefficient 0.4 is rejected outright.
    p_one, p_joint, p_alt = [], [], []
    for seed in range(100):
        rng = np.random.default_rng(1000 + seed)
        y, w = _armax(rng, 3000, A2, [B1, B2, np.zeros(3)], C2)
        fit = fit_common_denominator(y, w, [1.0, -0.4, 0.1], numerator_lags(2, 3), burn_in=20)
        p_one.append(fit.wald([(2, 1)])[2])
        stat, df, p = fit.wald([(2, 1), (2, 2)])
        assert df == 2
        np.testing.assert_allclose(p, scipy.stats.chi2.sf(stat, 2))
        p_joint.append(p)
        p_alt.append(fit.wald([(0, 2)])[2])
    assert scipy.stats.kstest(p_one, "uniform").pvalue > 0.01
    assert scipy.stats.kstest(p_joint, "uniform").pvalue > 0.01
    # rejections at 5 % within the 99.9 % binomial band for 100 draws
    lo, hi = scipy.stats.binom.ppf([0.0005, 0.9995], 100, 0.05)
    assert lo <= sum(p < 0.05 for p in p_one) <= hi
    assert max(p_alt) < 1e-6


def test_wald_statistic_is_coefficient_over_its_variance():
    rng = np.random.default_rng(7)
    y, w = _armax(rng, 3000, A2, [B1, B2], C2)
    fit = fit_common_denominator(y, w, [1.0, -0.4, 0.1], numerator_lags(2, 2), burn_in=20)
    stat, df, p = fit.wald([(1, 2)])
    pos = fit.order + 2 + 1  # a_1, a_2, then signal 0 lags (1, 2), then signal 1 lag 2
    assert df == 1
    np.testing.assert_allclose(stat, fit.numerators[1][1] ** 2 / fit.covariance[pos, pos], rtol=1e-12)
    with pytest.raises(IdentificationError, match="no numerator lag 5"):
        fit.wald([(1, 5)])
    nocov = fit_common_denominator(y, w, [1.0, -0.4, 0.1], numerator_lags(2, 2), burn_in=20,
                                   covariance=False)
    with pytest.raises(IdentificationError, match="no covariance"):
        nocov.wald([(1, 2)])


# ------------------------------------------------------------------ 6. numerator lags
def test_numerator_lags_layouts():
    assert numerator_lags(2, 2) == [(1, 2), (1, 2), (1, 2)]
    assert numerator_lags(3, 2, feedthrough=[False, True]) == [(1, 2, 3), (0, 1, 2, 3), (1, 2, 3)]
    assert numerator_lags(2, 3, aliased=[1], extra_lags=4) == [(1, 2), (3, 4, 5, 6), (1, 2), (1, 2)]
    assert numerator_lags(2, 2, long=[0], extra_lags=3) == [(1, 2, 3, 4, 5), (1, 2), (1, 2)]
    assert numerator_lags(1, 3, aliased=[2], long=[0], extra_lags=2) == [(1, 2, 3), (1,), (2, 3), (1,)]
    assert numerator_lags(2, 1, aliased=[0]) == [(), (1, 2)]
    assert numerator_lags(1, 0) == [(1,)]


# ------------------------------------------------------------------ 7. fed-back delay
FO = dict(a=[1.0, -0.7], b1=[0.0, 1.0], b2=[0.0, -0.6], c=[1.0, 0.5], gain=0.5, k=0.5)
SO = dict(a=list(A2), b1=list(B1), b2=list(B2), c=list(C2), gain=0.5, k=0.2)


@pytest.mark.parametrize("system, start", [(FO, [1.0, 0.3]), (SO, [1.0, -0.3, 0.05])])
def test_fed_back_delay_found_past_order(system, start):
    # u = -k y acts through q^-6 (>= order + 2): the aliased numerator (lags n+1..n+10) is
    # zero up to lag 5 and gain at lag 6, so the sequential tests stop at 6.
    rng = np.random.default_rng(8)
    n = len(system["a"]) - 1
    y, w = _closed_loop(rng, 20000, delay=6, **system)
    lags = numerator_lags(n, 3, aliased=[2], extra_lags=10)
    fit = fit_common_denominator(y, w, start, lags, burn_in=30)
    assert not fit.rank_deficient
    fd = fed_back_delay(fit, [2], alpha=0.01 / 10)
    assert fd.delay == 6 and fd.identifiable and fd.order == n
    assert [t.lag for t in fd.tests] == list(range(n + 1, 7))
    assert all(t.pvalue >= 0.001 for t in fd.tests[:-1]) and fd.tests[-1].pvalue < 0.001
    # the open-loop model: D = C, gain at lag 6, N_y = C - A
    se = np.sqrt(np.diag(fit.covariance))
    np.testing.assert_allclose(fit.denominator[1:], system["c"][1:], atol=4 * se[:n].max())
    pos = n + 2 * n + (6 - n - 1)  # [a, N_w1, N_w2, N_u]: N_u's lag 6
    assert abs(fit.numerators[2][6 - n - 1] - system["gain"]) < 4 * se[pos]
    assert np.all(np.abs(fit.numerators[3] - np.subtract(system["c"], system["a"])[1:]) < 4 * se[-n:])


def test_fed_back_delay_within_order_not_identifiable():
    # delay 1 <= order 1: u's effect is at y's own lag, so every aliased coefficient is zero.
    rng = np.random.default_rng(9)
    y, w = _closed_loop(rng, 20000, delay=1, **FO)
    fit = fit_common_denominator(y, w, [1.0, 0.3], numerator_lags(1, 3, aliased=[2], extra_lags=10),
                                 burn_in=30)
    fd = fed_back_delay(fit, [2], alpha=0.01 / 10)
    assert fd.delay is None and not fd.identifiable
    assert len(fd.tests) == 10


def test_fed_back_delay_order_plus_one_is_ambiguous():
    # At order 1 the fed-back input's lag 1 is a copy of y's lag 1 and is not tested: a first
    # significant lag of 2 is what a true delay of 2 gives, and also what an input acting at
    # lags 1 AND 2 gives (its lag-1 part is absorbed by the output numerator). The test cannot
    # tell them apart, so delay = order + 1 is reported as not identifiable.
    rng = np.random.default_rng(10)
    y, w = _closed_loop(rng, 20000, delay=2, **FO)
    lags = numerator_lags(1, 3, aliased=[2], extra_lags=10)
    fit = fit_common_denominator(y, w, [1.0, 0.3], lags, burn_in=30)
    # a true delay of 2: the open-loop system is in fact recovered (D = C, lag-2 gain, N_y = C - A)
    assert abs(fit.denominator[1] - 0.5) < 0.03
    assert abs(fit.numerators[2][0] - 0.5) < 0.03
    fd = fed_back_delay(fit, [2], alpha=0.01 / 10)
    assert fd.delay == 2 and not fd.identifiable
    # an input acting at lags 1 and 2 (0.4 q^-1 + 0.5 q^-2) gives the same verdict
    rng = np.random.default_rng(11)
    n = 20000
    wx = rng.standard_normal((n, 2))
    k = FO["k"]
    den = np.array([1.0, -0.7 + 0.4 * k, 0.5 * k])
    y2 = (scipy.signal.lfilter(FO["c"], den, SIGMA * rng.standard_normal(n))
          + scipy.signal.lfilter(FO["b1"], den, wx[:, 0]) + scipy.signal.lfilter(FO["b2"], den, wx[:, 1]))
    w2 = np.column_stack([wx, -k * y2])
    fit2 = fit_common_denominator(y2, w2, [1.0, 0.3], lags, burn_in=30)
    fd2 = fed_back_delay(fit2, [2], alpha=0.01 / 10)
    assert fd2.delay == 2 and not fd2.identifiable


# ------------------------------------------------------------------ order sweep
def test_sweep_orders_scores_and_picks_true_order():
    # AIC per order recomputed from each fit's variance and parameter count; the order-2 truth wins.
    rng = np.random.default_rng(12)
    y, w = _armax(rng, 20000, A2, [B1, B2], C2)
    sweep = sweep_orders(y, w, [np.array([1.0, -0.3])], max_order=6, burn_in=20)
    assert sweep.order == 2 and sweep.orders[0] == 1
    for n, val, fit in zip(sweep.orders, sweep.values, sweep.fits):
        n_e = fit.n_effective
        assert n_e == y.size - 20 and fit.n_parameters == 4 * n and fit.order == n
        np.testing.assert_allclose(val, n_e * np.log(fit.residual_variance)
                                   + n_e * (1 + np.log(2 * np.pi)) + 2 * (4 * n + 1), rtol=1e-12)
    assert sweep.orders == tuple(range(1, len(sweep.orders) + 1)) and len(sweep.orders) == 5
    assert sweep.chosen.residual_variance < sweep.fits[0].residual_variance * 0.9


# ------------------------------------------------------------------ 8. bad input
def test_bad_input_errors():
    rng = np.random.default_rng(13)
    y, w = _armax(rng, 500, A2, [B1, B2], C2)
    den = [1.0, -0.2, 0.0]
    with pytest.raises(IdentificationError, match="lags must give 3 lag lists"):
        fit_common_denominator(y, w, den, [(1, 2), (1, 2)], burn_in=5)
    with pytest.raises(IdentificationError, match=r"lags must be >= 0"):
        fit_common_denominator(y, w, den, [(-1, 1), (1, 2), (1, 2)], burn_in=5)
    with pytest.raises(IdentificationError, match=r">= 1 for the output"):
        fit_common_denominator(y, w, den, [(1, 2), (1, 2), (0, 1)], burn_in=5)
    with pytest.raises(IdentificationError, match="roots inside the unit circle"):
        fit_common_denominator(y, w, [1.0, -2.5, 1.5], numerator_lags(2, 2), burn_in=5)
    with pytest.raises(IdentificationError, match="roots inside the unit circle"):
        fit_common_denominator(y, w, [2.0, -0.2, 0.0], numerator_lags(2, 2), burn_in=5)
    with pytest.raises(IdentificationError, match="too few samples"):
        fit_common_denominator(y[:21], w[:21], den, numerator_lags(2, 2), burn_in=5)
    with pytest.raises(IdentificationError, match=r"w must be \(N, m\)"):
        fit_common_denominator(y, w[:-1], den, numerator_lags(2, 2), burn_in=5)
    with pytest.raises(IdentificationError, match="criterion"):
        sweep_orders(y, w, [np.array([1.0, -0.3])], max_order=2, burn_in=5, criterion="hqc")
