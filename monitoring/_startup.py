"""The start-up of the steady-state predictor: how many samples to discard (§VI).

The predictor starts from ``x(0|-1) = 0`` and zero-filled delay blocks, so its first innovations
carry the error of that start, which decays as ``(Phi - K H)^t``.  The paper discards 29 samples
for its 7-state model ("The first 29 points are used for initialization"); a slower predictor (a
21-state engine model with spectral radius 0.96) still remembers its start after 29 samples, and
on fault-free data the score statistic crossed its chi-square level at sample 30 (issue: the
command line as a new user meets it).  :func:`startup_samples` discards the delay blocks' fill
and the decay to a relative ``tolerance``, never fewer than the paper's 29.
"""

from __future__ import annotations

import math

import numpy as np

from identification import InnovationsModel

from ._errors import MonitoringError

__all__ = ["PAPER_BURN_IN", "startup_samples", "state_spread"]

#: The paper's start-up (§VI): the first 29 samples initialise the predictor.
PAPER_BURN_IN = 29


def startup_samples(model: InnovationsModel, *, tolerance: float = 1e-6,
                    minimum: int = PAPER_BURN_IN) -> int:
    """Samples to discard before the steady-state predictor has forgotten its zero start.

    Parameters
    ----------
    model : InnovationsModel
    tolerance : float
        Relative size in ``(0, 1)`` the initial-state error must have decayed to.
    minimum : int
        Never fewer (the paper's 29 by default).

    Returns
    -------
    int
        ``max(minimum, max_delay + ceil(ln(tolerance) / ln(rho)))`` with ``rho`` the spectral
        radius of the predictor's state matrix ``F = Phi - K H`` (``max_delay`` alone when
        ``rho = 0``).

    Raises
    ------
    MonitoringError
        An unstable predictor (``rho >= 1``): its start-up never ends.
    """
    if not (0 < tolerance < 1):
        raise MonitoringError(f"tolerance must be in (0, 1); got {tolerance!r}")
    if int(minimum) != minimum or minimum < 0:
        raise MonitoringError(f"minimum must be a non-negative integer; got {minimum!r}")
    n = model.n_states
    rho = float(np.max(np.abs(np.linalg.eigvals(model.Phi - model.K @ model.H)))) if n else 0.0
    if rho >= 1.0:
        raise MonitoringError(f"the model's predictor is unstable (spectral radius of "
                              f"Phi - K H = {rho:.6g} >= 1): no start-up length forgets its start")
    decay = 0 if rho <= tolerance else math.ceil(math.log(tolerance) / math.log(rho))
    return int(max(int(minimum), model.max_delay + decay))


def state_spread(model: InnovationsModel, y: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The covariance of the steady-state predictor's states over a record.

    The ``P0`` of the time-varying Kalman start (``monitor(..., initial_covariance=P0)``) that
    ``enginebench monitor --start kalman`` and a scenario's ``monitor: {start: kalman}`` use: the
    initial state ``x(0|-1) = 0`` is as uncertain as the states are spread over the data.

    Parameters
    ----------
    model : InnovationsModel
    y : (n_samples, p) ndarray
    u : (n_samples, n_channels) ndarray
        Raw input channels in the model's order.

    Returns
    -------
    (n, n) ndarray
    """
    x = model.predictor_states(y, model.model_inputs(u))
    return np.atleast_2d(np.cov(x, rowvar=False))
