"""Basis terms written as expressions over the input channels: ``maf/fpw``, ``log(maf)``,
``1/rpm``, ``sqrt(map)*rpm`` — the paper's "more general bases of nonlinear functions"
(abstract, §II) beyond the monomials of eqs. 2-3.

The grammar is small and parsed here, never by ``eval``::

    expr   := term (("+" | "-") term)*
    term   := unary (("*" | "/") unary)*
    unary  := "-" unary | power
    power  := atom ("^" signed_number)?
    atom   := number | channel | function "(" expr ")" | "(" expr ")"
    function := log | exp | sqrt

A channel is a name of the basis's input channels (letters, digits, ``_`` and ``.``, not
starting with a digit).  Exponents are numbers (``maf^-1``, ``x^0.5``): a channel in an
exponent would make the term's derivative with respect to an input gain depend on a logarithm
the data may not have.

Besides the values, an expression gives its gradient and Hessian with respect to its channels
(forward-mode, second order, exact), which :meth:`Basis.derivatives` needs for the chain rule
of a fault that acts on a channel (an ``input_gain`` on ``fpw`` through ``maf/fpw``: first
derivative ``-maf/fpw`` at gamma = 1, second ``2 maf/fpw``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._errors import IdentificationError

__all__ = ["ExpressionTerm", "parse_expression", "FUNCTIONS"]

#: The functions an expression may call, each with its first and second derivative.
FUNCTIONS = ("log", "exp", "sqrt")

_TOKEN = re.compile(r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
                    r"|(?P<name>[A-Za-z_][A-Za-z0-9_.]*)|(?P<op>[-+*/^()]))")

# A node is a tuple: ("num", value) | ("var", channel) | ("neg", a) | ("add"|"sub"|"mul"|"div", a, b)
# | ("pow", a, exponent) | ("call", function, a).
Node = tuple


class _Parser:
    """Recursive descent over the tokens of one term's text."""

    def __init__(self, text: str, channels: tuple[str, ...], what: str = "basis term") -> None:
        self.text = text
        self.channels = channels
        self.what = what
        self.tokens: list[tuple[str, str, int]] = []
        pos = 0
        while pos < len(text):
            if text[pos:].strip() == "":
                break
            m = _TOKEN.match(text, pos)
            if m is None or m.end() == pos:
                here = len(text) - len(text[pos:].lstrip())
                self.fail(f"unexpected character {text[here]!r}", here)
            kind = m.lastgroup or "op"
            self.tokens.append((kind, m.group(kind), m.start(kind)))
            pos = m.end()
        self.i = 0

    def fail(self, what: str, at: int | None = None) -> None:
        where = f" at position {at + 1}" if at is not None else ""
        raise IdentificationError(
            f"{self.what} '{self.text}': {what}{where}; expected an expression over the input "
            f"channels {list(self.channels)} with + - * / ^ numbers and "
            f"{', '.join(FUNCTIONS)}, e.g. 'maf/fpw' or 'log(maf)'")

    def peek(self) -> tuple[str, str, int] | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take(self, value: str | None = None) -> tuple[str, str, int]:
        tok = self.peek()
        if tok is None:
            self.fail("the expression ends too early" if value is None
                      else f"expected {value!r} at the end")
        if value is not None and tok[1] != value:
            self.fail(f"expected {value!r}, found {tok[1]!r}", tok[2])
        self.i += 1
        return tok  # type: ignore[return-value]

    def parse(self) -> Node:
        if not self.tokens:
            self.fail("the term is empty")
        node = self.expr()
        tok = self.peek()
        if tok is not None:
            self.fail(f"unexpected {tok[1]!r}", tok[2])
        return node

    def expr(self) -> Node:
        node = self.term()
        while (tok := self.peek()) is not None and tok[1] in "+-" and tok[0] == "op":
            self.i += 1
            node = ("add" if tok[1] == "+" else "sub", node, self.term())
        return node

    def term(self) -> Node:
        node = self.unary()
        while (tok := self.peek()) is not None and tok[1] in "*/" and tok[0] == "op":
            self.i += 1
            node = ("mul" if tok[1] == "*" else "div", node, self.unary())
        return node

    def unary(self) -> Node:
        tok = self.peek()
        if tok is not None and tok == ("op", "-", tok[2]):
            self.i += 1
            return ("neg", self.unary())
        return self.power()

    def power(self) -> Node:
        base = self.atom()
        tok = self.peek()
        if tok is not None and tok[1] == "^":
            self.i += 1
            sign = 1.0
            nxt = self.peek()
            if nxt is not None and nxt[1] in "+-" and nxt[0] == "op":
                sign = -1.0 if nxt[1] == "-" else 1.0
                self.i += 1
                nxt = self.peek()
            if nxt is None or nxt[0] != "num":
                self.fail("an exponent must be a number", None if nxt is None else nxt[2])
            self.i += 1
            return ("pow", base, sign * float(nxt[1]))
        return base

    def atom(self) -> Node:
        tok = self.take()
        kind, value, at = tok
        if kind == "num":
            return ("num", float(value))
        if kind == "name":
            nxt = self.peek()
            if nxt is not None and nxt[1] == "(":
                if value not in FUNCTIONS:
                    self.fail(f"unknown function {value!r} (known: {', '.join(FUNCTIONS)})", at)
                self.i += 1
                inner = self.expr()
                self.take(")")
                return ("call", value, inner)
            if value not in self.channels:
                self.fail(f"unknown channel {value!r}", at)
            return ("var", value)
        if value == "(":
            inner = self.expr()
            self.take(")")
            return inner
        self.fail(f"unexpected {value!r}", at)
        raise AssertionError  # unreachable


def _channels_of(node: Node, out: set[str]) -> None:
    if node[0] == "var":
        out.add(node[1])
    for child in node[1:]:
        if isinstance(child, tuple):
            _channels_of(child, out)


@dataclass(frozen=True, slots=True)
class ExpressionTerm:
    """A basis term given as an expression over raw input channels.

    Attributes
    ----------
    name : str
        The expression as written, without spaces (the term's column name, and what a model
        file stores).
    channels : tuple of str
        The channels it reads, in the basis's channel order.
    tree : tuple
        The parsed expression (not compared: ``name`` determines it).
    """

    name: str
    channels: tuple[str, ...]
    tree: Node = field(compare=False, repr=False)

    def values(self, x: np.ndarray) -> np.ndarray:
        """The term at each sample.

        Parameters
        ----------
        x : (n_samples, k) ndarray
            The columns of :attr:`channels`.

        Returns
        -------
        (n_samples,) ndarray
        """
        col = {c: i for i, c in enumerate(self.channels)}
        with np.errstate(all="ignore"):
            v = _value(self.tree, x, col)
        return np.broadcast_to(v, (x.shape[0],)).astype(float, copy=True)

    def grad_hess(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient ``(n_samples, k)`` and Hessian ``(n_samples, k, k)`` with respect to
        :attr:`channels` (forward mode, exact)."""
        col = {c: i for i, c in enumerate(self.channels)}
        n, k = x.shape
        with np.errstate(all="ignore"):
            _, g, h = _second_order(self.tree, x, col, n, k)
        return (np.broadcast_to(g, (n, k)).astype(float, copy=True),
                np.broadcast_to(h, (n, k, k)).astype(float, copy=True))


def parse_expression(text: str, channels: tuple[str, ...] | list[str], *,
                     what: str = "basis term") -> ExpressionTerm:
    """Parse one basis term (or another expression over the channels: ``what`` names it in the
    messages, e.g. a delay schedule's ``"feature"``).

    Parameters
    ----------
    text : str
        E.g. ``"maf/fpw"``, ``"log(maf) - log(fpw)"``, ``"rpm^-1"``.
    channels : sequence of str
        The basis's input channels.

    Raises
    ------
    IdentificationError
        One line naming the term, what is wrong and where: an unknown channel or function,
        a non-numeric exponent, unbalanced parentheses, a stray character.
    """
    ch = tuple(channels)
    tree = _Parser(text, ch, what).parse()
    used: set[str] = set()
    _channels_of(tree, used)
    if not used:
        raise IdentificationError(f"{what} '{text}' reads no input channel; a constant is "
                                  f"not a {what} (the model has its offsets)")
    return ExpressionTerm(name="".join(text.split()), channels=tuple(c for c in ch if c in used),
                          tree=tree)


# --------------------------------------------------------------------- evaluation
def _value(node: Node, x: np.ndarray, col: dict[str, int]) -> Any:
    op = node[0]
    if op == "num":
        return node[1]
    if op == "var":
        return x[:, col[node[1]]]
    if op == "neg":
        return -_value(node[1], x, col)
    if op == "pow":
        return _value(node[1], x, col) ** node[2]
    if op == "call":
        return getattr(np, node[1])(_value(node[2], x, col))
    a, b = _value(node[1], x, col), _value(node[2], x, col)
    return {"add": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide}[op](a, b)


def _unary(v: Any, g: Any, h: Any, f: Any, f1: Any, f2: Any) -> tuple[Any, Any, Any]:
    """The chain rule for ``f(a)``: value, gradient and Hessian from ``a``'s and f', f''."""
    f1 = np.asarray(f1)
    f2 = np.asarray(f2)
    g = np.asarray(g)
    gv = f1[..., None] * g if g.ndim else 0.0
    outer = g[..., :, None] * g[..., None, :] if g.ndim else 0.0
    hv = (f1[..., None, None] * h if np.ndim(h) else 0.0) + (
        f2[..., None, None] * outer if np.ndim(outer) else 0.0)
    return f, gv, hv


def _second_order(node: Node, x: np.ndarray, col: dict[str, int], n: int, k: int
                  ) -> tuple[Any, Any, Any]:
    """Value, gradient and Hessian of a node (scalars 0.0 where identically zero)."""
    op = node[0]
    if op == "num":
        return node[1], 0.0, 0.0
    if op == "var":
        g = np.zeros((n, k))
        g[:, col[node[1]]] = 1.0
        return x[:, col[node[1]]], g, 0.0
    if op == "neg":
        v, g, h = _second_order(node[1], x, col, n, k)
        return -v, -np.asarray(g), -np.asarray(h)
    if op == "pow":
        v, g, h = _second_order(node[1], x, col, n, k)
        p = node[2]
        return _unary(v, g, h, v ** p, p * v ** (p - 1), p * (p - 1) * v ** (p - 2))
    if op == "call":
        v, g, h = _second_order(node[2], x, col, n, k)
        if node[1] == "log":
            return _unary(v, g, h, np.log(v), 1.0 / v, -1.0 / v ** 2)
        if node[1] == "exp":
            e = np.exp(v)
            return _unary(v, g, h, e, e, e)
        s = np.sqrt(v)
        return _unary(v, g, h, s, 0.5 / s, -0.25 / (s * v))
    va, ga, ha = _second_order(node[1], x, col, n, k)
    vb, gb, hb = _second_order(node[2], x, col, n, k)
    if op in ("add", "sub"):
        sign = 1.0 if op == "add" else -1.0
        return va + sign * vb, np.asarray(ga) + sign * np.asarray(gb), \
            np.asarray(ha) + sign * np.asarray(hb)
    if op == "div":  # a / b = a * b^-1
        vb, gb, hb = _unary(vb, gb, hb, 1.0 / vb, -1.0 / vb ** 2, 2.0 / vb ** 3)
    # product rule, second order: (ab)'' = a h_b + b h_a + g_a g_b' + g_b g_a'
    ga, gb = np.asarray(ga), np.asarray(gb)
    va_, vb_ = np.asarray(va), np.asarray(vb)
    g = (va_[..., None] * gb if gb.ndim else 0.0) + (vb_[..., None] * ga if ga.ndim else 0.0)
    h = 0.0
    if np.ndim(hb):
        h = h + va_[..., None, None] * hb
    if np.ndim(ha):
        h = h + vb_[..., None, None] * ha
    if ga.ndim and gb.ndim:
        h = h + ga[..., :, None] * gb[..., None, :] + gb[..., :, None] * ga[..., None, :]
    return va * vb, g, h
