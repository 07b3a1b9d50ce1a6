"""Tests of the NARX regression (identification/_narx.py), eqs. (1)-(3).

Oracles: the explicit design of :func:`narx_design` built by hand for a tiny
case, ``numpy.linalg.lstsq`` on that design for the moment-based fit, the
Gaussian log-likelihood and criteria worked out by hand, and a simulated
system with known nonlinear terms for the basis selection.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from identification import (
    DataError,
    IdentifiabilityWarning,
    IdentificationError,
    fit_narx,
    narx_design,
)
from identification._moments import lagged_moments
from systems import NARX_TRUE_TERMS, simulate_narx_selection


def test_design_by_hand():
    y = np.arange(20.0) ** 2
    w = np.column_stack([100 + np.arange(20.0), 200 - np.arange(20.0) ** 2])
    d = narx_design(y, w, na=2, nb=2, first_lag=1, delays=[0, 2], names=["a", "b"],
                    output_names=["y"])
    # lags: y 1..2, a 1..2, b 3..4  -> max lag 4, equations t = 4..19
    assert d.max_lag == 4 and d.n_eff == 16
    assert d.column_names == ("y[t-1]", "y[t-2]", "a[t-1]", "a[t-2]", "b[t-3]", "b[t-4]",
                              "const")
    t = 4
    np.testing.assert_array_equal(d.X[0], [y[t - 1], y[t - 2], w[t - 1, 0], w[t - 2, 0],
                                           w[t - 3, 1], w[t - 4, 1], 1.0])
    np.testing.assert_array_equal(d.target[:, 0], y[4:])
    np.testing.assert_array_equal(d.groups, [-1, -1, 0, 0, 1, 1, -2])
    assert "group" in d.summary()


def test_design_first_lag_zero_and_multi_output():
    rng = np.random.default_rng(0)
    y = rng.standard_normal((30, 2))
    w = rng.standard_normal((30, 1))
    d = narx_design(y, w, na=1, nb=3, first_lag=0, intercept=False)
    assert d.column_names == ("y0[t-1]", "y1[t-1]", "w0[t]", "w0[t-1]", "w0[t-2]")
    np.testing.assert_array_equal(d.X[:, 2], w[2:, 0])
    np.testing.assert_array_equal(d.target, y[2:])


def test_lagged_moments_equal_explicit_products():
    rng = np.random.default_rng(1)
    z = rng.standard_normal((57, 3)) + [1.0, -2.0, 5.0]
    L = 4
    mom = lagged_moments(z, L, center=True)
    zs = (z - mom.mu) / mom.sd
    for a in range(3):
        for b in range(3):
            for i in range(L + 1):
                for j in range(L + 1):
                    want = zs[L - i:57 - i, a] @ zs[L - j:57 - j, b]
                    assert mom.M[a, i, b, j] == pytest.approx(want, rel=1e-12, abs=1e-12)
        for i in range(L + 1):
            assert mom.s[a, i] == pytest.approx(zs[L - i:57 - i, a].sum(), abs=1e-11)


def _sim_arx(rng, n=3000, p=1):
    w = rng.choice([-1.0, 0.0, 1.0, 2.0], size=(n, 3))
    x = np.zeros((n, p))
    x[1:] += np.outer(w[:-1, 0], np.ones(p)) * 0.7
    x[2:] += np.outer(w[:-2, 1] ** 1, np.linspace(-0.5, 0.5, p))
    e = rng.standard_normal((n, p)) @ np.array([[1.0, 0.3], [0.0, 0.8]])[:p, :p]
    y = lfilter([1.0], [1.0, -0.5], x + e + 0.2, axis=0)
    return y, w


@pytest.mark.parametrize("p", [1, 2])
def test_fit_equals_lstsq_and_criteria_by_hand(p):
    rng = np.random.default_rng(2 + p)
    y, w = _sim_arx(rng, p=p)
    r = fit_narx(y, w, na=2, nb=3, criterion=None)
    d = narx_design(y, w, na=2, nb=3)
    coef, *_ = np.linalg.lstsq(d.X, d.target, rcond=None)
    np.testing.assert_allclose(r.coef, coef, rtol=1e-8, atol=1e-10)
    E = d.target - d.X @ coef
    n = d.n_eff
    Sigma = E.T @ E / n
    llf = -n / 2 * (p * math.log(2 * math.pi) + math.log(np.linalg.det(Sigma)) + p)
    M = p * d.X.shape[1] + p * (p + 1) // 2
    assert r.n_params == M
    assert r.llf == pytest.approx(llf, rel=1e-10)
    assert r.aic == pytest.approx(-2 * llf + 2 * M, rel=1e-10)
    assert r.bic == pytest.approx(-2 * llf + M * math.log(n), rel=1e-10)
    np.testing.assert_allclose(r.sigma, Sigma, rtol=1e-9)
    assert r.rss == pytest.approx(float(np.sum(E ** 2)), rel=1e-9)
    np.testing.assert_allclose(r.residuals(y, w), E, atol=1e-9)
    # structured views of the same coefficients
    np.testing.assert_allclose(r.ar[0], coef[:p].T, atol=1e-10)
    np.testing.assert_allclose(r.intercept, coef[-1], atol=1e-9)
    assert r.selected == (0, 1, 2) and "NARX fit" in r.summary()


def test_aic_by_hand_tiny():
    """Numbers worked out by hand: p = 1, n_eff = 4, one regressor plus constant."""
    w = np.array([1.0, 0.0, 2.0, 1.0, 3.0])
    y = np.array([0.0, 1.0, 0.0, 2.0, 2.0])
    # na = 0, nb = 1, first_lag = 1: y_t = b w_{t-1} + c for t = 1..4
    r = fit_narx(y, w, na=0, nb=1, criterion=None)
    # pairs (1,1) (0,0) (2,2) (1,2): xbar = 1, ybar = 1.25, Sxy = 2.0, Sxx = 2 -> b = 1,
    # c = 0.25; residuals 1-1.25=-0.25, -0.25, -0.25, 0.75 -> RSS = 0.75
    assert r.coef[:, 0] == pytest.approx([1.0, 0.25])
    assert r.rss == pytest.approx(0.75)
    llf = -4 / 2 * (math.log(2 * math.pi) + math.log(0.75 / 4) + 1)
    assert r.llf == pytest.approx(llf)
    assert r.aic == pytest.approx(-2 * llf + 2 * 3)  # M = 2 coefficients + 1 variance
    assert r.bic == pytest.approx(-2 * llf + 3 * math.log(4))


_engine_like = simulate_narx_selection
TRUE_TERMS = set(NARX_TRUE_TERMS)


def test_basis_selection_bic_exact_33_groups():
    y, w, names = _engine_like(1, n_channels=6)
    assert len(names) == 33
    r = fit_narx(y, w, na=2, nb=3, criterion="bic", names=names)
    assert set(r.selected_names) == TRUE_TERMS
    assert r.selection.n_evaluated < r.selection.n_total / 1e5


@pytest.mark.slow
def test_basis_selection_aic_contains_truth_33_groups():
    # exact AIC over 33 strongly collinear groups (x, x^2, x^3 of 5-level inputs) is the
    # hard case of leaps and bounds: about a minute here (BIC: a second)
    y, w, names = _engine_like(1, n_channels=6)
    r = fit_narx(y, w, na=2, nb=3, criterion="aic", names=names)
    assert TRUE_TERMS <= set(r.selected_names)


@pytest.mark.parametrize("seed", [1, 2])
def test_basis_selection_aic_contains_truth(seed):
    y, w, names = _engine_like(seed, n_channels=5)  # 25 groups
    r = fit_narx(y, w, na=2, nb=3, criterion="aic", names=names)
    assert TRUE_TERMS <= set(r.selected_names)
    b = fit_narx(y, w, na=2, nb=3, criterion="bic", names=names)
    assert set(b.selected_names) == TRUE_TERMS
    assert r.aic <= b.aic  # AIC's choice is AIC-optimal


def test_forced_and_candidate_groups():
    y, w, names = _engine_like(3, n_channels=3)
    r = fit_narx(y, w, na=2, nb=2, criterion="bic", names=names, forced=[names.index("rpm")],
                 groups=[0, 1, 2, 4, names.index("TPS*rpm")])
    assert "rpm" in r.selected_names
    assert set(r.selected) <= {0, 1, 2, 4, names.index("TPS*rpm")}
    assert r.input_coef.shape == (len(names), 2, 1)
    unused = [j for j in range(len(names)) if j not in r.selected]
    assert np.all(r.input_coef[unused] == 0.0)


# ------------------------------------------------------------- bad input
def test_bad_input_messages():
    rng = np.random.default_rng(5)
    y = rng.standard_normal(100)
    w = rng.standard_normal((100, 2))
    w_nan = w.copy()
    w_nan[17, 1] = np.nan
    with pytest.raises(DataError, match=r"'fpw' contains NaN \(first at sample 17"):
        fit_narx(y, w_nan, na=1, nb=1, names=["TPS", "fpw"])
    y_inf = y.copy()
    y_inf[3] = np.inf
    with pytest.raises(DataError, match=r"y channel 'afr' contains inf"):
        fit_narx(y_inf, w, na=1, nb=1, output_names=["afr"])
    w_const = w.copy()
    w_const[:, 0] = 3.0
    with pytest.raises(DataError, match=r"\['TPS'\] are constant"):
        fit_narx(y, w_const, na=1, nb=1, names=["TPS", "fpw"])
    with pytest.raises(DataError, match="too few samples"):
        fit_narx(y[:12], w[:12], na=3, nb=4)
    with pytest.raises(DataError, match="y has 100 samples but w has 99"):
        fit_narx(y, w[:99], na=1, nb=1)
    with pytest.raises(DataError, match="channels first"):
        fit_narx(y, w.T, na=1, nb=1)
    with pytest.raises(TypeError, match="na must be an integer"):
        fit_narx(y, w, na=1.5, nb=1)
    with pytest.raises(IdentificationError, match="criterion"):
        fit_narx(y, w, na=1, nb=1, criterion="cp")
    with pytest.raises(DataError, match="delays must have one entry"):
        narx_design(y, w, na=1, nb=1, delays=[1])


def test_collinear_inputs_warn_with_names():
    rng = np.random.default_rng(6)
    n = 400
    w = rng.standard_normal((n, 2))
    w = np.column_stack([w, 2.0 * w[:, 0] - w[:, 1]])
    y = lfilter([1.0], [1.0, -0.5], w[:, 0] + rng.standard_normal(n))
    with pytest.warns(IdentifiabilityWarning, match=r"TPS\[t-1\].*(fpw|mix)|mix\[t-1\]"):
        fit_narx(y, w, na=1, nb=1, criterion=None, names=["TPS", "fpw", "mix"])


def test_docstring_examples_run():
    import doctest

    from identification import _basis, _delays, _leaps, _narx, _narx_design

    for mod in (_narx, _narx_design, _basis, _leaps, _delays):
        res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert res.attempted > 0 and res.failed == 0, mod.__name__
