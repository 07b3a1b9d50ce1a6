"""Analytic score and information against finite differences and Monte Carlo.

Oracles: central differences of the log-likelihood (eq. 4) for the score;
central differences of the analytic score for the observed information;
the Monte Carlo covariance of the score over seeded runs for the expected
information (eq. 7); :meth:`Basis.derivatives` for the monomial fast path; a
plain time-varying Kalman filter loop for the ``initial_covariance`` start-up.
"""

from __future__ import annotations

import numpy as np
import pytest

from identification import Basis, FunctionTerm, InnovationsModel
from monitoring import FaultModel, input_bias, input_gain, output_bias, transform
from systems import inputs, linear_model, loglike_by_loop, recorded_to_model


def _data(model, n=300, seed=0):
    rng = np.random.default_rng(seed)
    u = inputs(n, rng)
    return model.simulate(u, rng=rng, noise=True), u


FAULT_SETS = {
    "bias": [output_bias("y")],
    "gain_quadratic": [input_gain("b")],
    "bias+gain": [output_bias("y"), input_gain("b")],
    "inbias+gain": [input_bias("a"), input_gain("b")],
}


@pytest.mark.parametrize("key", sorted(FAULT_SETS))
@pytest.mark.parametrize("theta_shift", [0.0, 0.05])
def test_score_matches_finite_differences_of_loglike(key, theta_shift):
    model = linear_model(quadratic=True)
    y, u = _data(model)
    fm = FaultModel(model, FAULT_SETS[key])
    theta = fm.theta0 + theta_shift
    U = fm.score(y, u, theta)
    h = 1e-5
    fd = np.empty_like(U)
    for a in range(fm.n_params):
        e = np.zeros(fm.n_params)
        e[a] = h
        fd[a] = (fm.loglike(y, u, theta + e) - fm.loglike(y, u, theta - e)) / (2 * h)
    np.testing.assert_allclose(U, fd, rtol=1e-6, atol=1e-6 * np.abs(U).max())
    # Independent oracle: eq. 4 by a plain predictor loop on the data mapped by Table II
    # written out by hand; its central differences are the analytic score to 1e-6.
    faults = FAULT_SETS[key]

    def ll(th):
        return loglike_by_loop(model, *recorded_to_model(model, faults, th, y, u), fm.burn_in)

    assert fm.loglike(y, u, theta) == pytest.approx(ll(theta), rel=1e-12)
    fd_ref = np.empty_like(U)
    for a in range(fm.n_params):
        e = np.zeros(fm.n_params)
        e[a] = h
        fd_ref[a] = (ll(theta + e) - ll(theta - e)) / (2 * h)
    np.testing.assert_allclose(U, fd_ref, rtol=1e-6, atol=1e-6 * np.abs(U).max())
    # The scale the atol refers to is not tiny: the score is O(sqrt(N)) or more here.
    assert np.abs(U).max() > 1.0


@pytest.mark.parametrize("key", sorted(FAULT_SETS))
def test_observed_information_matches_finite_differences_of_score(key):
    model = linear_model(quadratic=True)
    y, u = _data(model, seed=1)
    fm = FaultModel(model, FAULT_SETS[key])
    J = fm.information(y, u, kind="observed")
    h = 1e-5
    d = fm.n_params
    fd = np.empty((d, d))
    for b in range(d):
        e = np.zeros(d)
        e[b] = h
        fd[:, b] = -(fm.score(y, u, fm.theta0 + e) - fm.score(y, u, fm.theta0 - e)) / (2 * h)
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6 * np.abs(J).max())
    np.testing.assert_allclose(J, J.T, rtol=1e-10, atol=1e-10 * np.abs(J).max())
    # Independent oracle: second central differences of the loop log-likelihood (eq. 4).
    faults = FAULT_SETS[key]

    def ll(th):
        return loglike_by_loop(model, *recorded_to_model(model, faults, th, y, u), fm.burn_in)

    h2 = 1e-3
    ref = np.empty((d, d))
    for a in range(d):
        for b in range(d):
            ea, eb = np.eye(d)[a] * h2, np.eye(d)[b] * h2
            t0 = fm.theta0
            ref[a, b] = -(ll(t0 + ea + eb) - ll(t0 + ea - eb) - ll(t0 - ea + eb)
                          + ll(t0 - ea - eb)) / (4 * h2 * h2)
    np.testing.assert_allclose(J, ref, rtol=1e-6, atol=1e-6 * np.abs(J).max())


def test_loglike_is_eq4_by_hand():
    # One output, no inputs effect on the predictor beyond what we compute here.
    model = linear_model()
    y, u = _data(model, n=80)
    fm = FaultModel(model, [output_bias("y")], burn_in=5)
    nu = model.innovations(y, u)[5:, 0]
    R = model.R[0, 0]
    by_hand = -0.5 * np.sum(np.log(2 * np.pi * R) + nu ** 2 / R)
    assert fm.loglike(y, u) == pytest.approx(by_hand, rel=1e-12)


def test_expected_information_matches_monte_carlo_covariance_of_score():
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(2024)
    u = inputs(250, rng)  # fixed design: the information is the same in every run
    fm = FaultModel(model, [output_bias("y"), input_gain("b"), input_bias("a")])
    runs = 600
    scores = np.empty((runs, 3))
    for r in range(runs):
        y = model.simulate(u, rng=rng, noise=True)
        scores[r] = fm.score(y, u)
    info = fm.information(y, u)
    cov = np.cov(scores.T)
    se = np.sqrt((np.outer(np.diag(info), np.diag(info)) + info ** 2) / runs)
    assert np.all(np.abs(cov - info) < 4 * se), (cov, info)
    assert np.all(np.abs(scores.mean(axis=0)) < 4 * np.sqrt(np.diag(info) / runs))


def test_monomial_fast_path_equals_basis_derivatives():
    model = linear_model(quadratic=True, delays=(0, 2, 1, 3))
    y, u = _data(model, n=120, seed=3)
    fm = FaultModel(model, [input_gain("b"), input_bias("a")])
    th = np.array([1.1, 0.2])
    um = u.copy()
    um[:, 1] *= th[0]
    um[:, 0] -= th[1]
    du = np.zeros((u.shape[0], 2, 2))
    du[:, 0, 1] = u[:, 1]
    du[:, 1, 0] = -1.0
    fast = fm._monomial_derivatives(um, du)
    ref, _ = fm._sub_basis.derivatives(um[:, fm._sub_cols], du)
    np.testing.assert_allclose(fast, ref, rtol=1e-13, atol=1e-13)
    # And the whole evaluation with and without second derivatives agrees on de.
    e1 = fm.evaluate(y, u, th)
    e2 = fm.evaluate(y, u, th, second=True)
    np.testing.assert_allclose(e1.de, e2.de, rtol=1e-12, atol=1e-12)


def test_table_ii_chain_rule_through_quadratic_term():
    # d/dgamma of (gamma fpw)^2 is 2 gamma fpw^2 (Table II): check the innovations'
    # derivative against finite differences at gamma = 0.7 on a model using fpw^2 only.
    basis = Basis.from_names(["fpw"], ["fpw^2"])
    model = InnovationsModel(
        Phi=np.array([[0.5]]), G=np.array([[1.0]]), H=np.array([[1.0]]), A=np.zeros((1, 1)),
        K=np.array([[0.2]]), R=np.array([[1.0]]), output_names=("afr",), basis=basis,
        input_delays=(0,), term_offset=np.zeros(1), term_scale=np.ones(1),
        output_offset=np.zeros(1))
    rng = np.random.default_rng(4)
    u = 1 + rng.random((60, 1))
    y = model.simulate(u, rng=rng, noise=True)
    fm = FaultModel(model, [input_gain("fpw")], burn_in=0)
    g, h = 0.7, 1e-6
    de = fm.evaluate(y, u, [g]).de[:, 0, 0]
    fd = (fm.evaluate(y, u, [g + h]).e[:, 0] - fm.evaluate(y, u, [g - h]).e[:, 0]) / (2 * h)
    np.testing.assert_allclose(de, fd, rtol=1e-7, atol=1e-9)
    d2e = fm.evaluate(y, u, [g], second=True).d2e[:, 0, 0, 0]
    fd2 = (fm.evaluate(y, u, [g + h]).de[:, 0, 0] - fm.evaluate(y, u, [g - h]).de[:, 0, 0]) / (2 * h)
    np.testing.assert_allclose(d2e, fd2, rtol=1e-6, atol=1e-8)


def test_user_transform_and_function_terms():
    # A log-gain transform u -> u * exp(theta) on a model with a function term.
    exp_term = FunctionTerm("exp(b)", ("b",), lambda x: np.exp(x[:, 0]),
                            lambda x: np.exp(x), lambda x: np.exp(x)[:, :, None])
    base = linear_model()
    basis = Basis(("a", "b"), base.basis.terms + (exp_term,))
    model = InnovationsModel(
        Phi=base.Phi, G=np.hstack([base.G, np.array([[0.3], [0.0], [0.1]])]), H=base.H,
        A=np.zeros((1, 3)), K=base.K, R=base.R, output_names=("y",), basis=basis,
        input_delays=(0, 1, 1), term_offset=np.zeros(3), term_scale=np.ones(3),
        output_offset=np.zeros(1))
    y, u = _data(model, n=200, seed=8)
    f = transform("b", lambda x, t: x * np.exp(t), lambda x, t: x * np.exp(t),
                  lambda x, t: x * np.exp(t), null_value=0.0, name="loggain")
    fm = FaultModel(model, [f, output_bias("y")])
    U = fm.score(y, u)
    h = 1e-5
    fd = [(fm.loglike(y, u, [h, 0]) - fm.loglike(y, u, [-h, 0])) / (2 * h),
          (fm.loglike(y, u, [0, h]) - fm.loglike(y, u, [0, -h])) / (2 * h)]
    np.testing.assert_allclose(U, fd, rtol=1e-6)
    J = fm.information(y, u, kind="observed")
    fdJ = -(fm.score(y, u, [h, 0]) - fm.score(y, u, [-h, 0])) / (2 * h)
    np.testing.assert_allclose(J[:, 0], fdJ, rtol=1e-6, atol=1e-6 * np.abs(J).max())


def test_time_varying_startup_matches_plain_kalman_loop():
    model = linear_model(quadratic=True)
    y, u = _data(model, n=150, seed=9)
    P0 = np.diag([2.0, 1.0, 0.5])
    fm = FaultModel(model, [output_bias("y"), input_gain("b")], initial_covariance=P0)
    assert fm.burn_in == 0
    ev = fm.evaluate(y, u)
    # Oracle: the time-varying Kalman filter, one step at a time, with the same drive.
    w = model.model_inputs(u)
    Phi, G, H, A, K, R = model.Phi, model.G, model.H, model.A, model.K, model.R
    x = np.zeros(3)
    P = P0.copy()
    ll = 0.0
    for t in range(y.shape[0]):
        Rt = H @ P @ H.T + R
        nu = y[t] - model.output_offset - H @ x - A @ w[t]
        Kt = (Phi @ P @ H.T + K @ R) @ np.linalg.inv(Rt)
        np.testing.assert_allclose(ev.nu[t], nu, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ev.e[t, 0] ** 2, nu[0] ** 2 / Rt[0, 0], rtol=1e-9, atol=1e-14)
        ll += -0.5 * (np.log(2 * np.pi * Rt[0, 0]) + nu[0] ** 2 / Rt[0, 0])
        x = Phi @ x + G @ w[t] + Kt @ nu
        P = Phi @ P @ Phi.T + K @ R @ K.T - Kt @ Rt @ Kt.T
    assert fm.loglike(y, u) == pytest.approx(ll, rel=1e-10)
    # Its score is still the derivative of its log-likelihood.
    h = 1e-5
    fd = (fm.loglike(y, u, [h, 1]) - fm.loglike(y, u, [-h, 1])) / (2 * h)
    assert fm.score(y, u)[0] == pytest.approx(fd, rel=1e-6)


def test_monitor_with_observed_information_and_time_varying_startup():
    import warnings

    from monitoring import monitor

    model = linear_model(quadratic=True)
    y, u = _data(model, n=400, seed=12)
    faults = [output_bias("y"), input_gain("b")]
    res = monitor(model, faults, y, u, information="observed")
    fm = FaultModel(model, faults)
    J = fm.information(y, u, kind="observed")
    U = fm.score(y, u)
    assert res.statistic == pytest.approx(U @ np.linalg.solve(J, U), rel=1e-10)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tv = monitor(model, faults, y, u, initial_covariance=np.eye(3) * 0.5)
    assert tv.burn_in == 0 and np.isfinite(tv.statistic)
