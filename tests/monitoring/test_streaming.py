"""StreamingMonitor == batch monitor (to 1e-10), C kernel == Python oracle engine."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from identification import Basis, InnovationsModel
from monitoring import (
    MonitoringError,
    SingularInformationWarning,
    StreamingMonitor,
    input_bias,
    input_gain,
    monitor,
    output_bias,
    transform,
)
from systems import inputs, linear_model

FAULTS = [output_bias("y"), input_gain("b"), input_bias("a")]


def _data(model, n, seed):
    rng = np.random.default_rng(seed)
    u = inputs(n, rng)
    y = model.simulate(u, rng=rng, noise=True) + 0.05
    return y, u


def _rel(a, b):
    ok = np.isfinite(b)
    assert np.array_equal(np.isfinite(a), ok)
    return np.max(np.abs(a[ok] - b[ok]) / np.maximum(1.0, np.abs(b[ok])))


@pytest.mark.parametrize("engine", ["c", "python"])
@pytest.mark.parametrize("d", [1, 2, 3])
def test_streaming_equals_batch(engine, d):
    model = linear_model(quadratic=True, delays=(0, 2, 1, 3))
    y, u = _data(model, 700, seed=d)
    faults = FAULTS[:d]
    res = monitor(model, faults, y, u, window=50)
    sm = StreamingMonitor(model, faults, window=50, engine=engine)
    W = np.array([sm.update(y[t], u[t]) for t in range(y.shape[0])])
    assert _rel(W, res.W_U) < 1e-10
    assert sm.t == 700
    np.testing.assert_allclose(sm.U, res.U[-1], rtol=1e-10)
    np.testing.assert_allclose(sm.information, res.information[-1], rtol=1e-10)
    np.testing.assert_allclose(sm.score, res.score_obs[-1], rtol=1e-9, atol=1e-12)
    assert sm.W_window == pytest.approx(res.W_window[-1], rel=1e-9)


def test_update_many_equals_update_and_batch():
    model = linear_model(quadratic=True)
    y, u = _data(model, 900, seed=5)
    res = monitor(model, FAULTS[:2], y, u, window=40)
    a = StreamingMonitor(model, FAULTS[:2], window=40)
    out1 = a.update_many(y[:300], u[:300])
    out2 = a.update_many(y[300:], u[300:])
    W = np.concatenate([out1["W_U"], out2["W_U"]])
    Ww = np.concatenate([out1["W_window"], out2["W_window"]])
    assert _rel(W, res.W_U) < 1e-10
    assert _rel(Ww, res.W_window) < 1e-9
    s = np.concatenate([out1["score"], out2["score"]])
    np.testing.assert_allclose(s, res.score_obs, rtol=1e-9, atol=1e-12)


def test_python_engine_covers_user_transforms():
    model = linear_model(quadratic=True)
    y, u = _data(model, 300, seed=6)
    f = transform("a", lambda x, t: x + t, lambda x, t: np.ones_like(x),
                  lambda x, t: np.zeros_like(x), null_value=0.0, name="shift")
    res = monitor(model, [f, output_bias("y")], y, u)
    sm = StreamingMonitor(model, [f, output_bias("y")])
    assert sm.engine == "python"
    W = np.array([sm.update(y[t], u[t]) for t in range(300)])
    assert _rel(W, res.W_U) < 1e-10


def test_streaming_uses_the_compiled_engine():
    # The speed figure (>= 100,000 samples/s for the 7-state, 14-input model) is measured
    # by benchmarks/bench_monitoring.py, never timed here.  What guards it in the tests is
    # that the per-sample path runs in the C kernel (gcc is on every supported machine),
    # not in the Python oracle (~5,000 samples/s), and gives the same numbers.
    model = linear_model(quadratic=True)
    y, u = _data(model, 2000, seed=7)
    sm = StreamingMonitor(model, FAULTS[:2])
    assert sm.engine == "c"
    W = np.array([sm.update(y[t, 0], u[t]) for t in range(2000)])
    res = monitor(model, FAULTS[:2], y, u)
    assert _rel(W, res.W_U) < 1e-10


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), delays=st.lists(
    st.integers(0, 4), min_size=4, max_size=4), d=st.integers(1, 3))
def test_streaming_equals_batch_on_random_models(seed, n, delays, d):
    rng = np.random.default_rng(seed)
    basis = Basis.polynomial(["a", "b"], degree=2)
    phi = rng.standard_normal((n, n))
    phi *= 0.9 / max(1e-9, np.max(np.abs(np.linalg.eigvals(phi))))
    K = rng.standard_normal((n, 1)) * 0.3
    H = rng.standard_normal((1, n))
    # Keep the predictor stable (F = Phi - K H) by shrinking K if needed.
    while np.max(np.abs(np.linalg.eigvals(phi - K @ H))) >= 0.95:
        K *= 0.5
    model = InnovationsModel(
        Phi=phi, G=rng.standard_normal((n, 4)), H=H,
        A=np.where(np.array(delays) == 0, rng.standard_normal(4), 0.0)[None],
        K=K, R=np.array([[0.3]]), output_names=("y",), basis=basis,
        input_delays=tuple(delays), term_offset=rng.standard_normal(4),
        term_scale=1 + rng.random(4), output_offset=np.array([1.0]))
    u = 1 + 0.5 * rng.standard_normal((120, 2))
    y = model.simulate(u, rng=rng, noise=True)
    faults = FAULTS[:d]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularInformationWarning)
            res = monitor(model, faults, y, u, burn_in=5)
    except MonitoringError:
        return  # a random model whose information is singular: not a streaming question
    sm = StreamingMonitor(model, faults, burn_in=5)
    out = sm.update_many(y, u)
    # the two sum the same terms in another order: their difference is rounding amplified by the
    # condition number of I(t), which is huge for the first few samples of a 3-parameter test
    # (seed 1484: cond 2.6e9 at t = 7, difference 3.9e-8, the same before and after the
    # one-place-per-concept refactor); compare where I(t) is well conditioned
    well = np.linalg.cond(res.information) < 1e6
    assert np.array_equal(np.isfinite(out["W_U"]), np.isfinite(res.W_U))
    assert _rel(out["W_U"][well], res.W_U[well]) < 1e-9
