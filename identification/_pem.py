"""Prediction-error refinement of a one-output innovations model (common-denominator form).

The one-step predictor of an order-``n`` innovations model with one output,

    x(t+1) = (Phi - K H) x(t) + (G - K A) w(t) + K y(t),
    yhat(t) = H x(t) + A w(t),

is, in transfer-function form, ``yhat(t) = sum_i N_i(q) / D(q) v_i(t)`` over
the signals ``v = [w, y]``: one common denominator ``D(q) = 1 + a_1 q^-1 +
... + a_n q^-n`` (the characteristic polynomial of ``Phi - K H``) and one
numerator per signal, ``N_i(q) = sum_l b_il q^-l`` (lags ``1..n``, and lag 0
for a feed-through term).  That parametrisation has exactly the
``n (m + 2)`` parameters counted by :func:`identification._order.n_parameters`
for ``p = 1`` and no similarity freedom, so it is the natural coordinate
system for minimising the prediction error (Ljung, *System Identification*,
2nd ed., §4.2 and §7; Larimore's eq. 4 likelihood with ``R`` at its ML
value is ``N/2 ln(sum nu^2 / N)`` plus a constant).

Given ``D`` the predictor is linear in the ``b``: filter every signal by
``1 / D`` (a linear time-invariant filter, :func:`scipy.signal.lfilter`) and
regress ``y`` on the lagged filtered signals.  The ``a`` are found by
variable projection (Golub & Pereyra 1973) with Kaufman's Jacobian and
Levenberg-Marquardt damping: with ``yhat = X(a) b(a)``,
``d yhat / d a_k = -q^-k (yhat / D)`` at fixed ``b``, so the projected
Jacobian of the residual is ``P_X^perp q^-k (yhat / D)`` -- one more filter
pass per iteration.  Steps that would make ``D`` unstable (an unstable
predictor) are rejected.

Why it is here: under output feedback *without* excitation of the fed-back
input, ``u_c(t) = -k y(t)``, the lagged ``u_c`` regressors of the high-order
ARX that corrects the CVA future are copies of lagged ``y`` regressors, so
the CVA estimate is not consistent.  When ``u_c`` acts through a delay of at
least ``n`` samples (its first lag ``> n``) the order-``n`` model is still
identifiable -- ``u_c``'s numerator lags do not overlap ``y``'s -- and the
prediction-error minimum is the true system; with a shorter delay a family of
models has the same predictor (the open-loop system is not identifiable by
any method).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal

from ._criteria import check_criterion, criterion_value
from ._delays import LagTest
from ._errors import IdentificationError
from ._moments import LaggedMoments, window_sums
from ._order import StateSpaceEstimate

__all__ = ["CommonDenominatorFit", "FedBackDelay", "PemOrderSweep", "fed_back_delay",
           "fit_common_denominator", "initial_denominator", "numerator_lags", "realize",
           "sweep_orders"]

# Rows of the first pass of a long record's fit (multi-resolution start).
_WARM_ROWS = 25_000
# Largest root modulus of D accepted for a step (the predictor must stay stable).
_MAX_ROOT = 1.0 - 1e-7


@dataclass(frozen=True, slots=True, kw_only=True)
class CommonDenominatorFit:
    """A prediction-error fit ``yhat = sum_i N_i / D v_i``; immutable.

    Attributes
    ----------
    denominator : (n + 1,) ndarray
        ``[1, a_1, ..., a_n]``.
    lags : tuple of tuple of int
        Lags of each signal's numerator (signals ``v = [w, y]``).
    numerators : tuple of ndarray
        Coefficients ``b_il`` in the order of ``lags[i]``.
    covariance : (n + n_b, n + n_b) ndarray
        Asymptotic covariance of ``[a, b]`` (``sigma^2 (J^T J)^-1`` of the
        full residual Jacobian; pseudo-inverse where the regressors are
        collinear).
    residual_variance : float
        ``sum nu^2 / N_e`` over the scored samples.
    n_effective : int
        Samples scored (after ``burn_in``).
    n_iterations : int
    converged : bool
        The relative decrease of the cost fell below ``tol``.
    rank_deficient : bool
        The filtered regressors were collinear (a fed-back input whose lags
        overlap the output's: not identifiable).
    """

    denominator: np.ndarray
    lags: tuple[tuple[int, ...], ...]
    numerators: tuple[np.ndarray, ...]
    covariance: np.ndarray
    residual_variance: float
    n_effective: int
    n_iterations: int
    converged: bool
    rank_deficient: bool

    @property
    def order(self) -> int:
        return self.denominator.size - 1

    @property
    def n_parameters(self) -> int:
        """``n + sum_i len(lags_i)`` (the innovation variance not included)."""
        return self.order + sum(len(lg) for lg in self.lags)

    def wald(self, coefficients: Sequence[tuple[int, int]]) -> tuple[float, int, float]:
        """Joint Wald test that the numerator coefficients ``(signal, lag)`` are zero.

        Returns
        -------
        statistic : float
            ``b' C^-1 b`` with ``C`` the block of :attr:`covariance`.
        df : int
        pvalue : float
            ``chi2.sf(statistic, df)``.
        """
        import scipy.stats

        if self.covariance.size == 0:
            raise IdentificationError("this fit carries no covariance (covariance=False)")
        pos, coef = [], []
        for signal, lag in coefficients:
            lg = self.lags[signal]
            if lag not in lg:
                raise IdentificationError(f"signal {signal} has no numerator lag {lag}")
            pos.append(self.order + sum(len(x) for x in self.lags[:signal]) + lg.index(lag))
            coef.append(self.numerators[signal][lg.index(lag)])
        c = self.covariance[np.ix_(pos, pos)]
        b = np.array(coef)
        try:
            stat = float(b @ np.linalg.solve(c, b))
        except np.linalg.LinAlgError:
            stat = math.inf
        return stat, len(pos), float(scipy.stats.chi2.sf(stat, len(pos)))


def initial_denominator(est: StateSpaceEstimate) -> np.ndarray:
    """``[1, a_1..a_n]``: characteristic polynomial of ``Phi - K H`` (made stable)."""
    lam = np.linalg.eigvals(est.Phi - est.K @ est.H)
    big = np.abs(lam) > _MAX_ROOT
    lam = np.where(big, lam / np.abs(lam) * 0.99, lam)
    return np.real(np.poly(lam))


def _stable(den: np.ndarray) -> bool:
    return den.size == 1 or bool(np.max(np.abs(np.roots(den))) < _MAX_ROOT)


class _Design:
    """Second moments of the lagged filtered signals from lagged cross-products.

    Row ``t`` of the regression (``t >= burn_in``) holds ``f_i(t - l)`` for
    every numerator lag; its Gram matrix and cross-products with ``y`` and
    with the Jacobian columns come from :class:`~identification._moments.LaggedMoments`
    of a record of channels (edge-exact, no regressor matrix formed).  The
    window spans lags ``0..W`` (``W`` = the order); a lag ``l > W`` of signal
    ``i`` is lag ``l mod (W+1)`` of a channel holding ``f_i`` delayed by
    ``(W+1) floor(l / (W+1))`` -- so the long numerator of a fed-back input
    adds a few channels instead of widening every channel's window.
    """

    def __init__(self, n_signals: int, lags: Sequence[Sequence[int]], burn_in: int,
                 order: int) -> None:
        self.lags = [tuple(int(x) for x in lg) for lg in lags]
        self.max_lag = max((max(lg) for lg in self.lags if lg), default=0)
        self.width = max(int(order), 1)
        self.sig = np.array([i for i, lg in enumerate(self.lags) for _ in lg], dtype=np.intp)
        self.lag = np.array([lag for lg in self.lags for lag in lg], dtype=np.intp)
        self.n_cols = self.sig.size
        self.burn = max(int(burn_in), self.max_lag, int(order))
        step = self.width + 1
        chans = sorted({(int(i), int(lag) // step) for i, lag in zip(self.sig, self.lag)}
                       | {(i, 0) for i in range(n_signals)})
        self.channels = chans
        pos = {c: k for k, c in enumerate(chans)}
        self.col_channel = np.array([pos[(int(i), int(lag) // step)]
                                     for i, lag in zip(self.sig, self.lag)], dtype=np.intp)
        self.col_lag = self.lag % step

    def moments(self, f_t: np.ndarray, extra_t: np.ndarray) -> np.ndarray:
        """Window second moments (sums, not means) of ``[channels, extra]``, lags ``0..W``.

        ``f_t`` is ``(n_signals, N)`` and ``extra_t`` ``(n_extra, N)``: channels first.
        """
        step = self.width + 1
        n = f_t.shape[1]
        t0 = self.burn - self.width
        rec = np.empty((len(self.channels) + extra_t.shape[0], n - t0))
        for k, (i, q) in enumerate(self.channels):
            sh = q * step
            # rec[k, t - t0] = f_i(t - sh), zero before the record starts
            lo = max(sh - t0, 0)
            rec[k, :lo] = 0.0
            rec[k, lo:] = f_t[i, t0 + lo - sh: n - sh]
        rec[len(self.channels):] = extra_t[:, t0:]
        return window_sums(LaggedMoments(rec.T, self.width), self.width, 1)

    def index(self, channel: int | np.ndarray, lag: int | np.ndarray, n_extra: int) -> np.ndarray:
        """Row of record ``channel`` at window ``lag`` (block ``W - lag``) with ``n_extra`` extras."""
        c = len(self.channels) + n_extra
        return (self.width - np.asarray(lag)) * c + np.asarray(channel)


def _solve_gram(gram: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, bool]:
    d = np.sqrt(np.maximum(np.diag(gram), 1e-300))
    gs = gram / np.outer(d, d)
    try:
        c = scipy.linalg.cho_factor(gs, lower=True, check_finite=False)
        if np.min(np.abs(np.diag(c[0]))) ** 2 < 1e-11:
            raise np.linalg.LinAlgError
        return scipy.linalg.cho_solve(c, rhs / d[:, None] if rhs.ndim == 2 else rhs / d,
                                      check_finite=False) / (d[:, None] if rhs.ndim == 2 else d), False
    except (np.linalg.LinAlgError, ValueError):
        sol = np.linalg.lstsq(gs, rhs / d[:, None] if rhs.ndim == 2 else rhs / d, rcond=1e-9)[0]
        return sol / (d[:, None] if rhs.ndim == 2 else d), True


def fit_common_denominator(y: np.ndarray, w: np.ndarray, denominator: np.ndarray,
                           lags: Sequence[Sequence[int]], *, burn_in: int,
                           max_iter: int = 60, tol: float = 1e-10,
                           covariance: bool = True,
                           multiresolution: bool = True) -> CommonDenominatorFit:
    """Minimise the one-step prediction error over ``D`` and the numerators.

    Parameters
    ----------
    y : (N,) or (N, 1) ndarray
        The output, mean removed.
    w : (N, m) ndarray
        Model inputs (delays already removed).
    denominator : (n + 1,) ndarray
        Initial ``[1, a_1..a_n]`` (stable), e.g. :func:`initial_denominator`.
    lags : sequence of m + 1 sequences of int
        Numerator lags of each signal of ``v = [w, y]`` (``>= 0`` for inputs,
        ``>= 1`` for ``y``).
    burn_in : int
        Leading samples left out of the cost (zero initial state).
    max_iter : int
    tol : float
        Stop when the relative cost decrease of an accepted step is below it.
    covariance : bool
        Compute :attr:`CommonDenominatorFit.covariance` (one more pass);
        otherwise it is an empty array.
    multiresolution : bool
        On a long record, first converge on its first ~25,000 scored rows
        (each pass costs in proportion to the rows), then iterate on all of
        them from there.

    Returns
    -------
    CommonDenominatorFit
    """
    y = np.asarray(y, dtype=float).reshape(-1)
    w = np.asarray(w, dtype=float)
    lags = _check_lags(lags, w.shape, y.size)
    den = np.asarray(denominator, dtype=float).copy()
    if den.ndim != 1 or den[0] != 1.0 or not _stable(den):
        raise IdentificationError("the initial denominator must be [1, a_1..a_n] with roots "
                                  "inside the unit circle")
    pred = _Predictor(y, w, lags, burn_in, den.size - 1)
    n, k = pred.order, pred.design.n_cols
    n_sub = max(_WARM_ROWS, 4 * (n + k) * 10)
    if multiresolution and max_iter > 0 and pred.n_e > 3 * n_sub:
        # multi-resolution start: converge on the first n_sub scored rows (cost ~ rows), then
        # polish on all rows from there (the optimum moves by O(1/sqrt(n_sub)): a few steps)
        burn = pred.design.burn
        den = fit_common_denominator(y[: burn + n_sub], w[: burn + n_sub], den, lags,
                                     burn_in=burn, max_iter=max_iter, tol=max(tol, 1e-7),
                                     covariance=False).denominator
    fit = _levenberg_marquardt(pred, pred.evaluate(den), max_iter=max_iter, tol=tol)
    ev = fit.evaluation
    sigma2 = ev.cost / pred.n_e
    b = ev.b
    nums, pos = [], 0
    for lg in lags:
        nums.append(b[pos: pos + len(lg)].copy())
        pos += len(lg)
    return CommonDenominatorFit(
        denominator=ev.denominator, lags=tuple(lags), numerators=tuple(nums),
        covariance=pred.covariance(ev, sigma2) if covariance else np.zeros((0, 0)),
        residual_variance=sigma2, n_effective=pred.n_e, n_iterations=fit.n_iterations,
        converged=fit.converged, rank_deficient=ev.deficient)


def _check_lags(lags: Sequence[Sequence[int]], w_shape: tuple[int, ...],
                n: int) -> list[tuple[int, ...]]:
    """The numerator lags of ``[w, y]`` as tuples, checked against ``w`` of shape ``(N, m)``."""
    if len(w_shape) != 2 or w_shape[0] != n:
        raise IdentificationError(f"w must be (N, m) with N = {n}; got {w_shape}")
    out = [tuple(int(x) for x in lg) for lg in lags]
    if len(out) != w_shape[1] + 1:
        raise IdentificationError(f"lags must give {w_shape[1] + 1} lag lists (inputs and y); "
                                  f"got {len(out)}")
    if any(x < 1 for x in out[-1]) or any(x < 0 for lg in out for x in lg):
        raise IdentificationError("numerator lags must be >= 0 (>= 1 for the output)")
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class _Evaluation:
    """The predictor at one denominator, with its numerators solved for (variable projection)."""

    denominator: np.ndarray
    b: np.ndarray          # numerator coefficients, in the design's column order
    filtered: np.ndarray   # (n_signals, N): the signals filtered by 1 / D
    gram: np.ndarray       # (k, k): Gram matrix of the lagged filtered signals
    cost: float            # sum of squared prediction errors over the scored rows
    deficient: bool        # the Gram matrix was (numerically) singular


@dataclass(frozen=True, slots=True, kw_only=True)
class _Jacobian:
    """Moments of the denominator Jacobian ``h_k = q^-k (yhat / D)`` at an evaluation."""

    jj: np.ndarray   # (n, n): sum h h'
    xj: np.ndarray   # (k, n): sum x h'
    jr: np.ndarray   # (n,): sum h r


@dataclass(frozen=True, slots=True, kw_only=True)
class _Descent:
    evaluation: _Evaluation
    n_iterations: int
    converged: bool


class _Predictor:
    """Cost, projected Jacobian and covariance of the common-denominator predictor of ``y``."""

    def __init__(self, y: np.ndarray, w: np.ndarray, lags: Sequence[tuple[int, ...]],
                 burn_in: int, order: int) -> None:
        self.y, self.order = y, order
        self.v_t = np.ascontiguousarray(np.hstack([w, y[:, None]]).T)
        d = self.design = _Design(self.v_t.shape[0], lags, burn_in, order)
        self.n_e = y.size - d.burn
        if self.n_e <= 2 * (order + d.n_cols):
            raise IdentificationError(
                f"too few samples ({self.n_e}) for {order + d.n_cols} parameters")
        n_ch = len(d.channels)
        self._ix1 = d.index(d.col_channel, d.col_lag, 1)
        self._iy = d.index(n_ch, 0, 1)
        self._ix2 = d.index(d.col_channel, d.col_lag, 2)
        self._ih = d.index(n_ch, np.arange(1, order + 1), 2)
        self._ir = d.index(n_ch + 1, 0, 2)

    def evaluate(self, den: np.ndarray) -> _Evaluation:
        f = scipy.signal.lfilter([1.0], den, self.v_t, axis=1)
        mom = self.design.moments(f, self.y[None, :])
        gram = mom[np.ix_(self._ix1, self._ix1)]
        xty = mom[self._ix1, self._iy]
        b, deficient = _solve_gram(gram, xty)
        cost = float(mom[self._iy, self._iy] - 2.0 * b @ xty + b @ gram @ b)
        return _Evaluation(denominator=den, b=b, filtered=f, gram=gram, cost=cost,
                           deficient=bool(deficient))

    def jacobian(self, ev: _Evaluation) -> _Jacobian:
        d = self.design
        yhat = np.zeros(self.y.size)
        for i, lg in enumerate(d.lags):
            if not lg:
                continue
            num = np.zeros(max(lg) + 1)
            num[list(lg)] = ev.b[d.sig == i]
            yhat += scipy.signal.lfilter(num, [1.0], ev.filtered[i])
        h = scipy.signal.lfilter([1.0], ev.denominator, yhat)
        mom = d.moments(ev.filtered, np.vstack([h, self.y - yhat]))
        return _Jacobian(jj=mom[np.ix_(self._ih, self._ih)], xj=mom[np.ix_(self._ix2, self._ih)],
                         jr=mom[self._ih, self._ir])

    def covariance(self, ev: _Evaluation, sigma2: float) -> np.ndarray:
        """``sigma^2 (J^T J)^+`` of ``[a, b]`` from the full residual Jacobian."""
        jac = self.jacobian(ev)
        n, k = self.order, self.design.n_cols
        full = np.zeros((n + k, n + k))
        full[:n, :n] = jac.jj
        full[:n, n:] = -jac.xj.T
        full[n:, :n] = -jac.xj
        full[n:, n:] = ev.gram
        return sigma2 * np.linalg.pinv(0.5 * (full + full.T), rcond=1e-12, hermitian=True)


def _levenberg_marquardt(pred: _Predictor, ev: _Evaluation, *, max_iter: int,
                         tol: float) -> _Descent:
    """Damped Gauss-Newton on the denominator (Kaufman's projected Jacobian), stable steps only."""
    mu = 1e-3
    converged = False
    it = 0
    rel = math.inf
    for it in range(1, max_iter + 1):
        jac = pred.jacobian(ev)
        proj, _ = _solve_gram(ev.gram, jac.xj)
        jtj = jac.jj - jac.xj.T @ proj
        jtj = 0.5 * (jtj + jtj.T)
        diag = np.maximum(np.diag(jtj), 1e-12 * max(np.max(np.diag(jtj)), 1e-300))
        accepted = False
        while mu < 1e12:
            try:
                step = np.linalg.solve(jtj + mu * np.diag(diag), -jac.jr)
            except np.linalg.LinAlgError:
                mu *= 10.0
                continue
            trial = ev.denominator.copy()
            trial[1:] += step
            if _stable(trial):
                ev_new = pred.evaluate(trial)
                if ev_new.cost < ev.cost:
                    rel = (ev.cost - ev_new.cost) / ev.cost
                    ev = ev_new
                    mu = max(mu / 5.0, 1e-9)
                    accepted = True
                    break
            mu *= 6.0
        if not accepted or rel < tol:
            converged = True
            break
    return _Descent(evaluation=ev, n_iterations=it, converged=converged)


def realize(fit: CommonDenominatorFit) -> StateSpaceEstimate:
    """The innovations model of a fit whose numerator lags are ``1..n`` (``0..n`` for feed-through).

    Observer canonical form of the predictor, ``Phib`` companion in the
    ``a``, ``H = [1, 0, ..., 0]``, column ``i`` of ``[Gb, K]`` the numerator
    of signal ``i`` (less ``b_i0 [a_1..a_n]`` for a feed-through term,
    ``A_i = b_i0``); then ``Phi = Phib + K H``, ``G = Gb + K A``.  The state
    basis is changed so that the predictor state has unit covariance under
    white unit-variance drive (balances the companion form).
    """
    n = fit.order
    a = fit.denominator[1:]
    m = len(fit.lags) - 1
    phib = np.zeros((n, n))
    phib[:, 0] = -a
    phib[:-1, 1:] = np.eye(n - 1)
    h = np.zeros((1, n))
    h[0, 0] = 1.0
    bbar = np.zeros((n, m + 1))
    amat = np.zeros((1, m))
    for i, (lg, coef) in enumerate(zip(fit.lags, fit.numerators)):
        full = np.zeros(n + 1)
        for lag, c in zip(lg, coef):
            if lag > n:
                raise IdentificationError(
                    f"signal {i} has numerator lag {lag} > order {n}: not a realisable fit "
                    "(remove the delay first)")
            full[lag] = c
        if i < m:
            amat[0, i] = full[0]
        bbar[:, i] = full[1:] - full[0] * a
    gb, k = bbar[:, :m], bbar[:, m:]
    # balance: predictor-state covariance under white unit drive
    p = scipy.linalg.solve_discrete_lyapunov(phib, bbar @ bbar.T)
    try:
        lt = np.linalg.cholesky(0.5 * (p + p.T))
        t_inv = lt
        t = np.linalg.inv(lt)
    except np.linalg.LinAlgError:
        t = t_inv = np.eye(n)
    phib_b = t @ phib @ t_inv
    gb_b, k_b, h_b = t @ gb, t @ k, h @ t_inv
    phi = phib_b + k_b @ h_b
    g = gb_b + k_b @ amat
    return StateSpaceEstimate(Phi=phi, G=g, H=h_b, A=amat, K=k_b,
                              R=np.array([[fit.residual_variance]]), riccati=False)


# ------------------------------------------------------------------ orders
@dataclass(frozen=True, slots=True, kw_only=True)
class PemOrderSweep:
    """Prediction-error fits over state orders, scored like the CVA orders; immutable.

    Attributes
    ----------
    criterion : {"aic", "bic"}
    orders : tuple of int
        Orders fitted, ``1 .. n_last`` (the sweep stops ``patience`` orders
        past the running minimum).
    values : tuple of float
        ``N_e ln(sigma^2) + N_e (1 + ln 2 pi) + penalty * (M + 1)`` per order,
        ``M`` = :attr:`CommonDenominatorFit.n_parameters`.
    fits : tuple of CommonDenominatorFit
    order : int
        The minimiser.
    """

    criterion: str
    orders: tuple[int, ...]
    values: tuple[float, ...]
    fits: tuple[CommonDenominatorFit, ...]
    order: int

    @property
    def chosen(self) -> CommonDenominatorFit:
        return self.fits[self.orders.index(self.order)]

    def curve(self) -> list[tuple[int, float]]:
        return list(zip(self.orders, self.values))


def _gaussian_llf(fit: CommonDenominatorFit) -> float:
    """``-N_e / 2 (ln 2 pi + ln sigma^2 + 1)``: eq. (4) at the ML innovation variance."""
    n_e = fit.n_effective
    return -0.5 * n_e * (math.log(2 * math.pi) + math.log(fit.residual_variance) + 1.0)


def numerator_lags(order: int, n_inputs: int, *, feedthrough: Sequence[bool] | None = None,
                   aliased: Sequence[int] = (), long: Sequence[int] = (),
                   extra_lags: int = 0) -> list[tuple[int, ...]]:
    """Numerator lags of ``[w, y]`` for an order-``n`` fit.

    Inputs and ``y``: lags ``1..n`` (``0..n`` for a feed-through input).  An
    ``aliased`` input (a linear term of an input fed back from the output
    without excitation, ``u_c(t) = -k y(t)``): lags ``n+1 .. n+extra_lags``
    only -- its lags ``1..n`` are copies of ``y``'s and add nothing to the
    predictor, while lags past ``n`` carry its delayed effect.  A ``long``
    input (a nonlinear term of such an input, whose delay is not removed
    yet): lags ``1 .. n+extra_lags``.
    """
    n = int(order)
    ft = [False] * n_inputs if feedthrough is None else [bool(x) for x in feedthrough]
    al, lo = set(int(c) for c in aliased), set(int(c) for c in long)
    out = []
    for j in range(n_inputs):
        if j in al:
            out.append(tuple(range(n + 1, n + 1 + int(extra_lags))))
        elif j in lo:
            out.append(tuple(range(1, n + 1 + int(extra_lags))))
        else:
            out.append(tuple(range(0 if ft[j] else 1, n + 1)))
    out.append(tuple(range(1, n + 1)))
    return out


def sweep_orders(y: np.ndarray, w: np.ndarray,
                 initial: Sequence[StateSpaceEstimate | np.ndarray], *, max_order: int,
                 burn_in: int, criterion: str = "aic", feedthrough: Sequence[bool] | None = None,
                 aliased: Sequence[int] = (), long: Sequence[int] = (), extra_lags: int = 0,
                 patience: int = 3, max_iter: int = 15, polish_iter: int = 5,
                 tol: float = 1e-7) -> PemOrderSweep:
    """Fit orders ``1, 2, ...`` by prediction error and score them; stop past the minimum.

    Parameters
    ----------
    y : (N,) or (N, 1) ndarray
        Output, mean removed.
    w : (N, m) ndarray
        Model inputs (delays removed).
    initial : sequence of StateSpaceEstimate or of ndarray
        Starting points of orders ``1, 2, ...`` (order ``n`` at index
        ``n-1``): CVA estimates (their predictor poles) or denominators
        ``[1, a_1..a_n]``; each order starts from the better (lower initial
        cost) of its own and the previous order's optimum with one pole
        added at zero (the only start past the end of ``initial``).
    max_order : int
        Largest order fitted.  The fits carry no covariance; refit the chosen
        order with :func:`fit_common_denominator` for tests on it.
    burn_in : int
        Leading samples left out of every score (the same for all orders).
    criterion : {"aic", "bic"}
    feedthrough, aliased, long, extra_lags
        See :func:`numerator_lags`.
    patience : int
        Orders fitted past the running minimum before stopping.
    max_iter, polish_iter, tol
        Iterations on the first ~25,000 scored rows, then on all rows, and the
        relative cost decrease that stops either (:func:`fit_common_denominator`);
        ``tol = 1e-7`` keeps each criterion value within ``1e-7 N_e`` of its
        minimum per step.

    Returns
    -------
    PemOrderSweep

    Notes
    -----
    With ``sigma_n^2`` the mean squared one-step prediction error of order
    ``n`` over the ``N_e`` scored samples (the same samples for every order),
    ``AIC(n) = N_e ln sigma_n^2 + N_e (1 + ln 2 pi) + 2 (M_n + 1)`` (BIC:
    ``ln N_e`` for 2), the Gaussian ``-2 log L`` of eq. (4) at the ML
    variance; ``M_n = n (m + 2)`` with all numerators of length ``n`` -- the
    count :func:`identification._order.n_parameters` gives for ``p = 1``.
    """
    check_criterion(criterion)
    y = np.asarray(y, dtype=float).reshape(-1)
    m = w.shape[1]
    max_n = int(max_order)
    if max_n < 1 or not initial:
        raise IdentificationError("sweep_orders needs max_order >= 1 and a first initial estimate")
    # one scored window for every order
    burn = max(int(burn_in), max_n + int(extra_lags), max_n)
    orders, values, fits = [], [], []
    best_i = 0
    prev: CommonDenominatorFit | None = None
    for n in range(1, max_n + 1):
        lags = numerator_lags(n, m, feedthrough=feedthrough, aliased=aliased, long=long,
                              extra_lags=extra_lags)
        starts = []
        if n <= len(initial):
            ini = initial[n - 1]
            starts.append(initial_denominator(ini) if isinstance(ini, StateSpaceEstimate)
                          else np.asarray(ini, dtype=float))
        if prev is not None:
            starts.append(np.append(prev.denominator, 0.0))
        fit = _fit_order(y, w, starts, lags, order=n, burn=burn, max_iter=max_iter,
                         polish_iter=polish_iter, tol=tol)
        val = criterion_value(criterion, _gaussian_llf(fit), fit.n_parameters + 1,
                              fit.n_effective)
        orders.append(n)
        values.append(float(val))
        fits.append(fit)
        prev = fit
        if values[-1] < values[best_i]:
            best_i = len(values) - 1
        if len(values) - 1 - best_i >= patience:
            break
    return PemOrderSweep(criterion=criterion, orders=tuple(orders), values=tuple(values),
                         fits=tuple(fits), order=orders[best_i])


def _fit_order(y: np.ndarray, w: np.ndarray, starts: Sequence[np.ndarray],
               lags: Sequence[tuple[int, ...]], *, order: int, burn: int, max_iter: int,
               polish_iter: int, tol: float) -> CommonDenominatorFit:
    """One order of :func:`sweep_orders`: the better start, converged on the first rows, polished.

    The start of lower initial cost on the first rows is converged there, then polished on all
    rows (a few steps: the optimum moves by O(1/sqrt(rows))).
    """
    rows = min(y.size, burn + max(_WARM_ROWS, 40 * (order + sum(len(lg) for lg in lags))))
    if len(starts) > 1:
        cost0 = [fit_common_denominator(y[:rows], w[:rows], s, lags, burn_in=burn,
                                        max_iter=0, covariance=False).residual_variance
                 for s in starts]
        starts = [starts[int(np.argmin(cost0))]]
    den0 = starts[0]
    if rows < y.size:
        den0 = fit_common_denominator(y[:rows], w[:rows], den0, lags, burn_in=burn,
                                      max_iter=max_iter, tol=tol, covariance=False,
                                      multiresolution=False).denominator
    return fit_common_denominator(y, w, den0, lags, burn_in=burn, max_iter=polish_iter,
                                  tol=tol, covariance=False, multiresolution=False)


# ------------------------------------------------------------------ delays
@dataclass(frozen=True, slots=True, kw_only=True)
class FedBackDelay:
    """Delay of an input fed back without excitation, from Wald tests on a PEM fit; immutable.

    Attributes
    ----------
    delay : int or None
        First lag with a significant coefficient (None: none up to the
        longest lag tested).
    tests : tuple of LagTest
        The sequential joint Wald tests over the input's terms, in lag order.
    identifiable : bool
        ``delay >= order + 2``.  The input's lags ``1..n`` are copies of the
        output's and are not tested, so a first significant lag of ``n + 1``
        is what a true delay of ``n + 1`` gives and also what an input
        acting from an earlier, aliased lag gives: only a first significant
        lag past ``n + 1`` shows that the input's whole effect lies past the
        output's numerator lags (then the open-loop effect is identified).
        A known delay of ``n + 1`` (given, not tested) is enough.
    order : int
        Order of the fit tested.
    """

    delay: int | None
    tests: tuple
    identifiable: bool
    order: int


def fed_back_delay(fit: CommonDenominatorFit, signals: Sequence[int], *,
                   alpha: float) -> FedBackDelay:
    """Sequential Wald tests of one fed-back input's numerator lags (earliest first).

    At each lag the coefficients of all of the input's terms that carry it
    are tested jointly; the delay is the first lag significant at ``alpha``
    (give a Bonferroni-corrected level for the sequence).
    """
    lag_set = sorted({lag for s in signals for lag in fit.lags[s]})
    tests = []
    delay = None
    for lag in lag_set:
        pairs = [(s, lag) for s in signals if lag in fit.lags[s]]
        stat, df, pv = fit.wald(pairs)
        tests.append(LagTest(lag=int(lag), statistic=stat, df=df, pvalue=pv))
        if pv < alpha:
            delay = int(lag)
            break
    ok = delay is not None and delay >= fit.order + 2
    return FedBackDelay(delay=delay, tests=tuple(tests), identifiable=ok, order=fit.order)
