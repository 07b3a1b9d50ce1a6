"""Score statistics from per-sample scores and information (eq. 11, §V, §VIII, §X).

All functions take the per-sample scores ``s`` (n_samples, d) and the
per-sample information ``I_t`` (n_samples, d, d) and work with cumulative
sums, vectorised over time; none loops over samples in Python.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.stats

from ._errors import MonitoringError

__all__ = ["quad_inv", "window_statistic", "glr_statistic", "projected_statistics",
           "huber_kappa"]

# A d x d information matrix counts as singular when its smallest eigenvalue
# (of the correlation form) is below this.
SINGULAR_TOL = 1e-10


def quad_inv(U: np.ndarray, info: np.ndarray) -> np.ndarray:
    """``U_t' I_t^-1 U_t`` for every row; NaN where ``I_t`` is (numerically) singular.

    Parameters
    ----------
    U : (n, d) ndarray
    info : (n, d, d) ndarray

    Returns
    -------
    (n,) ndarray
        NaN marks rows whose information matrix is singular (e.g. fewer
        informative samples than parameters); callers treat them as
        "not yet defined", never as a value.
    """
    n, d = U.shape
    if d == 1:
        i11 = info[:, 0, 0]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(i11 > 0, U[:, 0] ** 2 / i11, np.nan)
    if d == 2:
        a, b, c = info[:, 0, 0], info[:, 0, 1], info[:, 1, 1]
        det = a * c - b * b
        with np.errstate(invalid="ignore", divide="ignore"):
            ok = (a > 0) & (c > 0) & (det > SINGULAR_TOL * a * c)
            u1, u2 = U[:, 0], U[:, 1]
            val = (c * u1 * u1 - 2 * b * u1 * u2 + a * u2 * u2) / det
        return np.where(ok, val, np.nan)
    diag = np.einsum("tii->ti", info)
    ok = np.all(diag > 0, axis=1)
    out = np.full(n, np.nan)
    if not np.any(ok):
        return out
    sd = np.sqrt(diag[ok])
    corr = info[ok] / (sd[:, :, None] * sd[:, None, :])
    ev_min = np.linalg.eigvalsh(corr)[:, 0]
    good = ev_min > SINGULAR_TOL
    idx = np.flatnonzero(ok)[good]
    z = U[idx] / sd[good]
    sol = np.linalg.solve(corr[good], z[:, :, None])[:, :, 0]
    out[idx] = np.sum(z * sol, axis=1)
    return out


def window_statistic(s: np.ndarray, info: np.ndarray, window: int) -> np.ndarray:
    """Sliding-window score statistic on samples ``t-L+1 .. t``.

    ``W_L(t) = U_L' I_L^-1 U_L`` with ``U_L(t) = U(t) - U(t-L)``; under H0
    each value is chi-square(d) (the values at different t are correlated).

    Parameters
    ----------
    s : (n, d) ndarray
        Per-sample scores.
    info : (n, d, d) ndarray
        Per-sample information.
    window : int
        ``L``.

    Returns
    -------
    (n,) ndarray
        NaN where the window's information is singular.
    """
    if window < 1:
        raise MonitoringError(f"window must be a positive integer; got {window}")
    cU = np.concatenate([np.zeros((1,) + s.shape[1:]), np.cumsum(s, axis=0)])
    cI = np.concatenate([np.zeros((1,) + info.shape[1:]), np.cumsum(info, axis=0)])
    n = s.shape[0]
    lo = np.maximum(np.arange(1, n + 1) - window, 0)
    hi = np.arange(1, n + 1)
    return quad_inv(cU[hi] - cU[lo], cI[hi] - cI[lo])


def glr_statistic(s: np.ndarray, info: np.ndarray, max_window: int,
                  min_window: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Window-limited GLR over the onset: ``max_{k in [t-L+1, t-m+1]} W(k..t)``.

    Parameters
    ----------
    s : (n, d) ndarray
    info : (n, d, d) ndarray
    max_window, min_window : int
        ``L`` and ``m``: the candidate segments ``k..t`` have between ``m``
        and ``L`` samples.

    Returns
    -------
    stat : (n,) ndarray
        NaN where no candidate segment has a non-singular information.
    onset : (n,) int ndarray
        The maximising ``k`` (-1 where ``stat`` is NaN).

    Notes
    -----
    Computed from cumulative sums with one vectorised pass per segment
    length (O(n L) work, a Python loop over the L - m + 1 lengths only).
    """
    if not (1 <= min_window <= max_window):
        raise MonitoringError(
            f"need 1 <= min_window <= max_window; got {min_window}, {max_window}")
    n, d = s.shape
    cU = np.concatenate([np.zeros((1,) + s.shape[1:]), np.cumsum(s, axis=0)])
    cI = np.concatenate([np.zeros((1,) + info.shape[1:]), np.cumsum(info, axis=0)])
    best = np.full(n, -np.inf)
    onset = np.full(n, -1, dtype=np.int64)
    if d <= 2:
        _glr_small(cU, cI, n, d, min_window, max_window, best, onset)
        return np.where(np.isfinite(best), best, np.nan), onset
    for length in range(min_window, min(max_window, n) + 1):
        # segments ending at t = length-1 .. n-1 start at k = t - length + 1
        w = quad_inv(cU[length:] - cU[:n + 1 - length], cI[length:] - cI[:n + 1 - length])
        np.nan_to_num(w, copy=False, nan=-np.inf)
        tail = best[length - 1:]
        better = w > tail
        np.copyto(tail, w, where=better)
        np.copyto(onset[length - 1:], np.arange(n + 1 - length), where=better)
    stat = np.where(np.isfinite(best), best, np.nan)
    return stat, onset


def _glr_small(cU, cI, n, d, lo_len, hi_len, best, onset) -> None:
    """GLR for d <= 2 on contiguous 1-D cumulative sums (same rule as :func:`quad_inv`)."""
    u0 = np.ascontiguousarray(cU[:, 0])
    a_ = np.ascontiguousarray(cI[:, 0, 0])
    if d == 2:
        u1 = np.ascontiguousarray(cU[:, 1])
        b_ = np.ascontiguousarray(cI[:, 0, 1])
        c_ = np.ascontiguousarray(cI[:, 1, 1])
    ks = np.arange(n + 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        for length in range(lo_len, min(hi_len, n) + 1):
            m = n + 1 - length
            a = a_[length:] - a_[:m]
            x = u0[length:] - u0[:m]
            if d == 1:
                w = np.where(a > 0, x * x / a, -np.inf)
            else:
                b = b_[length:] - b_[:m]
                c = c_[length:] - c_[:m]
                y = u1[length:] - u1[:m]
                det = a * c - b * b
                ok = (a > 0) & (c > 0) & (det > SINGULAR_TOL * a * c)
                w = np.where(ok, (c * x * x - 2 * b * x * y + a * y * y) / det, -np.inf)
            tail = best[length - 1:]
            better = w > tail
            np.copyto(tail, w, where=better)
            np.copyto(onset[length - 1:], ks[:m], where=better)


def projected_statistics(U: np.ndarray, info: np.ndarray, joint: np.ndarray) -> np.ndarray:
    """Nuisance-projected (effective-score) test of each fault, (n, d).

    ``W_{a|rest} = (U_a - I_ar I_rr^-1 U_r)^2 / (I_aa - I_ar I_rr^-1 I_ra)``,
    computed as ``W_joint - W_rest`` (the same number, by the partitioned
    inverse).  For d = 1 it equals the joint statistic.

    Parameters
    ----------
    U : (n, d) ndarray
        Cumulative scores.
    info : (n, d, d) ndarray
        Cumulative information.
    joint : (n,) ndarray
        The joint statistic ``U' I^-1 U`` of the same rows (:func:`quad_inv`).

    Returns
    -------
    (n, d) ndarray
    """
    n, d = U.shape
    if d == 1:
        return joint[:, None].copy()
    out = np.empty((n, d))
    for a in range(d):
        rest = [b for b in range(d) if b != a]
        w_rest = quad_inv(U[:, rest], info[:, rest][:, :, rest])
        out[:, a] = joint - w_rest
    return out


def huber_kappa(c: float) -> float:
    """``E[psi_c(Z)^2]`` for ``Z ~ N(0, 1)``, ``psi_c(z) = clip(z, -c, c)``.

    ``kappa(c) = (2 Phi(c) - 1) - 2 c phi(c) + 2 c^2 (1 - Phi(c))``.
    """
    if not (c > 0 and math.isfinite(c)):
        raise MonitoringError(f"Huber constant must be positive and finite; got {c}")
    nd = scipy.stats.norm
    return float((2 * nd.cdf(c) - 1) - 2 * c * nd.pdf(c) + 2 * c * c * nd.sf(c))


def first_crossing(stat: np.ndarray, threshold: float) -> int | None:
    """First index where ``stat > threshold`` (NaN never crosses), or None."""
    hit = np.flatnonzero(np.nan_to_num(stat, nan=-np.inf) > threshold)
    return int(hit[0]) if hit.size else None
