"""Tests of CVA between the past and the corrected future (identification/_cva.py).

Oracles: the explicit block-Hankel product for the lagged-moment covariances;
the known truth system (tests/support/systems.py) for the states'
predictive content; invariance of canonical correlations, eigenvalues and
Markov parameters under rescaling of the channels (Hypothesis).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from identification import DataError, IdentificationError
from identification._cva import cva, select_past_lag
from identification._linalg import stable_cholesky
from identification._moments import LaggedMoments, window_covariance
from identification._order import estimate_system
from systems import simulate_truth


def _hankel(z: np.ndarray, n_past: int, n_future: int) -> np.ndarray:
    """Explicit windows v(t) = [z(t-L); ...; z(t+f-1)], t = L..N-f, one per row."""
    n = z.shape[0]
    rows = [z[t - n_past: t + n_future].reshape(-1) for t in range(n_past, n - n_future + 1)]
    return np.array(rows)


@pytest.mark.parametrize(("n_past", "n_future"), [(1, 1), (3, 2), (5, 7), (2, 9)])
def test_window_covariance_equals_explicit_hankel_product(n_past, n_future):
    rng = np.random.default_rng(3)
    z = rng.standard_normal((157, 3)) @ rng.standard_normal((3, 3))
    mom = LaggedMoments(z, 2)  # lags extended on demand
    s, n_s = window_covariance(mom, n_past, n_future)
    hk = _hankel(z, n_past, n_future)
    assert n_s == hk.shape[0]
    np.testing.assert_allclose(s, hk.T @ hk / n_s, rtol=1e-12, atol=1e-12)


def test_window_covariance_reuses_longer_moments():
    rng = np.random.default_rng(4)
    z = rng.standard_normal((90, 2))
    mom = LaggedMoments(z, 20)
    s, n_s = window_covariance(mom, 2, 3)
    hk = _hankel(z, 2, 3)
    np.testing.assert_allclose(s, hk.T @ hk / n_s, rtol=1e-12, atol=1e-12)


def test_stable_cholesky_handles_collinearity_and_rejects_constants():
    rng = np.random.default_rng(5)
    x = rng.standard_normal((500, 2))
    x = np.hstack([x, x[:, :1] * 3.0])  # exactly collinear third column
    s = x.T @ x / 500
    lo = stable_cholesky(s)
    np.testing.assert_allclose(lo @ lo.T, s, rtol=1e-6, atol=1e-8)
    s[2, 2] = 0.0
    s[2, :2] = s[:2, 2] = 0.0
    with pytest.raises(DataError, match="zero-variance"):
        stable_cholesky(s)


def test_select_past_lag_matches_direct_least_squares():
    rng = np.random.default_rng(6)
    n = 3000
    w = rng.standard_normal((n, 1))
    y = np.zeros((n, 1))
    for t in range(2, n):
        y[t] = 0.6 * y[t - 1] - 0.2 * y[t - 2] + w[t - 1] + 0.1 * rng.standard_normal()
    z = np.hstack([y, w])
    lag, curve = select_past_lag(LaggedMoments(z, 0), 1, max_lag=6)
    # Oracle: explicit regression of y(t) on z(t-1..t-L), t = 6..N-1.
    for big_l, value in curve:
        x = np.hstack([z[6 - j: n - j] for j in range(1, big_l + 1)])
        target = y[6:]
        beta, *_ = np.linalg.lstsq(x, target, rcond=None)
        rss = float(np.sum((target - x @ beta) ** 2)) / (n - 6)
        expected = (n - 6) * np.log(rss) + 2 * (big_l * 2)
        assert value == pytest.approx(expected, rel=1e-9)
    assert lag == 2


def test_states_have_unit_covariance_and_match_projection():
    tc = simulate_truth(6000, rng=1)
    w = tc.model.model_inputs(tc.u)[12:]
    y = tc.y[12:] - tc.y[12:].mean(0)
    w = (w - w.mean(0)) / w.std(0)
    res = cva(y, w, past_lag=8, max_order=10)
    x = res.states(y, w)
    # rows L .. N-f of the windows: states x(L) .. x(N-f)
    n_s = res.n_windows
    xs = x[:n_s]
    np.testing.assert_allclose(xs.T @ xs / n_s, np.eye(res.max_order), atol=1e-8)
    # explicit J p_t at one time
    t = 100
    past = np.concatenate([np.hstack([y[t - j], w[t - j]]) for j in range(1, 9)])
    np.testing.assert_allclose(x[t - 8], res.projection @ past, rtol=1e-10, atol=1e-10)
    assert np.all(np.diff(res.canonical_correlations) <= 1e-12)


def test_truth_recovery_open_loop_30k():
    tc = simulate_truth(30000, rng=2)
    mdl = tc.model
    w = mdl.model_inputs(tc.u)[12:]
    y = tc.y[12:] - tc.y[12:].mean(0)
    sd = w.std(0)
    res = cva(y, (w - w.mean(0)) / sd)
    est = estimate_system(res, 7)
    true_eig = np.sort_complex(np.linalg.eigvals(mdl.Phi))
    est_eig = np.sort_complex(np.linalg.eigvals(est.Phi))
    np.testing.assert_allclose(est_eig, true_eig, atol=0.03)
    ht = mdl.impulse_response(200, include_delays=False)
    he = est.markov(200) / sd
    assert np.linalg.norm(he - ht) / np.linalg.norm(ht) < 0.03


def _markov_errors(tc, correction):
    mdl = tc.model
    w = mdl.model_inputs(tc.u)[12:]
    y = tc.y[12:] - tc.y[12:].mean(0)
    sd = w.std(0)
    res = cva(y, (w - w.mean(0)) / sd, correction=correction)
    est = estimate_system(res, 7)
    ht = mdl.impulse_response(150, include_delays=False)
    he = est.markov(150) / sd
    fed = [0, 7]
    return (np.linalg.norm(he - ht) / np.linalg.norm(ht),
            np.linalg.norm(he[:, :, fed] - ht[:, :, fed]) / np.linalg.norm(ht[:, :, fed]))


def test_predictor_correction_beats_regression_under_feedback():
    """Closed loop u1 = sat(-0.1 y + r): the fed-back input's response is where plain CVA is biased."""
    pred, regr = [], []
    for seed in (11, 12):
        tc = simulate_truth(30000, rng=seed, feedback_gain=0.1)
        pred.append(_markov_errors(tc, "predictor"))
        regr.append(_markov_errors(tc, "regression"))
    pred_fed = np.mean([p[1] for p in pred])
    regr_fed = np.mean([r[1] for r in regr])
    assert max(p[0] for p in pred) < 0.03
    assert pred_fed < 0.045
    assert regr_fed > 1.3 * pred_fed


def test_cva_rejects_bad_arguments():
    rng = np.random.default_rng(0)
    y = rng.standard_normal((500, 1))
    w = rng.standard_normal((500, 2))
    with pytest.raises(IdentificationError, match="correction"):
        cva(y, w, correction="none")
    with pytest.raises(IdentificationError, match="feedthrough must have length 2"):
        cva(y, w, feedthrough=[True])
    with pytest.raises(DataError, match="same N"):
        cva(y[:10], w)
    with pytest.raises(DataError, match="too short"):
        cva(y[:60], w[:60], past_lag=5)


@settings(max_examples=8, deadline=None)
@given(scale_y=st.floats(0.01, 100.0), scales=st.lists(st.floats(0.01, 100.0), min_size=3,
                                                         max_size=3))
def test_invariance_to_channel_scaling(scale_y, scales):
    """CCA is invariant to rescaling the channels: eigenvalues identical, Markov parameters rescaled."""
    rng = np.random.default_rng(8)
    n = 4000
    w = rng.standard_normal((n, 3))
    x = np.zeros(2)
    y = np.zeros((n, 1))
    phi = np.array([[0.7, 0.2], [-0.2, 0.7]])
    g = np.array([[1.0, 0.5, -0.3], [0.2, -0.4, 0.8]])
    for t in range(n):
        e = 0.3 * rng.standard_normal()
        y[t] = x[0] + e
        x = phi @ x + g @ w[t] + np.array([0.3, 0.1]) * e
    sc = np.asarray(scales)
    r1 = cva(y, w, past_lag=6, max_order=4)
    r2 = cva(y * scale_y, w * sc, past_lag=6, max_order=4)
    np.testing.assert_allclose(r1.canonical_correlations, r2.canonical_correlations, atol=1e-9)
    e1, e2 = estimate_system(r1, 2), estimate_system(r2, 2)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(e1.Phi)),
                               np.sort_complex(np.linalg.eigvals(e2.Phi)), atol=1e-8)
    np.testing.assert_allclose(e2.markov(20), e1.markov(20) * scale_y / sc, rtol=1e-6, atol=1e-10)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_state_basis_of_the_data_generator_does_not_matter(seed):
    """The same system in another state basis gives the same eigenvalues and Markov parameters."""
    import dataclasses

    from systems import truth_system

    base = truth_system(delays=(0,) * 14)
    t = np.eye(7) + 0.4 * np.random.default_rng(seed).standard_normal((7, 7))
    if np.linalg.cond(t) > 50:
        t = np.eye(7)
    ti = np.linalg.inv(t)
    other = dataclasses.replace(base, Phi=t @ base.Phi @ ti, G=t @ base.G, H=base.H @ ti,
                                K=t @ base.K)
    fits = []
    for mdl in (base, other):
        tc = simulate_truth(5000, rng=4, model=mdl)
        w = tc.u - tc.u.mean(0)
        y = tc.y - tc.y.mean(0)
        fits.append(estimate_system(cva(y, w, past_lag=10, max_order=8), 7))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(fits[0].Phi)),
                               np.sort_complex(np.linalg.eigvals(fits[1].Phi)), atol=1e-6)
    np.testing.assert_allclose(fits[0].markov(30), fits[1].markov(30), rtol=1e-6, atol=1e-8)
