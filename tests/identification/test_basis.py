"""Tests of the nonlinear input basis (identification/_basis.py).

Oracles: hand-computed values, central finite differences of the terms along
a parameter path for the chain-rule derivatives (Table II of the paper).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from identification import Basis, FunctionTerm, IdentificationError, MonomialTerm


def test_polynomial_term_order_and_values():
    b = Basis.polynomial(["TPS", "fpw", "rpm"], degree=3, cross=True)
    assert b.names == ("TPS", "fpw", "rpm", "TPS^2", "fpw^2", "rpm^2", "TPS^3", "fpw^3",
                       "rpm^3", "TPS*fpw", "TPS*rpm", "fpw*rpm")
    u = np.array([[2.0, 3.0, 5.0]])
    np.testing.assert_array_equal(
        b.evaluate(u), [[2, 3, 5, 4, 9, 25, 8, 27, 125, 6, 10, 15]])


def test_from_names_parses_and_canonicalises():
    b = Basis.from_names(["a", "b"], ["b*a", "a^2*b", "b"])
    assert b.names == ("a*b", "a^2*b", "b")
    assert b.terms[1] == MonomialTerm((("a", 2), ("b", 1)))
    assert b.terms[1].degree == 3


@pytest.mark.parametrize("name, fragment", [
    ("c", "unknown channel 'c'"),
    ("a^x", "'a\\^x': an exponent must be a number"),
    ("a**2", r"'a\*\*2': unexpected '\*'"),
])
def test_from_names_rejects_bad_names(name, fragment):
    with pytest.raises(IdentificationError, match=fragment):
        Basis.from_names(["a", "b"], [name])


def test_duplicate_terms_and_channels_rejected():
    with pytest.raises(IdentificationError, match="repeated"):
        Basis.from_names(["a"], ["a", "a^1"])
    with pytest.raises(IdentificationError, match="distinct"):
        Basis.linear(["a", "a"])


def test_evaluate_checks_shape():
    b = Basis.linear(["a", "b"])
    with pytest.raises(IdentificationError, match=r"shape \(n_samples, 2\).*got \(2, 5\)"):
        b.evaluate(np.zeros((2, 5)))


def test_table_ii_gain_derivatives():
    """Paper Table II: d/dgamma (gamma fpw)^2 = 2 gamma fpw^2, second derivative 2 fpw^2."""
    b = Basis.from_names(["fpw"], ["fpw", "fpw^2"])
    fpw = np.array([1.5, 2.0, 4.0])
    gamma = 0.8
    u = (gamma * fpw)[:, None]
    du = fpw[:, None, None]          # d(gamma fpw)/dgamma = fpw
    dT, d2T = b.derivatives(u, du)
    np.testing.assert_allclose(dT[:, 0, 0], fpw)
    np.testing.assert_allclose(dT[:, 0, 1], 2 * gamma * fpw ** 2)
    np.testing.assert_allclose(d2T[:, 0, 0, 0], 0.0)
    np.testing.assert_allclose(d2T[:, 0, 0, 1], 2 * fpw ** 2)


def _path(u, du, d2u, theta):
    return (u + np.einsum("a,nac->nc", theta, du)
            + 0.5 * np.einsum("a,b,nabc->nc", theta, theta, d2u))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_derivatives_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    b = Basis.from_names(["a", "b", "c"], ["a", "a^2", "a*b", "b^3*c", "c^2", "a*b*c"])
    n, d = 6, 2
    u = rng.uniform(0.5, 2.0, size=(n, 3))
    du = rng.normal(size=(n, d, 3))
    d2u = rng.normal(size=(n, d, d, 3))
    d2u = 0.5 * (d2u + d2u.transpose(0, 2, 1, 3))
    dT, d2T = b.derivatives(u, du, d2u)
    h = 1e-4
    scale = np.abs(b.evaluate(u)).max() + 1.0
    for i in range(d):
        e = np.zeros(d)
        e[i] = h
        fd = (b.evaluate(_path(u, du, d2u, e)) - b.evaluate(_path(u, du, d2u, -e))) / (2 * h)
        np.testing.assert_allclose(dT[:, i], fd, atol=1e-6 * scale * 10)
        for j in range(d):
            f = np.zeros(d)
            f[j] = h
            fd2 = (b.evaluate(_path(u, du, d2u, e + f)) - b.evaluate(_path(u, du, d2u, e - f))
                   - b.evaluate(_path(u, du, d2u, -e + f))
                   + b.evaluate(_path(u, du, d2u, -e - f))) / (4 * h * h)
            np.testing.assert_allclose(d2T[:, i, j], fd2, atol=1e-4 * scale * 10)


def test_untouched_terms_have_zero_derivative():
    b = Basis.polynomial(["a", "b"], degree=2)
    u = np.ones((4, 2))
    du = np.zeros((4, 1, 2))
    du[:, 0, 0] = 1.0               # only channel a depends on the parameter
    dT, d2T = b.derivatives(u, du)
    assert np.all(dT[:, 0, [1, 3]] == 0.0)
    np.testing.assert_allclose(dT[:, 0, [0, 2]], [[1.0, 2.0]] * 4)
    np.testing.assert_allclose(d2T[:, 0, 0, 2], 2.0)


def test_function_term_chain_rule_and_serialisation_refused():
    term = FunctionTerm(
        name="exp(a)", channels=("a",), func=lambda x: np.exp(x[:, 0]),
        grad=lambda x: np.exp(x), hess=lambda x: np.exp(x)[:, :, None])
    b = Basis(("a", "b"), (MonomialTerm((("b", 1),)), term))
    u = np.array([[0.0, 2.0], [1.0, 3.0]])
    np.testing.assert_allclose(b.evaluate(u), [[2.0, 1.0], [3.0, np.e]])
    du = np.zeros((2, 1, 2))
    du[:, 0, 0] = 2.0
    dT, d2T = b.derivatives(u, du)
    np.testing.assert_allclose(dT[:, 0, 1], 2.0 * np.exp(u[:, 0]))
    np.testing.assert_allclose(d2T[:, 0, 0, 1], 4.0 * np.exp(u[:, 0]))
    with pytest.raises(IdentificationError, match=r"exp\(a\).*cannot be saved"):
        b.to_dict()


def test_dict_round_trip():
    b = Basis.polynomial(["x", "y"], degree=2, cross=True)
    assert Basis.from_dict(b.to_dict()) == b
