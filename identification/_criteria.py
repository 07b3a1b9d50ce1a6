"""The information criteria of every order and subset choice in the package: one definition.

Akaike's and Schwarz's criteria for a Gaussian model with ``M`` free parameters fitted to ``N``
effective samples (the paper, §II-III: AIC selects the basis, the past lag and the state order)::

    AIC = -2 llf + 2 M          BIC = -2 llf + M ln N

so a criterion is ``-2 llf + penalty(criterion, N) M`` with ``penalty = 2`` (AIC) or ``ln N``
(BIC).  Each caller states its own ``M`` (what the parameter count includes differs: the state
order's ``M(n) = n(2p + m) + p m_A + p(p+1)/2``, a regression's coefficients plus its noise
covariance) and its own ``N``.

A residual that is not white carries fewer independent samples than it has:
:func:`autocorrelation_time` gives the factor ``tau`` by which its ``N`` overstates them, so
a criterion on the simulation error (focus "simulation") counts ``N / tau`` samples.
"""

from __future__ import annotations

import math

import numpy as np

from ._errors import IdentificationError

__all__ = ["CRITERIA", "check_criterion", "penalty", "criterion_value", "autocorrelation_time"]

#: The criteria the package knows, in the order their names are listed in messages.
CRITERIA: tuple[str, ...] = ("aic", "bic")


def check_criterion(criterion: str, *, allow_none: bool = False) -> str | None:
    """``criterion`` if it is one of :data:`CRITERIA` (or None when ``allow_none``); else raise.

    Raises
    ------
    IdentificationError
        Naming the argument, the allowed values and the value found.
    """
    if criterion is None and allow_none:
        return None
    if criterion not in CRITERIA:
        allowed = ", ".join(repr(c) for c in CRITERIA) + (" or None" if allow_none else "")
        raise IdentificationError(f"criterion must be one of {allowed}; got {criterion!r}")
    return criterion


def penalty(criterion: str, n_samples: int | float) -> float:
    """The penalty per parameter: 2 for AIC, ``ln N`` for BIC.

    Parameters
    ----------
    criterion : {'aic', 'bic'}
    n_samples : int or float
        ``N``, the effective number of samples (> 0).
    """
    check_criterion(criterion)
    if criterion == "aic":
        return 2.0
    if not n_samples > 0:
        raise IdentificationError(f"n_samples must be positive for BIC; got {n_samples!r}")
    return math.log(n_samples)


def criterion_value(criterion: str, llf: float, n_params: int, n_samples: int | float) -> float:
    """``-2 llf + penalty(criterion, N) M``."""
    return -2.0 * llf + penalty(criterion, n_samples) * n_params


def autocorrelation_time(e: np.ndarray) -> float:
    """Integrated autocorrelation time of a residual: ``N`` over its effective number of samples.

    ``tau_j = 1 + 2 sum_{k=1}^{L} (1 - k / (L + 1)) rho_j(k)`` per column (the Bartlett-weighted
    sum of the autocorrelations, i.e. the long-run variance over the variance), with Newey and
    West's (1994) lag ``L = floor(4 (N / 100)^(2/9))``; the mean over the columns, at least 1.
    For a white residual ``tau ~ 1``; the sample mean of a residual of time ``tau`` has
    ``tau`` times the variance that ``N`` independent samples would give, so a Gaussian
    criterion on it counts ``N / tau`` samples: ``N_eff ln det S + 2 M`` is
    ``(N ln det S + 2 tau M) / tau``.

    Parameters
    ----------
    e : (n_samples,) or (n_samples, p) array_like
        The residual, time first.

    Returns
    -------
    float
        ``tau >= 1``; 1 for fewer than 3 samples or constant columns.
    """
    e = np.asarray(e, dtype=float)
    e = e[:, None] if e.ndim == 1 else e
    n = e.shape[0]
    if n < 3:
        return 1.0
    lag = max(1, min(n - 1, int(math.floor(4.0 * (n / 100.0) ** (2.0 / 9.0)))))
    ec = e - e.mean(axis=0)
    var = np.einsum("ij,ij->j", ec, ec)
    keep = var > 0
    if not np.any(keep):
        return 1.0
    ec, var = ec[:, keep], var[keep]
    tau = np.ones(ec.shape[1])
    for k in range(1, lag + 1):
        tau += 2.0 * (1.0 - k / (lag + 1.0)) * np.einsum("ij,ij->j", ec[:-k], ec[k:]) / var
    return max(1.0, float(np.mean(tau)))
