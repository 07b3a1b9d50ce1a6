"""Lagged cross-products of a multichannel record with exact edge corrections: one definition.

Every regression of §II-III (the NARX of eqs. 1-3 behind the delay tests and
the term selection, the CVA past and future of §III, the prediction-error
fits) needs sums ``sum_t z(t-i) z(t-j)^T`` over one range of equations.  They
all come from here:

* :class:`LaggedMoments` holds ``P_k = sum_s z(s+k) z(s)^T`` (one blocked GEMM
  over the record) and the cumulative head and tail outer products;
* :func:`window_sums` / :func:`window_covariance` restrict them to the window
  ``v(t) = [z(t-L); ...; z(t+f-1)]``, ``t = L .. N-f``: block ``(i, j)``,
  ``i >= j``, lag ``k = i - j``, is ``P_k - head_k(j) - tail_k(L+f-1-i)``;
* :func:`lagged_moments` is the NARX form: standardised signals, lags
  ``0..L`` over the equations ``t = L .. N-1`` (the window with ``f = 1``),
  indexed by (channel, lag), with the lag sums for an intercept.

The results equal the explicit block-Hankel products (the tests use those as
the oracle) at the cost of ``L + f`` products of the ``(N, c)`` record with itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._errors import DataError

__all__ = ["LaggedMoments", "window_sums", "window_covariance", "RegressionMoments",
           "lagged_moments"]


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


def _n_windows(moments: LaggedMoments, width: int) -> int:
    n_s = moments.n_samples - width + 1
    if n_s < 1:
        raise DataError(
            f"data too short: {moments.n_samples} samples for a window of {width} lags")
    return n_s


def window_sums(moments: LaggedMoments, n_past: int, n_future: int) -> np.ndarray:
    """Exact second-moment sums of the window ``[z(t-L); ...; z(t+f-1)]``, ``t = L .. N-f``.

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
    ((L+f) c, (L+f) c) ndarray
        ``sum_{t=L}^{N-f} v(t) v(t)^T`` with blocks oldest first (block ``i``
        is ``z(t-L+i)``); not divided by the number of windows.

    Notes
    -----
    Block ``(i, j)``, ``i >= j``, lag ``k = i - j``, is
    ``P_k - head_k(j) - tail_k(L+f-1-i)`` where ``head_k(r)`` sums the first
    ``r`` and ``tail_k(r)`` the last ``r`` outer products of ``P_k``.
    """
    width = n_past + n_future
    _n_windows(moments, width)
    moments.ensure(width - 1)
    c = moments.n_channels
    i, j = np.tril_indices(width)
    k = i - j
    prod = moments._prod_array
    blocks = prod[k] - moments._head[k, j] - moments._tail[k, width - 1 - i]
    full = np.zeros((width, width, c, c))
    full[i, j] = blocks
    full[j, i] = np.swapaxes(blocks, -1, -2)
    return full.transpose(0, 2, 1, 3).reshape(width * c, width * c)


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
        ``S = (1/N_s) sum_{t=L}^{N-f} v(t) v(t)^T`` (:func:`window_sums` over ``N_s``).
    n_windows : int
        ``N_s = N - L - f + 1``, the number of windows averaged.
    """
    n_s = _n_windows(moments, n_past + n_future)
    return window_sums(moments, n_past, n_future) / n_s, n_s


@dataclass(frozen=True, slots=True, kw_only=True)
class RegressionMoments:
    """Cross-products of the lagged, standardised signals over the equations ``t = L..n-1``.

    Attributes
    ----------
    M : (c, L+1, c, L+1) ndarray
        ``M[a, i, b, j] = sum_{t=L}^{n-1} z_a(t-i) z_b(t-j)`` for the
        standardised signals ``z = (raw - mu) / sd`` (outputs then inputs).
    s : (c, L+1) ndarray
        ``s[a, i] = sum_t z_a(t-i)``.
    mu, sd : (c,) ndarray
        The standardisation.
    n_eff : int
        Number of equations, ``n - L``.
    """

    M: np.ndarray
    s: np.ndarray
    mu: np.ndarray
    sd: np.ndarray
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
        """Means over the equations of the (channel, lag) columns (standardised units)."""
        a = np.array([q[0] for q in cols], dtype=int)
        i = np.array([q[1] for q in cols], dtype=int)
        return self.s[a, i] / self.n_eff if len(cols) else np.zeros(0)


def lagged_moments(z: np.ndarray, max_lag: int, *, center: bool = True) -> RegressionMoments:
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

    Returns
    -------
    RegressionMoments

    Notes
    -----
    ``M`` is the window of :func:`window_sums` with ``L`` past blocks and one
    future block (block ``L - i`` is lag ``i``), reindexed by (channel, lag).
    """
    n, c = z.shape
    L = max_lag
    mu = z.mean(axis=0) if center else np.zeros(c)
    sd = z.std(axis=0) if center else np.sqrt(np.mean(z * z, axis=0))
    sd = np.where(sd > 0.0, sd, 1.0)
    zs = (z - mu) / sd
    sums = window_sums(LaggedMoments(zs, L), L, 1).reshape(L + 1, c, L + 1, c)
    M = np.ascontiguousarray(sums[::-1, :, ::-1, :].transpose(1, 0, 3, 2))
    cs = np.concatenate([np.zeros((1, c)), np.cumsum(zs, axis=0)])
    lags = np.arange(L + 1)
    s = (cs[n - lags] - cs[L - lags]).T  # s[a, i] = sum_{t=L}^{n-1} z_a(t-i)
    return RegressionMoments(M=M, s=s, mu=mu, sd=sd, n_eff=n - L)
