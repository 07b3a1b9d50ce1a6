"""Alarm episodes, onset assessment, NoFault calibration, block calibration test, start-up length.

Oracles: a per-sample loop for the episodes, hand-worked cases for the onset and the thresholds,
``scipy.stats.chi2`` (Kolmogorov-Smirnov over seeded replications) for the block test, powers
of the predictor matrix for the start-up length.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.stats

from identification import InnovationsModel
from monitoring import (
    PAPER_BURN_IN,
    MonitoringError,
    alarm_episodes,
    assess_onset,
    block_calibration_test,
    calibrate,
    input_gain,
    monitor,
    output_bias,
    startup_samples,
)
from systems import inputs, linear_model


def _episodes_by_loop(stat, thr):
    """(start, end, peak) of each run of stat > thr, one sample at a time."""
    runs, cur = [], None
    for t, v in enumerate(stat):
        if v > thr:  # NaN compares False
            if cur is None:
                cur = [t, t, t]
            cur[1] = t
            if v > stat[cur[2]]:
                cur[2] = t
        elif cur is not None:
            runs.append(tuple(cur))
            cur = None
    if cur is not None:
        runs.append(tuple(cur))
    return runs


@pytest.mark.parametrize("seed", range(5))
def test_alarm_episodes_match_a_sample_loop(seed):
    rng = np.random.default_rng(seed)
    stat = np.cumsum(rng.standard_normal(3000))
    stat[rng.integers(0, 3000, 40)] = np.nan
    t = 0.5 + 0.01 * np.arange(3000)
    eps = alarm_episodes("cumulative", stat, 2.0, t)
    assert [(e.start_index, e.end_index, e.peak_index) for e in eps] == \
        _episodes_by_loop(stat, 2.0)
    assert eps, "the random walk should cross 2 somewhere"
    for e in eps:
        assert e.start_time == t[e.start_index] and e.end_time == t[e.end_index]
        assert e.peak_value == stat[e.peak_index] > 2.0
        assert e.n_samples == e.end_index - e.start_index + 1


def test_alarm_episodes_at_the_edges_and_none():
    t = np.arange(6.0)
    eps = alarm_episodes("w", np.array([5.0, 1, 1, 4, 6, 7]), 3.0, t)
    assert [(e.start_index, e.end_index, e.peak_index) for e in eps] == [(0, 0, 0), (3, 5, 5)]
    assert alarm_episodes("w", np.full(6, np.nan), 3.0, t) == ()
    assert alarm_episodes("w", np.zeros(6), 3.0, t) == ()


def test_assess_onset_delay_and_false_alarms():
    t = 10.0 + 0.1 * np.arange(100)
    stat = np.zeros(100)
    stat[5:8] = 9.0      # before the onset: a false alarm
    stat[60:] = 9.0      # after it
    a = assess_onset("cumulative", stat, 5.0, t, onset_time=15.0)  # sample 50
    assert a.onset_index == 50 and a.detection_index == 60
    assert a.delay_samples == 10 and a.delay_seconds == pytest.approx(1.0)
    assert [e.start_index for e in a.false_alarms] == [5]
    assert a.detected and "delay 10 samples" in a.summary()
    json.dumps(a.to_json_dict(), allow_nan=False)
    none = assess_onset("cumulative", stat, 5.0, t, onset_time=None)
    assert none.onset_index is None and len(none.false_alarms) == 2
    missed = assess_onset("cumulative", stat, 50.0, t, onset_time=15.0)
    assert not missed.detected and missed.delay_samples is None and missed.false_alarms == ()
    with pytest.raises(MonitoringError, match="after the record's last sample"):
        assess_onset("cumulative", stat, 5.0, t, onset_time=100.0)


def test_block_calibration_test_is_chi2_under_h0():
    """Per-sample scores s_t ~ N(0, I_t) exactly: sum of block W_b ~ chi2(B d), p uniform."""
    rng = np.random.default_rng(11)
    n, d, reps = 4000, 2, 200
    pvals = np.empty(reps)
    for r in range(reps):
        a = rng.standard_normal((n, d, d)) * 0.5
        info = a @ a.transpose(0, 2, 1) + 0.1 * np.eye(d)
        s = np.einsum("tij,tj->ti", np.linalg.cholesky(info), rng.standard_normal((n, d)))
        used = np.ones(n, bool)
        used[:29] = False
        res = block_calibration_test(s, info, used)
        assert res.n_blocks == 20 and res.df == 40 and res.first_index == 29
        pvals[r] = res.pvalue
    assert scipy.stats.kstest(pvals, "uniform").pvalue > 1e-3
    # a drift (mismodelling) of the scores is caught
    s_drift = s + 0.2 * np.sqrt(np.einsum("taa->ta", info))
    assert block_calibration_test(s_drift, info, used).pvalue < 1e-6


def test_block_calibration_test_stops_at_the_onset_and_needs_two_blocks():
    n = 1000
    s, info = np.zeros((n, 1)), np.ones((n, 1, 1))
    used = np.ones(n, bool)
    res = block_calibration_test(s, info, used, stop=500)
    assert res.stop_index <= 500 and res.n_blocks == 5 and res.block_length == 100
    assert block_calibration_test(s, info, used, stop=150) is None


def _record(model, n, seed, bias=0.0, onset=None):
    rng = np.random.default_rng(seed)
    u = inputs(n, rng)
    y = model.simulate(u, rng=rng, noise=True)
    if bias:
        y = y.copy()
        y[onset:, 0] += bias
    return y, u


def test_true_system_is_calibrated_and_a_mismodelled_one_is_not():
    model = linear_model(quadratic=True)
    faults = [output_bias("y", name="bias"), input_gain("b", name="gain")]
    y, u = _record(model, 6000, 1)
    res = monitor(model, faults, y, u)
    check = res.calibration_test()
    assert check.pvalue > 1e-3 and check.df == 40
    wrong = InnovationsModel.from_dict({**model.to_dict(), "G": (1.3 * model.G).tolist()})
    assert monitor(wrong, faults, y, u).calibration_test().pvalue < 1e-6


def test_calibrate_thresholds_are_factor_times_the_nofault_maximum():
    model = linear_model(quadratic=True)
    faults = [output_bias("y", name="bias"), input_gain("b", name="gain")]
    y0, u0 = _record(model, 5000, 2)
    nofault = monitor(model, faults, y0, u0, window=300, glr_window=100, robust=True)
    cal = calibrate(nofault, 2.5, source="nofault.csv")
    assert set(cal.thresholds) == {"cumulative", "window", "glr", "robust"}
    for name, values, level in nofault.statistic_paths():
        mx = np.nanmax(values)
        assert cal.maxima[name] == mx
        assert cal.thresholds[name] == max(2.5 * mx, level)
        assert cal.chi2_thresholds[name] == level
    json.dumps(cal.to_json_dict(), allow_nan=False)
    assert "nofault.csv" in cal.summary()
    # used on a record with a bias from sample 2500: no alarm before, detection after
    y1, u1 = _record(model, 5000, 3, bias=0.6, onset=2500)
    res = monitor(model, faults, y1, u1, window=300, glr_window=100, robust=True,
                  thresholds=cal.thresholds)
    assert res.threshold_source == "given" and res.threshold == cal.thresholds["cumulative"]
    assert res.thresholds_in_use() == dict(cal.thresholds)
    assert res.chi2_threshold == pytest.approx(scipy.stats.chi2.isf(0.01, 2))
    onset_time = 2500 * model.sample_time
    for a in res.assess(onset_time):
        assert a.onset_index == 2500
        assert a.detected, a.statistic
        assert a.detection_index >= 2500
    for bad, words in [(0.0, "positive"), (math.inf, "positive"), ("2", "positive")]:
        with pytest.raises(MonitoringError, match=words):
            calibrate(nofault, bad)


def test_monitor_threshold_validation():
    model = linear_model()
    faults = [output_bias("y")]
    y, u = _record(model, 500, 4)
    with pytest.raises(MonitoringError, match="unknown statistic 'cusum'"):
        monitor(model, faults, y, u, thresholds={"cusum": 3.0})
    with pytest.raises(MonitoringError, match="'window' threshold was given but"):
        monitor(model, faults, y, u, thresholds={"window": 3.0})
    with pytest.raises(MonitoringError, match="positive number"):
        monitor(model, faults, y, u, thresholds={"cumulative": -1.0})
    res = monitor(model, faults, y, u, thresholds={"cumulative": 1e9})
    assert res.alarm.index is None and res.episodes() == ()
    json.dumps(res.to_json_dict(), allow_nan=False)


def test_startup_samples_is_the_decay_of_the_predictor():
    model = linear_model()
    F = model.Phi - model.K @ model.H
    rho = np.max(np.abs(np.linalg.eigvals(F)))
    n = startup_samples(model, tolerance=1e-6, minimum=0)
    k = n - model.max_delay
    assert rho ** k <= 1e-6 < rho ** (k - 1)
    # the initial-state error really has decayed: ||F^k x0|| relative, x0 along the slowest mode
    w, v = np.linalg.eig(F)
    x0 = v[:, np.argmax(np.abs(w))]
    assert np.linalg.norm(np.linalg.matrix_power(F, k) @ x0) <= 1.01e-6 * np.linalg.norm(x0)
    assert startup_samples(model) == max(PAPER_BURN_IN, n)
    assert monitor(model, [output_bias("y")], *_record(model, 500, 5)).burn_in == \
        startup_samples(model)
    unstable = InnovationsModel.from_dict({**model.to_dict(), "K": np.zeros((3, 1)).tolist(),
                                           "Phi": (1.8 * model.Phi).tolist()})
    with pytest.raises(MonitoringError, match="unstable"):
        startup_samples(unstable)
