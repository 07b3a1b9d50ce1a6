"""Focus "simulation" with one output: the fresh-record criterion and the past-lag search (#13).

Oracles: the start-up transient against its defining sum, built term by term, and against a
Monte Carlo mean over random starts of a long record; the fresh-record criterion written out; the
past lag the search keeps against a recomputation by hand over every candidate lag (CVA,
order selection and refit run one by one); several outputs and a given past lag never
search, and keep the effective-samples form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from systems import simulate_truth

from identification import identify, lti_states
from identification._output_error import startup_transient


def _stable_system(rng: np.random.Generator, n: int = 3, p: int = 2):
    phi = np.diag([0.9, -0.6, 0.3])[:n, :n] + 0.05 * rng.standard_normal((n, n))
    return phi, rng.standard_normal((p, n)), rng.standard_normal((n, 2))


def test_startup_transient_is_its_sum_term_by_term():
    rng = np.random.default_rng(1)
    phi, h, g = _stable_system(rng)
    w = rng.standard_normal((400, 2))
    states = lti_states(phi, w @ g.T)
    half = states[200:]
    p_cov = half.T @ half / half.shape[0]
    horizon = 37
    want = np.zeros((2, 2))
    power = np.eye(3)
    for _ in range(horizon):
        want += h @ power @ p_cov @ power.T @ h.T
        power = phi @ power
    np.testing.assert_allclose(startup_transient(phi, h, states, horizon), want, rtol=1e-10,
                               atol=1e-12)
    # no states: nothing to start up
    assert np.array_equal(startup_transient(np.zeros((0, 0)), np.zeros((2, 0)),
                                            np.zeros((400, 0)), horizon), np.zeros((2, 2)))


def test_startup_transient_is_the_mean_start_up_error_of_a_fresh_record():
    """Monte Carlo over random starts of a long record: simulating from a zero state at ``t0``
    is off by ``H Phi^t x(t0)``, and its summed outer product over the horizon averages to
    ``startup_transient``."""
    from identification._output_error import zero_state_simulation

    rng = np.random.default_rng(3)
    phi = np.array([[0.9, 0.3, 0.0], [-0.3, 0.9, 0.0], [0.0, 0.0, -0.7]])
    g = rng.standard_normal((3, 2))
    h = rng.standard_normal((2, 3))
    a = np.zeros((2, 2))
    w = rng.standard_normal((60_000, 2))
    horizon = 10
    energy = startup_transient(phi, h, lti_states(phi, w @ g.T), horizon)
    whole = zero_state_simulation(phi, g, h, a, w)
    starts = rng.integers(1_000, w.shape[0] - horizon, size=3_000)
    mc = np.zeros((2, 2))
    for t0 in starts:
        err = whole[t0:t0 + horizon] - zero_state_simulation(phi, g, h, a, w[t0:t0 + horizon])
        mc += err.T @ err / starts.size
    # 3000 starts, relative to the diagonal: 0.001 apart here; without the truncation at the
    # horizon (the sum to infinity) 0.5 apart
    scale = np.sqrt(np.outer(np.diag(mc), np.diag(mc)))
    np.testing.assert_allclose(energy / scale, mc / scale, atol=0.03)
    assert np.all(np.linalg.eigvalsh(energy) > 0)


def test_fresh_record_criterion_is_written_out():
    from identification._pipeline import simulation_criterion

    rng = np.random.default_rng(3)
    err = np.cumsum(rng.standard_normal((500, 2)), axis=0) * 0.1 + rng.standard_normal((500, 2))
    startup = np.array([[40.0, 5.0], [5.0, 20.0]])
    cov = err.T @ err / 500 + startup / 500
    _, ld = np.linalg.slogdet(cov)
    assert simulation_criterion(err, 7, startup=startup) == pytest.approx(500 * ld + 2 * 7,
                                                                          rel=1e-12)
    assert simulation_criterion(err, 7, "bic", startup=startup) == pytest.approx(
        500 * ld + math.log(500) * 7, rel=1e-12)
    # a zero transient is the plain criterion with every sample counted (tau = 1)
    plain = 500 * np.linalg.slogdet(err.T @ err / 500)[1] + 2 * 7
    assert simulation_criterion(err, 7, startup=np.zeros((2, 2))) == pytest.approx(plain)
    singular = np.zeros((500, 2))
    assert simulation_criterion(singular, 7, startup=np.zeros((2, 2))) == math.inf


def test_halved_past_lags():
    from identification._pipeline import halved_past_lags

    assert halved_past_lags(28) == (28, 14, 7, 4, 2, 1)
    assert halved_past_lags(25) == (25, 13, 7, 4, 2, 1)
    assert halved_past_lags(2) == (2, 1)
    assert halved_past_lags(1) == (1,)


def _one_output_case():
    case = simulate_truth(4000, rng=21)
    return case, [f"u{j}" for j in range(case.u.shape[1])]


def test_one_output_keeps_the_past_lag_of_least_criterion_by_hand():
    """The kept lag is the minimum over ARX AIC's lag and its halvings, recomputed step by step."""
    from identification._data import read_channels
    from identification._order import select_order
    from identification._pipeline import (FRESH_RECORD, advance_terms, canonical_variates,
                                          choose_delays, choose_estimate, detect_fed_back_inputs,
                                          expand_basis, halved_past_lags, refit_for_simulation,
                                          select_terms)
    from identification._settings import IdentifySettings

    case, names = _one_output_case()
    res = identify(case.y, case.u, output_names=["y"], input_names=names, focus="simulation",
                   delays=[1] * len(names))
    info = res.model.info
    assert info["simulation_rule"] == FRESH_RECORD
    searched = info["past_lag_search"]
    # by hand, the same steps
    settings = IdentifySettings(output_names=("y",), input_names=tuple(names), criterion="aic",
                                max_order=30, past_lag=None, alpha=0.01, sample_time=1.0,
                                max_delay=None, narx_lags=8, max_past_lag=60,
                                correction="predictor", selection_budget=None, refine="auto",
                                focus="simulation")
    data = read_channels(case.y, case.u, settings.output_names, settings.input_names)
    terms = expand_basis(data, "linear")
    feedback = detect_fed_back_inputs(data, terms, settings)
    chan = choose_delays([1] * len(names), data, terms, feedback, settings)
    advanced = advance_terms(terms, chan, data)
    selection = select_terms(terms, advanced, data, settings)
    arx_lag = canonical_variates(advanced, selection, settings).past_lag
    by_hand = {}
    for lag in halved_past_lags(arx_lag):
        cv = canonical_variates(advanced, selection, settings, past_lag=lag)
        orders = select_order(cv, advanced.y, selection.w, max_order=30)
        chosen = refit_for_simulation(choose_estimate(orders, None, chan, advanced), advanced,
                                      selection, cv, orders, rule=FRESH_RECORD)
        by_hand[lag] = (chosen.simulation_criterion, chosen.order)
    assert [lag for lag, _ in searched] == list(halved_past_lags(arx_lag))
    for lag, value in searched:
        assert value == pytest.approx(by_hand[lag][0], rel=1e-9)
    kept = min(by_hand, key=lambda lag: by_hand[lag][0])
    assert res.past_lag == kept
    assert res.order == by_hand[kept][1]
    # the summary says what was searched
    line = next(t for t in res.summary().splitlines() if t.startswith("focus simulation:"))
    assert "fresh record" in line and f"past lag {kept} of " in line


def test_a_given_past_lag_and_several_outputs_do_not_search():
    from identification._pipeline import EFFECTIVE_SAMPLES, FRESH_RECORD

    case, names = _one_output_case()
    given = identify(case.y, case.u, output_names=["y"], input_names=names, focus="simulation",
                     delays=[1] * len(names), past_lag=6)
    assert given.past_lag == 6
    assert given.model.info["simulation_rule"] == FRESH_RECORD
    assert "past_lag_search" not in given.model.info
    rng = np.random.default_rng(22)
    two = np.column_stack([case.y[:, 0], 0.5 * case.y[:, 0] + rng.standard_normal(len(case.y))])
    several = identify(two, case.u, output_names=["y", "z"], input_names=names,
                       focus="simulation", delays=[1] * len(names))
    assert several.model.info["simulation_rule"] == EFFECTIVE_SAMPLES
    assert "past_lag_search" not in several.model.info
    line = next(t for t in several.summary().splitlines() if t.startswith("focus simulation:"))
    assert "effective samples" in line and "past lag" not in line
