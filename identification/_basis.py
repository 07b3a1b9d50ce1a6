"""Nonlinear input basis: monomials of the raw input channels (§II, eqs. 2-3).

Only the inputs are expanded (the paper keeps the AR terms linear in the
outputs so that a stable AR polynomial gives a stable model).  A term is a
power product of raw channels, ``TPS``, ``fpw^2``, ``TPS*rpm``, ``fpw^3`` …,
an expression over the channels (``maf/fpw``, ``log(maf)``:
:mod:`identification._expression`, saved in model files), or a user-given
function with its derivatives.  Besides evaluation, a basis
carries the chain rule that the monitoring package needs: given the first and
second derivatives of the raw channels with respect to fault parameters, it
returns those of every term (Table II: ``(gamma fpw)^2`` has derivative
``2 gamma fpw^2`` and second derivative ``2 fpw^2``).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ._errors import IdentificationError
from ._expression import ExpressionTerm, parse_expression

__all__ = ["Basis", "MonomialTerm", "FunctionTerm", "ExpressionTerm", "BASIS_KINDS", "make_basis",
           "parse_term"]

_TERM_FACTOR = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_.\[\]]*)\s*(?:\^\s*(\d+))?\s*$")


@dataclass(frozen=True, slots=True)
class MonomialTerm:
    """A power product ``prod_c u_c ** p_c`` of raw input channels.

    Attributes
    ----------
    powers : tuple of (channel, power)
        Channels in a canonical order, each power >= 1.
    """

    powers: tuple[tuple[str, int], ...]

    @property
    def name(self) -> str:
        return "*".join(c if p == 1 else f"{c}^{p}" for c, p in self.powers)

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(c for c, _ in self.powers)

    @property
    def degree(self) -> int:
        return sum(p for _, p in self.powers)


@dataclass(frozen=True, slots=True)
class FunctionTerm:
    """A user-given function of some raw channels, with its derivatives.

    Attributes
    ----------
    name : str
        Column name of the term.
    channels : tuple of str
        The raw channels it reads, in the order ``func`` takes them.
    func : callable
        ``func(X) -> (n_samples,)`` with ``X`` of shape ``(n_samples, k)``.
    grad : callable
        ``grad(X) -> (n_samples, k)``, the partial derivatives.
    hess : callable
        ``hess(X) -> (n_samples, k, k)``, the second partial derivatives.

    Notes
    -----
    Function terms cannot be saved to a model file (there is no way to
    serialise the callables); :meth:`InnovationsModel.save` refuses them.
    """

    name: str
    channels: tuple[str, ...]
    func: Callable[[np.ndarray], np.ndarray] = field(compare=False)
    grad: Callable[[np.ndarray], np.ndarray] = field(compare=False)
    hess: Callable[[np.ndarray], np.ndarray] = field(compare=False)


Term = MonomialTerm | ExpressionTerm | FunctionTerm


@dataclass(frozen=True, slots=True)
class Basis:
    """An ordered set of terms built from named raw input channels.

    Attributes
    ----------
    channels : tuple of str
        The raw input channels, the column order of ``u`` everywhere.
    terms : tuple of MonomialTerm, ExpressionTerm or FunctionTerm
        The model inputs, in order.

    Examples
    --------
    >>> b = Basis.polynomial(["TPS", "fpw"], degree=2)
    >>> b.names
    ('TPS', 'fpw', 'TPS^2', 'fpw^2')
    >>> b.evaluate(np.array([[2.0, 3.0]]))
    array([[2., 3., 4., 9.]])
    """

    channels: tuple[str, ...]
    terms: tuple[Term, ...]

    def __post_init__(self) -> None:
        if len(set(self.channels)) != len(self.channels):
            raise IdentificationError(f"basis channels must be distinct; got {list(self.channels)}")
        known = set(self.channels)
        names = [t.name for t in self.terms]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise IdentificationError(f"basis terms must be distinct; repeated: {dup}")
        for t in self.terms:
            missing = [c for c in t.channels if c not in known]
            if missing:
                raise IdentificationError(
                    f"basis term '{t.name}' uses channel(s) {missing} that are not among the "
                    f"input channels {list(self.channels)}")

    # ----------------------------------------------------------- constructors
    @classmethod
    def linear(cls, channels: Sequence[str]) -> Basis:
        """The channels themselves, one term each."""
        ch = tuple(channels)
        return cls(ch, tuple(MonomialTerm(((c, 1),)) for c in ch))

    @classmethod
    def polynomial(cls, channels: Sequence[str], *, degree: int = 2,
                   cross: bool = False) -> Basis:
        """Linear terms, pure powers up to ``degree`` and optionally cross products.

        Parameters
        ----------
        channels : sequence of str
            Raw input channels.
        degree : int
            Highest power (1 = linear, 2 = quadratic, 3 = cubic).
        cross : bool
            Add the pairwise products ``u_i * u_j`` (i < j).

        Returns
        -------
        Basis
            Terms ordered: linear, squares, cubes, ..., then cross products.
        """
        if degree < 1:
            raise IdentificationError(f"degree must be >= 1; got {degree}")
        ch = tuple(channels)
        terms: list[Term] = []
        for p in range(1, degree + 1):
            terms.extend(MonomialTerm(((c, p),)) for c in ch)
        if cross:
            for a, b in itertools.combinations(ch, 2):
                terms.append(MonomialTerm(((a, 1), (b, 1))))
        return cls(ch, tuple(terms))

    @classmethod
    def from_names(cls, channels: Sequence[str], names: Sequence[str]) -> Basis:
        """Parse term names such as ``"fpw"``, ``"fpw^2"``, ``"TPS*rpm"``, ``"maf/fpw"``,
        ``"log(maf)"`` (:func:`parse_term`).

        Raises
        ------
        IdentificationError
            For a name that does not parse or uses an unknown channel.
        """
        ch = tuple(channels)
        return cls(ch, tuple(parse_term(n, ch) for n in names))

    def with_terms(self, terms: Sequence[Term]) -> Basis:
        """The same channels with another list of terms."""
        return Basis(self.channels, tuple(terms))

    def select(self, indices: Sequence[int]) -> Basis:
        """The sub-basis of the terms at ``indices`` (in the given order)."""
        return Basis(self.channels, tuple(self.terms[i] for i in indices))

    # ------------------------------------------------------------ properties
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.terms)

    @property
    def n_terms(self) -> int:
        return len(self.terms)

    @property
    def serialisable(self) -> bool:
        return all(isinstance(t, (MonomialTerm, ExpressionTerm)) for t in self.terms)

    # ------------------------------------------------------------ evaluation
    def _check_u(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        if u.ndim != 2 or u.shape[1] != len(self.channels):
            raise IdentificationError(
                f"u must have shape (n_samples, {len(self.channels)}) for channels "
                f"{list(self.channels)}; got {u.shape}")
        return u

    def evaluate(self, u: np.ndarray) -> np.ndarray:
        """Term values.

        Parameters
        ----------
        u : (n_samples, n_channels) array_like
            Raw inputs in the order of :attr:`channels`.

        Returns
        -------
        (n_samples, n_terms) ndarray
        """
        u = self._check_u(u)
        col = {c: i for i, c in enumerate(self.channels)}
        out = np.empty((u.shape[0], len(self.terms)))
        for k, t in enumerate(self.terms):
            if isinstance(t, MonomialTerm):
                v = np.ones(u.shape[0])
                for c, p in t.powers:
                    v = v * u[:, col[c]] ** p
                out[:, k] = v
            elif isinstance(t, ExpressionTerm):
                x = u[:, [col[c] for c in t.channels]]
                out[:, k] = t.values(x)
                _check_finite(t, out[:, k], x)
            else:
                out[:, k] = np.asarray(t.func(u[:, [col[c] for c in t.channels]]), dtype=float)
        return out

    def derivatives(self, u: np.ndarray, du: np.ndarray,
                    d2u: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """First and second derivatives of every term along parameter directions.

        The raw channels depend on parameters ``theta`` (d of them):
        ``u = u(theta)``.  By the chain rule,
        ``dT/dtheta_a = sum_c dT/du_c du_c/dtheta_a`` and
        ``d2T/dtheta_a dtheta_b = sum_cc' d2T/du_c du_c' du_c/dtheta_a du_c'/dtheta_b
        + sum_c dT/du_c d2u_c/dtheta_a dtheta_b``.

        Parameters
        ----------
        u : (n_samples, n_channels) array_like
            Raw inputs at the parameter value of interest.
        du : (n_samples, d, n_channels) array_like
            ``du[t, a, c] = d u_c(t) / d theta_a``.
        d2u : (n_samples, d, d, n_channels) array_like, optional
            Second derivatives of the raw channels (zero if omitted).

        Returns
        -------
        dT : (n_samples, d, n_terms) ndarray
        d2T : (n_samples, d, d, n_terms) ndarray
        """
        u = self._check_u(u)
        du = np.asarray(du, dtype=float)
        n, nc = u.shape
        if du.ndim != 3 or du.shape[0] != n or du.shape[2] != nc:
            raise IdentificationError(
                f"du must have shape ({n}, d, {nc}); got {du.shape}")
        d = du.shape[1]
        if d2u is not None:
            d2u = np.asarray(d2u, dtype=float)
            if d2u.shape != (n, d, d, nc):
                raise IdentificationError(
                    f"d2u must have shape ({n}, {d}, {d}, {nc}); got {d2u.shape}")
        col = {c: i for i, c in enumerate(self.channels)}
        dT = np.zeros((n, d, len(self.terms)))
        d2T = np.zeros((n, d, d, len(self.terms)))
        for k, t in enumerate(self.terms):
            idx = [col[c] for c in t.channels]
            g, h = self._term_grad_hess(t, u[:, idx])  # (n, k), (n, k, k)
            dsub = du[:, :, idx]  # (n, d, k)
            active = np.any(dsub != 0.0) or (d2u is not None and np.any(d2u[..., idx] != 0.0))
            if not active:
                continue
            dT[:, :, k] = np.einsum("nk,ndk->nd", g, dsub)
            d2T[:, :, :, k] = np.einsum("nkl,nak,nbl->nab", h, dsub, dsub)
            if d2u is not None:
                d2T[:, :, :, k] += np.einsum("nk,nabk->nab", g, d2u[..., idx])
        return dT, d2T

    @staticmethod
    def _term_grad_hess(t: Term, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient (n, k) and Hessian (n, k, k) of one term w.r.t. its own channels."""
        if isinstance(t, FunctionTerm):
            return (np.asarray(t.grad(x), dtype=float), np.asarray(t.hess(x), dtype=float))
        if isinstance(t, ExpressionTerm):
            return t.grad_hess(x)
        n, k = x.shape
        pw = np.array([p for _, p in t.powers], dtype=int)
        g = np.empty((n, k))
        h = np.empty((n, k, k))
        for i in range(k):
            e = pw.copy()
            e[i] -= 1
            g[:, i] = pw[i] * np.prod(x ** e, axis=1)
            for j in range(k):
                e2 = e.copy()
                e2[j] -= 1
                coef = pw[i] * (pw[j] if i != j else pw[i] - 1)
                h[:, i, j] = 0.0 if coef == 0 else coef * np.prod(x ** np.maximum(e2, 0), axis=1)
        return g, h

    # --------------------------------------------------------- serialisation
    def to_dict(self) -> dict:
        """JSON-ready description: a monomial as ``[[channel, power], ...]``, an expression as
        ``{"expr": text}`` (user functions cannot be saved)."""
        if not self.serialisable:
            bad = [t.name for t in self.terms if isinstance(t, FunctionTerm)]
            raise IdentificationError(
                f"basis terms {bad} are user functions and cannot be saved to a model file")
        return {"channels": list(self.channels),
                "terms": [{"expr": t.name} if isinstance(t, ExpressionTerm)
                          else [[c, p] for c, p in t.powers] for t in self.terms]}

    @classmethod
    def from_dict(cls, data: dict) -> Basis:
        """Inverse of :meth:`to_dict`."""
        ch = tuple(data["channels"])
        return cls(ch, tuple(parse_expression(str(t["expr"]), ch) if isinstance(t, dict)
                             else MonomialTerm(tuple((str(c), int(p)) for c, p in t))
                             for t in data["terms"]))


def _check_finite(t: ExpressionTerm, v: np.ndarray, x: np.ndarray) -> None:
    """An expression term must be finite wherever it is evaluated (``log`` of a non-positive
    value, a division by zero): the first sample where it is not, with its channels' values."""
    bad = ~np.isfinite(v)
    if bad.any() and np.isfinite(x).all():
        i = int(np.argmax(bad))
        values = ", ".join(f"{c} = {x[i, j]:.6g}" for j, c in enumerate(t.channels))
        raise IdentificationError(f"basis term '{t.name}' is not finite at sample {i} "
                                  f"({values})")


def parse_term(name: str, channels: Sequence[str]) -> MonomialTerm | ExpressionTerm:
    """A term from its text: a monomial (``fpw``, ``fpw^2``, ``TPS*rpm``) where it is one,
    else an expression (``maf/fpw``, ``log(maf)``; :func:`parse_expression`)."""
    ch = tuple(channels)
    if all(_TERM_FACTOR.match(f) for f in name.split("*")):
        return parse_monomial(name, ch)
    return parse_expression(name, ch)


def parse_monomial(name: str, channels: Sequence[str]) -> MonomialTerm:
    """Parse ``"a^2*b"`` into a :class:`MonomialTerm` over ``channels``."""
    powers: dict[str, int] = {}
    for factor in name.split("*"):
        m = _TERM_FACTOR.match(factor)
        if m is None:
            raise IdentificationError(
                f"basis term '{name}' does not parse; expected e.g. 'fpw', 'fpw^2', 'TPS*rpm'")
        c, p = m.group(1), int(m.group(2) or 1)
        if c not in channels:
            raise IdentificationError(
                f"basis term '{name}' uses unknown channel '{c}'; channels are {list(channels)}")
        if p < 1:
            raise IdentificationError(f"basis term '{name}': powers must be >= 1")
        powers[c] = powers.get(c, 0) + p
    order = {c: i for i, c in enumerate(channels)}
    return MonomialTerm(tuple(sorted(powers.items(), key=lambda cp: order[cp[0]])))


#: The named candidate bases of :func:`make_basis`.
BASIS_KINDS = ("linear", "quadratic", "cubic", "cross", "auto")


def make_basis(kind: str | Basis, channels: Sequence[str], *,
               extra_terms: Sequence[str] = ()) -> Basis:
    """The candidate basis of a named kind, with ``extra_terms`` appended.

    ``linear``: the channels; ``quadratic``: and their squares; ``cubic``: and
    their cubes; ``cross``: quadratic, cubic and the pairwise products (the
    paper's richest model of Fig. 1); ``auto``: the ``cross`` candidates, to
    be thinned by subset selection.  A given :class:`Basis` is returned as it
    is, once its channels are checked to be ``channels``.  ``extra_terms`` are term texts
    (:func:`parse_term`: ``maf/fpw``, ``log(maf)``, ``TPS*rpm``) added after the kind's terms;
    not with ``auto``, whose selection is over the ``cross`` candidates.
    """
    if extra_terms:
        if kind == "auto":
            raise IdentificationError("extra basis terms cannot be added to basis 'auto' (its "
                                      "selection is over the cross candidates); give a named "
                                      "basis, e.g. quadratic")
        base = make_basis(kind, channels)
        return Basis(base.channels, base.terms + tuple(parse_term(t, base.channels)
                                                       for t in extra_terms))
    if isinstance(kind, Basis):
        if tuple(kind.channels) != tuple(channels):
            raise IdentificationError(
                f"basis channels {list(kind.channels)} differ from input_names {list(channels)}")
        return kind
    if kind == "linear":
        return Basis.linear(channels)
    if kind == "quadratic":
        return Basis.polynomial(channels, degree=2)
    if kind == "cubic":
        return Basis.polynomial(channels, degree=3)
    if kind in ("cross", "auto"):
        return Basis.polynomial(channels, degree=3, cross=True)
    raise IdentificationError(f"basis must be one of {list(BASIS_KINDS)} or a Basis; got {kind!r}")
