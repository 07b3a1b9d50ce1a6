"""Tests of the identification pipeline (identification/_identify.py).

Oracle: the known truth systems of tests/support/systems.py (order 7,
14 input channels, delays 0..12, open and closed loop): order, delays,
one-step prediction-error variance on fresh data against the true
predictor's, impulse-response (H2) error.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from identification import (Basis, DataError, IdentificationError, IdentificationWarning,
                            InnovationsModel, identify, make_basis)
from systems import (FEEDBACK_DELAYS, simulate_delayed_feedback,
                                         simulate_truth, truth_system)

NAMES = [f"u{j}" for j in range(1, 8)] + [f"u{j}sq" for j in range(1, 8)]
TRUE_DELAYS = [b + 1 for b in truth_system().input_delays]


def _h2_error(model, truth, n_lags=300):
    he, ht = model.impulse_response(n_lags), truth.impulse_response(n_lags)
    return np.linalg.norm(he - ht) / np.linalg.norm(ht)


@pytest.fixture(scope="module")
def open_loop():
    tc = simulate_truth(30000, rng=31)
    res = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays=TRUE_DELAYS)
    return tc, res


def test_truth_recovery_with_known_delays(open_loop):
    tc, res = open_loop
    assert res.order == 7
    assert res.model.input_delays == truth_system().input_delays
    assert res.delays == dict(zip(NAMES, TRUE_DELAYS))
    fresh = simulate_truth(30000, rng=131)
    burn = 300
    nu = res.model.innovations(fresh.y, fresh.u)[burn:]
    nu_true = tc.model.innovations(fresh.y, fresh.u)[burn:]
    assert nu.var() == pytest.approx(nu_true.var(), rel=0.02)
    assert _h2_error(res.model, tc.model) < 0.05
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(res.model.Phi)),
                               np.sort_complex(np.linalg.eigvals(tc.model.Phi)), atol=0.03)


def test_delays_not_removed_need_a_higher_order(open_loop):
    tc, res = open_loop
    res_none = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays="none")
    assert res_none.model.input_delays == (0,) * 14
    assert res_none.order > res.order + 4


def test_closed_loop_truth_recovery():
    tc = simulate_truth(30000, rng=32, feedback_gain=0.1)
    res = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays=TRUE_DELAYS)
    assert res.order == 7
    assert _h2_error(res.model, tc.model) < 0.05


def test_result_figures_summary_and_json(open_loop):
    _, res = open_loop
    assert [n for n, _ in res.criterion_curve] == list(range(1, len(res.criterion_curve) + 1))
    assert min(res.criterion_curve, key=lambda t: t[1])[0] == res.order
    assert res.selected_terms == tuple(NAMES)
    assert res.innovation_covariance.shape == (1, 1)
    np.testing.assert_array_equal(res.model.R, res.innovation_covariance)
    d = json.loads(json.dumps(res.to_json_dict()))
    assert d["order"] == 7 and d["past_lag"] == res.past_lag
    assert d["delays"]["u4"] == 13 and d["delay_blocks"]["u4"] == 12
    text = res.summary()
    assert "state order 7 (AIC)" in text and "u7sq" in text
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.order = 3  # type: ignore[misc]
    assert res.model.info["criterion_curve"][0][1] == pytest.approx(res.criterion_curve[0][1])


def test_mapping_input_equals_arrays(open_loop):
    tc, _ = open_loop
    n = 6000
    data = {"y": tc.y[:n, 0], **{c: tc.u[:n, j] for j, c in enumerate(NAMES)}}
    a = identify(data, output_names=["y"], input_names=NAMES, delays=TRUE_DELAYS, max_order=9)
    b = identify(tc.y[:n], tc.u[:n], output_names=["y"], input_names=NAMES, delays=TRUE_DELAYS,
                 max_order=9)
    np.testing.assert_array_equal(a.model.Phi, b.model.Phi)
    assert a.criterion_curve == b.criterion_curve


def test_two_outputs():
    base = truth_system(delays=(0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1))
    rng = np.random.default_rng(9)
    h2 = np.vstack([base.H, rng.standard_normal((1, 7))])
    k2 = np.hstack([base.K, 0.05 * rng.standard_normal((7, 1))])
    assert np.max(np.abs(np.linalg.eigvals(base.Phi - k2 @ h2))) < 0.95  # a true innovations form
    r2 = np.array([[0.25, 0.05], [0.05, 0.16]])
    mdl = dataclasses.replace(base, H=h2, K=k2, A=np.zeros((2, 14)), R=r2,
                              output_names=("afr", "torque"), output_offset=np.array([14.7, 100.0]))
    u = np.hstack([b := rng.choice([-1.0, 0.0, 1.0], size=(25000, 7)), b ** 2])
    y = mdl.simulate(u, noise=True, rng=10)
    res = identify(y, u, output_names=["afr", "torque"], input_names=NAMES,
                   delays=[d + 1 for d in mdl.input_delays], max_order=12)
    assert res.order == 7
    np.testing.assert_allclose(res.innovation_covariance, r2, rtol=0.05, atol=0.005)
    np.testing.assert_allclose(res.model.output_offset, y.mean(0))
    he, ht = res.model.impulse_response(100), mdl.impulse_response(100)
    assert np.linalg.norm(he - ht) / np.linalg.norm(ht) < 0.05


def _narx_with_a_square(n: int, n_inputs: int) -> tuple[np.ndarray, np.ndarray]:
    """y(t) = 0.7 y(t-1) + a(t-1) + 0.8 b(t-2)^2 + e(t); further inputs do not act."""
    rng = np.random.default_rng(12)
    u = rng.uniform(-1, 1, size=(n, n_inputs))
    y = np.zeros(n)
    e = 0.05 * rng.standard_normal(n)
    for t in range(2, n):
        y[t] = 0.7 * y[t - 1] + u[t - 1, 0] + 0.8 * u[t - 2, 1] ** 2 + e[t]
    return y, u


def test_auto_basis_selects_the_terms_that_act():
    y, u = _narx_with_a_square(20000, 2)
    res = identify(y, u, output_names=["y"], input_names=["a", "b"], basis="auto",
                   delays=[1, 1], max_order=6)
    assert "a" in res.selected_terms and "b^2" in res.selected_terms
    assert len(res.selected_terms) < 7
    assert res.subset is not None
    assert res.model.basis.names == res.selected_terms


def test_auto_basis_selection_budget_warns_when_spent():
    y, u = _narx_with_a_square(5000, 3)
    kw = dict(output_names=["y"], input_names=["a", "b", "c"], basis="auto", delays=[1, 1, 1],
              max_order=4)
    exact = identify(y, u, **kw)
    assert exact.subset.selection.search_complete
    with pytest.warns(IdentificationWarning, match=r"selection_budget=1\b.*not proven optimal"):
        cut = identify(y, u, selection_budget=1, **kw)
    assert not cut.subset.selection.search_complete
    assert cut.subset.selection.chosen_value >= exact.subset.selection.chosen_value - 1e-6


def test_make_basis_kinds():
    ch = ["a", "b"]
    assert make_basis("linear", ch).names == ("a", "b")
    assert make_basis("quadratic", ch).names == ("a", "b", "a^2", "b^2")
    assert make_basis("cubic", ch).names == ("a", "b", "a^2", "b^2", "a^3", "b^3")
    assert make_basis("cross", ch).names[-1] == "a*b"
    with pytest.raises(IdentificationError, match="basis must be one of"):
        make_basis("spline", ch)
    with pytest.raises(IdentificationError, match="differ from input_names"):
        make_basis(Basis.linear(["x"]), ch)


@pytest.mark.parametrize(("kwargs", "exc", "message"), [
    ({"u": np.zeros((14, 500))}, DataError, "channels first"),
    ({"criterion": "hqc"}, IdentificationError, "criterion"),
    ({"delays": [1, 2]}, IdentificationError, "must give 14 values"),
    ({"delays": "some"}, IdentificationError, "delays must be"),
    ({"max_order": 0}, IdentificationError, "max_order"),
    ({"alpha": 1.5}, IdentificationError, "alpha"),
    ({"basis": "spline"}, IdentificationError, "basis must be one of"),
])
def test_bad_arguments(kwargs, exc, message):
    rng = np.random.default_rng(0)
    args = {"u": rng.standard_normal((500, 14)), "output_names": ["y"], "input_names": NAMES,
            "delays": "none"}
    args.update(kwargs)
    with pytest.raises(exc, match=message):
        identify(rng.standard_normal((500, 1)), **args)


def test_bad_data():
    rng = np.random.default_rng(0)
    y, u = rng.standard_normal((500, 1)), rng.standard_normal((500, 2))
    u_nan = u.copy()
    u_nan[3, 1] = np.nan
    with pytest.raises(DataError, match=r"NaN or inf in channel\(s\) \['b'\]"):
        identify(y, u_nan, output_names=["y"], input_names=["a", "b"], delays="none")
    u_const = u.copy()
    u_const[:, 0] = 2.0
    with pytest.raises(DataError, match=r"\['a'\] are constant"):
        identify(y, u_const, output_names=["y"], input_names=["a", "b"], delays="none")
    with pytest.raises(DataError, match="has 400 samples but u has 500"):
        identify(y[:400], u, output_names=["y"], input_names=["a", "b"], delays="none")
    with pytest.raises(DataError, match=r"channel\(s\) \['c'\] not in the data"):
        identify({"y": y[:, 0], "a": u[:, 0]}, output_names=["y"], input_names=["a", "c"])
    # a record too short names what it has and what identification needs
    with pytest.raises(DataError, match=r"too few samples: 60 after removing delays of up to 0; "
                                        r"identification needs at least 100"):
        identify(y[:60], u[:60], output_names=["y"], input_names=["a", "b"], delays="none")


def test_saved_identified_model_round_trips(open_loop, tmp_path):
    _, res = open_loop
    back = InnovationsModel.load(res.model.save(tmp_path / "m.json"))
    np.testing.assert_array_equal(back.Phi, res.model.Phi)
    assert back.info["delays"] == res.delays


def test_delay_tests_find_every_delay_30k():
    tc = simulate_truth(30000, rng=33)
    res = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES)
    assert res.delays == dict(zip(NAMES, TRUE_DELAYS))
    assert res.model.input_delays == truth_system().input_delays
    assert res.order == 7
    assert res.delay_test is not None and len(res.delay_test.delays) == 14
    d = json.loads(json.dumps(res.to_json_dict(), allow_nan=False))
    # each delay is reported with its test statistics and p-values (issue #3, item 1)
    dt = d["delay_test"]
    assert dt["names"] == NAMES and dt["delays"] == TRUE_DELAYS
    assert dt["capped"] == [False] * 14 and dt["test"] == "lr"
    for j, tests in enumerate(res.delay_test.tests):
        assert dt["tests"][NAMES[j]] == [
            {"lag": t.lag, "statistic": t.statistic, "df": t.df, "pvalue": t.pvalue} for t in tests]
        assert dt["tests"][NAMES[j]][-1]["pvalue"] < dt["alpha"]
        assert dt["tests"][NAMES[j]][-1]["lag"] == TRUE_DELAYS[j]
    text = res.summary()
    assert "Delays by sequential LR tests" in text
    assert f"lag 13: stat={res.delay_test.tests[3][-1].statistic:.4g}" in text


@pytest.mark.slow
@pytest.mark.parametrize("feedback_gain", [0.0, 0.1])
def test_truth_recovery_117k_ten_seeds(feedback_gain):
    """The acceptance case: N = 117,230, delays by the LR tests, order by AIC, 10 seeds."""
    orders, h2, var_ratio = [], [], []
    fresh = simulate_truth(117230, rng=1000, feedback_gain=feedback_gain)
    for seed in range(10):
        tc = simulate_truth(117230, rng=seed, feedback_gain=feedback_gain)
        res = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES)
        assert res.delays == dict(zip(NAMES, TRUE_DELAYS)), f"seed {seed}"
        orders.append(res.order)
        h2.append(_h2_error(res.model, tc.model))
        nu = res.model.innovations(fresh.y, fresh.u)[500:]
        var_ratio.append(nu.var() / 0.25)
    assert sum(o == 7 for o in orders) >= 9, orders
    assert max(h2) < 0.05, h2
    assert max(abs(r - 1) for r in var_ratio) < 0.02, var_ratio


def test_collinear_terms_are_dropped_with_a_warning():
    from identification import IdentifiabilityWarning

    rng = np.random.default_rng(14)
    n = 8000
    u = np.column_stack([rng.choice([12.0, 13.5, 14.0], size=n), rng.uniform(-1, 1, n)])
    y = np.zeros(n)
    for t in range(1, n):
        y[t] = 0.5 * y[t - 1] + 0.3 * u[t - 1, 0] + u[t - 1, 1] ** 2 + 0.1 * rng.standard_normal()
    with pytest.warns(IdentifiabilityWarning, match=r"\['v\^3'\] are linear combinations"):
        res = identify(y, u, output_names=["y"], input_names=["v", "x"], basis="cubic",
                       delays="none", max_order=4)
    assert res.selected_terms == ("v", "x", "v^2", "x^2", "x^3")


def test_criterion_minimum_at_a_search_limit_is_flagged(open_loop):
    tc, res = open_loop
    assert not res.order_at_limit and not res.past_lag_at_limit
    assert "raise max_" not in res.summary()
    low = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays=TRUE_DELAYS,
                   max_order=3, max_past_lag=2)
    assert low.order == 3 and low.order_at_limit
    assert low.past_lag == 2 and low.past_lag_at_limit
    assert "raise max_order" in low.summary() and "raise max_past_lag" in low.summary()
    d = low.to_json_dict()
    assert d["order_at_limit"] is True and d["past_lag_at_limit"] is True
    given = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays=TRUE_DELAYS,
                     max_order=3, past_lag=2)
    assert not given.past_lag_at_limit


def test_default_past_covers_a_45_sample_delay_left_in():
    # the engine's fuel->UEGO delay reaches 35 samples at idle; with the delays
    # not removed the past must span it (the old default of 40 lags could not)
    rng = np.random.default_rng(45)
    n = 20000
    u = rng.standard_normal(n)
    e = 0.1 * rng.standard_normal(n)
    y = np.zeros(n)
    for t in range(45, n):
        y[t] = 0.5 * y[t - 1] + u[t - 45] + e[t]
    res = identify(y, u, output_names=["y"], input_names=["u"], delays="none", max_order=4)
    assert 45 <= res.past_lag < 60 and not res.past_lag_at_limit
    auto = identify(y, u, output_names=["y"], input_names=["u"], max_order=4, max_delay=50)
    assert auto.delays == {"u": 45}
    assert auto.order == 1


def test_user_given_delay_zero_estimates_the_direct_term():
    # y(t) = 0.8 a(t) + 0.5 b(t-1) + (AR(1) part) + e(t): a acts without delay, so the user
    # says delay 0 and the model must carry the feed-through A on a (A = 0 elsewhere)
    rng = np.random.default_rng(7)
    n = 20000
    a, b = rng.standard_normal(n), rng.standard_normal(n)
    e = 0.1 * rng.standard_normal(n)
    x = np.zeros(n)
    for t in range(1, n):
        x[t] = 0.7 * x[t - 1] + 0.5 * b[t - 1]
    y = x + 0.8 * a + e
    u = np.column_stack([a, b])
    res = identify(y, u, output_names=["y"], input_names=["a", "b"], delays=[0, 1], max_order=4)
    assert res.delays == {"a": 0, "b": 1}
    direct = res.model.A[0] / res.model.term_scale  # raw units
    assert direct[0] == pytest.approx(0.8, abs=0.01)
    assert direct[1] == 0.0
    assert res.model.impulse_response(1)[0, 0, 0] == pytest.approx(0.8, abs=0.01)
    nu = res.model.innovations(y, u)[100:]
    assert nu.var() == pytest.approx(0.01, rel=0.05)
    assert res.order == 1


@pytest.mark.parametrize("reference", [False, True])
def test_feedback_without_reference_leaves_the_open_loop_model_unidentified(reference):
    # Why the no-reference closed-loop case of issue #3 cannot meet the Markov-error target
    # (benchmarks/bench_identification.py, section 3): with u1(t) = -k y(t) and no excitation,
    # the model (Phi + k d H, G with g1 + d, H, K + k d) has the same predictor drive
    # G w + K y + d (u1 + k y) = G w + K y, hence the same innovations -- the same likelihood --
    # for every d, while its open-loop impulse response differs.  A reference r(t) in u1 breaks it.
    k = 0.1
    tc = simulate_truth(5000, rng=1, feedback_gain=k, reference=reference)
    true = tc.model
    d = 0.3 * np.linspace(-1.0, 1.0, true.n_states)
    g = np.array(true.G)
    g[:, 0] += d
    other = dataclasses.replace(true, Phi=true.Phi + k * np.outer(d, true.H[0]), G=g,
                                K=true.K + k * d[:, None])
    assert np.max(np.abs(np.linalg.eigvals(other.Phi - other.K @ other.H))) < 1
    nu_true, nu_other = true.innovations(tc.y, tc.u), other.innovations(tc.y, tc.u)
    h2 = _h2_error(other, true)
    assert h2 > 0.2
    if reference:
        assert np.linalg.norm(nu_other - nu_true) > 0.1 * np.linalg.norm(nu_true)
    else:
        assert np.max(np.abs(tc.u[:, 0])) < 3.0  # the actuator limit was never reached
        np.testing.assert_allclose(nu_other, nu_true, rtol=0, atol=1e-9 * np.abs(nu_true).max())


def test_collinear_channel_with_delay_tests_warns_and_is_left_out_of_them():
    # c = 2 a - b + 1 exactly: the term c is dropped with a warning naming it, and the delay
    # tests (default delays="auto") run on a and b alone instead of failing on collinear lags
    from identification import IdentifiabilityWarning

    rng = np.random.default_rng(1)
    n = 5000
    a, b = rng.standard_normal(n), rng.standard_normal(n)
    y = np.zeros(n)
    for t in range(3, n):
        y[t] = 0.5 * y[t - 1] + a[t - 3] + 0.5 * b[t - 1] + 0.1 * rng.standard_normal()
    u = np.column_stack([a, b, 2 * a - b + 1])
    with pytest.warns(IdentifiabilityWarning, match=r"\['c'\] are linear combinations"):
        res = identify(y, u, output_names=["y"], input_names=["a", "b", "c"], max_order=3)
    assert res.delay_test.names == ("a", "b")
    assert res.delays == {"a": 3, "b": 1, "c": 1}
    assert res.selected_terms == ("a", "b")
    assert res.order == 1


def test_input_fed_back_without_excitation_warns_naming_it():
    from identification import IdentifiabilityWarning

    tc = simulate_truth(30000, rng=1, feedback_gain=0.1, reference=False)
    with pytest.warns(IdentifiabilityWarning, match=r"input\(s\) \['u1'\] are \(nearly\) "
                      r"functions of the current and past outputs") as rec:
        identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays=TRUE_DELAYS,
                 max_order=8)
    assert len(rec) == 1
    # with a reference in u1 (test_closed_loop_truth_recovery, warnings are errors) nothing warns


# ------------------------------------------------ feedback without reference, delayed input
FB_DELAYS = [b + 1 for b in FEEDBACK_DELAYS]


def _fresh_variance_ratio(model, fresh):
    return model.innovations(fresh.y, fresh.u)[500:].var() / 0.25


@pytest.fixture(scope="module")
def delayed_feedback():
    # u1 = -0.07 y exactly (no reference, actuator limit never reached), u1 acting after 13
    # samples: the open-loop model is identifiable because the delay exceeds the order + 1
    tm = truth_system(delays=FEEDBACK_DELAYS)
    tc = simulate_truth(30000, rng=0, feedback_gain=0.07, reference=False, model=tm)
    assert np.max(np.abs(tc.u[:, 0])) < 3.0
    res = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES)  # warnings are errors
    return tm, tc, res


def test_feedback_without_reference_on_a_delayed_input_is_recovered(delayed_feedback):
    tm, tc, res = delayed_feedback
    assert res.refinement is not None and res.refinement.fed_back == ("u1",)
    assert res.delays == dict(zip(NAMES, FB_DELAYS))
    fd = res.refinement.delay_tests["u1"]
    assert fd.delay == 13 and fd.identifiable and fd.order == 7
    assert fd.tests[0].lag == 8  # lags 1..7 of u1 alias y's and are not tested
    assert all(t.pvalue > 0.01 / 19 for t in fd.tests[:-1]) and fd.tests[-1].pvalue < 0.01 / 19
    # the delay used is the maximum-likelihood one among the test's neighbours (past order + 1)
    cands = dict(res.refinement.delay_likelihood["u1"])
    assert sorted(cands) == [10, 11, 12, 13, 14] and min(cands, key=cands.get) == 13
    assert res.order == 7 and res.refinement.cva_order > 7
    assert res.model.input_delays[0] == 12
    assert _h2_error(res.model, tm) < 0.05
    fresh = simulate_truth(30000, rng=1000, feedback_gain=0.07, reference=False, model=tm)
    assert abs(_fresh_variance_ratio(res.model, fresh) - 1) < 0.02
    # the reported curve is the prediction-error one, its minimum the chosen order
    orders, values = zip(*res.criterion_curve)
    assert orders[0] == 1 and orders[int(np.argmin(values))] == 7
    text = res.summary()
    assert "Prediction-error refinement (fed-back input); CVA alone chose order" in text
    assert "u1: fed back without excitation; delay 13 from Wald tests at order 7" in text
    assert "delay by maximum likelihood among [10, 11, 12, 13, 14]: 13" in text
    d = json.loads(json.dumps(res.to_json_dict()))
    assert d["refinement"]["delay_tests"]["u1"]["delay"] == 13
    assert [c for c, _ in d["refinement"]["delay_likelihood"]["u1"]] == [10, 11, 12, 13, 14]
    assert d["order"] == 7 and d["refinement"]["cva_order"] == res.refinement.cva_order


def test_cva_alone_on_delayed_feedback_warns_and_is_biased(delayed_feedback):
    from identification import IdentifiabilityWarning

    tm, tc, res = delayed_feedback
    with pytest.warns(IdentifiabilityWarning, match=r"\['u1'\] are \(nearly\) functions"):
        plain = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, refine="none")
    assert plain.refinement is None
    assert plain.delays["u1"] == 1  # not testable by the ARX delay tests
    assert _h2_error(plain.model, tm) > 2 * _h2_error(res.model, tm)


def test_refine_option_is_checked():
    tc = simulate_truth(3000, rng=3)
    with pytest.raises(IdentificationError, match="refine must be 'auto', 'pem' or 'none'"):
        identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, refine="yes")
    y2 = np.hstack([tc.y, tc.y[::-1]])
    with pytest.raises(IdentificationError, match="refine='pem' needs one output"):
        identify(y2, tc.u, output_names=["y", "z"], input_names=NAMES, refine="pem",
                 delays=TRUE_DELAYS, max_order=3)


def test_refine_pem_on_open_loop_data_keeps_the_truth():
    tc = simulate_truth(20000, rng=5)
    fresh = simulate_truth(20000, rng=1005)
    cva_only = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays=TRUE_DELAYS)
    res = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays=TRUE_DELAYS,
                   refine="pem")
    assert res.refinement is not None and res.refinement.reason == "requested"
    assert res.order == 7
    # prediction-error fit at least as good as CVA's on fresh data, and close to the truth
    assert _fresh_variance_ratio(res.model, fresh) <= _fresh_variance_ratio(cva_only.model, fresh) + 1e-3
    assert _h2_error(res.model, tc.model) < 0.05


@pytest.mark.slow
def test_truth_recovery_feedback_without_reference_117k_ten_seeds():
    """Issue #3 acceptance, feedback without reference: u1 = -0.07 y, u1 delayed 13 samples."""
    tm = truth_system(delays=FEEDBACK_DELAYS)
    fresh = simulate_truth(117230, rng=1000, feedback_gain=0.07, reference=False, model=tm)
    orders, h2, var_ratio = [], [], []
    for seed in range(10):
        tc = simulate_truth(117230, rng=seed, feedback_gain=0.07, reference=False, model=tm)
        assert np.max(np.abs(tc.u[:, 0])) < 3.0, f"seed {seed}: the actuator limit was reached"
        res = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES)
        assert res.delays == dict(zip(NAMES, FB_DELAYS)), f"seed {seed}"
        orders.append(res.order)
        h2.append(_h2_error(res.model, tm))
        var_ratio.append(_fresh_variance_ratio(res.model, fresh))
    assert sum(o == 7 for o in orders) >= 9, orders
    assert max(h2) < 0.05, h2
    assert max(abs(r - 1) for r in var_ratio) < 0.02, var_ratio


def test_delayed_feedback_at_10k_the_delay_comes_from_the_likelihood():
    # at N = 10k u1's first coefficient is often not significant on its own (seed 100: lag 13
    # p = 0.03, lag 14 p = 5e-11): the test says 14, the likelihood of the structured fits 13
    tm = truth_system(delays=FEEDBACK_DELAYS)
    tc = simulate_truth(10000, rng=100, feedback_gain=0.07, reference=False, model=tm)
    res = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES)
    assert res.refinement.delay_tests["u1"].delay == 14
    assert res.delays == dict(zip(NAMES, FB_DELAYS))
    assert res.order == 7 and _h2_error(res.model, tm) < 0.05


def test_a_dropped_copy_of_a_fed_back_input_does_not_block_the_refinement():
    # u = -0.5 y acts after 6 samples; v = 0.4 y is an exact copy of -0.8 u: v's term is dropped
    # (one warning), and u is still refined (before: v's empty term group failed the delay test)
    from identification import IdentifiabilityWarning

    data = simulate_delayed_feedback(20000, rng=31)
    data["v"] = -0.8 * data["u"]
    with pytest.warns(IdentifiabilityWarning, match=r"\['v'\] are linear combinations") as rec:
        res = identify(data, output_names=["y"], input_names=["w", "u", "v"], max_order=4,
                       criterion="bic")
    assert len(rec) == 1
    assert res.refinement is not None and res.refinement.fed_back == ("u",)
    assert res.delays["u"] == 6 and res.order == 1


def test_delayed_feedback_with_the_delays_given(delayed_feedback):
    # the user gives every delay: no Wald tests, the prediction-error sweep alone
    tm, tc, _ = delayed_feedback
    res = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays=FB_DELAYS)
    assert res.refinement is not None and res.refinement.delay_tests == {}
    assert res.refinement.delay_sweep is None
    assert res.order == 7 and _h2_error(res.model, tm) < 0.05
