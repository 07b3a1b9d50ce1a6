"""Inputs fed back from the outputs without excitation of their own (§III, consistency).

``u_j(t) = F(q) y(t)`` with no reference or dither (a controller without a
set-point change) makes the predictor's ``y`` and ``u_j`` regressors collinear:
the high-order ARX behind the CVA future correction cannot split them, and
the delay tests cannot test ``u_j``'s lags.  :func:`detect_feedback` finds such
inputs; the pipeline then refines by prediction error
(:mod:`identification._refine`) or, where that cannot help, warns with
:func:`warn_fed_back`.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._errors import IdentifiabilityWarning

__all__ = ["FEEDBACK_TOL", "FeedbackCheck", "detect_feedback", "warn_fed_back"]

#: Fraction of an input's variance left unexplained by y(t), ..., y(t-L) below which the input
#: is taken as fed back without excitation (truth case u1 = sat(-0.1 y): 5e-4; with a reference
#: 0.6; the engine's inputs, fpw under closed-loop fuel control included: > 0.99).
FEEDBACK_TOL = 1e-2


@dataclass(frozen=True, slots=True, kw_only=True)
class FeedbackCheck:
    """Which inputs are (nearly) linear functions of the current and past outputs; immutable.

    Attributes
    ----------
    channels : tuple of int
        Indices of the inputs fed back without excitation (unexplained
        fraction below :data:`FEEDBACK_TOL`).
    unexplained : (n_inputs,) ndarray
        Per input, the fraction of its variance not explained by
        ``y(t) .. y(t - lags)`` (ones when the record is too short to tell).
    lags : int
        ``L``.
    """

    channels: tuple[int, ...]
    unexplained: np.ndarray
    lags: int


def detect_feedback(y: np.ndarray, u: np.ndarray, lags: int) -> FeedbackCheck:
    """Regress each input on ``y(t) .. y(t - lags)`` and flag those it explains (nearly) exactly.

    Parameters
    ----------
    y : (n_samples, p) ndarray
        Outputs, mean removed.
    u : (n_samples, n_inputs) ndarray
        Raw input channels.
    lags : int
        ``L``.

    Returns
    -------
    FeedbackCheck
    """
    n = y.shape[0]
    if n <= 10 * (lags + 1) * y.shape[1]:
        return FeedbackCheck(channels=(), unexplained=np.ones(u.shape[1]), lags=lags)
    x = np.hstack([y[lags - k: n - k] for k in range(lags + 1)])
    uc = u[lags:] - u[lags:].mean(axis=0)
    coef = np.linalg.lstsq(x, uc, rcond=None)[0]
    frac = np.sum((uc - x @ coef) ** 2, axis=0) / np.sum(uc ** 2, axis=0)
    return FeedbackCheck(channels=tuple(j for j in range(u.shape[1]) if frac[j] < FEEDBACK_TOL),
                         unexplained=frac, lags=lags)


def warn_fed_back(check: FeedbackCheck, channels: Sequence[int], names: Sequence[str], why: str,
                  *, stacklevel: int) -> None:
    """Warn that ``channels`` are fed back without excitation: open-loop effect unidentified.

    Parameters
    ----------
    check : FeedbackCheck
    channels : sequence of int
        The inputs to name (indices into ``names``).
    names : sequence of str
        Input channel names.
    why : str
        Why the refinement cannot recover them (part of the message).
    stacklevel : int
        As for :func:`warnings.warn`, counted from the caller of this function.
    """
    frac = check.unexplained
    warnings.warn(
        f"input(s) {[names[j] for j in channels]} are (nearly) functions of the current and past "
        f"outputs (fraction of variance not explained by y(t)..y(t-{check.lags}): "
        f"{', '.join(f'{frac[j]:.2g}' for j in channels)}): output feedback without excitation, "
        f"so the open-loop dynamics and Markov parameters are not identifiable from these data "
        f"(the one-step predictor is; {why}); add a reference or dither signal",
        IdentifiabilityWarning, stacklevel=stacklevel + 1)
