"""The NARX regression problem of §II (eqs. 1-3): validated data, regressor columns, design.

:func:`check_narx_data` validates the data and lag orders once, at the public
boundary of every NARX computation (fit, delay tests); :func:`regressor_columns`
lists the (channel, lag) regressors; :func:`narx_design` builds the explicit
regressor matrix, for inspection and as the oracle of the moment-based fits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._errors import DataError, IdentificationError

__all__ = ["NarxData", "check_narx_data", "RegressorColumns", "regressor_columns",
           "NarxDesign", "narx_design"]


# ============================================================ validation
@dataclass(frozen=True, slots=True, kw_only=True)
class NarxData:
    """Validated NARX data and lag structure (:func:`check_narx_data`); immutable.

    Attributes
    ----------
    y : (n, p) ndarray
    w : (n, m) ndarray
    output_names, input_names : tuple of str
    na, nb, first_lag : int
    delays : tuple of int
        Per-input lag offsets.
    max_lag : int
        The largest lag of the regression.
    """

    y: np.ndarray
    w: np.ndarray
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
                    n_extra: int = 0) -> NarxData:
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
    return NarxData(y=ya, w=wa, output_names=onames, input_names=inames, na=na, nb=nb,
                    first_lag=first_lag, delays=dl, max_lag=max_lag)


# ================================================================ design
def _lag_name(name: str, lag: int) -> str:
    return f"{name}[t]" if lag == 0 else f"{name}[t-{lag}]"


@dataclass(frozen=True, slots=True, kw_only=True)
class RegressorColumns:
    """The regressors of a NARX problem other than the intercept; immutable.

    Attributes
    ----------
    pairs : tuple of (int, int)
        ``(channel, lag)`` per column; channels ``0..p-1`` are the outputs,
        ``p + j`` input ``j``.  AR lags first (lag-major), then each input's lags.
    names : tuple of str
        ``"afr[t-1]"``, ``"fpw^2[t-3]"``.
    groups : (k,) ndarray of int
        -1 for AR columns, ``j`` for the lags of input ``j``.
    """

    pairs: tuple[tuple[int, int], ...]
    names: tuple[str, ...]
    groups: np.ndarray

    def of_groups(self, groups: Sequence[int]) -> np.ndarray:
        """Column indices of the given groups, group by group (each in lag order)."""
        parts = [np.nonzero(self.groups == g)[0] for g in groups]
        return np.concatenate(parts).astype(int) if parts else np.zeros(0, dtype=int)


def regressor_columns(c: NarxData) -> RegressorColumns:
    """The AR and input-lag columns of the validated problem ``c`` (eqs. 1-3)."""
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
    return RegressorColumns(pairs=tuple(cols), names=tuple(names),
                            groups=np.asarray(group, dtype=int))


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
    cols = regressor_columns(c)
    z = np.concatenate([c.y, c.w], axis=1)
    L, n = c.max_lag, c.n
    X = np.empty((n - L, len(cols.pairs) + int(bool(intercept))))
    for k, (ch, lag) in enumerate(cols.pairs):
        X[:, k] = z[L - lag:n - lag, ch]
    cnames, group = list(cols.names), list(cols.groups)
    if intercept:
        X[:, -1] = 1.0
        cnames.append("const")
        group.append(-2)
    return NarxDesign(X=X, target=c.y[L:].copy(), column_names=tuple(cnames),
                      groups=np.asarray(group, dtype=int), intercept=bool(intercept),
                      max_lag=L, n_eff=n - L, delays=c.delays)
