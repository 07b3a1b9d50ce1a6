"""Fast simulation of a discrete linear time-invariant state-space system.

``x(t+1) = A x(t) + B w(t)``, ``y(t) = C x(t) + D w(t)`` over a long record,
without a Python loop over samples: the state recursion is rotated into a
(triangular) Schur or diagonal eigenbasis and each coordinate is a scalar
first-order recursion run by :func:`scipy.signal.lfilter` in compiled code.

Used by the innovations model for Kalman prediction (the predictor is LTI
once the steady-state gain K is fixed) and for simulation.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.signal

__all__ = ["lti_states"]

# Above this condition number of the eigenvector matrix the diagonal route
# loses digits; the Schur route is unitary and always accurate.
_MAX_EIGVEC_COND = 1e6


def lti_states(a: np.ndarray, drive: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
    """States of ``x(t+1) = a x(t) + drive(t)``, ``x(0) = x0``.

    Parameters
    ----------
    a : (n, n) array_like
        State transition matrix.
    drive : (n_samples, n) array_like
        The forcing term ``B w(t)`` already multiplied out, time first.
    x0 : (n,) array_like, optional
        Initial state, zero by default.

    Returns
    -------
    x : (n_samples, n) ndarray
        ``x[t]`` is the state at time ``t`` (before ``drive[t]`` acts), so
        ``x[0] = x0`` and ``x[t+1] = a @ x[t] + drive[t]``.

    Notes
    -----
    With ``a = V diag(lambda) V^-1`` (well-conditioned V) each modal
    coordinate ``z_i = (V^-1 x)_i`` obeys ``z_i(t+1) = lambda_i z_i(t) +
    (V^-1 drive)_i(t)``, a one-pole IIR filter.  Otherwise the complex Schur
    form ``a = Q T Q^H`` (T upper triangular) gives ``z = Q^H x`` with
    ``z_i(t+1) = T_ii z_i(t) + sum_{j>i} T_ij z_j(t) + (Q^H drive)_i(t)``,
    solved from the last coordinate upwards, each again a one-pole filter.
    """
    a = np.asarray(a, dtype=float)
    drive = np.asarray(drive, dtype=float)
    n = a.shape[0]
    n_samples = drive.shape[0]
    if n == 0:
        return np.zeros((n_samples, 0))
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
    if n_samples == 0:
        return np.zeros((0, n))
    eigvals, eigvecs = np.linalg.eig(a)
    if np.linalg.cond(eigvecs) < _MAX_EIGVEC_COND:
        z = _modal_states(eigvals, eigvecs, drive, x0)
        x = z @ eigvecs.T
    else:
        t, q = scipy.linalg.schur(a.astype(complex), output="complex")
        z = _triangular_states(t, drive @ q.conj(), q.conj().T @ x0)
        x = z @ q.T
    return np.ascontiguousarray(x.real)


def _one_pole(pole: complex, forcing: np.ndarray, z0: complex) -> np.ndarray:
    """``z(t+1) = pole z(t) + forcing(t)`` for t = 0..N-2, with ``z(0) = z0``."""
    out = np.empty(forcing.shape[0], dtype=complex)
    out[0] = z0
    if forcing.shape[0] > 1:
        # z(t) = lfilter([0, 1], [1, -pole], forcing)(t) + pole**t z0
        zi = np.array([pole * z0])
        out[1:], _ = scipy.signal.lfilter([1.0], [1.0, -pole], forcing[:-1], zi=zi)
    return out


def _modal_states(eigvals: np.ndarray, eigvecs: np.ndarray, drive: np.ndarray,
                  x0: np.ndarray) -> np.ndarray:
    inv = np.linalg.inv(eigvecs)
    forcing = drive @ inv.T
    z0 = inv @ x0
    z = np.empty(forcing.shape, dtype=complex)
    for i, pole in enumerate(eigvals):
        z[:, i] = _one_pole(pole, forcing[:, i], z0[i])
    return z


def _triangular_states(t: np.ndarray, forcing: np.ndarray, z0: np.ndarray) -> np.ndarray:
    n = t.shape[0]
    z = np.empty(forcing.shape, dtype=complex)
    for i in range(n - 1, -1, -1):
        f = forcing[:, i]
        if i + 1 < n:
            f = f + z[:, i + 1:] @ t[i, i + 1:]
        z[:, i] = _one_pole(t[i, i], f, z0[i])
    return z
