"""The moving-block bootstrap of ``benchmarks/simulation_fit_uncertainty.py`` (#13).

Oracles: the index blocks by construction; a whole-record block gives back the point figure;
the paired difference of a model with itself is zero on every resample; with white series
and blocks of one the bootstrap spread of a fit matches a Monte Carlo over fresh records.
"""

from __future__ import annotations

import numpy as np
import pytest
from benchmark_scripts import benchmark_module


@pytest.fixture(scope="module")
def script():
    with benchmark_module("simulation_fit_uncertainty") as module:
        yield module


def test_blocks_are_runs_of_consecutive_indices(script):
    idx = script.block_indices(103, 10, 50, np.random.default_rng(0))
    assert idx.shape == (50, 103)
    assert idx.min() >= 0 and idx.max() <= 102
    runs = idx[:, :100].reshape(50, 10, 10)
    assert np.all(np.diff(runs, axis=2) == 1)
    assert np.all(idx[:, 100:] - idx[:, 100:101] == np.arange(3))


def test_fit_columns_is_the_fit_percent(script):
    from identification import fit_percent

    rng = np.random.default_rng(1)
    y = rng.standard_normal((200, 3))
    y_hat = y + 0.3 * rng.standard_normal((200, 3))
    np.testing.assert_allclose(script.fit_percent_columns(y.T, (y - y_hat).T),
                               fit_percent(y, y_hat), rtol=1e-12)


def test_whole_record_block_and_self_difference(script):
    rng = np.random.default_rng(2)
    y = np.cumsum(rng.standard_normal(300))
    e_a, e_b = 0.5 * rng.standard_normal(300), rng.standard_normal(300)
    # one block of the record's length can only start at 0: every resample is the record
    d = script.fit_difference(y, e_a, e_b, 300, 20, rng)
    point = script.fit_percent_columns(y, e_a) - script.fit_percent_columns(y, e_b)
    np.testing.assert_allclose(d, point, rtol=1e-12)
    assert np.all(script.fit_difference(y, e_a, e_a, 7, 200, rng) == 0.0)


def test_bootstrap_spread_matches_a_monte_carlo_of_fresh_records(script):
    rng = np.random.default_rng(3)
    n = 400

    def record():
        return rng.standard_normal(n), 0.6 * rng.standard_normal(n), 0.8 * rng.standard_normal(n)

    mc = np.array([script.fit_percent_columns(y, a) - script.fit_percent_columns(y, b)
                   for y, a, b in (record() for _ in range(2000))])
    y, a, b = record()
    boot = script.fit_difference(y, a, b, 1, 4000, rng)
    assert 0.8 < boot.std() / mc.std() < 1.25, (boot.std(), mc.std())


def test_input_shift_in_identification_standard_deviations(script):
    u = np.concatenate([np.zeros((100, 2)) + [[1.0, 0.0]], np.zeros((50, 2)) + [[1.0, 3.0]]])
    u[:100] += np.array([[0.0, 1.0]]) * np.where(np.arange(100) % 2, 1.0, -1.0)[:, None]
    np.testing.assert_allclose(script.input_shift(u, 100), [0.0, 3.0])


def test_level_share_splits_the_error_into_its_mean_and_the_rest(script):
    assert script.level_share(np.full(50, 2.0)) == pytest.approx(1.0)
    e = np.where(np.arange(100) % 2, 1.0, -1.0)
    assert script.level_share(e) == pytest.approx(0.0)
    # mean 1, deviations +-1: |e|^2 / N = 2, the mean's part 1
    assert script.level_share(e + 1.0) == pytest.approx(0.5)
