"""Tests of the core innovations model (identification/_model.py).

Oracles: plain Python loops of the Kalman predictor and of the k-step
predictor (state propagated k-1 steps without innovations), python-control's
own simulation for ``to_statespace``, exact float equality for JSON.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from identification import Basis, IdentificationError, InnovationsModel, ModelFileError


def _model(p=2, with_a=True):
    rng = np.random.default_rng(42)
    n, channels = 3, ["a", "b"]
    basis = Basis.polynomial(channels, degree=2)  # a, b, a^2, b^2
    m = basis.n_terms
    phi = np.array([[0.7, 0.2, 0.0], [-0.2, 0.7, 0.1], [0.0, 0.0, -0.4]])
    r = np.array([[0.5, 0.1], [0.1, 0.3]])[:p, :p]
    return InnovationsModel(
        Phi=phi, G=rng.standard_normal((n, m)), H=rng.standard_normal((p, n)),
        A=rng.standard_normal((p, m)) if with_a else np.zeros((p, m)),
        K=0.2 * rng.standard_normal((n, p)), R=r, output_names=("y1", "y2")[:p], basis=basis,
        input_delays=(0, 2, 1, 3), term_offset=np.array([0.1, -0.2, 1.0, 0.5]),
        term_scale=np.array([1.5, 0.7, 2.0, 1.1]), output_offset=np.array([3.0, -1.0])[:p],
        sample_time=0.01, info={"note": "test", "curve": [[1, 2.5]]})


def _loop_states(model, y, w):
    """x(t|t-1) by a plain loop."""
    x = np.zeros(model.n_states)
    xs, nus = [], []
    for t in range(y.shape[0]):
        xs.append(x.copy())
        nu = y[t] - model.output_offset - model.H @ x - model.A @ w[t]
        nus.append(nu)
        x = model.Phi @ x + model.G @ w[t] + model.K @ nu
    return np.array(xs), np.array(nus)


@pytest.fixture()
def data():
    rng = np.random.default_rng(1)
    u = rng.standard_normal((300, 2))
    y = rng.standard_normal((300, 2)) + np.array([3.0, -1.0])
    return y, u


def test_model_inputs_apply_basis_scaling_and_delays(data):
    _, u = data
    mdl = _model()
    w = mdl.model_inputs(u)
    terms = np.column_stack([u[:, 0], u[:, 1], u[:, 0] ** 2, u[:, 1] ** 2])
    z = (terms - mdl.term_offset) / mdl.term_scale
    for j, d in enumerate(mdl.input_delays):
        np.testing.assert_array_equal(w[:d, j], 0.0)
        np.testing.assert_allclose(w[d:, j], z[: 300 - d, j], rtol=1e-15)


def test_innovations_match_loop(data):
    y, u = data
    mdl = _model()
    _, nus = _loop_states(mdl, y, mdl.model_inputs(u))
    np.testing.assert_allclose(mdl.innovations(y, u), nus, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("k", [1, 2, 5])
def test_k_step_prediction_matches_brute_force(data, k):
    y, u = data
    mdl = _model()
    w = mdl.model_inputs(u)
    xs, _ = _loop_states(mdl, y, w)
    pred = mdl.predict(y, u, horizon=k)
    sim = mdl.predict(y, u, horizon=math.inf)
    for t in range(k - 1, y.shape[0]):
        # start from x(t-k+1 | t-k) and propagate k-1 steps with inputs only
        x = xs[t - k + 1].copy()
        for s in range(t - k + 1, t):
            x = mdl.Phi @ x + mdl.G @ w[s]
        expected = mdl.H @ x + mdl.A @ w[t] + mdl.output_offset
        np.testing.assert_allclose(pred[t], expected, rtol=1e-9, atol=1e-9)
    # the first k-1 rows hold the simulation
    np.testing.assert_allclose(pred[: k - 1], sim[: k - 1], rtol=1e-12)


@pytest.mark.parametrize("k", [20, 39, 40, 41, 42, 60, 78, 79, 80, 81, 500])
def test_horizon_near_and_beyond_the_record_matches_brute_force(data, k):
    # a short record (n = 40): horizons from n/2 to past 2n, where n < k < 2n once crashed
    y, u = data[0][:40], data[1][:40]
    mdl = _model()
    w = mdl.model_inputs(u)
    xs, _ = _loop_states(mdl, y, w)
    pred = mdl.predict(y, u, horizon=k)
    sim = mdl.predict(y, u, horizon=math.inf)
    assert pred.shape == (40, 2)
    for t in range(k - 1, 40):
        x = xs[t - k + 1].copy()
        for s in range(t - k + 1, t):
            x = mdl.Phi @ x + mdl.G @ w[s]
        np.testing.assert_allclose(pred[t], mdl.H @ x + mdl.A @ w[t] + mdl.output_offset,
                                   rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(pred[: k - 1], sim[: k - 1], rtol=1e-12)
    if k >= 40:  # no output k samples back on any row: the simulation, exactly
        np.testing.assert_array_equal(pred, sim)


def test_infinite_horizon_is_noise_free_simulation(data):
    _, u = data
    mdl = _model()
    w = mdl.model_inputs(u)
    x = np.zeros(3)
    out = []
    for t in range(u.shape[0]):
        out.append(mdl.H @ x + mdl.A @ w[t] + mdl.output_offset)
        x = mdl.Phi @ x + mdl.G @ w[t]
    np.testing.assert_allclose(mdl.predict(None, u, horizon=math.inf), out, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(mdl.simulate(u), out, rtol=1e-9, atol=1e-9)


def test_bad_horizon_rejected(data):
    y, u = data
    with pytest.raises(IdentificationError, match="horizon"):
        _model().predict(y, u, horizon=0)


@pytest.mark.parametrize("horizon", [True, 2.0, -1])
def test_horizon_must_be_an_int_not_a_bool_or_float(data, horizon):
    y, u = data
    with pytest.raises(IdentificationError, match="horizon must be an integer >= 1 or inf"):
        _model().predict(y, u, horizon=horizon)


def test_save_load_round_trip_is_exact(tmp_path):
    mdl = _model()
    path = mdl.save(tmp_path / "m.json")
    back = InnovationsModel.load(path)
    for name in ("Phi", "G", "H", "A", "K", "R", "term_offset", "term_scale", "output_offset"):
        np.testing.assert_array_equal(getattr(back, name), getattr(mdl, name))
    assert back.basis == mdl.basis
    assert back.input_delays == mdl.input_delays
    assert back.output_names == mdl.output_names
    assert back.sample_time == mdl.sample_time
    assert back.info == {"note": "test", "curve": [[1, 2.5]]}
    assert back.to_dict() == mdl.to_dict()
    assert not list(tmp_path.glob(".*.tmp"))


def test_load_errors_name_the_problem(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "other"}')
    with pytest.raises(ModelFileError, match="format"):
        InnovationsModel.load(bad)
    d = _model().to_dict()
    del d["K"]
    with pytest.raises(ModelFileError, match="missing field"):
        InnovationsModel.from_dict(d)
    d = _model().to_dict()
    d["R"] = [[1.0, 2.0], [2.0, 1.0]]
    with pytest.raises(ModelFileError, match="positive definite"):
        InnovationsModel.from_dict(d)


def test_to_statespace_matches_simulation(data):
    import control

    y, u = data
    mdl = _model()
    sys_ = mdl.to_statespace(include_noise=False)
    assert sys_.dt == 0.01
    w = mdl.model_inputs(u)
    resp = control.forced_response(sys_, U=w.T, X0=np.zeros(3))
    np.testing.assert_allclose(resp.outputs.T + mdl.output_offset, mdl.simulate(u),
                               rtol=1e-9, atol=1e-9)
    full = mdl.to_statespace()
    np.testing.assert_array_equal(full.B, np.hstack([mdl.G, mdl.K]))
    np.testing.assert_array_equal(full.D, np.hstack([mdl.A, np.eye(2)]))


def test_impulse_response_in_raw_units_with_delays():
    mdl = _model(p=1, with_a=False)
    h = mdl.impulse_response(12)
    for j, d in enumerate(mdl.input_delays):
        np.testing.assert_array_equal(h[: d + 1, 0, j], 0.0)
        for k in range(d + 1, 12):
            expected = (mdl.H @ np.linalg.matrix_power(mdl.Phi, k - d - 1) @ mdl.G[:, j]) / mdl.term_scale[j]
            assert h[k, 0, j] == pytest.approx(expected[0], rel=1e-12)


def test_noise_simulation_reproducible_and_has_innovation_covariance():
    mdl = _model()
    rng = np.random.default_rng(3)
    u = rng.standard_normal((40000, 2))
    y1 = mdl.simulate(u, noise=True, rng=7)
    y2 = mdl.simulate(u, noise=True, rng=7)
    np.testing.assert_array_equal(y1, y2)
    nu = mdl.innovations(y1, u)
    np.testing.assert_allclose(np.cov(nu.T), mdl.R, atol=0.02)
