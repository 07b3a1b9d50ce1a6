"""The autocorrelation time that turns ``N`` into effective samples (focus "simulation", #13).

Oracles: an AR(1) process ``e(t) = phi e(t-1) + w(t)`` has autocorrelations ``phi^k``, so the
Bartlett-weighted sum with lag ``L`` has the exact expectation
``1 + 2 sum_{k=1}^{L} (1 - k/(L+1)) phi^k`` (large-N); white noise has 1; a sum over columns is
their mean.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from identification._criteria import autocorrelation_time


def _ar1(phi: float, n: int, rng: np.random.Generator, columns: int = 1) -> np.ndarray:
    import scipy.signal

    w = rng.standard_normal((n, columns))
    return scipy.signal.lfilter([1.0], [1.0, -phi], w, axis=0)


def _expected(phi: float, n: int) -> float:
    lag = int(math.floor(4.0 * (n / 100.0) ** (2.0 / 9.0)))
    k = np.arange(1, lag + 1)
    return float(1.0 + 2.0 * np.sum((1.0 - k / (lag + 1.0)) * phi ** k))


@pytest.mark.parametrize("phi", [0.3, 0.6, 0.8])
def test_ar1_matches_the_bartlett_expectation(phi):
    n = 200_000
    tau = autocorrelation_time(_ar1(phi, n, np.random.default_rng(7)))
    assert tau == pytest.approx(_expected(phi, n), rel=0.03)
    # and it approaches the true integrated time (1 + phi) / (1 - phi) from below
    assert tau < (1.0 + phi) / (1.0 - phi)


def test_white_noise_is_one_and_never_below():
    rng = np.random.default_rng(3)
    tau = autocorrelation_time(rng.standard_normal(50_000))
    assert 1.0 <= tau < 1.05
    # a negatively correlated residual (tau < 1 in the formula) is clipped at 1
    alternating = _ar1(-0.7, 20_000, rng)[:, 0]
    assert autocorrelation_time(alternating) == 1.0


def test_columns_are_averaged_and_constants_ignored():
    rng = np.random.default_rng(11)
    n = 100_000
    a, b = _ar1(0.5, n, rng)[:, 0], _ar1(0.8, n, rng)[:, 0]
    both = autocorrelation_time(np.column_stack([a, b]))
    assert both == pytest.approx(0.5 * (autocorrelation_time(a) + autocorrelation_time(b)),
                                 rel=1e-12)
    with_constant = autocorrelation_time(np.column_stack([a, np.full(n, 2.0)]))
    assert with_constant == pytest.approx(autocorrelation_time(a), rel=1e-12)
    assert autocorrelation_time(np.full((100, 2), 1.0)) == 1.0
    assert autocorrelation_time(np.array([1.0, 2.0])) == 1.0


def test_simulation_criterion_is_the_criterion_written_out():
    from identification._pipeline import simulation_criterion

    rng = np.random.default_rng(7)
    e = _ar1(0.6, 800, rng, columns=2)
    s = e.T @ e / 800
    tau = autocorrelation_time(e)
    want = 800 * np.log(np.linalg.det(s)) + 2.0 * tau * 13
    assert simulation_criterion(e, 13) == pytest.approx(want, rel=1e-12)
    # BIC of the N / tau effective samples, times tau: the penalty 2 becomes ln(N / tau)
    want_bic = 800 * np.log(np.linalg.det(s)) + tau * math.log(800 / tau) * 13
    assert simulation_criterion(e, 13, "bic") == pytest.approx(want_bic, rel=1e-12)
    # a singular error covariance (an output simulated exactly) has no criterion
    singular = np.column_stack([e[:, 0], np.zeros(800)])
    assert simulation_criterion(singular, 13) == math.inf
    assert simulation_criterion(singular, 13, "bic") == math.inf
