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

Everything is computed from lagged cross-products of the data
(:func:`identification._moments.lagged_moments`), never from a loop over
samples, so a fit at N = 117,230 costs a few matrix products of size
``(p + m) x N``.  The problem itself (validation, regressor columns, the
explicit design matrix that serves as the test oracle) is in
:mod:`identification._narx_design`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ._criteria import check_criterion, criterion_value
from ._errors import IdentificationError
from ._leaps import SubsetResult, leaps_from_moments
from ._linalg import check_rank
from ._moments import RegressionMoments, lagged_moments
from ._narx_design import NarxData, RegressorColumns, check_narx_data, regressor_columns

__all__ = ["NarxResult", "GaussianCriteria", "gaussian_criteria", "fit_narx"]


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
        return self._predict(self._check(y, w))

    def residuals(self, y: object, w: object) -> np.ndarray:
        """``e_t = y_t - yhat_t`` for ``t = max_lag .. n-1``; (n_samples - max_lag, p)."""
        c = self._check(y, w)
        return c.y[self.max_lag:] - self._predict(c)

    def _check(self, y: object, w: object) -> NarxData:
        c = check_narx_data(y, w, na=self.na, nb=self.nb, first_lag=self.first_lag,
                            delays=self.delays, names=self.input_names,
                            output_names=self.output_names)
        if c.max_lag != self.max_lag:
            raise IdentificationError("internal: max_lag mismatch")
        return c

    def _predict(self, c: NarxData) -> np.ndarray:
        L, n = self.max_lag, c.n
        out = np.broadcast_to(self.intercept, (n - L, c.p)).copy()
        for i in range(self.na):
            out += c.y[L - 1 - i:n - 1 - i] @ self.ar[i].T
        for j in self.selected:
            l0 = self.first_lag + self.delays[j]
            for l in range(self.nb):
                lag = l0 + l
                out += np.outer(c.w[L - lag:n - lag, j], self.input_coef[j, l])
        return out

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


@dataclass(frozen=True, slots=True, kw_only=True)
class GaussianCriteria:
    """Log-likelihood and criteria of a Gaussian regression fit; immutable.

    Attributes
    ----------
    llf : float
        ``-n_eff / 2 (p ln 2 pi + ln|Sigma_ML| + p)``.
    aic, bic : float
        ``-2 llf + 2 M`` and ``-2 llf + M ln n_eff``
        (:func:`identification._criteria.criterion_value`).
    n_params : int
        ``M``: the regression coefficients (all outputs) plus ``p (p + 1) / 2``.
    """

    llf: float
    aic: float
    bic: float
    n_params: int


def gaussian_criteria(S: np.ndarray, n_eff: int, n_coef: int) -> GaussianCriteria:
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
    return GaussianCriteria(llf=llf, aic=criterion_value("aic", llf, M, n_eff),
                            bic=criterion_value("bic", llf, M, n_eff), n_params=M)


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
    the standardised signals (:func:`identification._moments.lagged_moments`).
    Let ``E`` be the ``(n_eff, p)`` residuals, ``Sigma_ML = E'E / n_eff``, ``k`` the number of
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

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> w = rng.standard_normal((500, 2))
    >>> y = np.zeros(500)
    >>> for t in range(1, 500):
    ...     y[t] = 0.5 * y[t - 1] + w[t - 1, 0] + 0.01 * rng.standard_normal()
    >>> r = fit_narx(y, w, na=1, nb=1, criterion="bic", names=["a", "b"])
    >>> r.selected_names, round(float(r.ar[0, 0, 0]), 2)
    (('a',), 0.5)
    """
    c = check_narx_data(y, w, na=na, nb=nb, first_lag=first_lag, delays=delays,
                        names=names, output_names=output_names)
    check_criterion(criterion, allow_none=True)
    forced_in, free = _check_groups(c.m, groups, forced)
    cols = regressor_columns(c)
    mom = lagged_moments(np.concatenate([c.y, c.w], axis=1), c.max_lag, center=intercept)
    selection = None
    if criterion is not None and free:
        selection = _select_groups(mom, cols, c.p, forced_in, free, criterion=criterion,
                                   intercept=intercept, max_size=max_size,
                                   max_evaluations=max_evaluations)
        selected = sorted(forced_in + [int(g) for g in selection.chosen])
    else:
        selected = sorted(set(forced_in) | set(free))
    return _fit_groups(c, cols, mom, selected, intercept=intercept, criterion=criterion,
                       selection=selection)


def _check_groups(m: int, groups: Sequence[int] | None,
                  forced: Sequence[int]) -> tuple[list[int], list[int]]:
    """``(forced, free)`` input groups, checked to index the ``m`` columns of ``w``."""
    cand = list(range(m)) if groups is None else [int(g) for g in groups]
    forced_in = [int(g) for g in forced]
    for label, lst in (("groups", cand), ("forced", forced_in)):
        bad = [g for g in lst if not 0 <= g < m]
        if bad:
            raise IdentificationError(f"{label} must index columns of w (0..{m - 1}); got {bad}")
    if len(set(cand)) != len(cand):
        raise IdentificationError(f"groups must be distinct; got {cand}")
    return forced_in, [g for g in cand if g not in forced_in]


def _select_groups(mom: RegressionMoments, cols: RegressorColumns, p: int,
                   forced_in: Sequence[int], free: Sequence[int], *, criterion: str,
                   intercept: bool, max_size: int | None,
                   max_evaluations: int | None) -> SubsetResult:
    """Leaps and bounds over the ``free`` input groups, AR and ``forced_in`` always in."""
    targets = [(a, 0) for a in range(p)]
    forced_idx = cols.of_groups([-1] + list(forced_in))
    free_idx = cols.of_groups(free)
    allc = [cols.pairs[i] for i in np.concatenate([forced_idx, free_idx])]
    # raw output units, so the reported RSS are those of the data
    sd_y = mom.sd[:p]
    XtX = mom.block(allc, allc, intercept)
    Xty = mom.block(allc, targets, intercept) * sd_y[None, :]
    yty = mom.block(targets, targets, intercept) * np.outer(sd_y, sd_y)
    labels = [-1] * forced_idx.size + [int(g) for g in cols.groups[free_idx]]
    return leaps_from_moments(
        XtX, Xty, yty, n_obs=mom.n_eff, groups=labels, forced=(-1,) if forced_idx.size else (),
        max_size=max_size, criterion=criterion, nbest=1, extra_coef=int(bool(intercept)),
        table=False, max_evaluations=max_evaluations)


def _fit_groups(c: NarxData, cols: RegressorColumns, mom: RegressionMoments,
                selected: Sequence[int], *, intercept: bool, criterion: str | None,
                selection: SubsetResult | None) -> NarxResult:
    """Least squares on the AR columns and the ``selected`` input groups, in raw units."""
    keep = np.sort(cols.of_groups([-1] + list(selected)))
    kcols = [cols.pairs[i] for i in keep]
    knames = [cols.names[i] for i in keep]
    targets = [(a, 0) for a in range(c.p)]
    G = mom.block(kcols, kcols, intercept)
    check_rank(G, knames, context="NARX regressors")
    beta, S = _solve(G, mom.block(kcols, targets, intercept),
                     mom.block(targets, targets, intercept))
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
    crit = gaussian_criteria(S, mom.n_eff, c.p * (len(kcols) + int(bool(intercept))))
    ar, bcoef = _unpack(c, cols, keep, coef)
    extra = ["const"] if intercept else []
    return NarxResult(
        coef=np.vstack([coef, c0[None, :]]) if intercept else coef,
        column_names=tuple(knames + extra),
        column_groups=np.asarray([int(cols.groups[i]) for i in keep] + [-2] * len(extra),
                                 dtype=int),
        ar=ar, input_coef=bcoef, intercept=c0, sigma=S / mom.n_eff,
        rss=float(np.trace(S)), llf=crit.llf, aic=crit.aic, bic=crit.bic,
        n_params=crit.n_params, n_eff=mom.n_eff, selected=tuple(selected),
        selected_names=tuple(c.input_names[g] for g in selected),
        na=c.na, nb=c.nb, first_lag=c.first_lag, max_lag=c.max_lag, delays=c.delays,
        output_names=c.output_names, input_names=c.input_names, criterion=criterion,
        selection=selection)


def _unpack(c: NarxData, cols: RegressorColumns, keep: np.ndarray,
            coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(ar, input_coef)`` of :class:`NarxResult` from the coefficients of the kept columns."""
    ar = np.zeros((c.na, c.p, c.p))
    bcoef = np.zeros((c.m, c.nb, c.p))
    for r, i in enumerate(keep):
        ch, lag = cols.pairs[i]
        j = int(cols.groups[i])
        if j == -1:
            ar[lag - 1, :, ch] = coef[r]
        else:
            bcoef[j, lag - c.first_lag - c.delays[j]] = coef[r]
    return ar, bcoef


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
