"""Tests of delay estimation (identification/_delays.py), §II.

Oracles: simulated ARX / innovations-like systems with known delays, explicit
refits of the restricted regressions by ``numpy.linalg.lstsq`` for the test
statistics, and a seeded Monte Carlo of the false-detection rate under H0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.signal import lfilter

from identification import (
    DataError,
    IdentificationError,
    advance_inputs,
    estimate_delays,
    narx_design,
)

TRUE_DELAYS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 4)


def simulate(n, rng, delays=TRUE_DELAYS, *, innovations=True):
    """7 white multi-level inputs and their squares, each acting from lag ``d_j``.

    ``y = (sum_j b_j(q) q^-d_j w_j + C(q) e) / A(q)``, ``A = 1 - 1.2 q^-1 + 0.5 q^-2``;
    ``C = 1 + 0.5 q^-1`` (innovations-like, approximated by the long AR of the
    test) or ``C = 1`` (exact ARX).
    """
    u = rng.choice([-1.0, -0.3, 0.4, 1.0], size=(n, 7))
    w = np.hstack([u, u ** 2])
    x = np.zeros(n)
    for j, d in enumerate(delays):
        b0, b1 = 0.4 + 0.03 * j, -0.25
        x[d:] += b0 * w[:n - d, j]
        x[d + 1:] += b1 * w[:n - d - 1, j]
    e = rng.standard_normal(n)
    noise = lfilter([1.0, 0.5], [1.0], e) if innovations else e
    y = lfilter([1.0], [1.0, -1.2, 0.5], x + noise)
    return y, w


def test_every_delay_exact_20k():
    y, w = simulate(20_000, np.random.default_rng(2026))
    # alpha per test: an input of delay d faces d null tests, 83 in all here, so
    # P(no false detection) = (1 - alpha)^83 = 0.992 at alpha = 1e-4
    r = estimate_delays(y, w, na=10, nb=15, alpha=1e-4)
    assert r.delays == TRUE_DELAYS
    assert not any(r.capped)
    for d, tests in zip(TRUE_DELAYS, r.tests):
        assert [t.lag for t in tests] == list(range(d + 1))  # stopped at the first hit
        assert tests[-1].pvalue < 1e-4
        assert all(t.pvalue >= 1e-4 for t in tests[:-1])
    assert "delay" in r.summary() and r.as_dict()["w12"] == 12


def test_statistics_equal_explicit_refits():
    rng = np.random.default_rng(7)
    delays = (0, 2, 3)
    u = rng.choice([-1.0, 0.0, 1.0, 2.0], size=(3000, 3))
    x = sum(np.concatenate([np.zeros(d), 0.5 * u[:3000 - d, j]]) for j, d in enumerate(delays))
    y = lfilter([1.0], [1.0, -0.5], x + rng.standard_normal(3000))
    r = estimate_delays(y, u, na=2, nb=5, alpha=1e-6)
    assert r.delays == delays
    d = narx_design(y, u, na=2, nb=5, first_lag=0)
    n = d.n_eff

    def rss(drop):
        keep = [k for k in range(d.X.shape[1]) if k not in drop]
        X = d.X[:, keep]
        e = d.target[:, 0] - X @ np.linalg.lstsq(X, d.target[:, 0], rcond=None)[0]
        return float(e @ e)

    j = 2
    cols = [k for k, g in enumerate(d.groups) if g == j]  # lags 0..4 of input 2
    for k, t in enumerate(r.tests[j]):
        lr = n * (math.log(rss(cols[:k + 1])) - math.log(rss(cols[:k])))
        assert t.statistic == pytest.approx(lr, rel=1e-7, abs=1e-7)
        assert t.pvalue == pytest.approx(stats.chi2.sf(lr, 1), rel=1e-6, abs=1e-12)
        assert t.df == 1
    f = estimate_delays(y, u, na=2, nb=5, alpha=1e-6, test="f")
    assert f.delays == delays
    K = d.X.shape[1]
    for k, t in enumerate(f.tests[j]):
        r0, r1 = rss(cols[:k]), rss(cols[:k + 1])
        F = (r1 - r0) / (r0 / (n - K + k))
        assert t.statistic == pytest.approx(F, rel=1e-7, abs=1e-7)
        assert t.pvalue == pytest.approx(stats.f.sf(F, 1, n - K + k), rel=1e-6, abs=1e-12)


def test_false_detection_rate_under_h0():
    """First test of an input with delay >= 1 is a test of a true H0.

    Exact ARX system; 150 replicates x 10 null inputs = 1500 p-values.  At
    alpha = 0.05 the detection rate must be within 4 binomial s.d. (0.0225)
    of 0.05, and the p-values must pass a KS test of uniformity at 0.1%.
    """
    rng = np.random.default_rng(11)
    delays = (0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4, 0, 5, 1)
    null = [j for j, d in enumerate(delays) if d >= 1]
    pv = []
    for _ in range(150):
        y, w = simulate(1500, rng, delays, innovations=False)
        r = estimate_delays(y, w, na=2, nb=7, alpha=0.05)
        pv.extend(r.tests[j][0].pvalue for j in null)
    pv = np.asarray(pv)
    sd = math.sqrt(0.05 * 0.95 / pv.size)
    assert abs(np.mean(pv < 0.05) - 0.05) < 4 * sd
    assert stats.kstest(pv, "uniform").pvalue > 1e-3


def test_multi_output_lr():
    rng = np.random.default_rng(3)
    n = 6000
    u = rng.choice([-1.0, 1.0], size=(n, 2))
    y = np.zeros((n, 2))
    y[3:, 0] = 0.6 * u[:-3, 0]
    y[1:, 1] = 0.5 * u[:-1, 1]
    y[3:, 1] += 0.3 * u[:-3, 0]
    y = lfilter([1.0], [1.0, -0.4], y + rng.standard_normal((n, 2)), axis=0)
    r = estimate_delays(y, u, na=2, nb=5, alpha=1e-4)
    assert r.delays == (3, 1)
    assert all(t.df == 2 for t in r.tests[0])
    with pytest.raises(IdentificationError, match="test='f' needs one output"):
        estimate_delays(y, u, na=2, nb=5, test="f")


def test_capped_when_no_effect():
    rng = np.random.default_rng(4)
    u = rng.standard_normal((2000, 2))
    y = lfilter([1.0], [1.0, -0.5], np.concatenate([[0.0], u[:-1, 0]]) + rng.standard_normal(2000))
    r = estimate_delays(y, u, na=1, nb=4, alpha=1e-6, max_delay=3)
    assert r.delays[0] == 1 and not r.capped[0]
    assert r.delays[1] == 3 and r.capped[1]
    assert "capped" in r.summary()


def test_advance_inputs_leaves_one_sample_of_delay():
    y, w = simulate(20_000, np.random.default_rng(9))
    v = advance_inputs(w, TRUE_DELAYS, keep=1)
    A = max(TRUE_DELAYS) - 1
    assert v.shape == (20_000 - A, 14)
    # v_j(t) = w_j(t - a_j), row r is time A + r
    for j, d in enumerate(TRUE_DELAYS):
        a = max(d - 1, 0)
        np.testing.assert_array_equal(v[:, j], w[A - a:20_000 - a, j])
    r = estimate_delays(y[A:], v, na=10, nb=4, alpha=1e-4)
    assert r.delays == tuple(min(d, 1) for d in TRUE_DELAYS)


def test_bad_arguments():
    rng = np.random.default_rng(0)
    y = rng.standard_normal(300)
    w = rng.standard_normal((300, 2))
    with pytest.raises(IdentificationError, match="max_delay must be between"):
        estimate_delays(y, w, na=1, nb=3, max_delay=5)
    with pytest.raises(IdentificationError, match="alpha"):
        estimate_delays(y, w, na=1, nb=3, alpha=1.5)
    w_nan = w.copy()
    w_nan[5, 0] = np.nan
    with pytest.raises(DataError, match="'TPS' contains NaN"):
        estimate_delays(y, w_nan, na=1, nb=3, names=["TPS", "fpw"])
    with pytest.raises(DataError, match="one entry per column"):
        advance_inputs(w, [1])
    with pytest.raises(IdentificationError, match="keep"):
        advance_inputs(w, [1, 2], keep=-1)
