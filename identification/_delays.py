"""Delay estimation by sequential likelihood-ratio tests on an ARX/NARX fit (§II).

The paper determines "the delays between the various inputs and outputs of
the NARX model ... by hypothesis testing (Larimore, 2003)" and then removes
them so that the state-space model needs fewer states, keeping delay blocks
at the inputs.  :func:`estimate_delays` does the tests, :func:`advance_inputs`
removes the delays from the data.

One Gram matrix of the full NARX regression (eq. 1-3, all inputs with lags
``first_lag .. first_lag + nb - 1``) is built from lagged cross-products and
inverted once; every test statistic then follows from the coefficients and
the inverse Gram matrix: the residual cross-product of the model with the
first ``k`` lags of input ``j`` set to zero is

    S_k = S + B_{R_k}' (V_{R_k R_k})^{-1} B_{R_k},

``V = (X'X)^{-1}``, ``B`` the full-model coefficients and ``R_k`` the first
``k`` lag columns of input ``j``.  Because the ``R_k`` are nested leading
blocks, one Cholesky factor ``V_PP = L L'`` of input ``j``'s block gives all of
them: with ``Z = L^{-1} B_P``, ``S_k = S + sum_{i<k} Z_i' Z_i``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.stats

from ._basis import Basis
from ._errors import DataError, IdentificationError
from ._linalg import check_rank
from ._moments import lagged_moments
from ._narx_design import NarxData, check_narx_data, regressor_columns

__all__ = ["DelayResult", "LagTest", "estimate_delays", "advance_inputs", "term_delays",
           "delay_blocks", "DelaysRemoved", "remove_delays"]


class LagTest(NamedTuple):
    """One sequential test: is the coefficient of ``w_{j, t-lag}`` zero?

    Attributes
    ----------
    lag : int
        The lag tested (``first_lag + k``).
    statistic : float
        LR statistic ``n_eff (ln det S_{k+1} - ln det S_k)`` (or the F value).
    df : int
        Degrees of freedom (``p``; for F the numerator df 1).
    pvalue : float
        ``chi2.sf(statistic, df)`` (or ``f.sf(statistic, 1, n_eff - K + k)``).
    """

    lag: int
    statistic: float
    df: int
    pvalue: float


@dataclass(frozen=True, slots=True, kw_only=True)
class DelayResult:
    """Estimated input delays and the tests behind them.

    Attributes
    ----------
    delays : tuple of int
        Per column of ``w``: the lag of the first significant coefficient,
        ``first_lag + (number of leading zero lags)``; a delay of ``d`` means
        ``y_t`` depends on ``w_{t-d}, w_{t-d-1}, ...``.
    names : tuple of str
        Input names.
    tests : tuple of tuple of LagTest
        Per input, the sequential tests performed, in lag order; the last one
        is the first significant test unless the input is ``capped``.
    capped : tuple of bool
        True where no tested lag was significant and the delay was set to
        ``max_delay`` (the input may have no detectable effect at all).
    alpha : float
        Significance level of each test.
    test : str
        ``"lr"`` or ``"f"``.
    first_lag, max_delay, na, nb, n_eff : int
        Fit settings; ``n_eff`` equations.
    """

    delays: tuple[int, ...]
    names: tuple[str, ...]
    tests: tuple[tuple[LagTest, ...], ...]
    capped: tuple[bool, ...]
    alpha: float
    test: str
    first_lag: int
    max_delay: int
    na: int
    nb: int
    n_eff: int

    def as_dict(self) -> dict[str, int]:
        """``{name: delay}``."""
        return dict(zip(self.names, self.delays))

    def summary(self) -> str:
        """One line per input: delay and the decisive test."""
        w = max([len(n) for n in self.names] + [5])
        lines = [f"Delays by sequential {self.test.upper()} tests (alpha={self.alpha:g}, "
                 f"na={self.na}, nb={self.nb}, lags {self.first_lag}..{self.first_lag + self.nb - 1}"
                 f", n_eff={self.n_eff})",
                 f"  {'input':<{w}}  delay  decisive test"]
        for name, d, tst, cap in zip(self.names, self.delays, self.tests, self.capped):
            if cap or not tst:
                what = "no significant lag up to max_delay (capped)"
            else:
                t = tst[-1]
                what = f"lag {t.lag}: stat={t.statistic:.4g}, df={t.df}, p={t.pvalue:.3g}"
            lines.append(f"  {name:<{w}}  {d:5d}  {what}")
        return "\n".join(lines)


def estimate_delays(y: object, w: object, *, na: int, nb: int, alpha: float = 0.01,
                    max_delay: int | None = None, names: Sequence[str] | None = None,
                    first_lag: int = 0, output_names: Sequence[str] | None = None,
                    test: str = "lr") -> DelayResult:
    """Delay of each input by sequential tests on the full NARX fit (§II; Larimore 2003).

    Parameters
    ----------
    y : (n_samples,) or (n_samples, p) array_like
        Outputs.
    w : (n_samples,) or (n_samples, m) array_like
        Input terms (one column per input or basis term).
    na : int
        AR order of the test regression.
    nb : int
        Lags per input: ``first_lag .. first_lag + nb - 1``.
    alpha : float
        Level of each test, in (0, 1).
    max_delay : int, optional
        Largest delay reported, ``first_lag <= max_delay <= first_lag + nb - 1``
        (default the upper limit: at least one lag is always kept).
    names, output_names : sequence of str, optional
        Channel names.
    first_lag : int
        Smallest lag in the regression; 0 (default) allows a delay of 0, a
        direct feed-through.
    test : {"lr", "f"}
        Likelihood-ratio (chi-square, any p) or exact F (p = 1 only).

    Returns
    -------
    DelayResult

    Notes
    -----
    Procedure, for each input ``j`` separately, all other inputs keeping all
    their lags and the AR terms and intercept always in.  Let ``M_k`` be the
    model in which the first ``k`` lags of input ``j`` (lags
    ``first_lag .. first_lag + k - 1``) are zero, ``M_0`` the full model, and
    ``S_k`` its residual cross-product matrix.  For ``k = 0, 1, ...,
    max_delay - first_lag - 1``, test ``H0: M_{k+1}`` against ``M_k`` (the
    coefficient(s) of lag ``first_lag + k`` zero, given that the earlier lags
    are zero) with

        LR_k = n_eff (ln det S_{k+1} - ln det S_k)  ~  chi2(p)   under H0,

    or, for ``p = 1``, ``F_k = (RSS_{k+1} - RSS_k) / (RSS_k / (n_eff - K + k))``
    ``~ F(1, n_eff - K + k)`` with ``K`` the coefficients of the full model.
    Stop at the first ``k`` with p-value ``< alpha``: the delay is
    ``first_lag + k``, the largest number of leading lags all found zero.  If
    no test is significant the delay is ``max_delay`` (``capped``).

    Each test has level ``alpha``, so an input of true delay ``d`` is
    declared earlier with probability about ``1 - (1 - alpha)^(d - first_lag)``;
    choose ``alpha`` accordingly (e.g. ``alpha = 0.001`` for delays up to 12).
    """
    c = check_narx_data(y, w, na=na, nb=nb, first_lag=first_lag, names=names,
                        output_names=output_names)
    if not (isinstance(alpha, (float, int)) and 0.0 < float(alpha) < 1.0):
        raise IdentificationError(f"alpha must be in (0, 1); got {alpha!r}")
    if test not in ("lr", "f"):
        raise IdentificationError(f"test must be 'lr' or 'f'; got {test!r}")
    if test == "f" and c.p != 1:
        raise IdentificationError(f"test='f' needs one output; y has {c.p} — use test='lr'")
    if c.m == 0:
        raise DataError("w has no columns; there is no input delay to estimate")
    top = c.first_lag + c.nb - 1
    md = top if max_delay is None else int(max_delay)
    if not c.first_lag <= md <= top:
        raise IdentificationError(
            f"max_delay must be between first_lag={c.first_lag} and first_lag + nb - 1 = {top} "
            f"(increase nb to test longer delays); got {max_delay}")
    fits = _nested_fits(c)
    delays: list[int] = []
    tests: list[tuple[LagTest, ...]] = []
    capped: list[bool] = []
    n_steps = md - c.first_lag  # tests k = 0 .. n_steps-1
    for j in range(c.m):
        steps = _sequential_tests(fits, j, n_steps, first_lag=c.first_lag, alpha=alpha,
                                  test=test)
        found = steps[-1].lag if steps and steps[-1].pvalue < alpha else None
        delays.append(md if found is None else found)
        capped.append(found is None and n_steps > 0)
        tests.append(steps)
    return DelayResult(delays=tuple(delays), names=c.input_names, tests=tuple(tests),
                       capped=tuple(capped), alpha=float(alpha), test=test,
                       first_lag=c.first_lag, max_delay=md, na=c.na, nb=c.nb, n_eff=fits.n_eff)


@dataclass(frozen=True, slots=True, kw_only=True)
class _NestedFits:
    """Residual cross-products of the models with the first ``k`` lags of one input zeroed."""

    S: np.ndarray       # (m, nb + 1, p, p): S[j, k] = S_k of input j
    logdet: np.ndarray  # (m, nb + 1): ln det S[j, k]
    n_eff: int
    n_coef: int         # coefficients of the full model, intercept included


def _nested_fits(c: NarxData) -> _NestedFits:
    """``S_k = S + sum_{i<k} Z_i' Z_i`` per input from one inverse Gram matrix (module notes)."""
    cols = regressor_columns(c)
    mom = lagged_moments(np.concatenate([c.y, c.w], axis=1), c.max_lag, center=True)
    targets = [(a, 0) for a in range(c.p)]
    G = mom.block(cols.pairs, cols.pairs, True)
    g_y = mom.block(cols.pairs, targets, True)
    Syy = mom.block(targets, targets, True)
    check_rank(G, cols.names, context="delay-test regressors")
    try:
        # numpy's LAPACK, not scipy's: scipy ships a second OpenBLAS whose threads
        # contend with numpy's spinning ones right after the big products (0.25 s vs 2 ms)
        Lg = np.linalg.cholesky(G)
    except np.linalg.LinAlgError as exc:
        raise IdentificationError("the delay-test regressors are collinear; "
                                  "remove the redundant inputs") from exc
    Li = np.linalg.solve(Lg, np.eye(G.shape[0]))
    V = Li.T @ Li
    B = V @ g_y
    S = Syy - g_y.T @ B
    S = 0.5 * (S + S.T)
    P = np.stack([np.nonzero(cols.groups == j)[0] for j in range(c.m)])  # (m, nb), lag order
    VPP = V[P[:, :, None], P[:, None, :]]
    L = np.linalg.cholesky(VPP)  # (m, nb, nb)
    Zs = np.linalg.solve(L, B[P])  # (m, nb, p): L^-1 B_P, batched triangular
    outer = np.einsum("mka,mkb->mkab", Zs, Zs)
    Sk = S[None, None] + np.concatenate(
        [np.zeros((c.m, 1, c.p, c.p)), np.cumsum(outer, axis=1)], axis=1)  # (m, nb+1, p, p)
    if c.p == 1:
        ld = np.log(Sk[..., 0, 0])
    else:
        sign, ld = np.linalg.slogdet(Sk)
        if np.any(sign <= 0):
            raise IdentificationError("residual covariance is singular in the delay tests")
    return _NestedFits(S=Sk, logdet=ld, n_eff=mom.n_eff, n_coef=len(cols.pairs) + 1)


def _sequential_tests(fits: _NestedFits, j: int, n_steps: int, *, first_lag: int,
                      alpha: float, test: str) -> tuple[LagTest, ...]:
    """Input ``j``'s tests of lags ``first_lag, first_lag + 1, ...`` up to the first significant."""
    p = fits.S.shape[-1]
    steps: list[LagTest] = []
    for k in range(n_steps):
        lag = first_lag + k
        if test == "lr":
            stat = float(fits.n_eff * (fits.logdet[j, k + 1] - fits.logdet[j, k]))
            stat = max(stat, 0.0)
            df = p
            pv = float(scipy.stats.chi2.sf(stat, df))
        else:
            rss0, rss1 = float(fits.S[j, k, 0, 0]), float(fits.S[j, k + 1, 0, 0])
            df2 = fits.n_eff - fits.n_coef + k
            stat = max((rss1 - rss0) / (rss0 / df2), 0.0)
            df = 1
            pv = float(scipy.stats.f.sf(stat, 1, df2))
        steps.append(LagTest(lag=lag, statistic=stat, df=df, pvalue=pv))
        if pv < alpha:
            break
    return tuple(steps)


def advance_inputs(w: object, delays: Sequence[int], keep: int = 1) -> np.ndarray:
    """Remove estimated delays from the inputs, leaving ``keep`` samples of delay (§II).

    Input ``j`` is shifted by ``a_j = max(delays[j] - keep, 0)`` samples so
    that its first effect on the output, at lag ``delays[j]`` of the original
    signal, appears at lag ``min(delays[j], keep)`` of the shifted one:

        v_j(t) = w_j(t - a_j),      t = A .. n-1,   A = max_j a_j,

    returned as rows ``0 .. n-A-1`` (row ``r`` is time ``A + r``), so the result
    is aligned with ``y[A:]``.  This is the paper's "inputs advanced to remove
    the delays": relative to the shifted inputs the outputs are advanced by
    ``a_j``.  The model then applies the same shift as a delay block
    (``InnovationsModel.delay`` with ``input_delays = a``) and its state-space
    part sees each input with delay ``min(d_j, keep)``; ``keep = 1`` leaves no
    direct feed-through on any input whose delay is at least one (a fed-back
    input must never feed through).

    Parameters
    ----------
    w : (n_samples, m) array_like
        Inputs.
    delays : sequence of m int
        Estimated delays (:attr:`DelayResult.delays`).
    keep : int
        Samples of delay to keep (>= 0).

    Returns
    -------
    (n_samples - A, m) ndarray

    Examples
    --------
    >>> advance_inputs(np.arange(10.0).reshape(5, 2), [3, 1])
    array([[0., 5.],
           [2., 7.],
           [4., 9.]])
    """
    wa = np.asarray(w, dtype=float)
    if wa.ndim == 1:
        wa = wa[:, None]
    if wa.ndim != 2:
        raise DataError(f"w must have shape (n_samples, m); got {wa.shape}")
    d = [int(x) for x in delays]
    if len(d) != wa.shape[1]:
        raise DataError(f"delays must have one entry per column of w ({wa.shape[1]}); "
                        f"got {len(d)}")
    if any(x < 0 for x in d):
        raise IdentificationError(f"delays must be >= 0; got {d}")
    if isinstance(keep, bool) or int(keep) != keep or keep < 0:
        raise IdentificationError(f"keep must be a non-negative integer; got {keep!r}")
    a = [max(x - int(keep), 0) for x in d]
    n = wa.shape[0]
    A = max(a, default=0)
    if A >= n:
        raise DataError(f"delays up to {A} samples leave no data from {n} samples")
    out = np.empty((n - A, wa.shape[1]))
    for j, aj in enumerate(a):
        out[:, j] = wa[A - aj:n - aj, j]
    return out



def term_delays(basis: Basis, channel_delays: Sequence[int],
                input_names: Sequence[str]) -> tuple[int, ...]:
    """Delay of each term of ``basis``: the smallest delay of the raw channels it uses.

    Parameters
    ----------
    basis : Basis
    channel_delays : sequence of int
        Delay of each channel of ``input_names``.
    input_names : sequence of str
    """
    index = {c: i for i, c in enumerate(input_names)}
    return tuple(min(channel_delays[index[c]] for c in t.channels) for t in basis.terms)


def delay_blocks(delays: Sequence[int]) -> tuple[int, ...]:
    """Delay block of each term, ``max(d - 1, 0)``: one sample of delay stays in the state part."""
    return tuple(max(d - 1, 0) for d in delays)


@dataclass(frozen=True, slots=True, kw_only=True)
class DelaysRemoved:
    """Terms with their delays removed (one sample kept) and the outputs on the same rows.

    Attributes
    ----------
    w : (n_samples - trim, m) ndarray
        :func:`advance_inputs` of the terms with ``keep=1``.
    y : (n_samples - trim, p) ndarray
        The outputs from row ``trim`` on.
    term_delays : tuple of int
        Delay of each term (:func:`term_delays`).
    blocks : tuple of int
        Delay block of each term (:func:`delay_blocks`).
    trim : int
        ``max(blocks)``: start-up rows without a delayed input, dropped.
    """

    w: np.ndarray
    y: np.ndarray
    term_delays: tuple[int, ...]
    blocks: tuple[int, ...]
    trim: int

    @property
    def n_samples(self) -> int:
        return self.y.shape[0]


def remove_delays(z: np.ndarray, y: np.ndarray, basis: Basis, channel_delays: Sequence[int],
                  input_names: Sequence[str]) -> DelaysRemoved:
    """Advance the terms ``z`` of ``basis`` by their delays less one sample and trim ``y`` to match.

    Parameters
    ----------
    z : (n_samples, m) ndarray
        The terms of ``basis`` (columns in basis order).
    y : (n_samples, p) ndarray
    basis : Basis
    channel_delays : sequence of int
        Delay of each raw channel of ``input_names``.
    input_names : sequence of str

    Returns
    -------
    DelaysRemoved
    """
    td = term_delays(basis, channel_delays, input_names)
    blocks = delay_blocks(td)
    trim = max(blocks, default=0)
    return DelaysRemoved(w=advance_inputs(z, td, keep=1), y=y[trim:], term_delays=td,
                         blocks=blocks, trim=trim)
