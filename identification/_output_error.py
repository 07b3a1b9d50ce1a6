"""The deterministic part re-estimated on the simulation error (focus "simulation").

CVA (Larimore §III) gives the state basis, and with it ``Phi`` and ``H``; its ``G`` (and the
feed-through columns of ``A``) come from a regression on the CVA states, which
serves the one-step predictor.  Given ``Phi`` and ``H`` the noise-free simulation

    y_s(t) = H Phi^t x0 + sum_{k<t} H Phi^(t-1-k) G w(k) + A_f w_f(t)

is *linear* in ``(G, A_f, x0)``, so the parameters that minimise the simulation
(output) error ``sum_t |W (y(t) - y_s(t))|^2`` are one least-squares problem
(the approach of SLICOT's IB01BD and MATLAB's ``n4sidOptions('Focus',
'simulation')``).  ``W = diag(1 / std(y_i))`` weights each output by its spread,
so the criterion is the one the fit percentages measure, output by output.
``x0`` is a nuisance parameter (the state at the first identification sample):
estimated so that the start-up transient does not bias ``G``, never stored in the
model.  This goes beyond the paper, whose model serves the one-step predictor of the
score statistic (§V-VI); :func:`identification.identify` uses it for ``focus="simulation"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal

from ._errors import IdentificationError
from ._filter import lti_states

__all__ = ["OutputErrorFit", "simulation_regressors", "regression_factors", "fit_output_error",
           "holdout_cost", "output_weights", "initial_state_fit", "zero_state_simulation",
           "startup_transient", "HOLDOUT_FRACTION"]

#: The share of the identification data that :func:`holdout_cost` holds out (the last part).
HOLDOUT_FRACTION = 0.25

# Largest condition number of Phi's eigenvector matrix for the modal route.
_MAX_MODAL_CONDITION = 1e8
# Relative threshold below which gelsy's pivoted QR treats a direction of X as absent.  The
# default (machine epsilon) keeps directions that are zero but for rounding -- the columns
# of a mode that H does not see -- and gives them coefficients of 1e12 and more.
_RANK_RCOND = 1e-10


@dataclass(frozen=True, slots=True, kw_only=True)
class OutputErrorFit:
    """Least-squares ``(G, A_f, x0)`` on the simulation error given ``Phi``, ``H``; immutable.

    Attributes
    ----------
    G : (n, m) ndarray
    A : (p, m) ndarray
        Zero outside the feed-through columns.
    x0 : (n,) ndarray
        Initial state of the identification data (zeros when not estimated).
    weights : (p,) ndarray
        The output weights ``1 / std(y_i)`` of the criterion.
    error_covariance : (p, p) ndarray
        ``(1/N) sum e(t) e(t)^T`` of the unweighted simulation error.
    """

    G: np.ndarray
    A: np.ndarray
    x0: np.ndarray
    weights: np.ndarray
    error_covariance: np.ndarray

    def summary(self) -> str:
        sd = np.sqrt(np.diag(self.error_covariance))
        return (f"output-error fit: G {self.G.shape}, simulation error s.d. "
                f"{np.array2string(sd, precision=4)}")


def simulation_regressors(phi: np.ndarray, h: np.ndarray, w: np.ndarray, *,
                          feedthrough: np.ndarray | None = None,
                          initial_state: bool = True) -> np.ndarray:
    """The regression matrix of the simulation in ``(vec G, A_f, x0)``.

    Parameters
    ----------
    phi : (n, n) ndarray
    h : (p, n) ndarray
    w : (N, m) ndarray
        Model inputs.
    feedthrough : (m,) bool ndarray, optional
        Inputs with an estimated direct term (none by default).
    initial_state : bool
        Add the ``n`` columns of ``x0``.

    Returns
    -------
    (N, p, n m + p m_f + n) ndarray
        Column ``i + n j`` is ``H s_ij(t)``, the output of ``x(t+1) = Phi x(t)
        + e_i w_j(t)`` from ``x(0) = 0`` (the coefficient of ``G[i, j]``); then
        for each output ``r`` and feed-through input ``f`` (``r`` fastest) the
        column ``e_r w_f(t)``; then column ``H Phi^t e_i`` for ``x0[i]``.
        ``y_s = X @ theta`` with ``theta = [G.ravel('F'), A[:, f].ravel('F'), x0]``.
    """
    phi = np.asarray(phi, dtype=float)
    h = np.asarray(h, dtype=float)
    w = np.asarray(w, dtype=float)
    n, p = phi.shape[0], h.shape[0]
    n_t, m = w.shape
    fa = (np.zeros(m, bool) if feedthrough is None else np.asarray(feedthrough, bool))
    fidx = np.flatnonzero(fa)
    n_cols = n * m + p * fidx.size + (n if initial_state else 0)
    x = np.empty((n_t, p, n_cols))
    c = n * m
    vals, vecs = np.linalg.eig(phi) if n else (np.zeros(0), np.zeros((0, 0)))
    modal = None
    if n and np.linalg.cond(vecs) < _MAX_MODAL_CONDITION:
        # Phi = V diag(lam) V^-1: H Phi^k e_i = sum_l (H V)_l lam_l^k (V^-1)_li, so every
        # column of input j comes from the n one-pole filters 1 / (z - lam_l) of w_j
        hv = h @ vecs
        vinv = np.linalg.inv(vecs)
        modal = _modal_features(vals, hv, vinv, w)
    if modal is not None:
        feats, coef = modal
        for r in range(p):
            for j in range(m):
                x[:, r, n * j: n * (j + 1)] = feats[:, j, :].T @ coef[r]
        if initial_state:
            powers = vals[None, :] ** np.arange(n_t)[:, None]
            for r in range(p):
                x[:, r, n * m + p * fidx.size:] = ((powers * hv[r]) @ vinv).real
    elif n:
        # the direct route (an ill-conditioned eigenbasis), through the dual system: entry
        # (r, i + n j) at t is sum_k h_r Phi^k e_i w_j(t-1-k) = (sum_k Phi'^k h_r' w_j(t-1-k))_i,
        # the state of q(t+1) = Phi' q(t) + h_r' w_j(t) -- one filter per (output, input)
        # instead of one per (state, input); likewise h_r Phi^t e_i = (Phi'^t h_r')_i
        phi_t = np.ascontiguousarray(phi.T)
        for r in range(p):
            for j in range(m):
                x[:, r, n * j: n * (j + 1)] = lti_states(phi_t, np.outer(w[:, j], h[r]))
        if initial_state:
            zero = np.zeros((n_t, n))
            for r in range(p):
                x[:, r, n * m + p * fidx.size:] = lti_states(phi_t, zero, h[r])
    for f_ in fidx:
        for r in range(p):
            x[:, :, c] = 0.0
            x[:, r, c] = w[:, f_]
            c += 1
    return x


def _modal_features(vals: np.ndarray, hv: np.ndarray, vinv: np.ndarray,
                    w: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Real one-pole responses of every input and the coefficients that make the regressors.

    With ``Phi = V diag(lam) V^-1`` the column of ``G[i, j]`` is ``sum_l (H V)_rl
    f_l(w_j) (V^-1)_li`` for output ``r``, ``f_l = 1 / (z - lam_l)``.  A real ``lam_l`` gives a
    real feature ``f_l(w_j)``; a complex pair gives the real and imaginary parts of the
    filter of its member with positive imaginary part (the other member's term is the
    conjugate: twice the real part of one), so every product is real.

    Returns
    -------
    (feats, coef) or None
        ``feats`` ``(n, m, N)``: the features, per input; ``coef`` ``(p, n, n)``:
        ``coef[r]`` maps an input's ``n`` features to its ``n`` columns of output ``r``.  None
        when the eigenvalues are not in exact conjugate pairs (then the caller's direct
        route).
    """
    n, p = vals.shape[0], hv.shape[0]
    wt = np.ascontiguousarray(w.T)
    feats = np.empty((n, wt.shape[0], wt.shape[1]))
    coef = np.empty((p, n, n))
    k = 0
    for l_ in range(n):
        if vals[l_].imag < 0.0:
            continue  # the conjugate of a member with positive imaginary part
        c = hv[:, l_, None] * vinv[None, l_, :]  # (p, n)
        if vals[l_].imag == 0.0:
            feats[k] = scipy.signal.lfilter([0.0, 1.0], [1.0, -vals[l_].real], wt, axis=1)
            coef[:, k] = c.real
            k += 1
        elif k + 2 > n:  # more members above the real axis than below: not pairs
            return None
        else:
            f = scipy.signal.lfilter([0.0, 1.0], [1.0, -vals[l_]], wt, axis=1)
            feats[k], feats[k + 1] = f.real, f.imag
            coef[:, k], coef[:, k + 1] = 2.0 * c.real, -2.0 * c.imag
            k += 2
    return (feats, coef) if k == n else None


def fit_output_error(phi: np.ndarray, h: np.ndarray, y: np.ndarray, w: np.ndarray, *,
                     feedthrough: np.ndarray | None = None,
                     initial_state: bool = True,
                     regressors: np.ndarray | None = None,
                     factors: Sequence[np.ndarray] | None = None) -> OutputErrorFit:
    """``(G, A_f, x0)`` minimising the weighted simulation error given ``Phi`` and ``H``.

    Parameters
    ----------
    phi : (n, n) ndarray
        Stable (spectral radius < 1), else the simulation regressors blow up.
    h : (p, n) ndarray
    y : (N, p) ndarray
        Outputs, mean removed.
    w : (N, m) ndarray
        Model inputs.
    feedthrough : (m,) bool ndarray, optional
    initial_state : bool
        Estimate ``x0`` (else ``x0 = 0``).
    regressors : (N, p, k) ndarray, optional
        :func:`simulation_regressors` of these arguments, when the caller has them (the
        first ``N`` rows of a longer record's are this record's: the simulation is causal).
    factors : sequence of (p, r, k + 1) ndarray, optional
        :func:`regression_factors` of blocks of samples that together are these ``N`` (the
        first blocks of a longer record's serve a fit on its first samples).

    Returns
    -------
    OutputErrorFit

    Raises
    ------
    IdentificationError
        ``Phi`` not stable, or shapes that disagree.

    Notes
    -----
    With ``X`` from :func:`simulation_regressors` and ``W = diag(1/std(y_i))``,

        theta = argmin sum_t |W (y(t) - X(t) theta)|^2,

    solved by least squares: the triangular factors of each output's ``[X_r | y_r]``
    (:func:`regression_factors`), weighted and stacked, go to QR with column pivoting
    (``scipy.linalg.lstsq``, LAPACK gelsy; a rank deficient ``X`` gets a basic solution).
    ``X = Q R`` makes the pivoted QR of the stacked ``R`` that of ``X`` (orthogonal ``Q``
    keeps the column norms that choose the pivots), so the solution is gelsy's on ``X``,
    while the tall factorisation is unpivoted, blocked, and shared between fits on nested
    records (the hold-out test of :func:`identification.identify`'s refit).  The cost is
    ``n m`` state filters of ``N`` samples and one QR of ``N`` rows.
    """
    phi = np.asarray(phi, dtype=float)
    h = np.asarray(h, dtype=float)
    y = np.asarray(y, dtype=float)
    w = np.asarray(w, dtype=float)
    n, p = phi.shape[0], h.shape[0]
    if y.ndim != 2 or y.shape[1] != p or w.ndim != 2 or w.shape[0] != y.shape[0]:
        raise IdentificationError(
            f"y must have shape (N, {p}) and w (N, m) with the same N; got {y.shape} and "
            f"{w.shape}")
    if n and np.max(np.abs(np.linalg.eigvals(phi))) >= 1.0:
        raise IdentificationError("Phi is not stable: the simulation error is not defined "
                                  "on long records")
    m = w.shape[1]
    fa = np.zeros(m, bool) if feedthrough is None else np.asarray(feedthrough, bool)
    fidx = np.flatnonzero(fa)
    wt = output_weights(y)
    x = (simulation_regressors(phi, h, w, feedthrough=fa, initial_state=initial_state)
         if regressors is None else regressors)
    k = x.shape[2]
    if factors is None:
        factors = regression_factors(x, y)
    if any(f.ndim != 3 or f.shape[0] != p or f.shape[2] != k + 1 for f in factors):
        raise IdentificationError(
            f"factors must have shape ({p}, r, {k + 1}) for these regressors; got "
            f"{[f.shape for f in factors]}")
    stacked = np.concatenate([(f * wt[:, None, None]).reshape(-1, k + 1) for f in factors])
    # QR with column pivoting (LAPACK gelsy) of the small stacked factor: the SVD route is
    # 3-4x slower on tall X, and gelsy on the tall X itself twice as slow as its unpivoted
    # blocked QR (117k x 361, one thread: 3.7 s against 1.9 s)
    theta = scipy.linalg.lstsq(stacked[:, :k], stacked[:, k], cond=_RANK_RCOND,
                               lapack_driver="gelsy", check_finite=False)[0]
    g = theta[: n * m].reshape(m, n).T
    a = np.zeros((p, m))
    c = n * m
    if fidx.size:
        a[:, fidx] = theta[c: c + p * fidx.size].reshape(fidx.size, p).T
    c += p * fidx.size
    x0 = theta[c:] if initial_state else np.zeros(n)
    err = y - x @ theta
    return OutputErrorFit(G=g, A=a, x0=x0, weights=wt, error_covariance=err.T @ err / y.shape[0])


def regression_factors(x: np.ndarray, y: np.ndarray,
                       starts: Sequence[int] = (0,)) -> tuple[np.ndarray, ...]:
    """Triangular factors of the simulation regression, per block of samples and per output.

    Parameters
    ----------
    x : (N, p, k) ndarray
        :func:`simulation_regressors`.
    y : (N, p) ndarray
        Outputs, mean removed.
    starts : sequence of int
        The first sample of each block, increasing from 0; the last block ends at ``N``.

    Returns
    -------
    tuple of (p, r_b, k + 1) ndarray
        Per block ``b``, ``R`` of the QR factorisation ``[X_r | y_r] = Q R`` of output ``r``'s
        rows over the block (``r_b = min(k + 1, rows)``): ``R^T R`` is their Gram matrix, so
        the least-squares problem of any blocks, with the rows of output ``r`` weighted by
        ``W_r``, is that of the factors stacked, ``W_r R`` (:func:`fit_output_error`).

    Raises
    ------
    IdentificationError
        ``starts`` not increasing from 0 within ``N``, or shapes that disagree.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 3 or y.shape != x.shape[:2]:
        raise IdentificationError(f"x must have shape (N, p, k) and y (N, p); got {x.shape} "
                                  f"and {y.shape}")
    n_t, p, k = x.shape
    bounds = [int(s) for s in starts] + [n_t]
    if bounds[0] != 0 or any(b <= a for a, b in zip(bounds, bounds[1:])):
        raise IdentificationError(f"starts must increase from 0 below N = {n_t}; got "
                                  f"{list(starts)}")
    geqrf, geqrf_lwork = scipy.linalg.get_lapack_funcs(("geqrf", "geqrf_lwork"), (x,))
    blocks = []
    for lo, hi in zip(bounds, bounds[1:]):
        rows = min(k + 1, hi - lo)
        out = np.empty((p, rows, k + 1))
        for r in range(p):
            aug = np.empty((hi - lo, k + 1), order="F")
            aug[:, :k] = x[lo:hi, r, :]
            aug[:, k] = y[lo:hi, r]
            # unpivoted blocked Householder QR in place, R in the upper triangle; the
            # workspace LAPACK asks for (the default minimum runs it unblocked, 2.7x slower)
            lwork, info = geqrf_lwork(hi - lo, k + 1)
            qr, _, _, info = geqrf(aug, lwork=int(lwork) if info == 0 else k + 1,
                                   overwrite_a=True)
            if info != 0:
                raise IdentificationError(f"the QR factorisation failed (LAPACK geqrf info "
                                          f"{info})")
            out[r] = np.triu(qr[:rows])
        blocks.append(out)
    return tuple(blocks)


def holdout_cost(phi: np.ndarray, h: np.ndarray, g: np.ndarray, a: np.ndarray, y: np.ndarray,
                 w: np.ndarray, weights: np.ndarray) -> float:
    """Weighted squared simulation error of ``(Phi, G, H, A)`` on a segment, its own ``x0`` fitted.

    ``sum_t |W (y(t) - H x(t) - A w(t))|^2`` with ``x(t+1) = Phi x(t) + G w(t)`` from the
    initial state that minimises it (least squares on the columns ``H Phi^t e_i``), so a
    segment cut out of a record is scored without its start-up transient.

    Parameters
    ----------
    phi : (n, n) ndarray
        Stable.
    h : (p, n) ndarray
    g : (n, m) ndarray
    a : (p, m) ndarray
    y : (N, p) ndarray
        The segment's outputs, mean removed as for the fit.
    w : (N, m) ndarray
    weights : (p,) ndarray
        ``W = diag(weights)``: the fit's ``1 / std(y_i)``.
    """
    _, resid = initial_state_fit(phi, h, y - zero_state_simulation(phi, g, h, a, w), weights)
    return float(np.sum((resid * weights) ** 2))


def zero_state_simulation(phi: np.ndarray, g: np.ndarray, h: np.ndarray, a: np.ndarray,
                          w: np.ndarray) -> np.ndarray:
    """``y_s(t) = H x(t) + A w(t)``, ``x(t+1) = Phi x(t) + G w(t)``, ``x(0) = 0``.

    Parameters
    ----------
    phi : (n, n) ndarray
    g : (n, m) ndarray
    h : (p, n) ndarray
    a : (p, m) ndarray
    w : (N, m) ndarray
        Model inputs.

    Returns
    -------
    (N, p) ndarray
        The noise-free simulation (``A w`` alone for ``n = 0``).
    """
    direct = w @ a.T
    return direct + lti_states(phi, w @ g.T) @ h.T if phi.shape[0] else direct


def startup_transient(phi: np.ndarray, h: np.ndarray, states: np.ndarray,
                      horizon: int) -> np.ndarray:
    """``T = sum_{t<horizon} H Phi^t P Phi'^t H'``: the start-up error a fresh record expects.

    A record that starts where the model's state is ``x`` but is simulated from a zero state
    (as ``predict(horizon=inf)`` runs it) is off by ``H Phi^t x`` at its sample ``t``.  With
    ``x`` of covariance ``P``, that error's summed outer product over ``horizon`` samples has
    the mean ``T``; ``P`` is taken as the second moment of the model's input-driven states
    over the second half of ``states`` (past their own start-up from zero).

    Parameters
    ----------
    phi : (n, n) ndarray
        Stable.
    h : (p, n) ndarray
    states : (N, n) ndarray
        The zero-state simulation's states (:func:`~._filter.lti_states` of ``Phi`` and
        ``G w``).
    horizon : int
        The record's length.

    Returns
    -------
    (p, p) ndarray
        ``H (X - Phi^h X Phi'^h) H'`` with ``X = Phi X Phi' + P`` (the discrete Lyapunov
        equation), zero for ``n = 0``.
    """
    n, p = phi.shape[0], h.shape[0]
    if n == 0 or states.shape[0] < 2:
        return np.zeros((p, p))
    xs = states[states.shape[0] // 2:]
    lyap = scipy.linalg.solve_discrete_lyapunov(phi, xs.T @ xs / xs.shape[0])
    tail = np.linalg.matrix_power(phi, int(horizon))
    return h @ (lyap - tail @ lyap @ tail.T) @ h.T


def output_weights(y: np.ndarray) -> np.ndarray:
    """``1 / std(y_i)`` per output (1 for a constant one): the fit's ``W``."""
    sd = np.asarray(y, dtype=float).std(axis=0)
    return 1.0 / np.where(sd > 0, sd, 1.0)


def initial_state_fit(phi: np.ndarray, h: np.ndarray, resid: np.ndarray,
                      weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ``x0`` whose free response ``H Phi^t x0`` fits ``resid`` best, weighted by ``W``.

    Parameters
    ----------
    phi : (n, n) ndarray
    h : (p, n) ndarray
    resid : (N, p) ndarray
        The error of the simulation from a zero state.
    weights : (p,) ndarray

    Returns
    -------
    x0 : (n,) ndarray
    resid : (N, p) ndarray
        What is left, ``resid - H Phi^t x0``.
    """
    n = phi.shape[0]
    if n == 0:
        return np.zeros(0), resid
    cols = simulation_regressors(phi, h, np.zeros((resid.shape[0], 0)), initial_state=True)
    theta = scipy.linalg.lstsq((cols * weights[None, :, None]).reshape(-1, n),
                               (resid * weights).reshape(-1), cond=_RANK_RCOND,
                               lapack_driver="gelsy", check_finite=False)[0]
    return theta, resid - cols @ theta
