"""Unknown onset: sliding-window statistic and window-limited GLR over the onset time.

Oracles: a brute-force double loop over (t, k) for the GLR and its maximiser;
seeded Monte Carlo for the per-time false-alarm bound of the Bonferroni
threshold ``chi2.isf(alpha / (L - m + 1), d)`` and the level of the window
statistic.
"""

from __future__ import annotations

import numpy as np
import scipy.stats

from monitoring import FaultModel, glr_statistic, input_gain, monitor, output_bias, quad_inv
from systems import inputs, linear_model


def test_glr_matches_brute_force():
    rng = np.random.default_rng(0)
    n, d, L, m = 400, 2, 30, 3
    s = rng.standard_normal((n, d))
    g = rng.standard_normal((n, d, 2))
    info = g @ g.transpose(0, 2, 1)  # rank 2 per sample: every segment non-singular
    stat, onset = glr_statistic(s, info, L, m)
    for t in range(n):
        best, arg = -np.inf, -1
        for k in range(max(0, t - L + 1), t - m + 2):
            w = quad_inv(s[k:t + 1].sum(0)[None], info[k:t + 1].sum(0)[None])[0]
            if w > best:
                best, arg = w, k
        if arg < 0:
            assert np.isnan(stat[t])
        else:
            assert abs(stat[t] - best) <= 1e-9 * max(1.0, best)
            assert onset[t] == arg


def test_window_statistic_by_hand():
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(1)
    u = inputs(300, rng)
    y = model.simulate(u, rng=rng, noise=True)
    res = monitor(model, [output_bias("y"), input_gain("b")], y, u, window=40)
    for t in (80, 150, 299):
        U = res.score_obs[t - 39:t + 1].sum(0)
        I = res.information_obs[t - 39:t + 1].sum(0)
        assert abs(res.W_window[t] - U @ np.linalg.solve(I, U)) < 1e-9 * res.W_window[t] + 1e-12


def test_fault_with_unknown_onset_is_detected_with_its_onset():
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(2)
    n, k0, b = 3000, 2000, 0.6
    u = inputs(n, rng)
    y = model.simulate(u, rng=rng, noise=True)
    y[k0:] += b
    res = monitor(model, [output_bias("y")], y, u, window=100, glr_window=100, alpha=0.001)
    g = res.glr_alarm
    assert g is not None and g.index is not None
    assert k0 <= g.index < k0 + 40
    assert abs(g.onset_index - k0) <= 10  # O(1 / delta_s) at the alarm
    w = res.window_alarm
    assert w is not None and k0 <= w.index < k0 + 60
    # The cumulative statistic from the start is slower: it carries 2000 fault-free samples.
    assert res.alarm.index is None or res.alarm.index > g.index


def test_bonferroni_threshold_bounds_the_false_alarm_probability():
    model = linear_model(quadratic=True)
    rng = np.random.default_rng(3)
    fm = FaultModel(model, [output_bias("y"), input_gain("b")])
    L, m, alpha, runs = 60, 5, 0.05, 600
    gthr = scipy.stats.chi2.isf(alpha / (L - m + 1), 2)
    wthr = scipy.stats.chi2.isf(alpha, 2)
    glr_hits = win_hits = 0
    for _ in range(runs):
        u = inputs(150, rng)
        y = model.simulate(u, rng=rng, noise=True)
        ev = fm.evaluate(y, u)
        s, info = ev.score_obs(), ev.information_obs("expected")
        stat, _ = glr_statistic(s, info, L, m)
        glr_hits += stat[-1] > gthr
        U, I = s[-L:].sum(0), info[-L:].sum(0)
        win_hits += U @ np.linalg.solve(I, U) > wthr
    se = np.sqrt(alpha * (1 - alpha) / runs)
    assert glr_hits / runs <= alpha + 3 * se      # Bonferroni: at most alpha per time t
    assert abs(win_hits / runs - alpha) < 3.5 * se  # window statistic: exactly chi2(2)
