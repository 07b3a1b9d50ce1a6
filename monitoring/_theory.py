"""Detection-time theory (§V, §IX, eqs. 12, 19-20).

A fault ``dtheta`` present from the start makes ``W_U(N)`` noncentral
chi-square with ``d`` degrees of freedom and noncentrality ``N delta_s``,
``delta_s = dtheta' I_s dtheta`` (eqs. 12, 19), so ``E W_U(N) = d + N
delta_s``: the statistic grows linearly with slope ``delta_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.stats

from ._errors import MonitoringError

__all__ = ["noncentrality", "detection_sample_size", "DetectionTime"]


def noncentrality(dtheta: np.ndarray | float, information_per_sample: np.ndarray | float) -> float:
    """Per-sample noncentrality ``delta_s = dtheta' I_s dtheta`` (eq. 19).

    Parameters
    ----------
    dtheta : (d,) array_like or float
        ``theta* - theta0``.
    information_per_sample : (d, d) array_like or float
        ``I_s``.

    Examples
    --------
    >>> round(noncentrality(0.2, 100.0), 12)   # eq. 14 of the paper
    4.0
    >>> round(noncentrality([0.2, -0.3], [[100.0, 0.0], [0.0, 1.3]]), 12)   # eqs. 14 + 18
    4.117
    """
    dt = np.atleast_1d(np.asarray(dtheta, dtype=float))
    Is = np.atleast_2d(np.asarray(information_per_sample, dtype=float))
    if Is.shape != (dt.size, dt.size):
        raise MonitoringError(
            f"information_per_sample must have shape ({dt.size}, {dt.size}) for "
            f"{dt.size} parameter(s); got {Is.shape}")
    if not (np.all(np.isfinite(Is)) and np.all(np.isfinite(dt))):
        raise MonitoringError("dtheta and information_per_sample must be finite")
    if np.any(np.linalg.eigvalsh((Is + Is.T) / 2) < -1e-12 * max(1.0, np.abs(Is).max())):
        raise MonitoringError("information_per_sample must be positive semi-definite")
    return float(dt @ Is @ dt)


@dataclass(frozen=True, slots=True, kw_only=True)
class DetectionTime:
    """Samples needed to detect a fault.

    Attributes
    ----------
    delta_s : float
        Per-sample noncentrality (expected slope of ``W_U``).
    df : int
    threshold : float
        ``h``.
    alpha : float or None
        Level giving ``h = chi2.isf(alpha, df)``, when given that way.
    power : float
        ``1 - beta``.
    n_samples : int
        Least N with ``P[ncx2(df, N delta_s) > h] >= power`` (eq. 20).
    achieved_power : float
        The power at ``n_samples``.
    mean_path : float
        ``max(0, (h - df) / delta_s)``: where the mean path ``df + N delta_s``
        crosses the threshold (the paper's rule ``h / delta_s`` ignores the
        ``df`` offset of the mean); 0 when ``h <= df`` (the mean is above
        the threshold from the start).
    """

    delta_s: float
    df: int
    threshold: float
    alpha: float | None
    power: float
    n_samples: int
    achieved_power: float
    mean_path: float

    def to_json_dict(self) -> dict:
        """Every attribute (and ``slope``) as JSON-ready values."""
        return {"delta_s": self.delta_s, "slope": self.slope, "df": self.df,
                "threshold": self.threshold, "alpha": self.alpha, "power": self.power,
                "n_samples": self.n_samples, "achieved_power": self.achieved_power,
                "mean_path": self.mean_path}

    @property
    def slope(self) -> float:
        """Expected slope of ``W_U`` after the fault, ``delta_s``."""
        return self.delta_s

    def summary(self) -> str:
        lvl = f" (alpha {self.alpha:g})" if self.alpha is not None else ""
        return "\n".join([
            "Detection sample size (eqs. 19-20)",
            f"  delta_s (slope)  : {self.delta_s:.6g}",
            f"  df, threshold    : {self.df}, {self.threshold:.6g}{lvl}",
            f"  power target     : {self.power:g}",
            f"  least N          : {self.n_samples}  (power {self.achieved_power:.4f})",
            f"  mean-path N      : {self.mean_path:.6g}",
        ])


def detection_sample_size(delta_s: float, *, df: int = 1, alpha: float | None = None,
                          threshold: float | None = None, power: float = 0.9,
                          max_samples: int = 10 ** 12) -> DetectionTime:
    """Least sample size that detects a fault with probability ``power`` (eq. 20).

    Parameters
    ----------
    delta_s : float
        Per-sample noncentrality ``dtheta' I_s dtheta`` (> 0).
    df : int
        Degrees of freedom (number of fault parameters).
    alpha, threshold : float
        Exactly one: the level (``h = chi2.isf(alpha, df)``) or ``h`` itself.
    power : float
        ``1 - beta`` in (0, 1).
    max_samples : int
        Give up (MonitoringError) beyond this many samples.

    Returns
    -------
    DetectionTime

    Notes
    -----
    ``P(N) = ncx2.sf(h, df, N delta_s)`` increases with N, so the least
    integer N with ``P(N) >= power`` is found by doubling to a bracket and
    integer bisection (exact, with :mod:`scipy.stats.ncx2`).  ``N = 0`` if
    ``chi2.sf(h, df) >= power`` already.

    Examples
    --------
    The paper's afr bias (eq. 14, slope 4 per sample) at level 0.01:

    >>> res = detection_sample_size(4.0, alpha=0.01, power=0.9)
    >>> res.n_samples, round(res.achieved_power, 4), round(res.mean_path, 3)
    (4, 0.9228, 1.409)
    """
    if int(df) != df or df < 1:
        raise MonitoringError(f"df must be a positive integer; got {df!r}")
    df = int(df)
    if not (math.isfinite(delta_s) and delta_s > 0):
        raise MonitoringError(f"delta_s must be positive and finite; got {delta_s!r}")
    if not (0 < power < 1):
        raise MonitoringError(f"power must be in (0, 1); got {power!r}")
    if (alpha is None) == (threshold is None):
        raise MonitoringError("give exactly one of alpha and threshold")
    if alpha is not None:
        if not (0 < alpha < 1):
            raise MonitoringError(f"alpha must be in (0, 1); got {alpha!r}")
        h = float(scipy.stats.chi2.isf(alpha, df))
    else:
        h = float(threshold)  # type: ignore[arg-type]
        if not (math.isfinite(h) and h > 0):
            raise MonitoringError(f"threshold must be positive and finite; got {threshold!r}")

    def prob(n: int) -> float:
        if n == 0:
            return float(scipy.stats.chi2.sf(h, df))
        return float(scipy.stats.ncx2.sf(h, df, n * delta_s))

    if prob(0) >= power:
        n_star = 0
    else:
        lo, hi = 0, 1
        while prob(hi) < power:
            lo, hi = hi, hi * 2
            if hi > max_samples:
                raise MonitoringError(
                    f"more than {max_samples} samples needed (delta_s = {delta_s:g})")
        while hi - lo > 1:  # invariant: prob(lo) < power <= prob(hi)
            mid = (lo + hi) // 2
            if prob(mid) >= power:
                hi = mid
            else:
                lo = mid
        n_star = hi
    return DetectionTime(delta_s=float(delta_s), df=df, threshold=h, alpha=alpha, power=power,
                         n_samples=n_star, achieved_power=prob(n_star),
                         mean_path=max(0.0, (h - df) / delta_s))
