"""Tests of the state-space estimate and order selection (identification/_order.py).

Oracles: the core model's own Kalman filter (InnovationsModel.innovations_from_inputs)
and a plain Python loop for the parallel-form innovations; the AIC formula
worked out by hand; the Riccati gain against the iterated Riccati recursion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from identification import Basis, IdentificationError, InnovationsModel
from identification._cva import cva
from identification._order import (StateSpaceEstimate, _dare_gain, estimate_system, n_parameters,
                                   one_step_innovations, select_order)
from systems import simulate_truth


def _random_estimate(rng, n, p, m, poles, feedthrough=False):
    t = rng.standard_normal((n, n)) + 2 * np.eye(n)
    lam = np.zeros((n, n))
    i = 0
    for pl in poles:
        if isinstance(pl, complex):
            lam[i:i + 2, i:i + 2] = [[pl.real, pl.imag], [-pl.imag, pl.real]]
            i += 2
        else:
            lam[i, i] = pl
            i += 1
    phib = t @ lam @ np.linalg.inv(t)
    h = rng.standard_normal((p, n))
    k = 0.2 * rng.standard_normal((n, p))
    a = rng.standard_normal((p, m)) if feedthrough else np.zeros((p, m))
    return StateSpaceEstimate(Phi=phib + k @ h, G=rng.standard_normal((n, m)), H=h, A=a, K=k,
                              R=np.eye(p), riccati=False)


def _as_model(est, m):
    p = est.H.shape[0]
    return InnovationsModel(
        Phi=est.Phi, G=est.G, H=est.H, A=est.A, K=est.K, R=np.eye(p),
        output_names=tuple(f"y{i}" for i in range(p)), basis=Basis.linear([f"w{j}" for j in range(m)]),
        input_delays=(0,) * m, term_offset=np.zeros(m), term_scale=np.ones(m),
        output_offset=np.zeros(p))


@pytest.mark.parametrize(("p", "poles", "feedthrough"), [
    (1, [0.9, complex(0.5, 0.4), -0.3], False),
    (2, [complex(0.8, 0.1), complex(-0.2, 0.7), 0.1], True),
    (1, [0.95], False),
])
def test_parallel_innovations_match_core_filter_and_loop(p, poles, feedthrough):
    rng = np.random.default_rng(1)
    n = sum(2 if isinstance(pl, complex) else 1 for pl in poles)
    m = 3
    est = _random_estimate(rng, n, p, m, poles, feedthrough)
    y = rng.standard_normal((400, p))
    w = rng.standard_normal((400, m))
    nu = one_step_innovations(est, y, w)
    np.testing.assert_allclose(nu, _as_model(est, m).innovations_from_inputs(y, w), rtol=1e-9,
                               atol=1e-9)
    # plain loop
    x = np.zeros(n)
    loop = np.empty_like(y)
    for t in range(400):
        loop[t] = y[t] - est.H @ x - est.A @ w[t]
        x = est.Phi @ x + est.G @ w[t] + est.K @ loop[t]
    np.testing.assert_allclose(nu, loop, rtol=1e-9, atol=1e-9)


def test_parallel_innovations_defective_predictor_falls_back():
    est = StateSpaceEstimate(Phi=np.array([[0.5, 1.0], [0.0, 0.5]]), G=np.ones((2, 1)),
                             H=np.array([[1.0, 0.0]]), A=np.zeros((1, 1)), K=np.zeros((2, 1)),
                             R=np.eye(1), riccati=False)
    rng = np.random.default_rng(2)
    y, w = rng.standard_normal((50, 1)), rng.standard_normal((50, 1))
    np.testing.assert_allclose(one_step_innovations(est, y, w),
                               _as_model(est, 1).innovations_from_inputs(y, w), atol=1e-10)


def test_parameter_count_by_hand():
    # n (2p + m) + p m_A + p (p+1)/2: order 7, 1 output, 14 inputs -> 7*16 + 0 + 1 = 113
    assert n_parameters(7, 1, 14) == 113
    # order 3, 2 outputs, 4 inputs, 1 feed-through input -> 3*8 + 2 + 3 = 29
    assert n_parameters(3, 2, 4, 1) == 29


def test_dare_gain_matches_iterated_riccati():
    rng = np.random.default_rng(3)
    phi = np.array([[0.8, 0.3], [-0.2, 0.6]])
    h = np.array([[1.0, 0.5]])
    a = rng.standard_normal((3, 3))
    cov = a @ a.T + 0.1 * np.eye(3)  # Cov[eps; e]
    q, s, r = cov[:2, :2], cov[:2, 2:], cov[2:, 2:]
    p_mat = np.eye(2)
    for _ in range(2000):
        gain = (phi @ p_mat @ h.T + s) @ np.linalg.inv(h @ p_mat @ h.T + r)
        p_mat = phi @ p_mat @ phi.T + q - gain @ (h @ p_mat @ h.T + r) @ gain.T
    np.testing.assert_allclose(_dare_gain(phi, h, cov), gain, rtol=1e-8)


@pytest.fixture(scope="module")
def truth_fit():
    tc = simulate_truth(20000, rng=5)
    w = tc.model.model_inputs(tc.u)[12:]
    y = tc.y[12:] - tc.y[12:].mean(0)
    w = (w - w.mean(0)) / w.std(0)
    res = cva(y, w)
    return y, w, res, select_order(res, y, w)


def test_aic_value_by_hand_and_order(truth_fit):
    y, w, res, sel = truth_fit
    assert sel.order == 7
    assert sel.orders == tuple(range(1, res.max_order + 1))
    n = 4
    est = sel.estimates[n - 1]
    # innovations by a plain loop, x(0) = 0, scored after the burn-in L
    x = np.zeros(n)
    nu = np.empty_like(y)
    for t in range(y.shape[0]):
        nu[t] = y[t] - est.H @ x
        x = est.Phi @ x + est.G @ w[t] + est.K @ nu[t]
    burn = res.past_lag
    e = nu[burn:]
    n_e = e.shape[0]
    r = float((e.T @ e)[0, 0]) / n_e
    m_n = n * (2 + 14) + 1
    expected = n_e * math.log(r) + n_e * (1 + math.log(2 * math.pi)) + 2 * m_n
    assert sel.values[n - 1] == pytest.approx(expected, rel=1e-10)
    assert sel.n_parameters[n - 1] == m_n
    assert est.R[0, 0] == pytest.approx(r, rel=1e-10)
    assert sel.n_effective == n_e


def test_bic_penalises_more(truth_fit):
    y, w, res, sel = truth_fit
    bic = select_order(res, y, w, criterion="bic", max_order=10)
    assert bic.order <= sel.order
    ln = math.log(bic.n_effective)
    for k, (va, vb) in enumerate(zip(sel.values[:10], bic.values)):
        assert vb - va == pytest.approx((ln - 2) * sel.n_parameters[k], rel=1e-9)


def test_predictors_are_stable_for_every_order(truth_fit):
    _, _, _, sel = truth_fit
    for est in sel.estimates:
        assert np.max(np.abs(np.linalg.eigvals(est.Phi - est.K @ est.H))) < 1


def test_innovation_score_beats_state_regression_residual(truth_fit):
    """The order-7 model's own one-step variance is close to the truth's 0.25 and below order 5's."""
    _, _, _, sel = truth_fit
    r7 = sel.estimates[6].R[0, 0]
    assert r7 == pytest.approx(0.25, rel=0.03)
    assert sel.estimates[4].R[0, 0] > 1.05 * r7


def test_select_order_rejects_bad_arguments(truth_fit):
    y, w, res, _ = truth_fit
    with pytest.raises(IdentificationError, match="criterion"):
        select_order(res, y, w, criterion="hqc")
    with pytest.raises(IdentificationError, match="order must be in"):
        estimate_system(res, 0)
    with pytest.raises(IdentificationError, match="max_order"):
        select_order(res, y, w, max_order=0)
