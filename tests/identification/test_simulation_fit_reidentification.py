"""The sieve bootstrap of ``benchmarks/simulation_fit_reidentification.py`` (#13).

Oracles: the lagged design by construction; the companion radius of ARs with known roots;
a known ARX recovered by the sieve; the sieve run on its own residuals gives back the record
exactly; the sieve refitted on a long replicate gives back the sieve (the bootstrap world's
truth); the bootstrap spread of an estimate matches a Monte Carlo over fresh records of the
true system.
"""

from __future__ import annotations

import numpy as np
import pytest
from benchmark_scripts import benchmark_module


#: A stable 2-output, 1-input ARX(2): y(t) = A1 y(t-1) + A2 y(t-2) + B0 u(t) + B1 u(t-1) + e(t)
A1 = np.array([[0.6, 0.2], [-0.1, 0.5]])
A2 = np.array([[-0.2, 0.0], [0.05, -0.1]])
B0 = np.array([[0.0], [0.4]])
B1 = np.array([[1.0], [0.3]])
NOISE_SD = np.array([0.3, 0.2])


@pytest.fixture(scope="module")
def script():
    with benchmark_module("simulation_fit_reidentification") as module:
        yield module


def true_record(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    u = rng.standard_normal((n, 1))
    e = rng.standard_normal((n, 2)) * NOISE_SD
    y = np.zeros((n, 2))
    for t in range(2, n):
        y[t] = A1 @ y[t - 1] + A2 @ y[t - 2] + B0 @ u[t] + B1 @ u[t - 1] + e[t]
    return y, u


def test_lagged_design_rows_by_construction(script):
    y = np.arange(20.0).reshape(10, 2)
    u = 100 + np.arange(10.0).reshape(10, 1)
    x = script.lagged_design(y, u, 2)
    assert x.shape == (8, 2 * 2 + 3 * 1 + 1)
    t = 5  # row t - k
    np.testing.assert_array_equal(x[t - 2], np.r_[y[t - 1], y[t - 2], u[t], u[t - 1], u[t - 2],
                                                  1.0])


def test_companion_radius_of_known_roots(script):
    assert script.companion_radius(np.array([[[0.5]]])) == pytest.approx(0.5)
    # y(t) = 1.5 y(t-1) - 0.56 y(t-2): roots 0.8 and 0.7
    assert script.companion_radius(np.array([[[1.5]], [[-0.56]]])) == pytest.approx(0.8)
    # two decoupled outputs, roots 0.9 and -0.3
    ar = np.array([[[0.9, 0.0], [0.0, -0.3]]])
    assert script.companion_radius(ar) == pytest.approx(0.9)


def test_sieve_recovers_a_known_arx(script):
    y, u = true_record(6000, np.random.default_rng(3))
    sieve = script.fit_sieve(y, u, max_lag=8)
    assert sieve.lag >= 2
    np.testing.assert_allclose(sieve.ar[0], A1, atol=0.03)
    np.testing.assert_allclose(sieve.ar[1], A2, atol=0.03)
    np.testing.assert_allclose(sieve.exo[0], B0, atol=0.03)
    np.testing.assert_allclose(sieve.exo[1], B1, atol=0.03)
    np.testing.assert_allclose(sieve.residuals.std(axis=0), NOISE_SD, rtol=0.05)
    # AIC chose among the lags it tried: the chosen one is the least finite value
    finite = {k: v for k, v in sieve.aic.items() if np.isfinite(v)}
    assert min(finite, key=finite.get) == sieve.lag


def test_sieve_on_its_own_residuals_gives_back_the_record(script):
    y, u = true_record(500, np.random.default_rng(4))
    sieve = script.fit_sieve(y, u, max_lag=5)
    again = script.sieve_outputs(sieve, y[: sieve.lag], u, sieve.residuals[None])
    np.testing.assert_allclose(again[0], y, atol=1e-9)


def test_replicates_are_reproducible_and_refit_to_the_sieve(script):
    y, u = true_record(3000, np.random.default_rng(5))
    sieve = script.fit_sieve(y, u, max_lag=4)
    reps = script.replicate_records(sieve, y, u, 3, np.random.default_rng(11))
    assert reps.shape == (3, *y.shape)
    np.testing.assert_array_equal(reps, script.replicate_records(sieve, y, u, 3,
                                                                 np.random.default_rng(11)))
    assert not np.allclose(reps[0], reps[1])
    np.testing.assert_array_equal(reps[:, : sieve.lag], np.broadcast_to(y[: sieve.lag],
                                                                       (3, sieve.lag, 2)))
    # in the bootstrap world the sieve is the truth: refitted at its lag, it comes back
    refit = script.fit_sieve(reps[0], u, max_lag=sieve.lag)
    k = min(refit.lag, sieve.lag)
    np.testing.assert_allclose(refit.ar[:k], sieve.ar[:k], atol=0.06)
    np.testing.assert_allclose(refit.exo[:k + 1], sieve.exo[:k + 1], atol=0.06)


def test_bootstrap_spread_matches_fresh_records(script):
    """The sieve bootstrap's s.d. of an estimate against a Monte Carlo of the true system."""
    def estimate(y: np.ndarray, u: np.ndarray) -> float:
        # least-squares B1[0, 0] of the correct ARX(2) (the input's effect at lag 1)
        x = script.lagged_design(y, u, 2)
        return float(np.linalg.lstsq(x, y[2:], rcond=None)[0][5, 0])

    rng = np.random.default_rng(6)
    fresh = [estimate(*true_record(400, rng)) for _ in range(300)]
    y, u = true_record(400, np.random.default_rng(7))
    sieve = script.fit_sieve(y, u, max_lag=6)
    reps = script.replicate_records(sieve, y, u, 300, np.random.default_rng(8))
    boot = [estimate(r, u) for r in reps]
    ratio = np.std(boot) / np.std(fresh)
    assert 0.8 < ratio < 1.25


def test_an_unstable_or_short_record_is_refused(script):
    rng = np.random.default_rng(9)
    u = rng.standard_normal((8, 1))
    with pytest.raises(ValueError, match="no sieve lag"):
        script.fit_sieve(np.cumsum(rng.standard_normal((8, 2)), axis=0), u)
    # an exploding record: every lag's AR part is unstable
    n = 400
    y = np.zeros((n, 1))
    y[0] = 1.0
    for t in range(1, n):
        y[t] = 1.02 * y[t - 1] + 0.01 * rng.standard_normal()
    with pytest.raises(ValueError, match="stable AR part"):
        script.fit_sieve(y, rng.standard_normal((n, 1)), max_lag=3)


def test_at_or_above_the_others_to_a_tenth(script):
    nan = np.nan
    fits = {"a": np.array([[50.04, 10.0, nan, 5.0]]),
            "b": np.array([[50.0, 20.0, 1.0, nan]]),
            "c": np.array([[49.0, 30.0, 2.0, nan]])}
    # 50.04 rounds to 50.0 (a tie passes); a failed candidate never passes; others all failed
    np.testing.assert_array_equal(script.at_or_above_the_others(fits, "a"),
                                  [[True, False, False, True]])
    np.testing.assert_array_equal(script.at_or_above_the_others(fits, "c"),
                                  [[False, True, True, False]])
    np.testing.assert_array_equal(script.at_or_above_the_others({"a": fits["a"]}, "a"),
                                  [[True, True, False, True]])


@pytest.mark.slow
def test_replicate_validation_fits_spread_as_fresh_records_do(script):
    """The benchmark's statistic end to end: enginebench's validation fit on sieve replicates
    of one identification record against a Monte Carlo over fresh records of the truth.

    The bootstrap world is the sieve fitted to one record, so its spread varies from record
    to record (interquartile ratios 0.7-1.3 over four records, measured); pooled over four
    records it matches the Monte Carlo's, and the medians agree.
    """
    import math
    import warnings

    from identification import fit_percent, identify

    def validation_fit(y: np.ndarray, u: np.ndarray) -> np.ndarray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = identify(y, u, output_names=["a", "b"], input_names=["u"],
                             basis="linear", delays="auto", focus="simulation").model
        return fit_percent(yv, model.predict(yv, uv, horizon=math.inf))

    yv, uv = true_record(300, np.random.default_rng(99))
    rng = np.random.default_rng(10)
    fresh = np.array([validation_fit(*true_record(400, rng)) for _ in range(120)])
    boot = []
    for seed in range(4):
        y, u = true_record(400, np.random.default_rng(50 + seed))
        sieve = script.fit_sieve(y, u, max_lag=6)
        reps = script.replicate_records(sieve, y, u, 30, np.random.default_rng(70 + seed))
        boot += [validation_fit(r, u) for r in reps]
    boot = np.array(boot)

    def iqr(a: np.ndarray) -> np.ndarray:
        return np.subtract(*np.percentile(a, [75, 25], axis=0))

    ratio = iqr(boot) / iqr(fresh)
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio
    np.testing.assert_allclose(np.median(boot, axis=0), np.median(fresh, axis=0), atol=1.0)
