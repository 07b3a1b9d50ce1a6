"""NARX regression with linear AR terms and lagged nonlinear input terms (§II, eqs. 1-3).

The model fitted here is eq. (1) with the basis expansion (2)-(3) restricted,
as the paper prescribes, to the inputs: the AR part is linear in the outputs
(so a stable AR polynomial gives a stable model whatever the input terms are)
and every input basis term ``w_j`` (a column of ``Basis.evaluate(u)``) enters
with a block of lags,

    y_t = c + sum_{i=1..na} A_i y_{t-i}
            + sum_j sum_{l=l_j..l_j+nb-1} b_{j,l} w_{j,t-l} + e_t,
    l_j = first_lag + delays[j],      e_t ~ N(0, Sigma),

``y_t`` of dimension ``p``.  One input term with its ``nb`` lags is one
*group*: subset selection (:mod:`._leaps`) adds or removes a group whole.

Everything is computed from lagged cross-products of the data, never from a
loop over samples: the Gram matrix ``X'X`` of the regressors is assembled from
``D_h = sum_t z_t z_{t-h}'`` of the (standardised) raw signals plus exact
edge corrections, so a fit at N = 117,230 costs a few matrix products of
size ``(p + m) x N``.  :func:`narx_design` builds the explicit regressor
matrix for inspection and as the test oracle.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from ._errors import DataError, IdentifiabilityWarning, IdentificationError

if TYPE_CHECKING:
    from ._leaps import SubsetResult

__all__ = ["NarxDesign", "NarxResult", "narx_design", "fit_narx"]

_CRITERIA = ("aic", "bic")


# ============================================================ validation
@dataclass(frozen=True, slots=True, kw_only=True)
class _Checked:
    """Validated data and lag structure (internal)."""

    y: np.ndarray  # (n, p)
    w: np.ndarray  # (n, m)
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    na: int
    nb: int
    first_lag: int
    delays: tuple[int, ...]
    max_lag: int

    @property
    def n(self) -> int:
        return self.y.shape[0]

    @property
    def p(self) -> int:
        return self.y.shape[1]

    @property
    def m(self) -> int:
        return self.w.shape[1]

    @property
    def n_eff(self) -> int:
        return self.n - self.max_lag


def _as_int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer; got {type(value).__name__}")
    if value < minimum:
        raise IdentificationError(f"{name} must be >= {minimum}; got {value}")
    return int(value)


def _as_2d(name: str, value: object) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array; got {type(value).__name__}") from exc
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise DataError(f"{name} must have shape (n_samples, n_channels); got {arr.shape}")
    return arr


def _names(kind: str, given: Sequence[str] | None, count: int, prefix: str) -> tuple[str, ...]:
    if given is None:
        return tuple(f"{prefix}{i}" for i in range(count))
    names = tuple(str(s) for s in given)
    if len(names) != count:
        raise DataError(f"{kind} must name {count} channels; got {len(names)}: {list(names)}")
    if len(set(names)) != count:
        raise DataError(f"{kind} must be distinct; got {list(names)}")
    return names


def check_narx_data(y: object, w: object, *, na: int, nb: int, first_lag: int = 1,
                    delays: Sequence[int] | None = None,
                    names: Sequence[str] | None = None,
                    output_names: Sequence[str] | None = None,
                    n_extra: int = 0) -> _Checked:
    """Validate NARX data and lag orders once, at the public boundary.

    Parameters
    ----------
    y : (n_samples,) or (n_samples, p) array_like
    w : (n_samples,) or (n_samples, m) array_like
    na, nb, first_lag : int
    delays : sequence of m int, optional
    names, output_names : sequence of str, optional
        Channel names used in messages and column names.
    n_extra : int
        Regressors beyond AR, input lags and intercept (none here; for callers).

    Raises
    ------
    TypeError
        Non-numeric data or non-integer orders.
    DataError
        Mismatched lengths, NaN/inf (naming the channel and the first bad
        sample), a constant input column, or fewer usable samples than
        regressors.
    """
    ya = _as_2d("y", y)
    wa = _as_2d("w", w)
    n, p = ya.shape
    m = wa.shape[1]
    if wa.shape[0] != n:
        hint = " — channels first?" if wa.shape[1] == n else ""
        raise DataError(f"y has {n} samples but w has {wa.shape[0]} (w shape {wa.shape}){hint}")
    if p == 0:
        raise DataError("y must have at least one output channel; got shape "
                        f"{ya.shape}")
    na = _as_int("na", na, 0)
    nb = _as_int("nb", nb, 0)
    first_lag = _as_int("first_lag", first_lag, 0)
    if m > 0 and nb == 0:
        raise IdentificationError(f"nb must be >= 1 when w has {m} columns; got 0")
    onames = _names("output_names", output_names, p, "y")
    inames = _names("names", names, m, "w")
    if delays is None:
        dl: tuple[int, ...] = (0,) * m
    else:
        dl = tuple(_as_int(f"delays[{j}]", d, 0) for j, d in enumerate(delays))
        if len(dl) != m:
            raise DataError(f"delays must have one entry per column of w ({m}); got {len(dl)}")
    for label, arr, nm in (("y", ya, onames), ("w", wa, inames)):
        bad = ~np.isfinite(arr)
        if bad.any():
            col = int(np.nonzero(bad.any(axis=0))[0][0])
            row = int(np.nonzero(bad[:, col])[0][0])
            what = "NaN" if np.isnan(arr[row, col]) else "inf"
            raise DataError(f"{label} channel '{nm[col]}' contains {what} "
                            f"(first at sample {row}; {int(bad[:, col].sum())} bad values)")
    if n > 0 and m > 0:
        const = np.ptp(wa, axis=0) == 0.0
        if const.any():
            bad_names = [inames[j] for j in np.nonzero(const)[0]]
            raise DataError(f"w channel(s) {bad_names} are constant; a constant input is "
                            "collinear with the intercept — remove it")
    max_in = first_lag + max(dl) + nb - 1 if m > 0 else 0
    max_lag = max(na, max_in, 0)
    k = na * p + m * nb + 1 + n_extra
    n_eff = n - max_lag
    if n_eff <= k:
        raise DataError(
            f"too few samples: {n} samples leave {max(n_eff, 0)} after the first {max_lag} "
            f"(the largest lag) but the regression has {k} coefficients per output; "
            f"need at least {max_lag + k + 1} samples")
    return _Checked(y=ya, w=wa, output_names=onames, input_names=inames, na=na, nb=nb,
                    first_lag=first_lag, delays=dl, max_lag=max_lag)


# ================================================================ design
def _lag_name(name: str, lag: int) -> str:
    return f"{name}[t]" if lag == 0 else f"{name}[t-{lag}]"


def _columns(c: _Checked) -> tuple[list[tuple[int, int]], list[str], list[int]]:
    """(channel, lag) pairs of the regressors; channels: outputs 0..p-1, then inputs.

    Group index: -1 for AR columns, j for the lags of input j.
    """
    cols: list[tuple[int, int]] = []
    names: list[str] = []
    group: list[int] = []
    for i in range(1, c.na + 1):
        for a in range(c.p):
            cols.append((a, i))
            names.append(_lag_name(c.output_names[a], i))
            group.append(-1)
    for j in range(c.m):
        l0 = c.first_lag + c.delays[j]
        for lag in range(l0, l0 + c.nb):
            cols.append((c.p + j, lag))
            names.append(_lag_name(c.input_names[j], lag))
            group.append(j)
    return cols, names, group


@dataclass(frozen=True, slots=True, kw_only=True)
class NarxDesign:
    """Explicit NARX regression problem, eq. (1)-(3).

    Attributes
    ----------
    X : (n_eff, k) ndarray
        Regressors: AR lags (lag-major: ``y_1[t-1] .. y_p[t-1], y_1[t-2], ..``),
        then each input's lags in lag order, then the intercept column of
        ones if ``intercept``.
    target : (n_eff, p) ndarray
        ``y_t`` for ``t = max_lag .. n-1``.
    column_names : tuple of str
        ``"afr[t-1]"``, ``"fpw^2[t-3]"``, ``"const"``.
    groups : (k,) ndarray of int
        -1 for AR columns, -2 for the intercept, ``j`` for the lags of input ``j``.
    intercept : bool
        Whether the last column is the constant.
    max_lag : int
        The largest lag; the first ``max_lag`` samples serve only as regressors.
    n_eff : int
        Number of equations, ``n_samples - max_lag``.
    delays : tuple of int
        The per-input lag offsets used.
    """

    X: np.ndarray
    target: np.ndarray
    column_names: tuple[str, ...]
    groups: np.ndarray
    intercept: bool
    max_lag: int
    n_eff: int
    delays: tuple[int, ...]

    def summary(self) -> str:
        """One line per block of columns."""
        lines = [f"NARX design: n_eff={self.n_eff}, k={self.X.shape[1]}, "
                 f"p={self.target.shape[1]}, max_lag={self.max_lag}"]
        for g in np.unique(self.groups):
            idx = np.nonzero(self.groups == g)[0]
            lines.append(f"  group {int(g):3d}: {self.column_names[idx[0]]} .. "
                         f"{self.column_names[idx[-1]]} ({idx.size} columns)")
        return "\n".join(lines)


def narx_design(y: object, w: object, *, na: int, nb: int, first_lag: int = 1,
                delays: Sequence[int] | None = None, intercept: bool = True,
                names: Sequence[str] | None = None,
                output_names: Sequence[str] | None = None) -> NarxDesign:
    """The explicit regressor matrix of the NARX model (eqs. 1-3).

    Parameters
    ----------
    y : (n_samples,) or (n_samples, p) array_like
        Outputs.
    w : (n_samples,) or (n_samples, m) array_like
        Input basis terms, already evaluated (``Basis.evaluate(u)``).
    na : int
        AR order: lags ``1..na`` of every output.
    nb : int
        Number of lags of every input term.
    first_lag : int
        Smallest input lag (0 allows a direct feed-through ``w_t``).
    delays : sequence of m int, optional
        Extra per-input offset: input ``j`` enters with lags
        ``first_lag + delays[j] .. first_lag + delays[j] + nb - 1``
        (``nb`` lags, shifted as a block).  Default all 0.
    intercept : bool
        Append a column of ones.
    names, output_names : sequence of str, optional
        Channel names for the column names (default ``w0..``, ``y0..``).

    Returns
    -------
    NarxDesign

    Notes
    -----
    With ``L = max(na, max_j(first_lag + delays[j]) + nb - 1)``, row ``r``
    (``r = 0..n-L-1``) is the equation for ``t = L + r``; column
    ``(channel, lag)`` holds ``z[L + r - lag]``.  Built by slicing once per
    (channel, lag), never per sample.

    Examples
    --------
    >>> d = narx_design(np.arange(8.0), np.arange(8.0) ** 2, na=1, nb=2)
    >>> d.column_names
    ('y0[t-1]', 'w0[t-1]', 'w0[t-2]', 'const')
    >>> d.X[0], d.target[0]
    (array([1., 1., 0., 1.]), array([2.]))
    """
    c = check_narx_data(y, w, na=na, nb=nb, first_lag=first_lag, delays=delays,
                        names=names, output_names=output_names)
    cols, cnames, group = _columns(c)
    z = np.concatenate([c.y, c.w], axis=1)
    L, n = c.max_lag, c.n
    X = np.empty((n - L, len(cols) + int(bool(intercept))))
    for k, (ch, lag) in enumerate(cols):
        X[:, k] = z[L - lag:n - lag, ch]
    if intercept:
        X[:, -1] = 1.0
        cnames.append("const")
        group.append(-2)
    return NarxDesign(X=X, target=c.y[L:].copy(), column_names=tuple(cnames),
                      groups=np.asarray(group, dtype=int), intercept=bool(intercept),
                      max_lag=L, n_eff=n - L, delays=c.delays)


# ======================================================= lagged moments
@dataclass(frozen=True, slots=True, kw_only=True)
class _Moments:
    """Cross-products of the lagged, standardised signals (internal).

    ``M[a, i, b, j] = sum_{t=L}^{n-1} z_a(t-i) z_b(t-j)`` for the standardised
    signals ``z = (raw - mu) / sd`` (outputs then inputs) and lags
    ``0..L``; ``s[a, i] = sum_t z_a(t-i)``.
    """

    M: np.ndarray  # (c, L+1, c, L+1)
    s: np.ndarray  # (c, L+1)
    mu: np.ndarray  # (c,)
    sd: np.ndarray  # (c,)
    n_eff: int

    def block(self, rows: Sequence[tuple[int, int]], cols: Sequence[tuple[int, int]],
              intercept: bool) -> np.ndarray:
        """Gram block between (channel, lag) lists; intercept projected out if asked."""
        ra = np.array([r[0] for r in rows], dtype=int)
        ri = np.array([r[1] for r in rows], dtype=int)
        ca = np.array([q[0] for q in cols], dtype=int)
        ci = np.array([q[1] for q in cols], dtype=int)
        G = self.M[ra[:, None], ri[:, None], ca[None, :], ci[None, :]]
        if intercept:
            G = G - np.outer(self.s[ra, ri], self.s[ca, ci]) / self.n_eff
        return G

    def means(self, cols: Sequence[tuple[int, int]]) -> np.ndarray:
        a = np.array([q[0] for q in cols], dtype=int)
        i = np.array([q[1] for q in cols], dtype=int)
        return self.s[a, i] / self.n_eff if len(cols) else np.zeros(0)


def lagged_moments(z: np.ndarray, max_lag: int, *, center: bool = True) -> _Moments:
    """All lagged cross-products of ``z`` over the equations ``t = L..n-1``.

    Parameters
    ----------
    z : (n_samples, c) ndarray
        Raw signals (outputs then inputs).
    max_lag : int
        ``L``.
    center : bool
        Subtract the full-sample mean before forming products (exact when an
        intercept is in the model; otherwise only scaling is applied).

    Notes
    -----
    ``D_h = sum_{t=L}^{n-1} z_t z_{t-h}'`` costs one ``(c x N) (N x c)``
    product per ``h``; then ``M(i+1, j+1) = M(i, j) + z_{L-1-i} z_{L-1-j}' -
    z_{n-1-i} z_{n-1-j}'`` fills each diagonal of lag pairs with exact edge
    corrections, a cumulative sum of ``L`` outer products.
    """
    n, c = z.shape
    L = max_lag
    mu = z.mean(axis=0) if center else np.zeros(c)
    sd = z.std(axis=0) if center else np.sqrt(np.mean(z * z, axis=0))
    sd = np.where(sd > 0.0, sd, 1.0)
    zs = (z - mu) / sd
    n_eff = n - L
    M = np.empty((c, L + 1, c, L + 1))
    base = zs[L:n]
    for h in range(L + 1):
        D = base.T @ zs[L - h:n - h]  # D[a, b] = sum_t z_a(t) z_b(t-h)
        r = np.arange(L - h)
        if r.size:
            head = np.einsum("ra,rb->rab", zs[L - 1 - r], zs[L - 1 - r - h])
            tail = np.einsum("ra,rb->rab", zs[n - 1 - r], zs[n - 1 - r - h])
            diag = np.concatenate([D[None], D[None] + np.cumsum(head - tail, axis=0)])
        else:
            diag = D[None]
        i = np.arange(L + 1 - h)
        # M[a, i, b, i+h] = diag[i][a, b];  M[b, i+h, a, i] = diag[i][a, b]
        M[:, i, :, i + h] = diag
        M[:, i + h, :, i] = diag.transpose(0, 2, 1)
    cs = np.concatenate([np.zeros((1, c)), np.cumsum(zs, axis=0)])
    lags = np.arange(L + 1)
    s = (cs[n - lags] - cs[L - lags]).T  # s[a, i] = sum_{t=L}^{n-1} z_a(t-i)
    return _Moments(M=M, s=s, mu=mu, sd=sd, n_eff=n_eff)


# ============================================================ rank check
def collinear_columns(gram: np.ndarray, *, rtol: float = 1e-10
                      ) -> tuple[list[int], list[int]] | None:
    """Columns of a Gram matrix that are (nearly) linear combinations of others.

    A pivoted Cholesky (LAPACK ``dpstrf``, the Gram-matrix form of QR with
    column pivoting) of the correlation matrix orders the columns by how much
    new information each adds; those past the numerical rank (pivot below
    ``rtol``) are the dependent ones.  Returns ``(dependent, involved)``
    column indices, or None at full rank.
    """
    k = gram.shape[0]
    if k == 0:
        return None
    d = np.sqrt(np.clip(np.diag(gram), 0.0, None))
    zero = d <= 0.0
    scale = np.where(zero, 1.0, d)
    C = gram / np.outer(scale, scale)
    C[zero, :] = 0.0
    C[:, zero] = 0.0
    np.fill_diagonal(C, np.where(zero, 0.0, 1.0))
    try:  # fast path: numpy's LAPACK (scipy's own OpenBLAS would contend for threads)
        Lc = np.linalg.cholesky(C)
        if np.min(np.diag(Lc)) ** 2 > rtol:
            return None
    except np.linalg.LinAlgError:
        pass
    U, piv, rank, info = scipy.linalg.lapack.dpstrf(C, lower=0, tol=rtol)
    if rank >= k:
        return None
    piv = piv - 1
    dep = [int(i) for i in piv[rank:]]
    basis = [int(i) for i in piv[:rank]]
    involved: set[int] = set()
    Cbb = C[np.ix_(basis, basis)]
    for j in dep:
        coef = np.linalg.lstsq(Cbb, C[basis, j], rcond=None)[0]
        big = np.abs(coef) > 1e-6 * max(1.0, np.abs(coef).max())
        involved.update(basis[i] for i in np.nonzero(big)[0])
    return sorted(dep), sorted(involved)


def check_rank(gram: np.ndarray, names: Sequence[str], *, rtol: float = 1e-10,
               context: str = "regressors") -> None:
    """Warn with :class:`IdentifiabilityWarning` naming collinear columns.

    See :func:`collinear_columns` for the test.
    """
    found = collinear_columns(gram, rtol=rtol)
    if found is None:
        return
    dep, involved = found
    warnings.warn(IdentifiabilityWarning(
        f"{context} are collinear (numerical rank {gram.shape[0] - len(dep)} of "
        f"{gram.shape[0]}): columns {[names[j] for j in dep]} are linear combinations of "
        f"{[names[j] for j in involved]}; their coefficients are not identified"),
        stacklevel=3)


# ================================================================ result
@dataclass(frozen=True, slots=True, kw_only=True)
class NarxResult:
    """A fitted NARX model, eq. (1)-(3), with its likelihood and criteria.

    Attributes
    ----------
    coef : (k, p) ndarray
        Coefficients of the selected regressors (raw units), in the order of
        ``column_names``; ``y_t' = x_t' coef + e_t'``.
    column_names : tuple of str
        Selected regressors (AR lags, selected inputs' lags, ``"const"``).
    column_groups : (k,) ndarray of int
        -1 AR, -2 intercept, ``j`` input ``j``.
    ar : (na, p, p) ndarray
        ``A_i`` with ``y_t = sum_i A_i y_{t-i} + ...``.
    input_coef : (m, nb, p) ndarray
        ``b_{j,l}`` for lag ``first_lag + delays[j] + l``; zeros for inputs
        not selected.
    intercept : (p,) ndarray
        ``c`` (zeros when fitted without intercept).
    sigma : (p, p) ndarray
        Maximum-likelihood residual covariance ``E'E / n_eff``.
    rss : float
        ``trace(E'E)`` (the residual sum of squares for p = 1).
    llf, aic, bic : float
        See Notes.
    n_params : int
        ``M`` of the criteria.
    n_eff : int
        Number of equations.
    selected : tuple of int
        Indices of the input groups (columns of ``w``) in the model.
    selected_names : tuple of str
        Their names.
    na, nb, first_lag, max_lag : int
    delays : tuple of int
    output_names, input_names : tuple of str
    criterion : str or None
        Criterion used for the group selection (None: no selection).
    selection : SubsetResult or None
        Leaps-and-bounds details when a selection was made.

    Notes
    -----
    With ``Sigma_ML = E'E / n_eff`` and ``M = p * k + p (p + 1) / 2`` (``k``
    regressors including the intercept, times ``p`` outputs, plus the free
    elements of the noise covariance)::

        llf = -n_eff / 2 * (p ln(2 pi) + ln|Sigma_ML| + p)
        AIC = -2 llf + 2 M
        BIC = -2 llf + M ln(n_eff)
    """

    coef: np.ndarray
    column_names: tuple[str, ...]
    column_groups: np.ndarray
    ar: np.ndarray
    input_coef: np.ndarray
    intercept: np.ndarray
    sigma: np.ndarray
    rss: float
    llf: float
    aic: float
    bic: float
    n_params: int
    n_eff: int
    selected: tuple[int, ...]
    selected_names: tuple[str, ...]
    na: int
    nb: int
    first_lag: int
    max_lag: int
    delays: tuple[int, ...]
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    criterion: str | None
    selection: SubsetResult | None = field(default=None, repr=False)

    def predict(self, y: object, w: object) -> np.ndarray:
        """One-step predictions ``yhat_t`` for ``t = max_lag .. n-1``.

        Parameters
        ----------
        y : (n_samples, p) array_like
        w : (n_samples, m) array_like
            The same columns (all ``m`` of them) as in the fit.

        Returns
        -------
        (n_samples - max_lag, p) ndarray
        """
        c = check_narx_data(y, w, na=self.na, nb=self.nb, first_lag=self.first_lag,
                            delays=self.delays, names=self.input_names,
                            output_names=self.output_names)
        L, n = self.max_lag, c.n
        if c.max_lag != L:
            raise IdentificationError("internal: max_lag mismatch")
        out = np.broadcast_to(self.intercept, (n - L, c.p)).copy()
        for i in range(self.na):
            out += c.y[L - 1 - i:n - 1 - i] @ self.ar[i].T
        for j in self.selected:
            l0 = self.first_lag + self.delays[j]
            for l in range(self.nb):
                lag = l0 + l
                out += np.outer(c.w[L - lag:n - lag, j], self.input_coef[j, l])
        return out

    def residuals(self, y: object, w: object) -> np.ndarray:
        """``e_t = y_t - yhat_t`` for ``t = max_lag .. n-1``; (n_samples - max_lag, p)."""
        ya = _as_2d("y", y)
        return ya[self.max_lag:] - self.predict(y, w)

    def summary(self) -> str:
        """Plain-text table of the fit."""
        sel = ", ".join(self.selected_names) if self.selected_names else "(none)"
        lines = [
            f"NARX fit: p={len(self.output_names)}, na={self.na}, nb={self.nb}, "
            f"first_lag={self.first_lag}, n_eff={self.n_eff}",
            f"  input groups: {sel}",
            f"  selection: {self.criterion or 'none'}",
            f"  llf={self.llf:.6g}  AIC={self.aic:.6g}  BIC={self.bic:.6g}  M={self.n_params}",
            f"  rss={self.rss:.6g}  ln|Sigma|={np.linalg.slogdet(self.sigma)[1]:.6g}",
        ]
        if any(self.delays):
            lines.append("  delays: " + ", ".join(
                f"{nm}={d}" for nm, d in zip(self.input_names, self.delays)))
        return "\n".join(lines)


def gaussian_criteria(S: np.ndarray, n_eff: int, n_coef: int) -> tuple[float, float, float, int]:
    """llf, AIC, BIC and M from the residual cross-product matrix ``S = E'E`` (p x p).

    ``n_coef`` counts all regression coefficients (all outputs).  Formulas in
    :class:`NarxResult`.
    """
    p = S.shape[0]
    sign, logdet = np.linalg.slogdet(S / n_eff)
    if sign <= 0:
        raise IdentificationError("residual covariance is singular; the outputs are fitted "
                                  "exactly (too many regressors or a duplicated output)")
    llf = -0.5 * n_eff * (p * math.log(2.0 * math.pi) + logdet + p)
    M = n_coef + p * (p + 1) // 2
    return llf, -2.0 * llf + 2.0 * M, -2.0 * llf + M * math.log(n_eff), M


# =================================================================== fit
def fit_narx(y: object, w: object, *, na: int, nb: int,
             groups: Sequence[int] | None = None, criterion: str | None = "aic",
             forced: Sequence[int] = (), first_lag: int = 1,
             delays: Sequence[int] | None = None, intercept: bool = True,
             max_size: int | None = None,
             names: Sequence[str] | None = None,
             output_names: Sequence[str] | None = None,
             max_evaluations: int | None = None) -> NarxResult:
    """Fit the NARX model (eq. 1-3), selecting input groups by leaps and bounds.

    Parameters
    ----------
    y : (n_samples,) or (n_samples, p) array_like
        Outputs.
    w : (n_samples,) or (n_samples, m) array_like
        Input basis terms (columns of ``Basis.evaluate(u)``), one group each.
    na : int
        AR order (lags ``1..na`` of all outputs; always in the model).
    nb : int
        Lags per input group.
    groups : sequence of int, optional
        Candidate input groups (indices of columns of ``w``).  Default: all.
        Columns of ``w`` not listed are left out of the model.
    criterion : {"aic", "bic"} or None
        Select the subset of candidate groups minimising this criterion
        exactly (:func:`leaps_and_bounds`); None fits all candidates.
    forced : sequence of int
        Input groups always in the model (with the AR terms and intercept).
    first_lag : int
        Smallest input lag (0: direct feed-through allowed).
    delays : sequence of m int, optional
        Per-input lag offsets (see :func:`narx_design`).
    intercept : bool
        Include the constant.
    max_size : int, optional
        Largest number of free groups considered by the selection.
    names, output_names : sequence of str, optional
        Channel names for columns and messages.
    max_evaluations : int, optional
        Budget of the subset search (see :func:`leaps_and_bounds`); the
        result's ``selection.search_complete`` says whether it was exhausted.

    Returns
    -------
    NarxResult

    Raises
    ------
    DataError
        Bad data (see :func:`check_narx_data`).
    IdentifiabilityWarning
        Collinear regressors in the final model, naming the columns.

    Notes
    -----
    The coefficients are the least-squares (= Gaussian ML) estimates, solved
    by Cholesky from the Gram matrix assembled from lagged cross-products of
    the standardised signals (see :func:`lagged_moments`).  Let ``E`` be the
    ``(n_eff, p)`` residuals, ``Sigma_ML = E'E / n_eff``, ``k`` the number of
    regressors per output (including the intercept) and
    ``M = p k + p (p + 1) / 2``.  Then

        llf = -n_eff/2 (p ln 2 pi + ln|Sigma_ML| + p)
        AIC = -2 llf + 2 M
        BIC = -2 llf + M ln n_eff

    The selection minimises ``n_eff ln|E'E / n_eff| + 2 p k`` (AIC) or
    ``+ p k ln n_eff`` (BIC) over subsets of the candidate groups; these
    differ from the criteria above by ``n_eff p (ln 2 pi + 1) + p (p + 1)``
    (resp. ``p (p + 1) / 2 ln n_eff``), the same for every subset, so they
    order subsets identically.
    """
    from ._leaps import _leaps_from_moments

    c = check_narx_data(y, w, na=na, nb=nb, first_lag=first_lag, delays=delays,
                        names=names, output_names=output_names)
    if criterion is not None and criterion not in _CRITERIA:
        raise IdentificationError(f"criterion must be one of {_CRITERIA} or None; got {criterion!r}")
    cand = list(range(c.m)) if groups is None else [int(g) for g in groups]
    forced_in = [int(g) for g in forced]
    for label, lst in (("groups", cand), ("forced", forced_in)):
        bad = [g for g in lst if not 0 <= g < c.m]
        if bad:
            raise IdentificationError(f"{label} must index columns of w (0..{c.m - 1}); got {bad}")
    if len(set(cand)) != len(cand):
        raise IdentificationError(f"groups must be distinct; got {cand}")
    free = [g for g in cand if g not in forced_in]
    cols, cnames, group = _columns(c)
    z = np.concatenate([c.y, c.w], axis=1)
    mom = lagged_moments(z, c.max_lag, center=intercept)
    targets = [(a, 0) for a in range(c.p)]
    group_arr = np.asarray(group, dtype=int)
    ar_idx = np.nonzero(group_arr == -1)[0]
    forced_idx = np.concatenate([ar_idx] + [np.nonzero(group_arr == g)[0] for g in forced_in]
                                ).astype(int)
    selection = None
    if criterion is not None and free:
        free_idx = np.concatenate([np.nonzero(group_arr == g)[0] for g in free])
        allc = [cols[i] for i in np.concatenate([forced_idx, free_idx])]
        XtX = mom.block(allc, allc, intercept)
        Xty = mom.block(allc, targets, intercept)
        yty = mom.block(targets, targets, intercept)
        # raw output units, so the reported RSS are those of the data
        sd_y = mom.sd[:c.p]
        Xty = Xty * sd_y[None, :]
        yty = yty * np.outer(sd_y, sd_y)
        labels = [-1] * forced_idx.size + [int(g) for g in group_arr[free_idx]]
        selection = _leaps_from_moments(
            XtX, Xty, yty, n_obs=mom.n_eff, groups=labels, forced=(-1,) if forced_idx.size else (),
            max_size=max_size, criterion=criterion, nbest=1,
            extra_coef=int(bool(intercept)), table=False, max_evaluations=max_evaluations)
        selected = sorted(forced_in + [int(g) for g in selection.chosen])
    else:
        selected = sorted(set(forced_in) | set(free))
    keep = np.concatenate([ar_idx] + [np.nonzero(group_arr == g)[0] for g in selected]
                          ).astype(int)
    keep.sort()
    kcols = [cols[i] for i in keep]
    knames = [cnames[i] for i in keep]
    G = mom.block(kcols, kcols, intercept)
    g_y = mom.block(kcols, targets, intercept)
    Syy = mom.block(targets, targets, intercept)
    check_rank(G, knames, context="NARX regressors")
    beta, S = _solve(G, g_y, Syy)
    # back to raw units
    sd_t = mom.sd[:c.p]
    sd_x = mom.sd[[q[0] for q in kcols]]
    coef = beta * sd_t[None, :] / sd_x[:, None] if kcols else np.zeros((0, c.p))
    S = S * np.outer(sd_t, sd_t)
    if intercept:
        xbar = mom.means(kcols) * sd_x + mom.mu[[q[0] for q in kcols]]
        ybar = mom.means(targets) * sd_t + mom.mu[:c.p]
        c0 = ybar - xbar @ coef
    else:
        c0 = np.zeros(c.p)
    n_coef = c.p * (len(kcols) + int(bool(intercept)))
    llf, aic, bic, M = gaussian_criteria(S, mom.n_eff, n_coef)
    ar = np.zeros((c.na, c.p, c.p))
    bcoef = np.zeros((c.m, c.nb, c.p))
    for r, i in enumerate(keep):
        ch, lag = cols[i]
        if group[i] == -1:
            ar[lag - 1, :, ch] = coef[r]
        else:
            j = group[i]
            bcoef[j, lag - c.first_lag - c.delays[j]] = coef[r]
    full_coef = np.vstack([coef, c0[None, :]]) if intercept else coef
    full_names = knames + (["const"] if intercept else [])
    full_groups = np.asarray([group[i] for i in keep] + ([-2] if intercept else []), dtype=int)
    return NarxResult(
        coef=full_coef, column_names=tuple(full_names), column_groups=full_groups,
        ar=ar, input_coef=bcoef, intercept=c0, sigma=S / mom.n_eff,
        rss=float(np.trace(S)), llf=llf, aic=aic, bic=bic, n_params=M, n_eff=mom.n_eff,
        selected=tuple(selected), selected_names=tuple(c.input_names[g] for g in selected),
        na=c.na, nb=c.nb, first_lag=c.first_lag, max_lag=c.max_lag, delays=c.delays,
        output_names=c.output_names, input_names=c.input_names, criterion=criterion,
        selection=selection)


def _solve(G: np.ndarray, g_y: np.ndarray, Syy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least squares from moments: ``beta = G^-1 g_y``, ``S = Syy - g_y' beta``.

    Cholesky when ``G`` is positive definite, else the minimum-norm solution
    (the caller has already warned about the rank).
    """
    if G.shape[0] == 0:
        return np.zeros((0, Syy.shape[0])), Syy.copy()
    try:
        Lg = np.linalg.cholesky(G)
        beta = np.linalg.solve(Lg.T, np.linalg.solve(Lg, g_y))
    except np.linalg.LinAlgError:
        beta = np.linalg.lstsq(G, g_y, rcond=1e-12)[0]
    S = Syy - g_y.T @ beta
    S = 0.5 * (S + S.T)
    return beta, S
