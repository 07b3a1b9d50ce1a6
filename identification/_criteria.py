"""The information criteria of every order and subset choice in the package: one definition.

Akaike's and Schwarz's criteria for a Gaussian model with ``M`` free parameters fitted to ``N``
effective samples (the paper, §II-III: AIC selects the basis, the past lag and the state order)::

    AIC = -2 llf + 2 M          BIC = -2 llf + M ln N

so a criterion is ``-2 llf + penalty(criterion, N) M`` with ``penalty = 2`` (AIC) or ``ln N``
(BIC).  Each caller states its own ``M`` (what the parameter count includes differs: the state
order's ``M(n) = n(2p + m) + p m_A + p(p+1)/2``, a regression's coefficients plus its noise
covariance) and its own ``N``.
"""

from __future__ import annotations

import math

from ._errors import IdentificationError

__all__ = ["CRITERIA", "check_criterion", "penalty", "criterion_value"]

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
