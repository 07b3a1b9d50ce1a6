"""Canonical variate analysis between the past and the corrected future (§III).

The states of the innovations model are the leading canonical variates of the
past ``p_t = [z(t-1); ...; z(t-L)]``, ``z = [y; w]`` (outputs and the
basis-expanded, standardised, delay-advanced inputs of §II), with respect to
the *corrected* future ``f_t = [y~(t); ...; y~(t+f-1)]``.

Correction of the future (consistency under output feedback)
------------------------------------------------------------
Writing the innovations model in predictor form,
``x(t+1) = Phib x(t) + Gb w(t) + K y(t)`` with ``Phib = Phi - K H`` and
``Gb = G - K A``, the future outputs are

    y(t+k) = H Phib^k x(t) + A w(t+k) + sum_{j=1..k} H Phib^(j-1) [Gb K] z(t+k-j) + nu(t+k).

A high-order ARX predictor fitted on the past (lag ``L``) estimates the
predictor Markov parameters ``theta_j = H Phib^(j-1) [Gb K]`` and ``A``, and
the corrected future ``y~(t+k) = y(t+k) - A w(t+k) - sum_j theta_j z(t+k-j)``
equals ``H Phib^k x(t) + nu(t+k)``: the future inputs *and* outputs inside the
window are removed with the predictor's Markov parameters, so nothing is
regressed on future inputs that the feedback correlates with the future noise
(Jansson's SSARX, Chiuso's PBSID; Larimore 2004's CVA for feedback).
``correction="regression"`` keeps the classical open-loop CVA instead
(future outputs and past conditioned on the future inputs by regression),
which is biased under feedback and is provided for comparison.

Covariances from lagged cross-products
--------------------------------------
Every covariance needed (past, future, one-step-ahead state, state
regressions) is a sub-block of the exact second-moment matrix of the window
``v(t) = [z(t-L); ...; z(t+f-1)]`` over ``t = L .. N-f``
(:func:`identification._moments.window_covariance`: ``L+f`` products of the
``(N, c)`` data with itself instead of the ``(N, (L+f) c)`` block-Hankel
matrix, with the same result).

Whitened SVD
------------
With Cholesky factors ``Sigma_pp = Lp Lp^T`` and ``Sigma_ff = Lf Lf^T``
(computed on the correlation scale, with a diagonal jitter only when a factor
would not exist), ``Lf^-1 Sigma_fp Lp^-T = U diag(s) V^T``; the canonical
correlations are ``s`` and the state of order ``n`` is
``x(t) = V[:, :n]^T Lp^-1 p_t`` (unit covariance).  Only triangular solves
are used, never inverse square roots of an ill-conditioned covariance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg

from ._criteria import penalty
from ._errors import DataError, IdentificationError
from ._linalg import solve_normal, stable_cholesky
from ._moments import LaggedMoments, window_covariance

__all__ = ["CvaResult", "cva", "select_past_lag"]

Correction = Literal["predictor", "regression"]


# ------------------------------------------------------------------- result
@dataclass(frozen=True, slots=True, kw_only=True)
class CvaResult:
    """Canonical variates of the past and corrected future; immutable.

    Attributes
    ----------
    correction : {"predictor", "regression"}
    past_lag : int
        ``L``.
    future_horizon : int
        ``f``.
    canonical_correlations : (min(f p, L c),) ndarray
        Descending.
    projection : (n_max, L c) ndarray
        ``J``: the state of order ``n`` is ``x(t) = J[:n] p_t``.
    state_moments : (2 n_max + c, 2 n_max + c) ndarray
        Second moments of ``[x(t); x(t+1); w(t); y(t)]`` (full order n_max).
    arx_coefficients : (p, L c + m_A) ndarray
        The high-order ARX predictor ``[theta_1 ... theta_L, A]``.
    arx_aic : tuple of (int, float)
        ARX AIC per lag when the lag was selected, else empty.
    n_outputs, n_inputs : int
    feedthrough : tuple of bool
        Inputs with an estimated direct term ``A``.
    n_windows : int
        Number of windows behind the covariances.
    max_order : int
        ``n_max``, the largest order the data support here.
    """

    correction: str
    past_lag: int
    future_horizon: int
    canonical_correlations: np.ndarray
    projection: np.ndarray
    state_moments: np.ndarray
    arx_coefficients: np.ndarray
    arx_aic: tuple[tuple[int, float], ...] = ()
    n_outputs: int
    n_inputs: int
    feedthrough: tuple[bool, ...]
    n_windows: int
    max_order: int

    def states(self, y: np.ndarray, w: np.ndarray, order: int | None = None) -> np.ndarray:
        """Canonical-variate states ``x(t) = J p_t`` for ``t = L .. N``.

        Parameters
        ----------
        y : (N, p) ndarray
        w : (N, m) ndarray
        order : int, optional
            Number of states (default ``max_order``).

        Returns
        -------
        (N - L + 1, order) ndarray
            Row ``r`` is ``x(L + r)`` (it uses ``z(L+r-1), ..., z(r)``).
        """
        n = self.max_order if order is None else int(order)
        z = np.hstack([np.asarray(y, float).reshape(len(y), -1), np.asarray(w, float)])
        c = z.shape[1]
        big_l = self.past_lag
        jj = self.projection[:n].reshape(n, big_l, c)
        out = np.zeros((z.shape[0] - big_l + 1, n))
        for i in range(big_l):  # lag i+1
            out += z[big_l - 1 - i: z.shape[0] - i] @ jj[:, i].T
        return out

    def summary(self) -> str:
        cc = ", ".join(f"{v:.3f}" for v in self.canonical_correlations[:10])
        return (f"CVA ({self.correction} correction): past lag {self.past_lag}, "
                f"future horizon {self.future_horizon}, {self.n_windows} windows\n"
                f"leading canonical correlations: {cc}")


# --------------------------------------------------------------- past lag
def select_past_lag(moments: LaggedMoments, n_outputs: int, *, max_lag: int,
                    feedthrough: np.ndarray | None = None,
                    criterion: str = "aic") -> tuple[int, tuple[tuple[int, float], ...]]:
    """Past lag ``L`` by AIC (or BIC) of ARX fits of orders ``1..max_lag``.

    Every order is fitted on the same samples ``t = max_lag .. N-1`` from one
    Cholesky factor of the second moments of ``[w_A(t); z(t-1); ...;
    z(t-max_lag); y(t)]`` (nested least squares).

    Returns
    -------
    lag : int
    curve : tuple of (lag, criterion value)

    Notes
    -----
    ``AIC(L) = N_s ln det Sigma_e(L) + 2 (L c p + m_A p)`` and
    ``BIC(L) = N_s ln det Sigma_e(L) + ln(N_s) (L c p + m_A p)``, ``c = p + m``
    channels, ``N_s = N - max_lag``; the constant ``N_s p (1 + ln 2 pi)`` and
    the noise-covariance count are the same for every ``L`` and omitted.
    """
    p = n_outputs
    c = moments.n_channels
    s, n_s = window_covariance(moments, max_lag, 1)
    fa = np.zeros(c - p, bool) if feedthrough is None else np.asarray(feedthrough, bool)
    now = max_lag * c
    idx_a = [now + p + i for i in np.flatnonzero(fa)]
    idx_lags = [(max_lag - 1 - lag) * c + ch for lag in range(max_lag) for ch in range(c)]
    idx_y = list(range(now, now + p))
    order = idx_a + idx_lags + idx_y
    gram = s[np.ix_(order, order)]
    r = stable_cholesky(gram, "ARX regressor covariance").T  # upper, gram = r^T r
    m_a = len(idx_a)
    pen = penalty(criterion, n_s)
    curve = []
    for lag in range(1, max_lag + 1):
        k = m_a + lag * c
        ry = r[k:, -p:]
        sig = ry.T @ ry
        sign, logdet = np.linalg.slogdet(sig)
        if sign <= 0:
            logdet = -np.inf
        curve.append((lag, float(n_s * logdet + pen * (lag * c * p + m_a * p))))
    best = min(curve, key=lambda t: t[1])[0]
    return best, tuple(curve)


# -------------------------------------------------------------------- CVA
def cva(y: np.ndarray, w: np.ndarray, *, past_lag: int | None = None,
        future_horizon: int | None = None, max_order: int = 30, max_past_lag: int = 40,
        correction: Correction = "predictor", feedthrough: np.ndarray | None = None,
        lag_criterion: str = "aic", moments: LaggedMoments | None = None) -> CvaResult:
    """CVA states of the past with respect to the (corrected) future.

    Parameters
    ----------
    y : (N, p) ndarray
        Outputs, mean removed.
    w : (N, m) ndarray
        Model inputs (standardised basis terms, delays removed, one sample of
        delay kept unless ``feedthrough``).
    past_lag : int, optional
        ``L``; chosen by ARX AIC over ``1..max_past_lag`` when omitted.
    future_horizon : int, optional
        ``f``; default ``max(L, ceil(max_order / p))``.
    max_order : int
        Largest state order wanted; capped at ``min(f p, L (p + m))``.
    max_past_lag : int
        Upper end of the past-lag search.
    correction : {"predictor", "regression"}
        Predictor-based correction of the future (consistent under
        feedback) or the classical regression on the future inputs.
    feedthrough : (m,) bool array_like, optional
        Inputs that act on ``y(t)`` without delay (estimated ``A`` columns).
        Default none (``A = 0``).
    lag_criterion : {"aic", "bic"}
        Criterion of the past-lag search.
    moments : LaggedMoments, optional
        Precomputed cross-products of ``[y, w]`` (reused across calls).

    Returns
    -------
    CvaResult
    """
    y, w, fa = _check_cva_data(y, w, correction, feedthrough)
    n, p = y.shape
    m = w.shape[1]
    c = p + m
    if moments is None:
        moments = LaggedMoments(np.hstack([y, w]), 0)
    arx_curve: tuple[tuple[int, float], ...] = ()
    if past_lag is None:
        # the window needs n_s >= 10 L c samples, n_s = n - L - max(L, f_min) + 1 with the
        # future at least f_min = ceil(max_order / p): cap L so that the ARX choice fits
        f_min = math.ceil(max_order / p)
        cap = min((n + 1) // (10 * c + 2), (n - f_min + 1) // (10 * c + 1))
        max_past_lag = int(min(max_past_lag, max(1, (n // 10) // max(c, 1)), max(1, cap)))
        past_lag, arx_curve = select_past_lag(moments, p, max_lag=max_past_lag,
                                              feedthrough=fa, criterion=lag_criterion)
    big_l = int(past_lag)
    if big_l < 1:
        raise IdentificationError(f"past_lag must be >= 1; got {past_lag}")
    f = int(future_horizon) if future_horizon is not None else max(big_l, math.ceil(max_order / p))
    if f < 1:
        raise IdentificationError(f"future_horizon must be >= 1; got {future_horizon}")
    n_max = int(min(max_order, f * p, big_l * c))
    s, n_s = window_covariance(moments, big_l, f)
    if n_s < 10 * (big_l * c):
        raise DataError(
            f"data too short: {n} samples for a past of {big_l} lags x {c} channels")
    win = _Window(p=p, m=m, past=big_l, future=f)
    arx = _arx_predictor(s, win, fa)
    if correction == "predictor":
        cov = _predictor_corrected(s, win, arx, fa)
    else:
        cov = _regression_corrected(s, win)
    sv, proj = _canonical_variates(cov, n_max)
    return CvaResult(
        correction=correction, past_lag=big_l, future_horizon=f,
        canonical_correlations=np.clip(sv, 0.0, 1.0), projection=proj,
        state_moments=_state_moments(s, win, proj), arx_coefficients=arx, arx_aic=arx_curve,
        n_outputs=p, n_inputs=m, feedthrough=tuple(bool(v) for v in fa), n_windows=n_s,
        max_order=n_max)


def _check_cva_data(y: np.ndarray, w: np.ndarray, correction: str,
                    feedthrough: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(y, w, feedthrough)`` as float ``(N, p)``, ``(N, m)`` and bool ``(m,)`` arrays."""
    y = np.asarray(y, dtype=float)
    w = np.asarray(w, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or w.ndim != 2 or y.shape[0] != w.shape[0]:
        raise DataError(f"y must be (N, p) and w (N, m) with the same N; got {y.shape} and {w.shape}")
    if correction not in ("predictor", "regression"):
        raise IdentificationError(
            f"correction must be 'predictor' or 'regression'; got {correction!r}")
    m = w.shape[1]
    fa = np.zeros(m, bool) if feedthrough is None else np.asarray(feedthrough, bool).reshape(-1)
    if fa.shape != (m,):
        raise IdentificationError(f"feedthrough must have length {m}; got {fa.shape[0]}")
    return y, w, fa


@dataclass(frozen=True, slots=True, kw_only=True)
class _Window:
    """Indices into the window ``[z(t-L); ...; z(t+f-1)]``, ``z = [y; w]``, blocks oldest first."""

    p: int
    m: int
    past: int
    future: int

    @property
    def c(self) -> int:
        return self.p + self.m

    def block(self, i: int) -> slice:
        return slice(i * self.c, (i + 1) * self.c)

    def y_of(self, i: int) -> np.ndarray:
        return np.arange(self.p) + i * self.c

    def w_of(self, i: int) -> np.ndarray:
        return np.arange(self.p, self.c) + i * self.c

    def past_idx(self) -> np.ndarray:
        """``p_t = [z(t-1); ...; z(t-L)]``."""
        c, big_l = self.c, self.past
        return np.concatenate([np.arange(c) + (big_l - 1 - i) * c for i in range(big_l)])

    def next_idx(self) -> np.ndarray:
        """``p_{t+1} = [z(t); ...; z(t-L+1)]``."""
        c, big_l = self.c, self.past
        return np.concatenate([np.arange(c) + (big_l - i) * c for i in range(big_l)])


@dataclass(frozen=True, slots=True, kw_only=True)
class _PastFuture:
    """Second moments of the past ``p_t`` and the corrected future ``f_t``."""

    pp: np.ndarray
    fp: np.ndarray
    ff: np.ndarray


def _arx_predictor(s: np.ndarray, win: _Window, fa: np.ndarray) -> np.ndarray:
    """High-order ARX ``y(t) = [theta_1..theta_L] p_t + A w_A(t) + e(t)``: ``(p, L c + m_A)``."""
    reg_idx = np.concatenate([win.past_idx(), win.w_of(win.past)[np.flatnonzero(fa)]])
    return solve_normal(s[np.ix_(reg_idx, reg_idx)], s[np.ix_(reg_idx, win.y_of(win.past))])


def _predictor_corrected(s: np.ndarray, win: _Window, arx: np.ndarray,
                         fa: np.ndarray) -> _PastFuture:
    """``y~(t+k) = y(t+k) - A w_A(t+k) - sum_{j=1..min(k,L)} theta_j z(t+k-j)``."""
    p, c, big_l, f = win.p, win.c, win.past, win.future
    theta = arx[:, : big_l * c].reshape(p, big_l, c)   # theta[:, j-1] multiplies z(t-j)
    a_ff = arx[:, big_l * c:]
    fa_idx = np.flatnonzero(fa)
    t_map = np.zeros((f * p, s.shape[0]))
    for k in range(f):
        rows = slice(k * p, (k + 1) * p)
        t_map[rows, win.y_of(big_l + k)] = np.eye(p)
        if fa_idx.size:
            t_map[rows, win.w_of(big_l + k)[fa_idx]] -= a_ff
        for j in range(1, min(k, big_l) + 1):
            t_map[rows, win.block(big_l + k - j)] -= theta[:, j - 1]
    past_idx = win.past_idx()
    return _PastFuture(pp=s[np.ix_(past_idx, past_idx)], fp=t_map @ s[:, past_idx],
                       ff=t_map @ s @ t_map.T)


def _regression_corrected(s: np.ndarray, win: _Window) -> _PastFuture:
    """Classical CVA: future outputs and the past conditioned on the future inputs."""
    big_l, f = win.past, win.future
    past_idx = win.past_idx()
    fy = np.concatenate([win.y_of(big_l + k) for k in range(f)])
    fu = np.concatenate([win.w_of(big_l + k) for k in range(f)])
    luu = stable_cholesky(s[np.ix_(fu, fu)], "future-input covariance")

    def cond(a_idx: np.ndarray, b_idx: np.ndarray) -> np.ndarray:
        ga = scipy.linalg.solve_triangular(luu, s[np.ix_(fu, a_idx)], lower=True)
        gb = scipy.linalg.solve_triangular(luu, s[np.ix_(fu, b_idx)], lower=True)
        return s[np.ix_(a_idx, b_idx)] - ga.T @ gb

    return _PastFuture(pp=cond(past_idx, past_idx), fp=cond(fy, past_idx), ff=cond(fy, fy))


def _canonical_variates(cov: _PastFuture, n_max: int) -> tuple[np.ndarray, np.ndarray]:
    """Canonical correlations ``s`` and the projection ``J = V[:, :n]^T Lp^-1`` (whitened SVD)."""
    lp = stable_cholesky(cov.pp, "past covariance")
    lf = stable_cholesky(cov.ff, "future covariance")
    mid = scipy.linalg.solve_triangular(lf, cov.fp, lower=True)
    mid = scipy.linalg.solve_triangular(lp, mid.T, lower=True).T
    _, sv, vt = np.linalg.svd(mid, full_matrices=False)
    proj = scipy.linalg.solve_triangular(lp, vt[:n_max].T, lower=True, trans="T").T
    return sv, proj


def _state_moments(s: np.ndarray, win: _Window, proj: np.ndarray) -> np.ndarray:
    """Second moments of ``q(t) = [x(t); x(t+1); w(t); y(t)]`` from the window."""
    n_max, p, m, c = proj.shape[0], win.p, win.m, win.c
    e_map = np.zeros((2 * n_max + c, s.shape[0]))
    e_map[:n_max, win.past_idx()] = proj
    e_map[n_max: 2 * n_max, win.next_idx()] = proj
    e_map[2 * n_max: 2 * n_max + m, win.w_of(win.past)] = np.eye(m)
    e_map[2 * n_max + m:, win.y_of(win.past)] = np.eye(p)
    q = e_map @ s @ e_map.T
    return 0.5 * (q + q.T)
