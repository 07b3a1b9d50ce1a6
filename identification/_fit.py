"""The NRMSE fit of predictions to measured outputs, as MATLAB's ``compare`` reports it."""

from __future__ import annotations

import numpy as np

from ._errors import DataError

__all__ = ["fit_percent"]


def fit_percent(y: np.ndarray, y_hat: np.ndarray) -> np.ndarray | float:
    """Normalised root-mean-square-error fit per output, in percent.

    Parameters
    ----------
    y : (n_samples, p) or (n_samples,) array_like
        Measured outputs.
    y_hat : array_like, same shape as ``y``
        Predictions (or simulation) of ``y``.

    Returns
    -------
    (p,) ndarray, or float for 1-D input
        100 for a perfect prediction, 0 for one no better than the mean of ``y``, negative for
        a worse one; NaN for a constant output (the fit is undefined there).

    Raises
    ------
    DataError
        Shapes differ, no samples, or NaN / inf in ``y`` or ``y_hat``.

    Notes
    -----
    Per output column ``i``, over all ``n_samples`` samples,

        fit_i = 100 (1 - ||y_i - y_hat_i||_2 / ||y_i - mean(y_i)||_2)

    the ``'NRMSE'`` goodness of fit of MATLAB's ``compare`` (System Identification Toolbox,
    ``goodnessOfFit(y_hat, y, 'NRMSE')`` is ``1 - fit / 100``).

    Examples
    --------
    >>> fit_percent([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    100.0
    >>> fit_percent([1.0, 2.0, 3.0], [2.0, 2.0, 2.0])
    0.0
    """
    y_arr = np.asarray(y, dtype=float)
    y_hat_arr = np.asarray(y_hat, dtype=float)
    if y_arr.ndim not in (1, 2):
        raise DataError(f"y must have shape (n_samples, p) or (n_samples,); got {y_arr.shape}")
    if y_hat_arr.shape != y_arr.shape:
        raise DataError(f"y_hat must have the shape of y, {y_arr.shape}; got {y_hat_arr.shape}")
    if y_arr.shape[0] == 0:
        raise DataError("y must have at least one sample; got 0")
    if not (np.all(np.isfinite(y_arr)) and np.all(np.isfinite(y_hat_arr))):
        raise DataError("y and y_hat must be finite; got NaN or inf")
    den = np.linalg.norm(y_arr - y_arr.mean(axis=0), axis=0)
    num = np.linalg.norm(y_arr - y_hat_arr, axis=0)
    fit = np.where(den > 0, 100.0 * (1.0 - num / np.where(den > 0, den, 1.0)), np.nan)
    return float(fit) if y_arr.ndim == 1 else fit
