"""Basis terms written as expressions (``maf/fpw``, ``log(maf)``; identification/_expression.py):
the column equals the hand-computed one, the derivatives the monitor's chain rule needs equal
the hand-derived ones and finite differences, a malformed term is a one-line error naming it,
models with such terms save, load, identify and monitor (the same numbers as the monomial
written as an expression)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from identification import Basis, IdentificationError, InnovationsModel, identify
from identification._expression import parse_expression
from monitoring import monitor, parse_fault

from systems import inputs, linear_model

CH = ("maf", "fpw", "rpm")


@pytest.fixture(scope="module")
def u() -> np.ndarray:
    rng = np.random.default_rng(7)
    return np.column_stack([rng.uniform(5, 40, 500), rng.uniform(2, 9, 500),
                            rng.uniform(700, 5000, 500)])


@pytest.mark.parametrize("text,column", [
    ("maf/fpw", lambda m, f, r: m / f),
    ("log(maf) - log(fpw)", lambda m, f, r: np.log(m) - np.log(f)),
    ("1/rpm", lambda m, f, r: 1.0 / r),
    ("rpm^-1", lambda m, f, r: r ** -1.0),
    ("sqrt(maf)*rpm", lambda m, f, r: np.sqrt(m) * r),
    ("exp(fpw/10) - 2.5e-1*fpw^2", lambda m, f, r: np.exp(f / 10) - 0.25 * f ** 2),
    ("-(maf + fpw)*(maf - fpw)/rpm", lambda m, f, r: -(m + f) * (m - f) / r),
    ("120/rpm + 0.5*maf^0.5", lambda m, f, r: 120 / r + 0.5 * m ** 0.5),
])
def test_the_column_is_the_hand_computed_one(u: np.ndarray, text: str, column) -> None:
    b = Basis.from_names(CH, [text])
    np.testing.assert_allclose(b.evaluate(u)[:, 0], column(*u.T), rtol=1e-14)
    assert b.names == ("".join(text.split()),)


def test_monomials_stay_monomials() -> None:
    b = Basis.from_names(CH, ["fpw", "fpw^2", "maf*rpm", "maf/fpw"])
    kinds = [type(t).__name__ for t in b.terms]
    assert kinds == ["MonomialTerm", "MonomialTerm", "MonomialTerm", "ExpressionTerm"]
    assert b.terms[3].channels == ("maf", "fpw")  # in the basis's channel order


def test_chain_rule_of_an_input_gain_through_a_ratio(u: np.ndarray) -> None:
    """``maf / (gamma fpw)`` at gamma = 1: first derivative ``-maf/fpw``, second
    ``2 maf/fpw`` (hand-derived), as the monitor's input_gain fault needs."""
    b = Basis.from_names(CH, ["maf/fpw", "log(fpw)*rpm"])
    du = np.zeros((u.shape[0], 1, 3))
    du[:, 0, 1] = u[:, 1]  # d fpw / d gamma = fpw
    dT, d2T = b.derivatives(u, du)
    m, f, r = u.T
    np.testing.assert_allclose(dT[:, 0, 0], -m / f, rtol=1e-13)
    np.testing.assert_allclose(d2T[:, 0, 0, 0], 2 * m / f, rtol=1e-13)
    np.testing.assert_allclose(dT[:, 0, 1], r, rtol=1e-13)           # d/dg log(g f) r = r
    np.testing.assert_allclose(d2T[:, 0, 0, 1], -r, rtol=1e-13)      # second: -r


@pytest.mark.parametrize("text", ["maf/fpw", "log(maf)*sqrt(rpm)/fpw^2", "exp(-fpw/rpm)*maf",
                                  "(maf - 3*fpw)^3", "1/(maf*fpw)"])
def test_gradient_and_hessian_against_finite_differences(u: np.ndarray, text: str) -> None:
    t = parse_expression(text, CH)
    col = [CH.index(c) for c in t.channels]
    x = u[:50, col]
    g, h = t.grad_hess(x)
    k = x.shape[1]
    for i in range(k):
        e = np.zeros(k)
        e[i] = 1e-6 * np.abs(x[:, i]).max()
        fd = (t.values(x + e) - t.values(x - e)) / (2 * e[i])
        np.testing.assert_allclose(g[:, i], fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())
        gp, _ = t.grad_hess(x + e)
        gm, _ = t.grad_hess(x - e)
        fdh = (gp - gm) / (2 * e[i])
        np.testing.assert_allclose(h[:, :, i], fdh, rtol=1e-5, atol=1e-8 * np.abs(fdh).max())
    np.testing.assert_allclose(h, np.swapaxes(h, 1, 2), rtol=1e-13)  # symmetric


@pytest.mark.parametrize("text,why", [
    ("maf/", "ends too early"),
    ("log(maf", "expected ')'"),
    ("foo(maf)", "unknown function 'foo'"),
    ("maf^fpw", "exponent must be a number"),
    ("lambda*maf", "unknown channel 'lambda'"),
    ("maf $ fpw", "unexpected character '$'"),
    ("maf fpw", "unexpected 'fpw'"),
    ("()", "unexpected ')'"),
    ("", "empty"),
    ("3*2", "reads no input channel"),
    ("__import__('os')", "unexpected character"),
    ("__import__(maf)", "unknown function '__import__'"),
])
def test_a_malformed_term_is_a_one_line_error_naming_it(text: str, why: str) -> None:
    with pytest.raises(IdentificationError) as err:
        Basis.from_names(CH, ["fpw", text])
    msg = str(err.value)
    assert f"'{text}'" in msg and why in msg and "\n" not in msg, msg


def test_a_term_that_is_not_finite_on_the_data_is_an_error(u: np.ndarray) -> None:
    b = Basis.from_names(CH, ["log(fpw - 5)"])
    with pytest.raises(IdentificationError, match=r"'log\(fpw-5\)' is not finite at sample \d+ "
                       r"\(fpw = "):
        b.evaluate(u)


def _as_expression(model: InnovationsModel) -> InnovationsModel:
    """The same model with its squares written as expressions ``a*a``."""
    names = [n.replace("^2", "*a") if n.startswith("a^") else
             n.replace("^2", "*(b)") if n.startswith("b^") else n for n in model.basis.names]
    basis = Basis.from_names(model.basis.channels, names)
    return dataclasses.replace(model, basis=basis)


def test_monitor_through_expression_terms_equals_the_monomial_one() -> None:
    """The score's chain rule through the general path (expression terms) gives the numbers of
    the monomial fast path: the same model, its squares written ``a*a`` and ``b*(b)``."""
    model = linear_model(quadratic=True)
    expr = _as_expression(model)
    assert [type(t).__name__ for t in expr.basis.terms].count("ExpressionTerm") == 1  # b*(b)
    rng = np.random.default_rng(11)
    u_ = inputs(3000, rng)
    y = model.simulate(u_, rng=rng)
    faults = [parse_fault("g:input_gain:b"), parse_fault("o:output_bias:y")]
    a = monitor(model, faults, y, u_)
    b = monitor(expr, faults, y, u_)
    np.testing.assert_allclose(b.W_U, a.W_U, rtol=1e-9, equal_nan=True)
    np.testing.assert_allclose(b.information_per_sample, a.information_per_sample, rtol=1e-10)


def test_identify_save_and_load_with_an_expression_term(tmp_path) -> None:
    """A system driven by ``a/b``: the term is kept by name in the model file and the loaded
    model predicts exactly as the identified one."""
    rng = np.random.default_rng(5)
    n = 4000
    a_ = 1.5 + 0.5 * rng.random(n)
    b_ = 1.0 + 0.5 * rng.random(n)
    r = a_ / b_
    y = np.zeros(n)
    for t in range(1, n):
        y[t] = 0.7 * y[t - 1] + 0.8 * r[t - 1]
    y += 0.01 * rng.standard_normal(n)
    basis = Basis.from_names(("a", "b"), ["a", "b", "a/b"])
    res = identify({"y": y, "a": a_, "b": b_}, output_names=["y"], input_names=["a", "b"],
                   basis=basis, delays="none", max_order=4)
    assert "a/b" in res.model.basis.names
    path = res.model.save(tmp_path / "m.json")
    loaded = InnovationsModel.load(path)
    assert loaded.basis == res.model.basis
    u_ = np.column_stack([a_, b_])
    np.testing.assert_array_equal(loaded.predict(y[:, None], u_), res.model.predict(y[:, None], u_))
