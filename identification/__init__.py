"""Nonlinear CVA system identification (Larimore, §II-III).

NARX with linear AR terms and nonlinear input terms, basis selection by
leaps-and-bounds with AIC, delay estimation by hypothesis tests, CVA between
the past and the corrected future, state order by AIC, and a state-space
innovations model with delay blocks at the inputs; for one output, a
prediction-error refinement (consistent also when an input is fed back from
the output without excitation, if it acts through a delay past the order).

This package knows nothing of FMUs, YAML or the CLI.
"""

from __future__ import annotations

from ._basis import Basis, ExpressionTerm, FunctionTerm, MonomialTerm, make_basis, parse_term
from ._errors import (
    DataError,
    IdentifiabilityWarning,
    IdentificationError,
    IdentificationWarning,
    ModelFileError,
)
from ._ckernel import KernelUnavailableError, load_kernel
from ._filter import lti_outputs_many, lti_states, markov_parameters
from ._fit import fit_percent
from ._delays import DelayResult, LagTest, advance_inputs, estimate_delays
from ._leaps import SubsetResult, best_subsets_brute_force, leaps_and_bounds
from ._model import MODEL_FORMAT, MODEL_VERSION, InnovationsModel
from ._narx_design import NarxDesign, narx_design
from ._narx import NarxResult, fit_narx
from ._cva import CvaResult, cva
from ._identify import SELECTION_BUDGET, identify
from ._schedule import DelaySchedule, fractional_delay
from ._schedule_fit import ScheduleEstimate, ScheduleSpec, estimate_schedule
from ._results import IdentificationResult, PemRefinement
from ._pem import (CommonDenominatorFit, FedBackDelay, PemOrderSweep, fed_back_delay,
                   fit_common_denominator, sweep_orders)
from ._order import (
    OrderSelection,
    StateSpaceEstimate,
    estimate_system,
    one_step_innovations,
    select_order,
)

__all__ = [
    "one_step_innovations",
    "Basis",
    "ExpressionTerm",
    "FunctionTerm",
    "parse_term",
    "InnovationsModel",
    "fit_percent",
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "MonomialTerm",
    "lti_states",
    "lti_outputs_many",
    "markov_parameters",
    "KernelUnavailableError",
    "load_kernel",
    "NarxDesign",
    "NarxResult",
    "fit_narx",
    "narx_design",
    "SubsetResult",
    "best_subsets_brute_force",
    "leaps_and_bounds",
    "DelayResult",
    "LagTest",
    "advance_inputs",
    "estimate_delays",
    "DataError",
    "IdentifiabilityWarning",
    "IdentificationError",
    "IdentificationWarning",
    "ModelFileError",
    "CvaResult",
    "cva",
    "IdentificationResult",
    "PemRefinement",
    "CommonDenominatorFit",
    "FedBackDelay",
    "PemOrderSweep",
    "fed_back_delay",
    "fit_common_denominator",
    "sweep_orders",
    "SELECTION_BUDGET",
    "identify",
    "DelaySchedule",
    "fractional_delay",
    "ScheduleEstimate",
    "ScheduleSpec",
    "estimate_schedule",
    "make_basis",
    "OrderSelection",
    "StateSpaceEstimate",
    "estimate_system",
    "select_order",
]
