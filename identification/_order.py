"""State-space matrices from CVA states and the state order by AIC (§III, Fig. 1).

For each order ``n`` the matrices come from regressions on the canonical
variate states ``x(t)`` of :func:`identification._cva.cva` (all computed from
the second moments of ``[x(t); x(t+1); w(t); y(t)]``, no pass over the data):

* predictor correction (consistent under output feedback):
  ``y(t) = H x(t) + A w_A(t) + nu(t)`` and
  ``x(t+1) = Phib x(t) + Gb w(t) + K y(t)`` (predictor form: ``w(t)`` may
  depend on ``y(t)`` through the controller, so ``y(t)`` is a regressor),
  then ``Phi = Phib + K H``, ``G = Gb + K A``;
* regression correction (classical CVA): ``x(t+1) = Phi x(t) + G w(t) +
  eps(t)`` and ``K = Cov(eps, nu) R^-1``.

If ``Phi - K H`` is not stable, ``K`` is recomputed from the Riccati equation
of the state-regression residual covariances.  Each order is then scored on
the identified model's own one-step innovations (one filter pass per order),
not on the residual of the state regression.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ._criteria import check_criterion, penalty
from ._cva import CvaResult
from ._errors import IdentificationError
from ._filter import lti_outputs_many, markov_parameters
from ._linalg import solve_normal

__all__ = ["StateSpaceEstimate", "OrderSelection", "estimate_system", "select_order",
           "one_step_innovations", "n_parameters"]

# Predictor spectral radius above which K is recomputed from the Riccati equation.
_MAX_PREDICTOR_RADIUS = 1.0 - 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class StateSpaceEstimate:
    """Matrices of one order; immutable.

    Attributes
    ----------
    Phi : (n, n) ndarray
    G : (n, m) ndarray
    H : (p, n) ndarray
    A : (p, m) ndarray
        Zero outside the feed-through inputs.
    K : (n, p) ndarray
    R : (p, p) ndarray
        Covariance of the model's own one-step innovations (after burn-in),
        or the state-regression residual covariance before scoring.
    riccati : bool
        ``K`` came from the Riccati equation (the regression gain gave an
        unstable predictor).
    """

    Phi: np.ndarray
    G: np.ndarray
    H: np.ndarray
    A: np.ndarray
    K: np.ndarray
    R: np.ndarray
    riccati: bool

    @property
    def order(self) -> int:
        return self.Phi.shape[0]

    def markov(self, n_lags: int) -> np.ndarray:
        """``h[0] = A``, ``h[k] = H Phi^(k-1) G``; shape ``(n_lags, p, m)``.

        See :func:`~identification.markov_parameters`.
        """
        return markov_parameters(self.Phi, self.G, self.H, self.A, n_lags)


@dataclass(frozen=True, slots=True, kw_only=True)
class OrderSelection:
    """The criterion curve over state orders (Fig. 1) and the chosen order; immutable.

    Attributes
    ----------
    criterion : {"aic", "bic"}
    orders : tuple of int
    values : tuple of float
        Criterion per order.
    n_parameters : tuple of int
        ``M(n)`` per order.
    log_det_r : tuple of float
        ``ln det R_n`` of the one-step innovations per order.
    order : int
        The minimiser.
    n_effective : int
        Samples scored per order (after burn-in).
    estimates : tuple of StateSpaceEstimate
        Matrices per order (``R`` = innovation covariance).
    """

    criterion: str
    orders: tuple[int, ...]
    values: tuple[float, ...]
    n_parameters: tuple[int, ...]
    log_det_r: tuple[float, ...]
    order: int
    n_effective: int
    estimates: tuple[StateSpaceEstimate, ...]

    @property
    def chosen(self) -> StateSpaceEstimate:
        return self.estimates[self.orders.index(self.order)]

    def curve(self) -> list[tuple[int, float]]:
        return list(zip(self.orders, self.values))

    def summary(self) -> str:
        lines = [f"{'order':>5} {self.criterion.upper():>16} {'M(n)':>6} {'ln|R|':>10}"]
        for n, v, k, ld in zip(self.orders, self.values, self.n_parameters, self.log_det_r):
            mark = "  <-" if n == self.order else ""
            lines.append(f"{n:>5} {v:>16.2f} {k:>6} {ld:>10.4f}{mark}")
        return "\n".join(lines)


def n_parameters(order: int, n_outputs: int, n_inputs: int, n_feedthrough: int = 0) -> int:
    """Identifiable parameter count ``M(n) = n (2 p + m) + p m_A + p (p + 1) / 2``.

    ``Phi, G, H, K`` hold ``n^2 + n m + 2 n p`` numbers, of which ``n^2`` are
    fixed by nothing but the choice of state basis (``x -> T x`` leaves every
    input-output and noise property unchanged), so they are not counted; the
    set of order-``n`` systems with ``m + p`` inputs (``w`` and ``nu``) and
    ``p`` outputs is a manifold of dimension ``n (2p + m)`` (the count used by
    Larimore's CVA AIC).  ``A`` counts only where estimated; ``R`` adds
    ``p (p + 1) / 2``.
    """
    p, m = n_outputs, n_inputs
    return order * (2 * p + m) + p * n_feedthrough + p * (p + 1) // 2


# ------------------------------------------------------------ regressions
def _index(res: CvaResult, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    nm, m, p = res.max_order, res.n_inputs, res.n_outputs
    ix = np.arange(n)
    ix1 = nm + np.arange(n)
    iw = 2 * nm + np.arange(m)
    iy = 2 * nm + m + np.arange(p)
    return ix, ix1, iw, iy


def _dare_gain(phi: np.ndarray, h: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Kalman gain of ``x(t+1) = Phi x + eps``, ``y = H x + e`` with ``Cov[eps; e] = cov``."""
    n = phi.shape[0]
    cov = 0.5 * (cov + cov.T)
    vals, vecs = np.linalg.eigh(cov)
    floor = 1e-10 * max(vals.max(), 1e-300)
    cov = (vecs * np.maximum(vals, floor)) @ vecs.T
    q, s, r = cov[:n, :n], cov[:n, n:], cov[n:, n:]
    try:
        x = scipy.linalg.solve_discrete_are(phi.T, h.T, q, r, s=s)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise IdentificationError(f"Riccati equation for the Kalman gain has no solution: {exc}") from None
    return np.linalg.solve(h @ x @ h.T + r, (phi @ x @ h.T + s).T).T


def estimate_system(res: CvaResult, order: int) -> StateSpaceEstimate:
    """``(Phi, G, H, A, K)`` of order ``n`` from the CVA state moments.

    Parameters
    ----------
    res : CvaResult
    order : int
        ``1 <= n <= res.max_order``.

    Returns
    -------
    StateSpaceEstimate
        ``R`` is the covariance of the output-regression residual.
    """
    n = int(order)
    if not 1 <= n <= res.max_order:
        raise IdentificationError(f"order must be in 1..{res.max_order}; got {order}")
    q = res.state_moments
    ix, ix1, iw, iy = _index(res, n)
    m, p = res.n_inputs, res.n_outputs
    fa = np.flatnonzero(np.asarray(res.feedthrough, bool))
    # Output equation y(t) = H x(t) + A w_A(t) + nu(t).
    reg_y = np.concatenate([ix, iw[fa]])
    b_y = solve_normal(q[np.ix_(reg_y, reg_y)], q[np.ix_(reg_y, iy)])
    h = b_y[:, :n]
    a = np.zeros((p, m))
    a[:, fa] = b_y[:, n:]
    if res.correction == "predictor":
        reg_x = np.concatenate([ix, iw, iy])
        b_x = solve_normal(q[np.ix_(reg_x, reg_x)], q[np.ix_(reg_x, ix1)])
        phib, gb, k = b_x[:, :n], b_x[:, n: n + m], b_x[:, n + m:]
        phi = phib + k @ h
        g = gb + k @ a
    else:
        reg_x = np.concatenate([ix, iw])
        b_x = solve_normal(q[np.ix_(reg_x, reg_x)], q[np.ix_(reg_x, ix1)])
        phi, g = b_x[:, :n], b_x[:, n:]
        k = None
    # Residuals [eps; nu] = E q with eps = x1 - Phi x - G w, nu = y - H x - A w.
    e_map = np.zeros((n + p, q.shape[0]))
    e_map[np.arange(n)[:, None], ix1[None, :]] = np.eye(n)
    e_map[:n, ix] -= phi
    e_map[:n, iw] -= g
    e_map[n:, iy] = np.eye(p)
    e_map[n:, ix] -= h
    e_map[n:, iw] -= a
    cov = e_map @ q @ e_map.T
    r = 0.5 * (cov[n:, n:] + cov[n:, n:].T)
    if k is None:
        k = np.linalg.solve(r, cov[n:, :n]).T
    riccati = False
    if np.max(np.abs(np.linalg.eigvals(phi - k @ h))) > _MAX_PREDICTOR_RADIUS:
        k = _dare_gain(phi, h, cov)
        riccati = True
    return StateSpaceEstimate(Phi=phi, G=g, H=h, A=a, K=k, R=r, riccati=riccati)


# ----------------------------------------------------------- innovations
def one_step_innovations(est: StateSpaceEstimate, y: np.ndarray, w: np.ndarray) -> np.ndarray:
    """One-step innovations ``nu(t) = y(t) - H x(t|t-1) - A w(t)`` from ``x(0|-1) = 0``.

    Parameters
    ----------
    est : StateSpaceEstimate
    y : (N, p) ndarray
        Outputs, mean removed.
    w : (N, m) ndarray
        Model inputs.

    Returns
    -------
    (N, p) ndarray

    Notes
    -----
    The predictor ``x(t+1) = Phib x(t) + [Gb K] [w(t); y(t)]`` with
    ``Phib = Phi - K H``, ``Gb = G - K A`` is linear and time-invariant; it
    runs through :func:`~identification.lti_outputs_many` (the real modal form
    in compiled code, the Schur route for an ill-conditioned eigenbasis), and
    only the ``p`` outputs ``H x`` are formed.
    """
    y = np.asarray(y, dtype=float)
    w = np.asarray(w, dtype=float)
    return _innovations(est, y, w, np.ascontiguousarray(np.hstack([w, y]).T))


def _innovations(est: StateSpaceEstimate, y: np.ndarray, w: np.ndarray,
                 u_t: np.ndarray) -> np.ndarray:
    """:func:`one_step_innovations` with ``u_t = [w, y]^T`` (channels first) formed once.

    :func:`select_order` scores every order on the same data, so it stacks the inputs once.
    """
    bbar = np.hstack([est.G - est.K @ est.A, est.K])
    direct = y - w @ est.A.T if np.any(est.A) else y
    return direct - lti_outputs_many(est.Phi - est.K @ est.H, est.H, [(bbar, u_t.T)])[0]


# ---------------------------------------------------------------- order
def select_order(res: CvaResult, y: np.ndarray, w: np.ndarray, *, criterion: str = "aic",
                 max_order: int | None = None, burn_in: int | None = None) -> OrderSelection:
    """Score orders ``1..max_order`` on their own one-step innovations; pick the minimum.

    Parameters
    ----------
    res : CvaResult
        CVA of ``(y, w)``.
    y : (N, p) ndarray
        Outputs, mean removed (the data the CVA used).
    w : (N, m) ndarray
        Model inputs.
    criterion : {"aic", "bic"}
    max_order : int, optional
        Default ``res.max_order``.
    burn_in : int, optional
        Leading samples left out of the score (filter start-up); default the
        past lag ``L``.

    Returns
    -------
    OrderSelection

    Notes
    -----
    With ``nu_n(t)`` the innovations of the order-``n`` model from
    ``x(0) = 0``, ``N_e = N - burn_in`` and
    ``R_n = (1/N_e) sum_{t >= burn_in} nu_n(t) nu_n(t)^T``:

        AIC(n) = N_e ln det R_n + N_e p (1 + ln 2 pi) + 2 M(n),
        BIC(n) = N_e ln det R_n + N_e p (1 + ln 2 pi) + ln(N_e) M(n),

    i.e. ``-2 log L + penalty`` of the Gaussian likelihood (4) at the ML
    ``R``, with ``M(n) = n (2p + m) + p m_A + p (p + 1) / 2``
    (:func:`n_parameters`).  Larimore (§III); Akaike (1973).
    """
    check_criterion(criterion)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    w = np.asarray(w, dtype=float)
    n_max = res.max_order if max_order is None else min(int(max_order), res.max_order)
    if n_max < 1:
        raise IdentificationError(f"max_order must be >= 1; got {max_order}")
    burn = res.past_lag if burn_in is None else int(burn_in)
    n_e = y.shape[0] - burn
    if n_e < 10:
        raise IdentificationError(f"burn_in {burn} leaves {n_e} samples to score")
    p, m = y.shape[1], w.shape[1]
    m_a = int(np.sum(res.feedthrough))
    pen = penalty(criterion, n_e)
    const = n_e * p * (1.0 + math.log(2.0 * math.pi))
    u_t = np.ascontiguousarray(np.hstack([w, y]).T)
    orders, values, counts, logdets, ests = [], [], [], [], []
    for n in range(1, n_max + 1):
        est = estimate_system(res, n)
        nu = _innovations(est, y, w, u_t)[burn:]
        r = nu.T @ nu / n_e
        r = 0.5 * (r + r.T)
        sign, ld = np.linalg.slogdet(r)
        if sign <= 0 or not np.isfinite(ld):
            raise IdentificationError(f"order {n}: innovation covariance is singular or not finite")
        k = n_parameters(n, p, m, m_a)
        orders.append(n)
        counts.append(k)
        logdets.append(float(ld))
        values.append(float(n_e * ld + const + pen * k))
        ests.append(StateSpaceEstimate(Phi=est.Phi, G=est.G, H=est.H, A=est.A, K=est.K, R=r,
                                       riccati=est.riccati))
    best = orders[int(np.argmin(values))]
    return OrderSelection(criterion=criterion, orders=tuple(orders), values=tuple(values),
                          n_parameters=tuple(counts), log_det_r=tuple(logdets), order=best,
                          n_effective=n_e, estimates=tuple(ests))
