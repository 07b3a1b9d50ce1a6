"""Tests of leaps-and-bounds group subset selection (identification/_leaps.py).

Oracles: brute-force enumeration with ``numpy.linalg.lstsq`` on the raw
columns (:func:`best_subsets_brute_force`), and ``leaps::regsubsets`` in R
(results/make_leaps_fixture.R, provenance in results/README.md).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from identification import (
    DataError,
    IdentificationError,
    best_subsets_brute_force,
    leaps_and_bounds,
)

RESULTS = Path(__file__).parent / "results"


def _problem(seed: int, n_groups: int, *, p: int = 1, n: int = 150):
    rng = np.random.default_rng(seed)
    q = rng.integers(1, 4, size=n_groups)
    labels = [f"g{g:02d}" for g in range(n_groups) for _ in range(q[g])]
    common = rng.standard_normal((n, 1))
    X = rng.standard_normal((n, len(labels))) + 0.6 * common
    active = rng.random(n_groups) < 0.35
    beta = np.concatenate([rng.standard_normal((q[g], p)) * (0.4 if active[g] else 0.0)
                           for g in range(n_groups)])
    y = X @ beta + rng.standard_normal((n, p))
    return X, (y[:, 0] if p == 1 else y), labels


def _assert_same(a, b, rtol=1e-10):
    assert a.sizes == b.sizes
    assert a.subsets == b.subsets
    for ra, rb in zip(a.rss, b.rss):
        np.testing.assert_allclose(ra, rb, rtol=rtol)
    assert a.chosen == b.chosen


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("criterion", ["aic", "bic", None])
def test_equals_brute_force(seed, criterion):
    X, y, labels = _problem(seed, 7 + seed)
    kw = dict(forced=["g00"], criterion=criterion, nbest=2)
    a = leaps_and_bounds(X, y, labels, **kw)
    b = best_subsets_brute_force(X, y, labels, **kw)
    _assert_same(a, b)
    assert a.table_exact and b.table_exact
    assert b.n_evaluated == b.n_total == 2 ** (6 + seed)


@pytest.mark.parametrize("seed", range(3))
def test_equals_brute_force_multi_output(seed):
    X, y, labels = _problem(100 + seed, 10, p=3)
    a = leaps_and_bounds(X, y, labels, criterion="aic")
    b = best_subsets_brute_force(X, y, labels, criterion="aic")
    _assert_same(a, b)


def test_equals_brute_force_15_groups_and_prunes():
    X, y, labels = _problem(7, 15, n=120)
    a = leaps_and_bounds(X, y, labels, criterion="bic")
    b = best_subsets_brute_force(X, y, labels, criterion="bic")
    _assert_same(a, b)
    assert a.n_total == 2 ** 15
    assert a.n_evaluated < a.n_total / 4  # the bounds do prune


@pytest.mark.parametrize("criterion", ["aic", "bic"])
def test_evaluation_budget_stops_the_search_and_says_so(criterion):
    X, y, labels = _problem(3, 14)
    exact = best_subsets_brute_force(X, y, labels, criterion=criterion)
    full = leaps_and_bounds(X, y, labels, criterion=criterion, max_evaluations=10**7)
    assert full.search_complete and full.table_exact
    _assert_same(full, exact)
    cut = leaps_and_bounds(X, y, labels, criterion=criterion, max_evaluations=20)
    assert not cut.search_complete and not cut.table_exact
    assert "not proven optimal" in cut.summary()
    # it stops at the first node past the budget: at most one node's children more
    assert 20 <= cut.n_evaluated < 20 + 14
    # the choice is a subset that was met, so never better than the optimum
    assert cut.chosen_value >= exact.chosen_value - 1e-9
    with pytest.raises(IdentificationError, match="max_evaluations must be >= 1"):
        leaps_and_bounds(X, y, labels, criterion=criterion, max_evaluations=0)


def test_max_size_and_criterion_only_search():
    X, y, labels = _problem(11, 12)
    a = leaps_and_bounds(X, y, labels, max_size=4, criterion="aic")
    b = best_subsets_brute_force(X, y, labels, max_size=4, criterion="aic")
    _assert_same(a, b)
    assert a.sizes == (0, 1, 2, 3, 4)
    c = leaps_and_bounds(X, y, labels, criterion="aic", table=False)
    d = best_subsets_brute_force(X, y, labels, criterion="aic")
    assert c.chosen == d.chosen and not c.table_exact
    assert c.chosen_value == pytest.approx(d.chosen_value, rel=1e-12)
    assert c.n_evaluated <= leaps_and_bounds(X, y, labels, criterion="aic").n_evaluated


def test_criterion_value_by_hand():
    """AIC = n ln(RSS/n) + 2k, k = intercept + columns; ties to -2 llf + 2M."""
    rng = np.random.default_rng(3)
    n = 80
    X = rng.standard_normal((n, 3))
    y = 1.0 + 2.0 * X[:, 0] + rng.standard_normal(n)
    r = leaps_and_bounds(X, y, ["a", "b", "c"], criterion="aic")
    idx = [ord(c) - ord("a") for c in r.chosen]
    Z = np.column_stack([np.ones(n), X[:, idx]])
    e = y - Z @ np.linalg.lstsq(Z, y, rcond=None)[0]
    rss = float(e @ e)
    k = Z.shape[1]
    assert r.chosen_rss == pytest.approx(rss, rel=1e-12)
    assert r.chosen_value == pytest.approx(n * math.log(rss / n) + 2 * k, rel=1e-12)
    llf = -n / 2 * (math.log(2 * math.pi) + math.log(rss / n) + 1)
    gaussian_aic = -2 * llf + 2 * (k + 1)
    assert gaussian_aic - r.chosen_value == pytest.approx(n * (math.log(2 * math.pi) + 1) + 2)


def test_matches_r_regsubsets():
    with open(RESULTS / "leaps_data.csv") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], np.array([[float(v) for v in r] for r in rows[1:]])
    y, X = data[:, 0], data[:, 1:]
    names = header[1:]
    r = leaps_and_bounds(X, y, names, criterion=None)
    with open(RESULTS / "leaps_regsubsets.csv") as fh:
        ref = list(csv.DictReader(fh))
    assert len(ref) == 13
    for row in ref:
        s = int(row["size"])
        want = tuple(v for v in row["subset"].split(";") if v)
        assert r.best(s) == want, s
        assert r.rss[s][0] == pytest.approx(float(row["rss"]), rel=1e-9)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), col=st.integers(0, 9),
       scale=st.floats(1e-3, 1e3, allow_nan=False))
def test_rescaling_a_column_changes_nothing(seed, col, scale):
    X, y, labels = _problem(seed, 8)
    col = col % X.shape[1]
    a = leaps_and_bounds(X, y, labels, criterion="aic")
    X2 = X.copy()
    X2[:, col] *= scale
    b = leaps_and_bounds(X2, y, labels, criterion="aic")
    _assert_same(a, b, rtol=1e-8)


def test_summary_and_validation():
    X, y, labels = _problem(1, 5)
    r = leaps_and_bounds(X, y, labels, criterion="bic")
    text = r.summary()
    assert "BIC choice" in text and f"of {2 ** 5} subsets" in text
    with pytest.raises(DataError, match="one label per column"):
        leaps_and_bounds(X, y, labels[:-1])
    with pytest.raises(DataError, match="NaN or inf"):
        X2 = X.copy()
        X2[3, 1] = np.nan
        leaps_and_bounds(X2, y, labels)
    with pytest.raises(IdentificationError, match="criterion"):
        leaps_and_bounds(X, y, labels, criterion="hqc")
    with pytest.raises(IdentificationError, match="not among the groups"):
        leaps_and_bounds(X, y, labels, forced=["nope"])
    with pytest.raises(IdentificationError, match="collinear"):
        X3 = np.column_stack([X, X[:, 0] + X[:, 1]])
        leaps_and_bounds(X3, y, labels + ["dup"])
