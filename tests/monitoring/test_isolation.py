"""Simultaneous faults and isolation (§VIII): joint, marginal and nuisance-projected tests.

With both faults present each projected test detects its own fault; with
only one present the other's projected test keeps its nominal chi-square(1)
level (the marginal one does not when the scores are correlated).  The
correlation of the fault scores is read from the information matrix and is
not zero although the cross second derivative of Table II is.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from monitoring import input_gain, monitor, output_bias
from monitoring import projected_statistics, quad_inv
from systems import inputs, linear_model, score_runs


def _fault_data(model, rng, n, bias=0.0, gamma=1.0):
    """Data of a fault: afr + bias; fpw clogged by gamma (recorded b = b_true / gamma)."""
    u = inputs(n, rng)
    y = model.simulate(u, rng=rng, noise=True) + bias
    rec = u.copy()
    rec[:, 1] = u[:, 1] / gamma
    return y, rec


def test_projected_tests_isolate_two_faults():
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(1)
    faults = [output_bias("y", name="bias"), input_gain("b", name="clog")]
    y, u = _fault_data(model, rng, 1500, bias=0.15, gamma=0.9)
    res = monitor(model, faults, y, u, alpha=0.001)
    assert res.pvalue_projected[0] < 1e-3 and res.pvalue_projected[1] < 1e-3
    # The one-step estimate has the paper's sign convention: theta* = (0.15, 0.9).
    assert res.theta_hat[0] == pytest.approx(0.15, abs=0.05)
    assert res.theta_hat[1] == pytest.approx(0.9, abs=0.03)


@pytest.mark.parametrize("present,kw", [("bias", {"bias": 0.3}), ("clog", {"clog": 0.9})])
def test_projected_test_keeps_level_when_the_other_fault_is_present(present, kw):
    # Only one fault is present: the other's projected test must stay at level alpha (the
    # bias enters linearly, so that way round it is exact; a clog through b and b^2 is not
    # linear in gamma, its second-order part is small at gamma* = 0.9).
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(2 if present == "bias" else 5)
    runs, alpha = 1500, 0.05
    thr = scipy.stats.chi2.isf(alpha, 1)
    mc = score_runs(model, [output_bias("y"), input_gain("b")], runs, rng, 200, **kw)
    U, I = mc.U, mc.information
    Wp = projected_statistics(U, I, quad_inv(U, I))
    rej_proj = np.sum(Wp > thr, axis=0)
    rej_marg = np.sum(U ** 2 / np.einsum("raa->ra", I) > thr, axis=0)
    corr = I[:, 0, 1] / np.sqrt(I[:, 0, 0] * I[:, 1, 1])
    own, other = (0, 1) if present == "bias" else (1, 0)
    rate = rej_proj[other] / runs
    se = np.sqrt(alpha * (1 - alpha) / runs)
    assert abs(rate - alpha) < 3.5 * se, rate
    assert rej_proj[own] / runs > 0.5  # the present fault is detected by its own projected test
    # The scores are correlated (the cross second derivative is zero, the correlation is not),
    # so the absent fault's *marginal* test is contaminated by the present one.
    assert abs(np.mean(corr)) > 0.3
    assert rej_marg[other] / runs > alpha + 5 * se


def test_result_reports_information_correlation_and_partitioned_identity():
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(3)
    y, u = _fault_data(model, rng, 600)
    res = monitor(model, [output_bias("y"), input_gain("b")], y, u)
    I = res.information[-1]
    rho = I[0, 1] / np.sqrt(I[0, 0] * I[1, 1])
    np.testing.assert_allclose(res.score_correlation, [[1, rho], [rho, 1]], rtol=1e-12)
    # Effective score / effective information, written out (eq. of §VIII).
    U = res.U[-1]
    for a, b in ((0, 1), (1, 0)):
        ueff = U[a] - I[a, b] / I[b, b] * U[b]
        ieff = I[a, a] - I[a, b] / I[b, b] * I[b, a]
        assert res.W_projected[-1, a] == pytest.approx(ueff ** 2 / ieff, rel=1e-9)
    # d = 3 uses the general (batched solve) path; compare with the explicit formula.
    rng = np.random.default_rng(4)
    Us = rng.standard_normal((50, 3))
    G = rng.standard_normal((50, 3, 6))
    Is = G @ G.transpose(0, 2, 1)
    W = quad_inv(Us, Is)
    ref = np.array([Us[t] @ np.linalg.solve(Is[t], Us[t]) for t in range(50)])
    np.testing.assert_allclose(W, ref, rtol=1e-10)
    P = projected_statistics(Us, Is, W)
    for t in range(3):
        for a in range(3):
            r = [k for k in range(3) if k != a]
            ueff = Us[t, a] - Is[t, a, r] @ np.linalg.solve(Is[t][np.ix_(r, r)], Us[t, r])
            ieff = Is[t, a, a] - Is[t, a, r] @ np.linalg.solve(Is[t][np.ix_(r, r)], Is[t, r, a])
            assert P[t, a] == pytest.approx(ueff ** 2 / ieff, rel=1e-8)
