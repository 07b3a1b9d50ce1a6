"""The least-squares re-estimate of G, A and x0 on the simulation error (focus "simulation").

Oracles: the regression matrix against one built by brute force (each column simulated by
an explicit loop ``x(t+1) = Phi x(t) + e_i w_j(t)``), the estimate against ``lstsq`` on that
brute-force matrix, recovery of the true ``G``, ``A`` and ``x0`` on noise-free data of the
3-state truth system of ``tests/support/systems.py``, and the ``focus`` option end to end.
The hold-out score against a brute-force least squares over the initial state, and zero on
noise-free data from any initial state.  The triangular factors' solution against gelsy on
the tall weighted matrix, block by block.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from systems import inputs, linear_model, simulate_truth

from identification import IdentificationError, fit_percent, identify, lti_states
from identification._output_error import (fit_output_error, holdout_cost, regression_factors,
                                          simulation_regressors)


def _brute_force_regressors(phi, h, w, feedthrough):
    """Columns ``[G (i fastest), A_f (output fastest), x0]`` by explicit loops."""
    n_t, m = w.shape
    n, p = phi.shape[0], h.shape[0]
    cols = []
    for j in range(m):
        for i in range(n):
            out = np.zeros((n_t, p))
            x = np.zeros(n)
            for t in range(n_t):
                out[t] = h @ x
                x = phi @ x
                x[i] += w[t, j]
            cols.append(out)
    for f in np.flatnonzero(feedthrough):
        for r in range(p):
            out = np.zeros((n_t, p))
            out[:, r] = w[:, f]
            cols.append(out)
    for i in range(n):
        out = np.zeros((n_t, p))
        x = np.eye(n)[i]
        for t in range(n_t):
            out[t] = h @ x
            x = phi @ x
        cols.append(out)
    return np.stack(cols, axis=2)


def _random_system(rng, n, p):
    phi = rng.standard_normal((n, n))
    phi *= 0.9 / np.max(np.abs(np.linalg.eigvals(phi)))
    return phi, rng.standard_normal((p, n))


@pytest.mark.parametrize("n, p, m", [(3, 1, 2), (5, 2, 3)])
def test_regressors_equal_brute_force(n, p, m):
    rng = np.random.default_rng(n + p + m)
    phi, h = _random_system(rng, n, p)
    w = rng.standard_normal((300, m))
    fa = np.zeros(m, bool)
    fa[0] = True
    x = simulation_regressors(phi, h, w, feedthrough=fa)
    np.testing.assert_allclose(x, _brute_force_regressors(phi, h, w, fa), atol=1e-11)


@pytest.mark.parametrize("n, p, m", [(4, 1, 2), (5, 3, 2)])
def test_regressors_of_a_defective_phi_equal_brute_force(n, p, m):
    """An ill-conditioned eigenbasis takes the direct route (the dual filters of Phi')."""
    from identification._output_error import _MAX_MODAL_CONDITION
    rng = np.random.default_rng(10 * n + p)
    # a Jordan block at 0.6 and a deadbeat chain, turned by a random basis
    jordan = np.diag(np.full(n, 0.6)) + np.diag(np.ones(n - 1), 1)
    jordan[n - 2:, n - 2:] = [[0.0, 1.0], [0.0, 0.0]]
    basis = rng.standard_normal((n, n))
    phi = basis @ jordan @ np.linalg.inv(basis)
    assert np.linalg.cond(np.linalg.eig(phi)[1]) > _MAX_MODAL_CONDITION
    h = rng.standard_normal((p, n))
    w = rng.standard_normal((250, m))
    fa = np.zeros(m, bool)
    fa[-1] = True
    x = simulation_regressors(phi, h, w, feedthrough=fa)
    expected = _brute_force_regressors(phi, h, w, fa)
    np.testing.assert_allclose(x, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))


def test_estimate_is_the_least_squares_solution_of_the_explicit_regression():
    rng = np.random.default_rng(7)
    phi, h = _random_system(rng, 4, 2)
    w = rng.standard_normal((400, 3))
    y = rng.standard_normal((400, 2)) * np.array([1.0, 5.0])  # unequal scales: the weights
    fa = np.array([False, True, False])
    fit = fit_output_error(phi, h, y, w, feedthrough=fa)
    xb = _brute_force_regressors(phi, h, w, fa)
    wt = 1.0 / y.std(axis=0)
    theta = np.linalg.lstsq((xb * wt[None, :, None]).reshape(-1, xb.shape[2]),
                            (y * wt).reshape(-1), rcond=None)[0]
    np.testing.assert_allclose(fit.G.ravel(order="F"), theta[:12], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fit.A[:, 1], theta[12:14], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fit.A[:, [0, 2]], 0.0)
    np.testing.assert_allclose(fit.x0, theta[14:], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fit.weights, wt)


def _noise_free_record(n_samples: int, rng: np.random.Generator, x0: np.ndarray):
    """The truth model, its model inputs ``w`` and the noise-free simulation from ``x0``."""
    truth = linear_model()
    w = truth.model_inputs(inputs(n_samples, rng))
    y = lti_states(truth.Phi, w @ truth.G.T, x0) @ truth.H.T + w @ truth.A.T
    return truth, w, y


def test_noise_free_data_give_back_the_true_g_a_and_x0():
    x0 = np.array([0.5, -1.0, 0.3])
    truth, w, y = _noise_free_record(600, np.random.default_rng(11), x0)
    fa = np.any(truth.A != 0, axis=0)
    fit = fit_output_error(truth.Phi, truth.H, y, w, feedthrough=fa)
    np.testing.assert_allclose(fit.G, truth.G, atol=1e-9)
    np.testing.assert_allclose(fit.A, truth.A, atol=1e-9)
    np.testing.assert_allclose(fit.x0, x0, atol=1e-9)
    assert fit.error_covariance[0, 0] < 1e-18


def test_holdout_cost_fits_the_segment_initial_state():
    rng = np.random.default_rng(12)
    x0 = np.array([1.5, -0.7, 2.0])
    truth, w, y = _noise_free_record(400, rng, x0)
    weights = np.array([1.0 / y.std()])
    # noise-free: the fitted initial state takes the start-up transient away
    assert holdout_cost(truth.Phi, truth.H, truth.G, truth.A, y, w, weights) < 1e-18
    # with noise and another G: the minimum over x0 by brute force (explicit H Phi^t columns)
    y_noisy = y + 0.1 * rng.standard_normal(y.shape)
    g = truth.G * 1.1
    resid = y_noisy - lti_states(truth.Phi, w @ g.T) @ truth.H.T - w @ truth.A.T
    cols = _brute_force_regressors(truth.Phi, truth.H, w[:, :0], np.zeros(0, bool))[:, 0, :]
    theta = np.linalg.lstsq(cols * weights[0], resid[:, 0] * weights[0], rcond=None)[0]
    expected = float(np.sum(((resid[:, 0] - cols @ theta) * weights[0]) ** 2))
    got = holdout_cost(truth.Phi, truth.H, g, truth.A, y_noisy, w, weights)
    assert got == pytest.approx(expected, rel=1e-10)
    # and no worse than the cost from the true initial state
    from_x0 = y_noisy - (lti_states(truth.Phi, w @ g.T, x0) @ truth.H.T + w @ truth.A.T)
    assert got <= float(np.sum((from_x0 * weights) ** 2))


def test_unstable_phi_and_bad_shapes_raise():
    w = np.ones((50, 1))
    with pytest.raises(IdentificationError, match="not stable"):
        fit_output_error(np.array([[1.01]]), np.array([[1.0]]), np.ones((50, 1)), w)
    with pytest.raises(IdentificationError, match="y must have shape"):
        fit_output_error(np.array([[0.5]]), np.array([[1.0]]), np.ones((40, 1)), w)


def test_focus_simulation_on_the_truth_system_keeps_the_acceptance():
    """Order, delays and Markov parameters of the truth system are not lost by the focus."""
    case = simulate_truth(20_000, rng=5)
    names = [f"u{j}" for j in range(case.u.shape[1])]
    pred = identify(case.y, case.u, output_names=["y"], input_names=names)
    sim = identify(case.y, case.u, output_names=["y"], input_names=names, focus="simulation")
    assert sim.model.info["focus"] == "simulation"
    assert pred.model.info["focus"] == "prediction"
    # the G the refit kept, with the hold-out test behind it (a JSON-able record)
    gain = sim.model.info["simulation_gain"]
    assert gain["kept"] in ("output_error", "cva")
    assert gain["holdout_samples"] > 0
    assert set(gain["holdout_cost"]) == {"output_error", "cva"}
    kept = min(gain["holdout_cost"], key=gain["holdout_cost"].get)
    assert gain["kept"] == kept
    assert "simulation_gain" not in pred.model.info
    # and the summary says what the focus chose
    line = next(t for t in sim.summary().splitlines() if t.startswith("focus simulation:"))
    assert f"held-out last {gain['holdout_samples']} samples" in line
    assert ("G CVA's" in line) == (gain["kept"] == "cva")
    assert "focus simulation" not in pred.summary()
    assert sim.delays == pred.delays
    assert sim.order == case.model.n_states
    n_lags = 60
    ht = case.model.impulse_response(n_lags)
    err = np.linalg.norm(sim.model.impulse_response(n_lags) - ht) / np.linalg.norm(ht)
    err_pred = np.linalg.norm(pred.model.impulse_response(n_lags) - ht) / np.linalg.norm(ht)
    assert err < max(1.5 * err_pred, 0.05), (err, err_pred)
    # held-out simulation fit no worse than the prediction focus's (to 0.5 points)
    val = simulate_truth(5000, rng=6)
    fs = fit_percent(val.y, sim.model.predict(val.y, val.u, horizon=math.inf))
    fp = fit_percent(val.y, pred.model.predict(val.y, val.u, horizon=math.inf))
    assert np.all(fs >= fp - 0.5), (fs, fp)


def test_focus_is_checked():
    rng = np.random.default_rng(0)
    with pytest.raises(IdentificationError, match="focus must be"):
        identify(rng.standard_normal((500, 1)), rng.standard_normal((500, 1)),
                 output_names=["y"], input_names=["u"], focus="sim")


def test_gain_holdout_keeps_the_g_that_simulates_the_last_quarter_better():
    """The choice equals a recomputation by hand; a too-short quarter skips the test."""
    from types import SimpleNamespace

    from identification._order import StateSpaceEstimate
    from identification._output_error import HOLDOUT_FRACTION, simulation_regressors
    from identification._pipeline import _gain_holdout

    rng = np.random.default_rng(21)
    x0 = np.array([0.2, 0.1, -0.3])
    truth, w, y = _noise_free_record(400, rng, x0)
    y = y + 0.2 * rng.standard_normal(y.shape)
    fa = np.any(truth.A != 0, axis=0)
    weights = 1.0 / y.std(axis=0)
    selection = SimpleNamespace(w=w, feedthrough=fa)
    for g in (truth.G, truth.G * 1.5):  # CVA's G: the truth's (wins), then a wrong one (loses)
        est = StateSpaceEstimate(Phi=truth.Phi, G=g, H=truth.H, A=truth.A, K=truth.K,
                                 R=truth.R, riccati=True)
        check = _gain_holdout(est, weights, y, selection,
                              simulation_regressors(truth.Phi, truth.H, w, feedthrough=fa))
        cut = y.shape[0] - int(HOLDOUT_FRACTION * y.shape[0])
        early = fit_output_error(truth.Phi, truth.H, y[:cut], w[:cut], feedthrough=fa)
        by_hand = {"output_error": holdout_cost(truth.Phi, truth.H, early.G, early.A, y[cut:],
                                                w[cut:], weights),
                   "cva": holdout_cost(truth.Phi, truth.H, g, truth.A, y[cut:], w[cut:],
                                       weights)}
        assert check["holdout_samples"] == y.shape[0] - cut
        assert check["holdout_cost"] == pytest.approx(by_hand, rel=1e-9)
        assert check["kept"] == min(by_hand, key=by_hand.get)
    assert check["kept"] == "output_error"
    # 100 samples of one output: a quarter of 25 values is under 10 (n + 1) = 40, so no test
    # and the re-estimate
    short = _gain_holdout(est, weights, y[:100], SimpleNamespace(w=w[:100], feedthrough=fa),
                          simulation_regressors(truth.Phi, truth.H, w[:100], feedthrough=fa))
    assert short == {"kept": "output_error", "holdout_samples": 0}
    # the same samples seen by two outputs (H and A stacked): 50 values, so the test runs
    # (the count is of values, as the initial-state fit sees them)
    est2 = StateSpaceEstimate(Phi=truth.Phi, G=g, H=np.vstack([truth.H, truth.H]),
                              A=np.vstack([truth.A, truth.A]), K=np.hstack([truth.K, truth.K]) / 2,
                              R=np.eye(2), riccati=True)
    y2 = np.column_stack([y[:100], y[:100]])
    two = _gain_holdout(est2, np.concatenate([weights, weights]), y2,
                        SimpleNamespace(w=w[:100], feedthrough=fa),
                        simulation_regressors(est2.Phi, est2.H, w[:100], feedthrough=fa))
    assert two["holdout_samples"] == 25 and set(two["holdout_cost"]) == {"output_error", "cva"}


def test_a_mode_the_outputs_do_not_see_gets_no_gain():
    # Phi with a mode at z = 0 that H does not see (H v = 0 up to rounding): its G columns
    # are zero but for rounding, so only a rank threshold above rounding keeps G finite
    # (found on powerplant with delays [1, 1, 1, 1, 2], where G reached 8.5e12 and R
    # came out indefinite)
    rng = np.random.default_rng(11)
    t = rng.standard_normal((3, 3))
    t_inv = np.linalg.inv(t)
    phi = t @ np.diag([0.0, 0.8, 0.5]) @ t_inv
    h = np.array([[0.0, 1.0, 0.4], [0.0, -0.3, 1.0]]) @ t_inv
    g_true = t @ np.array([[0.0, 0.0], [1.0, 0.5], [-0.7, 1.0]])
    w = rng.standard_normal((300, 2))
    y = lti_states(phi, w @ g_true.T) @ h.T + 0.01 * rng.standard_normal((300, 2))
    fit = fit_output_error(phi, h, y, w)
    assert np.all(np.isfinite(fit.G))
    assert np.max(np.abs(fit.G)) < 10 * np.max(np.abs(g_true))
    # the seen part of G is the truth's (the unseen mode's row of T^-1 G is free)
    seen = (t_inv @ fit.G)[1:]
    np.testing.assert_allclose(seen, (t_inv @ g_true)[1:], atol=0.02)


def test_a_refit_without_a_positive_definite_innovation_covariance_keeps_the_estimate(
        monkeypatch):
    """A refit whose one-step innovations blow up: a warning, the prediction-focus model."""
    import identification._pipeline as pipeline
    from identification import IdentificationWarning
    from identification._output_error import OutputErrorFit

    real = pipeline.fit_output_error

    def blown_up(phi, h, y, w, **kw):
        fit = real(phi, h, y, w, **kw)
        return OutputErrorFit(G=fit.G * 1e200, A=fit.A, x0=fit.x0, weights=fit.weights,
                              error_covariance=fit.error_covariance)

    monkeypatch.setattr(pipeline, "fit_output_error", blown_up)
    monkeypatch.setattr(pipeline, "_gain_holdout",
                        lambda *args: {"kept": "output_error", "holdout_samples": 0})
    case = simulate_truth(3000, rng=8)
    names = [f"u{j}" for j in range(case.u.shape[1])]
    with pytest.warns(IdentificationWarning, match="no positive definite covariance"), \
            np.errstate(over="ignore", invalid="ignore"):
        res = identify(case.y, case.u, output_names=["y"], input_names=names,
                       delays=[1] * len(names), focus="simulation")
    assert res.model.info["focus"] == "prediction"
    assert np.all(np.isfinite(res.model.G))


def test_summary_line_of_a_quarter_too_short_for_the_hold_out_test():
    from identification._results import _simulation_focus_line

    line = _simulation_focus_line({"simulation_gain": {"kept": "output_error",
                                                       "holdout_samples": 0}})
    assert line.endswith("G re-estimated on the simulation error (the held-out quarter too "
                         "short for the hold-out test)")
    tested = _simulation_focus_line({"simulation_gain": {
        "kept": "cva", "holdout_samples": 32, "holdout_cost": {"cva": 8.9, "output_error": 18.0}}})
    assert "G CVA's (held-out last 32 samples" in tested and "CVA's 8.9, re-estimate 18" in tested


def test_zero_state_simulation_is_the_state_recursion():
    from identification._output_error import zero_state_simulation

    x0 = np.zeros(3)
    truth, w, y = _noise_free_record(200, np.random.default_rng(4), x0)
    np.testing.assert_allclose(zero_state_simulation(truth.Phi, truth.G, truth.H, truth.A, w),
                               y, atol=1e-12)
    # no states: the direct term alone
    a = np.ones((1, w.shape[1]))
    np.testing.assert_allclose(zero_state_simulation(np.zeros((0, 0)), np.zeros((0, w.shape[1])),
                                                     np.zeros((1, 0)), a, w), w @ a.T)


def test_simulation_order_minimises_the_criterion_asked_for():
    """AIC and BIC of the simulation error pick the order a recomputation by hand picks.

    Two stable candidates (one mode, and the same with a second, weak mode that the data
    have) and an unstable one, which is never scored.  The noise is orthogonal to the weak
    mode's signal, so the weak mode lowers ``N ln det S`` by exactly 10: more than AIC's
    extra penalty ``2 tau (p + m)`` (about 4) and less than BIC's ``ln(N / tau) tau (p + m)``
    (about 15), and the two criteria disagree.
    """
    from types import SimpleNamespace

    from identification._order import StateSpaceEstimate
    from identification._output_error import zero_state_simulation
    from identification._pipeline import _simulation_order, simulation_criterion

    def diagonal(poles, gains):
        k = len(poles)
        return StateSpaceEstimate(Phi=np.diag(poles), G=np.array(gains, float).reshape(k, 1),
                                  H=np.ones((1, k)), A=np.zeros((1, 1)), K=np.zeros((k, 1)),
                                  R=np.eye(1), riccati=False)

    rng = np.random.default_rng(3)
    n_t = 2000
    w = rng.standard_normal((n_t, 1))
    weak = zero_state_simulation(np.diag([-0.5]), np.ones((1, 1)), np.ones((1, 1)),
                                 np.zeros((1, 1)), w)[:, 0]
    noise = 0.1 * rng.standard_normal(n_t)
    noise -= weak * (weak @ noise) / (weak @ weak)
    gain = math.sqrt(math.expm1(10.0 / n_t) * (noise @ noise) / (weak @ weak))
    one, two = diagonal([0.8], [1.0]), diagonal([0.8, -0.5], [1.0, gain])
    unstable = diagonal([0.8, 1.01], [1.0, 0.0])
    y = zero_state_simulation(two.Phi, two.G, two.H, two.A, w) + noise[:, None]
    orders = SimpleNamespace(estimates=(one, two, unstable))
    advanced = SimpleNamespace(y=y)
    selection = SimpleNamespace(w=w, feedthrough=np.zeros(1, bool))
    picked = {}
    for criterion in ("aic", "bic"):
        by_hand = {e.order: simulation_criterion(
            y - zero_state_simulation(e.Phi, e.G, e.H, e.A, w), 2 * e.order, criterion)
            for e in (one, two)}
        picked[criterion] = _simulation_order(orders, advanced, selection, criterion).order
        assert picked[criterion] == min(by_hand, key=by_hand.get)
    assert picked == {"aic": 2, "bic": 1}
    assert _simulation_order(SimpleNamespace(estimates=(unstable,)), advanced, selection) is None


def test_focus_simulation_under_bic_says_so():
    case = simulate_truth(3000, rng=9)
    names = [f"u{j}" for j in range(case.u.shape[1])]
    res = identify(case.y, case.u, output_names=["y"], input_names=names, criterion="bic",
                   focus="simulation")
    line = next(t for t in res.summary().splitlines() if t.startswith("focus simulation:"))
    assert line.startswith("focus simulation: order by the BIC of a fresh record's "
                           "simulation error")
    assert res.model.info["criterion"] == "bic"


def test_stacked_factors_give_gelsys_solution_on_the_tall_matrix():
    """Per-output, per-block triangular factors, weighted and stacked, solve the weighted
    least squares of the whole record and of its first block, as gelsy on the tall matrix."""
    import scipy.linalg

    rng = np.random.default_rng(4)
    n_t, p, k = 500, 2, 9
    x = rng.standard_normal((n_t, p, k))
    x[:, :, 8] = 0.0  # an absent direction (a mode H does not see): a basic solution
    y = x[:, :, :8] @ rng.standard_normal(8) + 0.3 * rng.standard_normal((n_t, p))
    cut = 380
    factors = regression_factors(x, y, (0, cut))
    assert [f.shape for f in factors] == [(p, k + 1, k + 1), (p, k + 1, k + 1)]
    for rows, blocks in ((slice(None), factors), (slice(0, cut), factors[:1])):
        wt = 1.0 / y[rows].std(axis=0)
        tall = scipy.linalg.lstsq((x[rows] * wt[None, :, None]).reshape(-1, k),
                                  (y[rows] * wt).reshape(-1), cond=1e-10,
                                  lapack_driver="gelsy")[0]
        stacked = np.concatenate([(f * wt[:, None, None]).reshape(-1, k + 1) for f in blocks])
        got = scipy.linalg.lstsq(stacked[:, :k], stacked[:, k], cond=1e-10,
                                 lapack_driver="gelsy")[0]
        np.testing.assert_allclose(got, tall, rtol=1e-10, atol=1e-12)
        assert got[8] == 0.0
    # R^T R is the Gram matrix of [X_r | y_r] over the block
    for r in range(p):
        aug = np.column_stack([x[:cut, r], y[:cut, r]])
        np.testing.assert_allclose(factors[0][r].T @ factors[0][r], aug.T @ aug, rtol=1e-10,
                                   atol=1e-9)
    # a block shorter than k + 1 rows keeps its rows
    short = regression_factors(x, y, (0, n_t - 4))
    assert short[1].shape == (p, 4, k + 1)
    for bad in ((1,), (0, 0), (0, n_t), (0, 300, 200)):
        with pytest.raises(IdentificationError, match="starts must increase"):
            regression_factors(x, y, bad)
    with pytest.raises(IdentificationError, match="shape"):
        regression_factors(x, y[:, :1])


def test_fit_with_factors_equals_the_fit_without():
    """fit_output_error given the whole record's factors (the refit's route) or its first
    block's (the hold-out fit's) equals the fit that factors the rows itself."""
    rng = np.random.default_rng(9)
    truth, w, y = _noise_free_record(600, rng, np.array([0.3, -0.2, 0.1]))
    y = y + 0.1 * rng.standard_normal(y.shape)
    fa = np.any(truth.A != 0, axis=0)
    x = simulation_regressors(truth.Phi, truth.H, w, feedthrough=fa)
    factors = regression_factors(x, y, (0, 450))
    for rows, blocks in ((slice(None), factors), (slice(0, 450), factors[:1])):
        plain = fit_output_error(truth.Phi, truth.H, y[rows], w[rows], feedthrough=fa)
        shared = fit_output_error(truth.Phi, truth.H, y[rows], w[rows], feedthrough=fa,
                                  regressors=x[rows], factors=blocks)
        np.testing.assert_allclose(shared.G, plain.G, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(shared.A, plain.A, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(shared.x0, plain.x0, rtol=1e-9, atol=1e-12)
    with pytest.raises(IdentificationError, match="factors must have shape"):
        fit_output_error(truth.Phi, truth.H, y, w, feedthrough=fa, regressors=x,
                         factors=(factors[0][:, :, :-1],))
