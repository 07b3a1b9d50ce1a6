"""Helpers of ``benchmarks/bench_simulation_fit.py`` (#13): the fitted-state score, replicates.

Oracles: a record that is the model's own free response plus its zero-state simulation scores
100 % once the initial state is fitted, and less from a zero state; a replicate's outputs
replace the identification part only (the expected start-up transient that the probe's
``transient`` variant uses is ``identification._output_error.startup_transient``, tested in
``test_simulation_past_lag.py``).
"""

from __future__ import annotations

import numpy as np
import pytest
from benchmark_scripts import benchmark_module


@pytest.fixture(scope="module")
def bench():
    with benchmark_module("bench_simulation_fit") as module:
        yield module


def test_fitted_state_recovers_a_record_that_does_not_start_at_rest(bench):
    rng = np.random.default_rng(0)
    a = np.array([[0.95, 0.2], [-0.2, 0.95]])
    b = rng.standard_normal((2, 2))
    c = rng.standard_normal((3, 2))
    d = np.zeros((3, 2))
    u = rng.standard_normal((300, 2))
    y_sim = bench.zero_state_simulation(a, b, c, d, u)
    x0 = np.array([4.0, -3.0])
    free = np.array([c @ np.linalg.matrix_power(a, t) @ x0 for t in range(300)])
    y = y_sim + free
    from identification import fit_percent

    zero_state = fit_percent(y, y_sim)
    assert np.all(zero_state < 99.0)
    np.testing.assert_allclose(bench._fitted_state_fit(a, c, y, y_sim), 100.0, atol=1e-6)


def test_a_replicate_replaces_the_identification_outputs_only(bench):
    if not bench.DAISY.is_dir():
        pytest.skip("the shared DaISy data (../shared/data/daisy) are not present")
    u, y, nt = bench.load("powerplant")
    rep = np.arange(nt * y.shape[1], dtype=float).reshape(nt, -1)
    u2, y2, nt2 = bench.load("powerplant", rep)
    assert nt2 == nt
    np.testing.assert_array_equal(u2, u)
    np.testing.assert_array_equal(y2[:nt], rep)
    np.testing.assert_array_equal(y2[nt:], y[nt:])
    with pytest.raises(ValueError, match=r"y_train must have shape \(133, 3\) for powerplant"):
        bench.load("powerplant", rep[:-1])


def test_one_output_of_a_set(bench):
    """``outputs`` keeps those columns of y (simulation_fit_single_output.py's problems)."""
    if not bench.DAISY.is_dir():
        pytest.skip("the shared DaISy data (../shared/data/daisy) are not present")
    u, y, nt = bench.load("powerplant")
    u1, y1, nt1 = bench.load("powerplant", outputs=[2])
    assert nt1 == nt and y1.shape == (y.shape[0], 1)
    np.testing.assert_array_equal(u1, u)
    np.testing.assert_array_equal(y1[:, 0], y[:, 2])
    rep = np.ones((nt, 1))
    np.testing.assert_array_equal(bench.load("powerplant", rep, outputs=[0])[1][:nt], rep)
    with pytest.raises(ValueError, match=r"outputs must be indices in 0..2 for powerplant"):
        bench.load("powerplant", outputs=[3])
    with pytest.raises(ValueError, match=r"y_train must have shape \(133, 1\)"):
        bench.load("powerplant", np.ones((nt, 3)), outputs=[0])


def test_figures_are_written_whole_or_not_at_all(bench, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bench, "ROOT", tmp_path)
    out = tmp_path / "table.out.txt"
    out.write_text("old\n")
    bench.write_figures(out, ["a", "b"], complete=False)
    assert out.read_text() == "old\n"
    assert "partial run: table.out.txt not rewritten" in capsys.readouterr().out
    bench.write_figures(out, ["a", "b"], complete=True)
    assert out.read_text() == "a\nb\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.out.txt"]  # no temporary left


@pytest.mark.slow
def test_structure_probe_runs_on_replicates(bench, monkeypatch, capsys):
    """``simulation_structure_probe.py --replicates`` keeps running (it broke once unnoticed)."""
    missing = bench.missing_for_peers()
    if missing:
        pytest.skip(missing)
    monkeypatch.setattr("sys.argv", ["simulation_structure_probe.py", "--variants", "today",
                                     "--replicates", "1"])
    with benchmark_module("simulation_structure_probe") as probe:
        assert probe.main() == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("today"))
    assert row.count("|") == 4 and "nan" not in row, row
    assert "partial run" in out   # one variant: the replicates table is left as it was


@pytest.mark.slow
def test_structure_probe_runs_on_one_output_replicates(bench, monkeypatch, capsys):
    """``--single-output --replicates``: every output of a replicate identified alone."""
    missing = bench.missing_for_peers()
    if missing:
        pytest.skip(missing)
    monkeypatch.setattr("sys.argv", ["simulation_structure_probe.py", "--single-output",
                                     "--variants", "today,transient", "--replicates", "1"])
    with benchmark_module("simulation_structure_probe") as probe:
        assert probe.main() == 0
    out = capsys.readouterr().out
    assert "--single-output --replicates 1" in out
    for variant in ("today", "transient"):
        row = next(line for line in out.splitlines() if line.startswith(variant))
        assert row.count("|") == 4 and "nan" not in row, row
        assert len(row.split("|")[2].split()) == 6, row   # glassfurnace's six outputs
    assert "paired with 'today': " in out and " of 1 replicates" in out
    assert "partial run" in out


def test_paired_counts_of_two_variants_on_the_same_replicates():
    with benchmark_module("simulation_structure_probe") as probe:
        line = probe.paired_counts(np.array([12, 9, 9, 7]), np.array([10, 9, 11, 9]), "today")
    # differences +2, 0, -2, -2: mean -0.5, s.d. sqrt(((2.5)^2 + 0.5^2 + 2 (1.5)^2) / 3)
    sd = np.sqrt((2.5 ** 2 + 0.5 ** 2 + 2 * 1.5 ** 2) / 3)
    assert line.strip() == (f"paired with 'today': ahead on 1, level on 1, behind on 2 of 4 "
                            f"replicates; difference mean -0.50 (s.d. {sd:.2f}), range -2 to +2")


def test_rule_splits_never_validate_on_identification_data():
    with benchmark_module("simulation_rule_splits") as script:
        for n in (200, 1000, 9600):
            cuts = script.splits(n)
            assert len(cuts) == 2 * len(script.FRACTIONS)
            for s in cuts:
                train = set(range(n)[s.train])
                valid = set(range(n)[s.valid])
                assert not train & valid, (n, s.label)
                assert len(valid) == int(script.VALIDATE * n)
                assert len(train) >= int(min(script.FRACTIONS) * n)
            # half the splits identify on the start, half on the end of the record
            assert sum(s.train.start == 0 for s in cuts) == len(script.FRACTIONS)
            assert sum(s.train.stop == n for s in cuts) == len(script.FRACTIONS)
            bench_cut = script.benchmark_split(n)
            assert (bench_cut.train.stop, bench_cut.valid.start) == (2 * n // 3, 2 * n // 3)


def test_rule_splits_summary_counts_and_sign_test():
    from scipy.stats import binomtest

    with benchmark_module("simulation_rule_splits") as script:
        assert script.at_or_above(np.array([1.04, 2.0, -3.06]), np.array([1.0, 2.06, -3.1])) == 2
        line = script.paired_summary(np.array([3, 2, 2, 1, 0]), np.array([3, 3, 4, 0, 2]),
                                     np.array([10.0, 20.0, 30.0]), np.array([10.04, 25.0, 29.0]))
    p = binomtest(3, 4).pvalue  # (b) ahead on 3 splits, behind on 1, level on 1
    assert line == (f"(b) counts more on 3, as many on 1, fewer on 1 of 5 splits (sign test p "
                    f"{p:.2f}); its fit is above (a)'s on 1, level on 1, below on 1 outputs")


def _two_output_record(n_samples: int = 3000):
    """A stable two-output, two-input ARX record (white inputs, small noise)."""
    rng = np.random.default_rng(5)
    u = rng.standard_normal((n_samples, 2))
    y = np.zeros((n_samples, 2))
    for t in range(2, n_samples):
        y[t, 0] = 0.6 * y[t - 1, 0] - 0.2 * y[t - 2, 0] + u[t - 1, 0] + 0.3 * u[t - 2, 1]
        y[t, 1] = 0.5 * y[t - 1, 1] + 0.4 * y[t - 1, 0] + 0.8 * u[t - 1, 1]
    return y + 0.05 * rng.standard_normal(y.shape), u


def _info_under_rules(script, rules, y: np.ndarray, u: np.ndarray) -> dict:
    """``model.info`` of ``identify(focus="simulation")`` on ``(y, u)`` under each rule."""
    import warnings

    from identification import identify

    info = {}
    for rule in rules:
        with script.rule_in_force(rule), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify(y, u, output_names=[f"y{i + 1}" for i in range(y.shape[1])],
                           input_names=["u1", "u2"], basis="linear", delays="auto",
                           focus="simulation")
        info[rule] = res.model.info
    return info


def test_rule_splits_rules_set_the_criterion_and_the_search():
    y, u = _two_output_record()
    with benchmark_module("simulation_rule_splits") as script:
        info = _info_under_rules(script, script.RULES, y, u)
        with pytest.raises(ValueError, match="rule must be one of"):
            with script.rule_in_force("d"):
                pass
    assert info["a"]["simulation_rule"] == "effective samples"
    assert "past_lag_search" not in info["a"] or not info["a"]["past_lag_search"]
    assert info["b"]["simulation_rule"] == info["c"]["simulation_rule"] == "fresh record"
    assert len(info["b"]["past_lag_search"]) > 1  # ARX AIC's lag and its halvings
    assert len(info["c"]["past_lag_search"]) == 1  # several outputs: that lag only
    assert info["c"]["past_lag_search"][0][0] == info["b"]["past_lag_search"][0][0]


def test_rule_splits_one_output_rules():
    y, u = _two_output_record()
    with benchmark_module("simulation_rule_splits") as script:
        info = _info_under_rules(script, script.ONE_OUTPUT_RULES, y[:, [0]], u)
    assert info["a"]["simulation_rule"] == info["f"]["simulation_rule"] == "fresh record"
    assert len(info["a"]["past_lag_search"]) > 1  # today's one-output rule searches
    assert len(info["f"]["past_lag_search"]) == 1
    assert info["e"]["simulation_rule"] == "effective samples"
    assert not info["e"].get("past_lag_search")
