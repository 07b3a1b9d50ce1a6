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
``v(t) = [z(t-L); ...; z(t+f-1)]`` over ``t = L .. N-f``.  Its ``(i, j)``
block ``sum_t z(t-L+i) z(t-L+j)^T`` is the lag-``i-j`` cross-product
``P_k = sum_s z(s+k) z(s)^T`` minus a head and a tail of at most ``L+f``
outer products, so the whole matrix costs ``L+f`` products of the
``(N, c)`` data with itself instead of forming the ``(N, (L+f) c)``
block-Hankel matrix.  The result is identical to the explicit Hankel
product (the tests use that as the oracle).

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

from ._errors import DataError, IdentificationError

__all__ = ["CvaResult", "LaggedMoments", "cva", "window_covariance", "select_past_lag"]

Correction = Literal["predictor", "regression"]

# Relative diagonal jitter tried in turn when a Cholesky factor does not exist.
_JITTERS = (0.0, 1e-13, 1e-11, 1e-9, 1e-7, 1e-5)


# --------------------------------------------------------------------- moments
class LaggedMoments:
    """Lagged cross-products of a multichannel record, with edge corrections.

    Holds ``P_k = sum_{s=0}^{N-1-k} z(s+k) z(s)^T`` for ``k = 0..max_lag`` and
    the cumulative head and tail outer products needed to restrict each sum to
    a sub-range.  Lags are added on demand by :meth:`ensure`.

    Parameters
    ----------
    z : (n_samples, c) ndarray
        The record (time first).
    max_lag : int
        Largest lag computed now.
    """

    def __init__(self, z: np.ndarray, max_lag: int) -> None:
        self.z = np.ascontiguousarray(z, dtype=float)
        self.n_samples, self.n_channels = self.z.shape
        self._prod: list[np.ndarray] = []
        self._width = 0
        self._head = np.zeros((0, 1, self.n_channels, self.n_channels))
        self._tail = np.zeros((0, 1, self.n_channels, self.n_channels))
        self.ensure(max_lag)

    @property
    def max_lag(self) -> int:
        return len(self._prod) - 1

    def ensure(self, max_lag: int) -> None:
        """Make lags ``0..max_lag`` and edge sums of length ``max_lag + 1`` available."""
        z, n = self.z, self.n_samples
        if max_lag >= n:
            raise DataError(f"need more than {max_lag} samples for lag {max_lag}; got {n}")
        k0 = len(self._prod)
        if max_lag >= k0:
            self._prod.extend(_lag_products(z, k0, max_lag))
        width = max_lag + 1
        if width > self._width or self._head.shape[0] < max_lag + 1:
            c = self.n_channels
            n_lag = max_lag + 1
            head = np.zeros((n_lag, width + 1, c, c))
            tail = np.zeros((n_lag, width + 1, c, c))
            for k in range(n_lag):
                r = min(width, n - k)
                head[k, 1: r + 1] = np.cumsum(np.einsum("si,sj->sij", z[k: k + r], z[:r]), axis=0)
                # last r terms of the lag-k sum, s = n-1-k, n-2-k, ...
                s = np.arange(n - 1 - k, n - 1 - k - r, -1)
                tail[k, 1: r + 1] = np.cumsum(np.einsum("si,sj->sij", z[s + k], z[s]), axis=0)
            self._head, self._tail, self._width = head, tail, width

    @property
    def _prod_array(self) -> np.ndarray:
        return np.asarray(self._prod)


def _lag_products(z: np.ndarray, k0: int, k1: int, block: int = 4096) -> list[np.ndarray]:
    """``P_k = sum_{s=0}^{N-1-k} z(s+k) z(s)^T`` for ``k = k0..k1``.

    One GEMM per block of ``block`` samples against the lagged copies
    ``[z(s+k0), ..., z(s+k1)]`` of that block (a ``(block, (k1-k0+1) c)``
    window, never the whole Hankel matrix), over the common range
    ``s < N - k1``; the short remainders ``N - k1 <= s <= N - 1 - k`` are added
    per lag.
    """
    from numpy.lib.stride_tricks import sliding_window_view

    n, c = z.shape
    nl = k1 - k0 + 1
    m = n - k1
    acc = np.zeros((c, nl * c))
    for s0 in range(0, m, block):
        s1 = min(m, s0 + block)
        win = sliding_window_view(z[s0 + k0: s1 + k1], nl, axis=0)  # (s1-s0, c, nl)
        acc += z[s0:s1].T @ win.transpose(0, 2, 1).reshape(s1 - s0, nl * c)
    prods = acc.reshape(c, nl, c).transpose(1, 2, 0)
    out = []
    for i, k in enumerate(range(k0, k1 + 1)):
        pk = prods[i].copy()
        if k1 > k:
            pk += z[m + k: n].T @ z[m: n - k]
        out.append(pk)
    return out


def window_covariance(moments: LaggedMoments, n_past: int, n_future: int) -> tuple[np.ndarray, int]:
    """Exact second moments of the window ``[z(t-L); ...; z(t+f-1)]``.

    Parameters
    ----------
    moments : LaggedMoments
        Cross-products of the record ``z`` of shape ``(N, c)``.
    n_past : int
        ``L``, blocks before ``t``.
    n_future : int
        ``f``, blocks from ``t`` on (>= 1).

    Returns
    -------
    S : ((L+f) c, (L+f) c) ndarray
        ``S = (1/N_s) sum_{t=L}^{N-f} v(t) v(t)^T`` with blocks oldest first
        (block ``i`` is ``z(t-L+i)``).
    n_windows : int
        ``N_s = N - L - f + 1``, the number of windows averaged.

    Notes
    -----
    Block ``(i, j)``, ``i >= j``, lag ``k = i - j``, is
    ``P_k - head_k(j) - tail_k(L+f-1-i)`` where ``head_k(r)`` sums the first
    ``r`` and ``tail_k(r)`` the last ``r`` outer products of ``P_k``.
    """
    width = n_past + n_future
    n_s = moments.n_samples - width + 1
    if n_s < 1:
        raise DataError(
            f"data too short: {moments.n_samples} samples for a window of {width} lags")
    moments.ensure(width - 1)
    c = moments.n_channels
    i, j = np.tril_indices(width)
    k = i - j
    prod = moments._prod_array
    blocks = prod[k] - moments._head[k, j] - moments._tail[k, width - 1 - i]
    full = np.zeros((width, width, c, c))
    full[i, j] = blocks
    full[j, i] = np.swapaxes(blocks, -1, -2)
    s = full.transpose(0, 2, 1, 3).reshape(width * c, width * c) / n_s
    return s, n_s


# ------------------------------------------------------------------ helpers
def stable_cholesky(s: np.ndarray, name: str = "covariance") -> np.ndarray:
    """Lower Cholesky factor of a symmetric PSD matrix, computed on the correlation scale.

    ``s = D C D`` with ``D = diag(sqrt(diag(s)))``; ``C + eps I = Lc Lc^T`` for
    the smallest ``eps`` in (0, 1e-13, ..., 1e-5) that works; returns ``D Lc``.
    """
    d = np.sqrt(np.clip(np.diag(s), 0.0, None))
    if np.any(d <= 0):
        raise DataError(f"{name} has a zero-variance component (a constant channel?)")
    corr = s / np.outer(d, d)
    eye = np.eye(s.shape[0])
    for eps in _JITTERS:
        try:
            lc = np.linalg.cholesky(corr + eps * eye)
        except np.linalg.LinAlgError:
            continue
        return lc * d[:, None]
    raise IdentificationError(f"{name} is numerically singular (collinear channels)")


def _solve_normal(sxx: np.ndarray, sxy: np.ndarray) -> np.ndarray:
    """``argmin_B E|y - B x|^2`` from second moments: ``B^T = Sxx^-1 Sxy``."""
    lx = stable_cholesky(sxx, "regressor covariance")
    return scipy.linalg.cho_solve((lx, True), sxy).T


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
    pen = math.log(n_s) if criterion == "bic" else 2.0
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
    y = np.asarray(y, dtype=float)
    w = np.asarray(w, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or w.ndim != 2 or y.shape[0] != w.shape[0]:
        raise DataError(f"y must be (N, p) and w (N, m) with the same N; got {y.shape} and {w.shape}")
    if correction not in ("predictor", "regression"):
        raise IdentificationError(
            f"correction must be 'predictor' or 'regression'; got {correction!r}")
    n, p = y.shape
    m = w.shape[1]
    c = p + m
    fa = np.zeros(m, bool) if feedthrough is None else np.asarray(feedthrough, bool).reshape(-1)
    if fa.shape != (m,):
        raise IdentificationError(f"feedthrough must have length {m}; got {fa.shape[0]}")
    if moments is None:
        moments = LaggedMoments(np.hstack([y, w]), 0)
    arx_curve: tuple[tuple[int, float], ...] = ()
    if past_lag is None:
        max_past_lag = int(min(max_past_lag, max(1, (n // 10) // max(c, 1))))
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

    def blk(i: int) -> slice:
        return slice(i * c, (i + 1) * c)

    past_idx = np.concatenate([np.arange(c) + (big_l - 1 - i) * c for i in range(big_l)])
    next_idx = np.concatenate([np.arange(c) + (big_l - i) * c for i in range(big_l)])
    y_of = lambda blk_i: np.arange(p) + blk_i * c  # noqa: E731
    w_of = lambda blk_i: np.arange(p, c) + blk_i * c  # noqa: E731
    fa_idx = np.flatnonzero(fa)

    # High-order ARX predictor y(t) = [theta_1..theta_L] p_t + A w_A(t) + e(t).
    reg_idx = np.concatenate([past_idx, w_of(big_l)[fa_idx]])
    arx = _solve_normal(s[np.ix_(reg_idx, reg_idx)], s[np.ix_(reg_idx, y_of(big_l))])
    theta = arx[:, : big_l * c].reshape(p, big_l, c)   # theta[:, j-1] multiplies z(t-j)
    a_ff = arx[:, big_l * c:]

    sw = s.shape[0]
    if correction == "predictor":
        # y~(t+k) = y(t+k) - A w_A(t+k) - sum_{j=1..min(k,L)} theta_j z(t+k-j)
        t_map = np.zeros((f * p, sw))
        for k in range(f):
            rows = slice(k * p, (k + 1) * p)
            t_map[rows, y_of(big_l + k)] = np.eye(p)
            if fa_idx.size:
                t_map[rows, w_of(big_l + k)[fa_idx]] -= a_ff
            for j in range(1, min(k, big_l) + 1):
                t_map[rows, blk(big_l + k - j)] -= theta[:, j - 1]
        s_pp = s[np.ix_(past_idx, past_idx)]
        s_fp = t_map @ s[:, past_idx]
        s_ff = t_map @ s @ t_map.T
    else:
        fy = np.concatenate([y_of(big_l + k) for k in range(f)])
        fu = np.concatenate([w_of(big_l + k) for k in range(f)])
        luu = stable_cholesky(s[np.ix_(fu, fu)], "future-input covariance")

        def cond(a_idx: np.ndarray, b_idx: np.ndarray) -> np.ndarray:
            ga = scipy.linalg.solve_triangular(luu, s[np.ix_(fu, a_idx)], lower=True)
            gb = scipy.linalg.solve_triangular(luu, s[np.ix_(fu, b_idx)], lower=True)
            return s[np.ix_(a_idx, b_idx)] - ga.T @ gb

        s_pp = cond(past_idx, past_idx)
        s_fp = cond(fy, past_idx)
        s_ff = cond(fy, fy)

    lp = stable_cholesky(s_pp, "past covariance")
    lf = stable_cholesky(s_ff, "future covariance")
    mid = scipy.linalg.solve_triangular(lf, s_fp, lower=True)
    mid = scipy.linalg.solve_triangular(lp, mid.T, lower=True).T
    _, sv, vt = np.linalg.svd(mid, full_matrices=False)
    proj = scipy.linalg.solve_triangular(lp, vt[:n_max].T, lower=True, trans="T").T

    # Second moments of q(t) = [x(t); x(t+1); w(t); y(t)] from the window.
    e_map = np.zeros((2 * n_max + c, sw))
    e_map[:n_max, past_idx] = proj
    e_map[n_max: 2 * n_max, next_idx] = proj
    e_map[2 * n_max: 2 * n_max + m, w_of(big_l)] = np.eye(m)
    e_map[2 * n_max + m:, y_of(big_l)] = np.eye(p)
    q = e_map @ s @ e_map.T
    q = 0.5 * (q + q.T)
    return CvaResult(
        correction=correction, past_lag=big_l, future_horizon=f,
        canonical_correlations=np.clip(sv, 0.0, 1.0), projection=proj, state_moments=q,
        arx_coefficients=arx, arx_aic=arx_curve, n_outputs=p, n_inputs=m,
        feedthrough=tuple(bool(v) for v in fa), n_windows=n_s, max_order=n_max)
