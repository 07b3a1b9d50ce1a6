"""The options of :func:`identification.identify`, checked once at its boundary."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._criteria import check_criterion
from ._errors import IdentificationError

__all__ = ["DEFAULT_MAX_DELAY", "FOCUS_OPTIONS", "REFINE_OPTIONS", "IdentifySettings"]

#: Largest delay tested by default (samples).
DEFAULT_MAX_DELAY = 20
#: The values of ``refine``.
REFINE_OPTIONS = ("auto", "pem", "none")
#: The values of ``focus``.
FOCUS_OPTIONS = ("prediction", "simulation")


@dataclass(frozen=True, slots=True, kw_only=True)
class IdentifySettings:
    """Checked options of one identification (see :func:`identification.identify`); immutable.

    Attributes
    ----------
    output_names, input_names : tuple of str
        Non-empty.
    criterion : {"aic", "bic"}
    max_order : int
        ``>= 1``.
    past_lag : int or None
    alpha : float
        In ``(0, 1)``.
    sample_time : float
    max_delay : int or None
        As given; :attr:`delay_limit` is the value used.
    narx_lags, max_past_lag : int
    correction : {"predictor", "regression"}
    selection_budget : int or None
    refine : {"auto", "pem", "none"}
        ``"pem"`` only with one output.
    focus : {"prediction", "simulation"}

    Raises
    ------
    IdentificationError
        On construction, naming the option, the allowed values and the value found.
    """

    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    criterion: str
    max_order: int
    past_lag: int | None
    alpha: float
    sample_time: float
    max_delay: int | None
    narx_lags: int
    max_past_lag: int
    correction: str
    selection_budget: int | None
    refine: str
    focus: str = "prediction"

    def __post_init__(self) -> None:
        if not self.output_names:
            raise IdentificationError("output_names must name at least one output")
        if not self.input_names:
            raise IdentificationError("input_names must name at least one input")
        check_criterion(self.criterion)
        mo = self.max_order
        if isinstance(mo, bool) or not isinstance(mo, (int, np.integer)) or mo < 1:
            raise IdentificationError(f"max_order must be an integer >= 1; got {mo!r}")
        if not (0.0 < self.alpha < 1.0):
            raise IdentificationError(f"alpha must be in (0, 1); got {self.alpha}")
        if self.refine not in REFINE_OPTIONS:
            raise IdentificationError(
                f"refine must be 'auto', 'pem' or 'none'; got {self.refine!r}")
        if self.focus not in FOCUS_OPTIONS:
            raise IdentificationError(
                f"focus must be 'prediction' or 'simulation'; got {self.focus!r}")
        if self.refine == "pem" and len(self.output_names) > 1:
            raise IdentificationError("refine='pem' needs one output (the prediction-error fit "
                                      f"is for one output); got {len(self.output_names)}")

    @property
    def delay_limit(self) -> int:
        """``max_delay``, or :data:`DEFAULT_MAX_DELAY` when not given."""
        return int(self.max_delay) if self.max_delay is not None else DEFAULT_MAX_DELAY

    @property
    def refines_fed_back(self) -> bool:
        """Inputs fed back without excitation get the prediction-error refinement (one output)."""
        return self.refine != "none" and len(self.output_names) == 1
