"""Bad input: every mistake is a one-line MonitoringError naming the culprit, never a NaN."""

from __future__ import annotations

import numpy as np
import pytest

from monitoring import (
    FaultModel,
    MonitoringError,
    SingularInformationWarning,
    StreamingMonitor,
    detection_sample_size,
    input_gain,
    monitor,
    noncentrality,
    output_bias,
    parse_fault,
)
from systems import inputs, linear_model


@pytest.fixture()
def data():
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(0)
    u = inputs(200, rng)
    return model, model.simulate(u, rng=rng, noise=True), u


def test_fault_on_missing_channel(data):
    model, y, u = data
    with pytest.raises(MonitoringError, match="input 'fpw'.*lacks.*\\['a', 'b'\\]"):
        monitor(model, [input_gain("fpw")], y, u)
    with pytest.raises(MonitoringError, match="output 'afr'.*lacks"):
        FaultModel(model, [output_bias("afr")])
    with pytest.raises(MonitoringError, match="both act on channel 'b'"):
        FaultModel(model, [input_gain("b"), input_gain("b", name="other")])


def test_data_not_matching_the_model(data):
    model, y, u = data
    with pytest.raises(MonitoringError, match=r"u must have shape \(n_samples, 2\)"):
        monitor(model, [output_bias("y")], y, u[:, :1])
    with pytest.raises(MonitoringError, match="y has 199 samples but u has 200"):
        monitor(model, [output_bias("y")], y[:-1], u)
    with pytest.raises(MonitoringError, match="not more than burn_in"):
        monitor(model, [output_bias("y")], y[:20], u[:20])


def test_nan_in_data(data):
    model, y, u = data
    u = u.copy()
    u[50, 1] = np.nan
    with pytest.raises(MonitoringError, match=r"NaN or inf in channel\(s\) \['b'\]"):
        monitor(model, [output_bias("y")], y, u)
    y = y.copy()
    y[3] = np.inf
    with pytest.raises(MonitoringError, match="output data contain NaN"):
        monitor(model, [output_bias("y")], y, inputs(200, np.random.default_rng(1)))
    # Time stamps are data too: a NaN among them would make an alarm time NaN.
    t = np.arange(200) * 0.1
    t[35] = np.nan
    with pytest.raises(MonitoringError, match=r"time contains NaN or inf \(first at index 35\)"):
        monitor(model, [output_bias("y")], data[1], data[2], time=t)
    sm = StreamingMonitor(model, [output_bias("y")])
    with pytest.raises(MonitoringError, match="sample 0: NaN"):
        sm.update(np.nan, [1.0, 1.0])


def test_singular_information_names_the_fault(data):
    model, y, u = data
    u = u.copy()
    u[:, 1] = 0.0  # the gain on a channel that is identically zero is invisible
    with pytest.raises(MonitoringError, match="cannot see fault.*gain\\[b\\]:input_gain:b"):
        monitor(model, [output_bias("y"), input_gain("b")], y, u)


@pytest.mark.parametrize("engine", ["c", "python"])
def test_streaming_singular_information_warns_instead_of_silent_nan(data, engine):
    model, y, u = data
    u = u.copy()
    u[:, 1] = 0.0
    sm = StreamingMonitor(model, [output_bias("y"), input_gain("b")], engine=engine)
    with pytest.warns(SingularInformationWarning,
                      match=r"W_U is NaN.*cannot see.*gain\[b\]:input_gain:b"):
        W = [sm.update(y[t, 0], u[t]) for t in range(60)]
    assert np.isnan(W[-1])  # still not a number, but no longer silently so
    sm = StreamingMonitor(model, [output_bias("y"), input_gain("b")], engine=engine)
    with pytest.warns(SingularInformationWarning, match=r"gain\[b\]"):
        sm.update_many(y[:60], u[:60])


def test_options_and_theory_arguments(data):
    model, y, u = data
    with pytest.raises(MonitoringError, match="alpha"):
        monitor(model, [output_bias("y")], y, u, alpha=1.5)
    with pytest.raises(MonitoringError, match="information"):
        monitor(model, [output_bias("y")], y, u, information="opg")
    with pytest.raises(MonitoringError, match="window"):
        monitor(model, [output_bias("y")], y, u, window=0)
    with pytest.raises(MonitoringError, match="NAME:KIND:CHANNEL"):
        parse_fault("bias:afr")
    with pytest.raises(MonitoringError, match="kind must be one of"):
        parse_fault("x:scale:afr")
    with pytest.raises(MonitoringError, match="exactly one of alpha and threshold"):
        detection_sample_size(1.0)
    with pytest.raises(MonitoringError, match="delta_s must be positive"):
        detection_sample_size(0.0, alpha=0.01)
    with pytest.raises(MonitoringError, match=r"shape \(2, 2\)"):
        noncentrality([0.1, 0.2], 3.0)
    with pytest.raises(MonitoringError, match="initial_covariance"):
        FaultModel(model, [output_bias("y")], initial_covariance=np.eye(2))


def test_statistics_are_never_silently_nan(data):
    model, y, u = data
    res = monitor(model, [output_bias("y"), input_gain("b")], y, u, window=30, glr_window=20)
    # NaN only where the statistic is not yet defined: before the first used samples.
    first = np.flatnonzero(np.isfinite(res.W_U))[0]
    assert first <= res.burn_in + 1
    assert np.all(np.isfinite(res.W_U[first:]))
    assert np.all(np.isfinite(res.W_window[first + 1:]))
    assert np.isfinite(res.statistic) and np.isfinite(res.pvalue)


def test_nearly_singular_information_warns_and_singular_raises():
    from monitoring import SingularInformationWarning
    from monitoring import check_information

    faults = [output_bias("y"), input_gain("b")]
    near = np.array([[1.0, 1 - 1e-8], [1 - 1e-8, 1.0]]) * 50.0
    with pytest.warns(SingularInformationWarning, match="barely distinguishable"):
        check_information(near, faults)
    with pytest.raises(MonitoringError, match="not distinguishable"):
        check_information(np.ones((2, 2)), faults)
    check_information(np.array([[2.0, 0.5], [0.5, 1.0]]), faults)  # fine: no warning
