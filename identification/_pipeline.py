"""The steps of the identification pipeline (§II-III), in the paper's order, with typed results.

1. :func:`expand_basis` -- the candidate input terms (eqs. 2-3), standardised
   (:class:`Terms`); :func:`detect_fed_back_inputs` -- inputs that are
   functions of the outputs without excitation (:class:`~._feedback.FeedbackCheck`);
2. :func:`choose_delays` -- the delay of each raw channel, by sequential
   likelihood-ratio tests on the NARX or as given (:class:`ChannelDelays`);
   :func:`advance_terms` -- the delays removed, one sample kept
   (:class:`~._delays.DelaysRemoved`);
3. :func:`select_terms` -- for ``basis="auto"``, the terms kept by leaps and
   bounds on the NARX (:class:`TermSelection`);
4. :func:`canonical_variates` -- CVA between the past and the corrected
   future (:class:`~._cva.CvaResult`); the order by the criterion on the
   models' own innovations is :func:`~._order.select_order`;
5. :func:`refine_estimate` -- for one output, the prediction-error refinement
   (:class:`~._refine.RefinedEstimate`, or None);
6. :func:`choose_estimate` and :func:`build_model` -- the innovations model
   with delay blocks that put the removed delays back.

:func:`identification.identify` runs them; each can be run on its own.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._basis import Basis, make_basis
from ._criteria import autocorrelation_time, penalty
from ._cva import CvaResult, cva
from ._data import ChannelData
from ._delays import (DelayResult, DelaysRemoved, delay_blocks, estimate_delays, remove_delays,
                      term_delays)
from ._errors import DataError, IdentifiabilityWarning, IdentificationError, IdentificationWarning
from ._feedback import FeedbackCheck, detect_feedback, warn_fed_back
from ._filter import lti_states
from ._linalg import dependent_terms
from ._model import InnovationsModel
from ._narx import NarxResult, fit_narx
from ._order import OrderSelection, StateSpaceEstimate, one_step_innovations, select_order
from ._output_error import (HOLDOUT_FRACTION, fit_output_error, holdout_cost,
                            regression_factors, simulation_regressors, startup_transient,
                            zero_state_simulation)
from ._refine import RefinedEstimate, RefinementProblem, refine_by_prediction_error
from ._results import PemRefinement
from ._schedule import fractional_delay, scheduled_terms
from ._schedule_fit import ScheduleEstimate, ScheduleSpec, estimate_schedule
from ._settings import IdentifySettings

__all__ = ["Terms", "expand_basis", "detect_fed_back_inputs", "ChannelDelays", "choose_delays",
           "advance_terms", "TermSelection", "select_terms", "canonical_variates",
           "wants_refinement", "refine_estimate", "ChosenEstimate", "choose_estimate",
           "refit_for_simulation", "simulation_criterion", "simulation_rule", "halved_past_lags",
           "search_past_lag", "build_model", "schedule_delays", "EFFECTIVE_SAMPLES",
           "FRESH_RECORD"]

# Fewest samples left after removing the delays.
_MIN_SAMPLES = 100

#: The two forms of focus "simulation"'s criterion (:func:`simulation_criterion`, chosen by
#: :func:`simulation_rule`): the simulation error's effective samples, or a fresh record's
#: error from a zero state, its start-up transient included, with every sample counted.
EFFECTIVE_SAMPLES = "effective samples"
FRESH_RECORD = "fresh record"


# ------------------------------------------------------------------ 1. basis
@dataclass(frozen=True, slots=True, kw_only=True)
class Terms:
    """The candidate input terms, standardised, and the centred outputs; immutable.

    Attributes
    ----------
    kind : str
        The basis kind asked for (``"given"`` for a :class:`Basis`).
    basis : Basis
        The candidates less those that are linear combinations of earlier ones.
    z : (n_samples, m) ndarray
        ``(term - offset) / scale``.
    offset, scale : (m,) ndarray
    y : (n_samples, p) ndarray
        Outputs less ``y_offset``.
    y_offset : (p,) ndarray
    """

    kind: str
    basis: Basis
    z: np.ndarray
    offset: np.ndarray
    scale: np.ndarray
    y: np.ndarray
    y_offset: np.ndarray


def expand_basis(data: ChannelData, basis: str | Basis) -> Terms:
    """Evaluate the candidate basis (eqs. 2-3), standardise, drop linearly dependent terms.

    Raises
    ------
    DataError
        A constant term or output.
    """
    cand = make_basis(basis, data.input_names)
    terms = cand.evaluate(data.u)
    offset = terms.mean(axis=0)
    scale = terms.std(axis=0)
    const = [cand.names[j] for j in range(cand.n_terms)
             if not scale[j] > 1e-12 * max(1.0, abs(offset[j]))]
    if const:
        raise DataError(f"input term(s) {const} are constant over the data")
    z = (terms - offset) / scale
    dependent = dependent_terms(z)
    if dependent:
        warnings.warn(
            f"input term(s) {[cand.names[j] for j in dependent]} are linear combinations of "
            "earlier terms over these data (e.g. a channel with few distinct values) and are "
            "left out", IdentifiabilityWarning, stacklevel=3)
        kept = [j for j in range(cand.n_terms) if j not in set(dependent)]
        cand, z, offset, scale = cand.select(kept), z[:, kept], offset[kept], scale[kept]
    y_off = data.y.mean(axis=0)
    ys = np.std(data.y, axis=0)
    if np.any(ys <= 0):
        raise DataError(f"output(s) {[data.output_names[i] for i in np.flatnonzero(ys <= 0)]} "
                        "are constant")
    return Terms(kind=basis if isinstance(basis, str) else "given", basis=cand, z=z,
                 offset=offset, scale=scale, y=data.y - y_off, y_offset=y_off)


def detect_fed_back_inputs(data: ChannelData, terms: Terms,
                           settings: IdentifySettings) -> FeedbackCheck:
    """Inputs fed back without excitation; warns when the refinement will not treat them."""
    fb = detect_feedback(terms.y, data.u, settings.narx_lags)
    if fb.channels and not settings.refines_fed_back:
        why = ("prediction-error refinement needs one output" if len(data.output_names) > 1
               else "refine='none'")
        warn_fed_back(fb, fb.channels, data.input_names, why, stacklevel=3)
    return fb


# ------------------------------------------------------- 1b. delay schedule
def schedule_delays(data: ChannelData, terms: Terms, spec: ScheduleSpec,
                    settings: IdentifySettings) -> tuple[ChannelData, Terms, ScheduleEstimate]:
    """The variable delay estimated and removed: the data and terms the delay tests then see.

    :func:`~._schedule_fit.estimate_schedule` on the channels; every term that reads a
    scheduled input is read at ``t - v(t)`` (:func:`~._schedule.fractional_delay`, as the model
    will read it), the scheduled channels likewise (for the delay tests, which then find the
    constant part that is left), and the first ``floor(v_max) + 1`` rows are dropped (no
    delayed value yet).
    """
    est = estimate_schedule(data.y, data.u, data.input_names, spec, narx_lags=settings.narx_lags)
    sch = est.schedule
    v = sch.variable_delay(data.u, data.input_names)
    trim = sch.reach
    if data.y.shape[0] - trim < _MIN_SAMPLES:
        raise DataError(f"delay schedule: too few samples: {data.y.shape[0] - trim} after its "
                        f"start-up of {trim}; identification needs at least {_MIN_SAMPLES}")
    u = data.u.copy()
    for c in sch.inputs:
        j = data.input_names.index(c)
        u[:, j] = fractional_delay(data.u[:, j], 0, v)
    z = terms.z.copy()
    for j in scheduled_terms(terms.basis, sch):
        z[:, j] = fractional_delay(terms.z[:, j], 0, v)
    data2 = ChannelData(y=data.y[trim:], u=u[trim:], output_names=data.output_names,
                        input_names=data.input_names)
    terms2 = Terms(kind=terms.kind, basis=terms.basis, z=np.ascontiguousarray(z[trim:]),
                   offset=terms.offset, scale=terms.scale, y=terms.y[trim:],
                   y_offset=terms.y_offset)
    return data2, terms2, est


# ----------------------------------------------------------------- 2. delays
@dataclass(frozen=True, slots=True, kw_only=True)
class ChannelDelays:
    """Delay of each raw input channel (the lag of its first effect, §II); immutable.

    Attributes
    ----------
    delays : tuple of int
        In the order of the input names.
    test : DelayResult or None
        The sequential tests behind them (None when given).
    """

    delays: tuple[int, ...]
    test: DelayResult | None

    @property
    def tested(self) -> bool:
        return self.test is not None


def choose_delays(delays: str | Sequence[int] | Mapping[str, int], data: ChannelData,
                  terms: Terms, feedback: FeedbackCheck,
                  settings: IdentifySettings, *, first_lag: int | None = None) -> ChannelDelays:
    """The channel delays: ``"auto"`` by tests, ``"none"`` all 1, or given (sequence, mapping).

    ``first_lag`` (0 or 1) is the first lag the tests of ``"auto"`` try; None: 1, or 0 for
    ``focus="simulation"``.
    """
    names = data.input_names
    nch = len(names)
    if isinstance(delays, str):
        if delays == "auto":
            return _tested_delays(data, terms, feedback, settings, first_lag)
        if delays != "none":
            raise IdentificationError(
                f"delays must be 'auto', 'none' or a sequence of int; got {delays!r}")
        chan = [1] * nch
    elif isinstance(delays, Mapping):
        missing = [c for c in names if c not in delays]
        if missing:
            raise IdentificationError(f"delays: no delay given for input(s) {missing}")
        chan = [int(delays[c]) for c in names]
    else:
        chan = [int(d) for d in delays]
        if len(chan) != nch:
            raise IdentificationError(
                f"delays must give {nch} values (one per input {list(names)}); "
                f"got {len(chan)}")
    if any(d < 0 for d in chan):
        raise IdentificationError(f"delays must be >= 0; got {chan}")
    return ChannelDelays(delays=tuple(chan), test=None)


def _tested_delays(data: ChannelData, terms: Terms, feedback: FeedbackCheck,
                   settings: IdentifySettings, first_lag: int | None = None) -> ChannelDelays:
    """Sequential LR tests on a NARX of the standardised channels, Bonferroni over the lags."""
    md = settings.delay_limit
    if md < 1:
        raise IdentificationError(f"max_delay must be >= 1; got {settings.max_delay}")
    n_tests = max(md - 1, 1)
    u_std = (data.u - data.u.mean(axis=0)) / data.u.std(axis=0)
    # a channel that is a linear combination of earlier ones (warned about as a dropped
    # term) has no testable lags of its own: test the others, give it delay 1
    tested = [j for j in range(len(data.input_names)) if j not in set(dependent_terms(u_std))]
    # an input fed back without excitation has lags aliased with the AR lags (the test
    # regression is singular): its delay comes from the prediction-error fit (delay 1 until
    # then, and for good without the refinement)
    tested = [j for j in tested if j not in set(feedback.channels)]
    nl = settings.narx_lags
    # focus "simulation" tests lag 0 too (a direct term, as n4sid's D): the lag-1 start
    # serves the one-step predictor under output feedback (no feed-through estimated)
    first = (0 if settings.focus == "simulation" else 1) if first_lag is None else int(first_lag)
    if settings.max_delay is None:
        md = _supported_delay(md, data.y.shape[0], data.y.shape[1], len(tested), nl)
    n_tests = max(md - first, 1)
    test = estimate_delays(terms.y, u_std[:, tested], na=nl,
                           nb=md + nl // 2 + 1 - first, alpha=settings.alpha / n_tests,
                           max_delay=md, first_lag=first, names=[data.input_names[j] for j in tested],
                           output_names=data.output_names)
    chan = [1] * len(data.input_names)
    for j, d in zip(tested, test.delays):
        chan[j] = int(d)
    return ChannelDelays(delays=tuple(chan), test=test)


def _supported_delay(md: int, n: int, p: int, m: int, na: int) -> int:
    """The default largest delay, lowered until the test regression has 2 samples per coefficient.

    The regression of :func:`~._delays.estimate_delays` has ``k = na p + m (md + na // 2) + 1``
    coefficients per output and ``n - md - na // 2`` rows; on short records (DaISy's
    powerplant: 133 samples, 3 outputs, 5 inputs) the default 20 leaves fewer rows than
    coefficients.  Only the default is lowered; a given ``max_delay`` is kept.
    """
    while md > 1 and n - md - na // 2 < 2 * (na * p + m * (md + na // 2) + 1):
        md -= 1
    return md


def advance_terms(terms: Terms, delays: ChannelDelays, data: ChannelData) -> DelaysRemoved:
    """Remove the delays from the candidate terms (one sample kept) and drop the start-up rows."""
    adv = remove_delays(terms.z, terms.y, terms.basis, delays.delays, data.input_names)
    if adv.n_samples < _MIN_SAMPLES:
        raise DataError(f"too few samples: {adv.n_samples} after removing delays of up to "
                        f"{adv.trim}; identification needs at least {_MIN_SAMPLES}")
    return adv


# -------------------------------------------------------------- 3. selection
@dataclass(frozen=True, slots=True, kw_only=True)
class TermSelection:
    """The model's input terms; immutable.

    Attributes
    ----------
    basis : Basis
        The terms kept.
    keep : tuple of int
        Their indices among the candidates (:attr:`Terms.basis`).
    w : (n_samples - trim, k) ndarray
        Their columns with the delays removed.
    feedthrough : (k,) bool ndarray
        Terms given delay 0 (their column of ``A`` is estimated).
    narx : NarxResult or None
        The NARX fit of the selection (``basis="auto"``).
    """

    basis: Basis
    keep: tuple[int, ...]
    w: np.ndarray
    feedthrough: np.ndarray
    narx: NarxResult | None


def select_terms(terms: Terms, advanced: DelaysRemoved, data: ChannelData,
                 settings: IdentifySettings) -> TermSelection:
    """All candidates, or (``basis="auto"``) the groups leaps and bounds keeps on the NARX."""
    cand = terms.basis
    subset = None
    keep = list(range(cand.n_terms))
    if terms.kind == "auto":
        crit, budget = settings.criterion, settings.selection_budget
        subset = fit_narx(advanced.y, advanced.w, na=settings.narx_lags, nb=settings.narx_lags,
                          criterion=crit, names=cand.names, output_names=data.output_names,
                          max_evaluations=budget)
        if not subset.selection.search_complete:
            warnings.warn(
                f"term selection stopped after {subset.selection.n_evaluated} subset "
                f"regressions (selection_budget={budget}) over "
                f"{len(subset.selection.group_labels)} candidate groups: the {crit.upper()} "
                f"choice is the best subset met, not proven optimal; raise the budget or use "
                f"a smaller candidate basis", IdentificationWarning, stacklevel=3)
        keep = sorted(int(j) for j in subset.selected)
        if not keep:
            raise IdentificationError(
                f"term selection by {crit.upper()} kept no input term; use a fixed basis")
    # a term the user gave delay 0 acts on y(t) directly: estimate its column of A
    return TermSelection(
        basis=cand.select(keep), keep=tuple(keep), w=np.ascontiguousarray(advanced.w[:, keep]),
        feedthrough=np.array([advanced.term_delays[j] == 0 for j in keep], dtype=bool),
        narx=subset)


# -------------------------------------------------------------------- 4. CVA
def canonical_variates(advanced: DelaysRemoved, selection: TermSelection,
                       settings: IdentifySettings, past_lag: int | None = None) -> CvaResult:
    """CVA between the past and the corrected future of the delay-free data (§III).

    ``past_lag`` (given) replaces the settings' (None: theirs, by ARX AIC when not set).
    """
    lag = settings.past_lag if past_lag is None else past_lag
    return cva(advanced.y, selection.w, past_lag=lag, max_order=settings.max_order,
               max_past_lag=settings.max_past_lag, correction=settings.correction,
               lag_criterion=settings.criterion, feedthrough=selection.feedthrough)


# ------------------------------------------------------------- 5. refinement
def refine_estimate(terms: Terms, selection: TermSelection, delays: ChannelDelays,
                    feedback: FeedbackCheck, res: CvaResult, orders: OrderSelection,
                    data: ChannelData, settings: IdentifySettings) -> RefinedEstimate | None:
    """The prediction-error refinement (one output), if asked or needed; None if not resolved.

    Call only where :func:`wants_refinement` holds.
    """
    fed = feedback.channels if feedback.channels and settings.refines_fed_back else ()
    problem = RefinementProblem(
        y=terms.y, z=terms.z[:, list(selection.keep)], basis=selection.basis,
        input_names=data.input_names, channel_delays=delays.delays, feedback=feedback,
        fed_back=fed, test_delays=delays.tested, feedthrough=selection.feedthrough,
        cva_orders=orders, past_lag=res.past_lag)
    return refine_by_prediction_error(problem, settings)


def wants_refinement(feedback: FeedbackCheck, settings: IdentifySettings) -> bool:
    """``refine="pem"``, or ``"auto"`` with an input fed back without excitation (one output)."""
    return settings.refine == "pem" or (bool(feedback.channels) and settings.refines_fed_back)


# ------------------------------------------------------------------ 6. model
@dataclass(frozen=True, slots=True, kw_only=True)
class ChosenEstimate:
    """The estimate the model is built from: CVA's at its order, or the refined one; immutable.

    Attributes
    ----------
    estimate : StateSpaceEstimate
    order : int
    criterion_curve : list of (int, float)
        The curve ``order`` minimises.
    channel_delays : tuple of int
    n_samples : int
    refinement : PemRefinement or None
    focus : {"prediction", "simulation"}
        ``"simulation"`` once :func:`refit_for_simulation` replaced ``G`` and ``A``.
    simulation_criterion : float
        :func:`simulation_criterion` (e.g. ``N ln det S + 2 tau M_s``, the AIC of the
        effective samples) of the refit's in-sample simulation error (from a zero state, as
        the model runs), ``M_s = n (p + m) + p m_A``; inf before the refit.
    simulation_gain : mapping or None
        Which ``G`` the refit kept and the hold-out test behind it (``_gain_holdout``).
    simulation_rule : str or None
        The criterion's form (:func:`simulation_rule`) once refitted.
    past_lag_search : tuple of (int, float)
        ``(past lag, simulation_criterion)`` per lag :func:`search_past_lag` tried (empty:
        no search, the past lag is ARX AIC's or the one given).
    """

    estimate: StateSpaceEstimate
    order: int
    criterion_curve: list[tuple[int, float]]
    channel_delays: tuple[int, ...]
    n_samples: int
    refinement: PemRefinement | None
    focus: str = "prediction"
    simulation_criterion: float = float("inf")
    simulation_gain: Mapping[str, Any] | None = None
    simulation_rule: str | None = None
    past_lag_search: tuple[tuple[int, float], ...] = ()

    @property
    def order_at_limit(self) -> bool:
        """The minimum is at the last order scored.

        (A prediction-error sweep runs past its minimum unless it ran out of orders.)
        """
        curve = self.criterion_curve
        return len(curve) > 1 and self.order == curve[-1][0]


def choose_estimate(orders: OrderSelection, refined: RefinedEstimate | None,
                    delays: ChannelDelays, advanced: DelaysRemoved) -> ChosenEstimate:
    """The refined estimate when there is one, else CVA's at the order the criterion chose."""
    if refined is None:
        return ChosenEstimate(estimate=orders.chosen, order=orders.order,
                              criterion_curve=orders.curve(), channel_delays=delays.delays,
                              n_samples=advanced.n_samples, refinement=None)
    sweep = refined.refinement.sweep
    return ChosenEstimate(estimate=refined.estimate, order=sweep.order,
                          criterion_curve=sweep.curve(), channel_delays=refined.channel_delays,
                          n_samples=refined.n_samples, refinement=refined.refinement)


def simulation_rule(n_outputs: int) -> str:
    """The form of focus "simulation"'s criterion for ``n_outputs`` outputs.

    :data:`FRESH_RECORD` for one output, :data:`EFFECTIVE_SAMPLES` for more
    (:func:`simulation_criterion`); with one output the past lag is searched too
    (:func:`search_past_lag`).  The split is measured, not derived: on the 18 one-output
    problems of the shared DaISy sets the fresh-record form with the past-lag search brings
    the zero-state fit to the better peer's on 11 of them against 6 with the
    effective-samples form, and on sieve-bootstrap replicates it is ahead too (9.35 against
    7.60 of 18, and 10.20 against 9.30 on another 20 replicates); on the 18 outputs of the
    sets themselves it is ahead on the replicates but reaches the peers on 10 of the recorded
    outputs against 16, so several outputs keep the effective-samples form
    (``benchmarks/simulation_structure_probe.py``; the README's "Models for simulation").
    """
    return FRESH_RECORD if int(n_outputs) == 1 else EFFECTIVE_SAMPLES


def simulation_criterion(err: np.ndarray, n_par: int, criterion: str = "aic",
                         startup: np.ndarray | None = None) -> float:
    """The AIC or BIC of a simulation error, in one of its two forms (:func:`simulation_rule`).

    Parameters
    ----------
    err : (N, p) ndarray
        The simulation error (from a zero state, as the model runs).
    n_par : int
        ``M``, the parameters scored.
    criterion : {"aic", "bic"}
    startup : (p, p) ndarray, optional
        A fresh record's expected start-up error energy ``T``
        (:func:`~._output_error.startup_transient` over the ``N`` samples); given, the
        fresh-record form.

    Returns
    -------
    float
        Effective samples (``startup`` None): ``N ln det S + tau M c`` with
        ``S = err^T err / N``, ``tau`` the error's autocorrelation time
        (:func:`~._criteria.autocorrelation_time`) and ``c = 2`` (AIC) or ``ln(N / tau)``
        (BIC): a coloured error holds ``N / tau`` effective samples, and this is their
        criterion, ``(N / tau) ln det S + c M``, times ``tau``.  Fresh record:
        ``N ln det (S + T / N) + M c`` with ``c = 2`` or ``ln N``, every sample counted: the
        error covariance a record of the same length would show when simulated from a zero
        state while its own state is away from it.  inf when the covariance is singular.
    """
    n_t = err.shape[0]
    cov = err.T @ err / n_t
    if startup is not None:
        cov = cov + startup / n_t
    sign, ld = np.linalg.slogdet(cov)
    if sign <= 0:
        return float("inf")
    tau = 1.0 if startup is not None else autocorrelation_time(err)
    return float(n_t * ld + tau * penalty(criterion, n_t / tau) * n_par)


def _simulation_score(phi: np.ndarray, g: np.ndarray, h: np.ndarray, a: np.ndarray,
                      y: np.ndarray, w: np.ndarray, n_par: int, criterion: str,
                      rule: str) -> float:
    """:func:`simulation_criterion` of ``(Phi, G, H, A)`` simulated on ``w`` from a zero state
    against ``y``, in the form ``rule`` names (the fresh-record form simulates the states once
    for both of its terms)."""
    if rule != FRESH_RECORD:
        return simulation_criterion(y - zero_state_simulation(phi, g, h, a, w), n_par,
                                    criterion)
    states = lti_states(phi, w @ g.T) if phi.shape[0] else np.zeros((w.shape[0], 0))
    err = y - (w @ a.T + states @ h.T)
    return simulation_criterion(err, n_par, criterion,
                                startup=startup_transient(phi, h, states, y.shape[0]))


def _simulation_order(orders: OrderSelection, advanced: DelaysRemoved,
                      selection: TermSelection, criterion: str = "aic",
                      rule: str = EFFECTIVE_SAMPLES) -> StateSpaceEstimate | None:
    """The CVA estimate minimising the AIC (or BIC) of its simulation error over the stable orders.

    ``AIC_s(n) = N ln det S_n + 2 tau_n n (p + m)`` with ``S_n`` the covariance of
    ``e_n = y - y_s`` (the CVA estimate simulated from ``x(0) = 0``) and ``tau_n`` its
    autocorrelation time (:func:`~._criteria.autocorrelation_time`): the simulation error is
    coloured, so it holds ``N / tau_n`` effective samples, and the criterion is their AIC
    times ``tau_n`` (:func:`simulation_criterion`; with ``criterion="bic"`` the penalty
    ``2`` is ``ln(N / tau_n)``; under ``rule`` :data:`FRESH_RECORD` the fresh-record form).
    None when no order is stable.  The order that predicts best one step
    ahead often simulates badly (high orders with poles on or outside the unit circle fit
    the noise); SIPPY's CVA picks its order by the simulation error too, with ``tau = 1``.
    """
    y, w = advanced.y, selection.w
    p, m = y.shape[1], w.shape[1]
    best, best_val = None, np.inf
    for est in orders.estimates:
        if np.max(np.abs(np.linalg.eigvals(est.Phi))) >= 1.0:
            continue
        val = _simulation_score(est.Phi, est.G, est.H, est.A, y, w, est.order * (p + m),
                                criterion, rule)
        if val < best_val:
            best, best_val = est, val
    return best


def halved_past_lags(lag: int) -> tuple[int, ...]:
    """``lag`` and its halvings, rounded up, down to 1 (the past lags :func:`search_past_lag`
    tries): 28 gives 28, 14, 7, 4, 2, 1."""
    lags = [int(lag)]
    while lags[-1] > 1:
        lags.append((lags[-1] + 1) // 2)
    return tuple(lags)


def search_past_lag(res: CvaResult, orders: OrderSelection, advanced: DelaysRemoved,
                    selection: TermSelection, delays: ChannelDelays, settings: IdentifySettings,
                    rule: str = FRESH_RECORD) -> tuple[CvaResult, OrderSelection, ChosenEstimate]:
    """The past lag, too, by the in-sample simulation criterion (focus "simulation", one output).

    ``res`` is CVA at ARX AIC's past lag and ``orders`` its order selection.  CVA, the order
    selection and the refit (:func:`refit_for_simulation`, ``rule``) are run at that lag and
    at each of its halvings (:func:`halved_past_lags`), and the candidate of least
    ``simulation_criterion`` is kept (ties: the longer lag).  The ARX choice serves the
    one-step predictor; with one output it is long (28 on CD_player_arm) and CVA's
    low-order estimates from so long a past can sit on the unit circle, while shorter pasts
    give stable low orders that simulate as well from the data's own state and better from
    a zero state.  A shorter lag whose CVA or order selection fails (a singular innovation
    covariance) is skipped; only the kept lag's warnings are issued.

    Returns
    -------
    (CvaResult, OrderSelection, ChosenEstimate)
        The kept lag's; its ``past_lag_search`` lists ``(lag, criterion)`` per lag tried
        (inf: skipped, or no stable order to refit).
    """
    best, best_val, best_warnings, tried = None, np.inf, [], []
    for i, lag in enumerate(halved_past_lags(res.past_lag)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if i:
                try:
                    res = canonical_variates(advanced, selection, settings, past_lag=lag)
                    orders = select_order(res, advanced.y, selection.w,
                                          criterion=settings.criterion,
                                          max_order=settings.max_order)
                except (DataError, IdentificationError):
                    tried.append((lag, float("inf")))
                    continue
            chosen = refit_for_simulation(choose_estimate(orders, None, delays, advanced),
                                          advanced, selection, res, orders,
                                          criterion=settings.criterion, rule=rule)
        tried.append((lag, chosen.simulation_criterion))
        if best is None or chosen.simulation_criterion < best_val:
            best, best_val, best_warnings = (res, orders, chosen), chosen.simulation_criterion, \
                list(caught)
    for w in best_warnings:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    res, orders, chosen = best
    return res, orders, dataclasses.replace(chosen, past_lag_search=tuple(tried))


def refit_for_simulation(chosen: ChosenEstimate, advanced: DelaysRemoved,
                         selection: TermSelection, res: CvaResult,
                         orders: OrderSelection | None = None,
                         criterion: str = "aic", rule: str = EFFECTIVE_SAMPLES) -> ChosenEstimate:
    """``G`` and the feed-through ``A`` re-estimated on the simulation error (focus "simulation").

    Given the chosen ``Phi`` and ``H``, :func:`~._output_error.fit_output_error` on the
    delay-free data the CVA used; ``K`` kept (``Phi - K H`` is unchanged, so the predictor
    stays stable) and ``R`` recomputed from the new model's one-step innovations after the
    burn-in of the order selection (the past lag), as :func:`~._order.select_order` scores.
    With ``orders``, the order is first re-chosen by the AIC (or BIC, ``criterion``) of the
    simulation error over the stable orders (``_simulation_order``; ``criterion_curve`` stays
    the one-step curve).
    The re-estimated ``G`` replaces CVA's unless CVA's simulates the held-out end of the data
    better (``_gain_holdout``; ``simulation_gain`` records which and why).
    An unstable ``Phi`` has no simulation error to minimise: then an
    :class:`IdentificationWarning` and ``chosen`` unchanged (``focus`` stays "prediction").
    So does a refit whose one-step innovations have no positive definite covariance (``G``
    blown up): then CVA's estimate at the order chosen, ``focus`` "prediction" and
    ``simulation_criterion`` inf (the other delay structure, if any, wins).  ``criterion``
    ("aic" or "bic", the identification's) and ``rule`` (:func:`simulation_rule`) are those
    of the order choice and of the score.
    """
    est = (_simulation_order(orders, advanced, selection, criterion, rule)
           if orders is not None else None)
    if est is not None and est.order != chosen.order:
        curve = chosen.criterion_curve
        chosen = ChosenEstimate(estimate=est, order=est.order, criterion_curve=curve,
                                channel_delays=chosen.channel_delays,
                                n_samples=chosen.n_samples, refinement=None)
    est = chosen.estimate
    if est.order and np.max(np.abs(np.linalg.eigvals(est.Phi))) >= 1.0:
        warnings.warn(
            f"focus='simulation': the order-{est.order} estimate has an unstable Phi (its "
            "simulation diverges), so G was not re-estimated on the simulation error; the "
            "model keeps the prediction-focus estimate", IdentificationWarning, stacklevel=3)
        return chosen
    regressors = simulation_regressors(est.Phi, est.H, selection.w,
                                       feedthrough=selection.feedthrough)
    # one triangular factorisation serves the whole record's fit and the hold-out test's
    # fit on its first part
    factors = regression_factors(regressors, advanced.y, _holdout_starts(advanced.y.shape[0]))
    fit = fit_output_error(est.Phi, est.H, advanced.y, selection.w,
                           feedthrough=selection.feedthrough, regressors=regressors,
                           factors=factors)
    check = _gain_holdout(est, fit.weights, advanced.y, selection, regressors, factors)
    del regressors, factors
    g, a = (est.G, est.A) if check["kept"] == "cva" else (fit.G, fit.A)
    new = StateSpaceEstimate(Phi=est.Phi, G=g, H=est.H, A=a, K=est.K, R=est.R,
                             riccati=est.riccati)
    nu = one_step_innovations(new, advanced.y, selection.w)[res.past_lag:]
    r = nu.T @ nu / nu.shape[0]
    if not (np.all(np.isfinite(r)) and np.min(np.linalg.eigvalsh(0.5 * (r + r.T))) > 0):
        warnings.warn(
            f"focus='simulation': the order-{est.order} refit's one-step innovations have no "
            "positive definite covariance, so G was not re-estimated on the simulation "
            f"error; the model keeps CVA's order-{est.order} estimate", IdentificationWarning,
            stacklevel=3)
        return chosen
    new = StateSpaceEstimate(Phi=est.Phi, G=g, H=est.H, A=a, K=est.K,
                             R=0.5 * (r + r.T), riccati=est.riccati)
    # the criterion scores the simulation as the model will run it: from a zero state, in
    # the form of the order choice (as _simulation_order)
    p = advanced.y.shape[1]
    n, m = est.order, selection.w.shape[1]
    score = _simulation_score(est.Phi, g, est.H, a, advanced.y, selection.w,
                              n * (p + m) + p * int(np.sum(selection.feedthrough)), criterion,
                              rule)
    return ChosenEstimate(estimate=new, order=chosen.order, criterion_curve=chosen.criterion_curve,
                          channel_delays=chosen.channel_delays, n_samples=chosen.n_samples,
                          refinement=None, focus="simulation", simulation_criterion=float(score),
                          simulation_gain=check, simulation_rule=rule)


def _holdout_cut(n_t: int) -> int:
    """The first held-out sample of :func:`_gain_holdout` (the last ``HOLDOUT_FRACTION``)."""
    return n_t - int(HOLDOUT_FRACTION * n_t)


def _holdout_starts(n_t: int) -> tuple[int, ...]:
    """The blocks of :func:`_gain_holdout`'s split: ``(0, cut)``, or ``(0,)`` when the
    hold-out part would be empty."""
    cut = _holdout_cut(n_t)
    return (0, cut) if 0 < cut < n_t else (0,)


def _gain_holdout(est: StateSpaceEstimate, weights: np.ndarray, y: np.ndarray,
                  selection: TermSelection, regressors: np.ndarray,
                  factors: Sequence[np.ndarray] | None = None) -> dict:
    """Which ``G`` (and feed-through ``A``) simulates the held-out end of the data better.

    ``G`` re-estimated on the simulation error of the first ``1 - HOLDOUT_FRACTION`` of the
    data (given ``Phi`` and ``H``) against CVA's own ``G``; each simulates the last
    ``HOLDOUT_FRACTION`` from the initial state that fits it best
    (:func:`~._output_error.holdout_cost`, weighted as the fit).  The re-estimate is kept
    unless CVA's ``G`` scores lower: the least-squares ``G`` fits the identification data's
    simulation error by construction, and can fit its noise (on CD_player_arm and
    powerplant CVA's ``G`` simulates fresh data better).  A held-out part of fewer than
    ``10 (n + 1)`` values (``p`` outputs times its samples: the score fits the ``n`` values of
    its initial state to them) keeps the re-estimate without the test.  ``regressors`` are the
    whole record's :func:`~._output_error.simulation_regressors` (their first rows serve
    the shorter fit); ``factors``, when given, their
    :func:`~._output_error.regression_factors` over the blocks of :func:`_holdout_starts`
    (the first serves the shorter fit).

    Returns
    -------
    dict
        ``kept`` ("output_error" or "cva"), ``holdout_samples``, ``holdout_cost`` (per
        candidate; absent when not tested).
    """
    n_t = y.shape[0]
    cut = _holdout_cut(n_t)
    if y.shape[1] * (n_t - cut) < 10 * (est.order + 1):
        return {"kept": "output_error", "holdout_samples": 0}
    w = selection.w
    early = fit_output_error(est.Phi, est.H, y[:cut], w[:cut], feedthrough=selection.feedthrough,
                             regressors=regressors[:cut],
                             factors=None if factors is None else factors[:1])
    costs = {name: holdout_cost(est.Phi, est.H, g, a, y[cut:], w[cut:], weights)
             for name, g, a in (("output_error", early.G, early.A), ("cva", est.G, est.A))}
    kept = "cva" if costs["cva"] < costs["output_error"] else "output_error"
    return {"kept": kept, "holdout_samples": n_t - cut, "holdout_cost": costs}


def build_model(chosen: ChosenEstimate, terms: Terms, selection: TermSelection, res: CvaResult,
                data: ChannelData, settings: IdentifySettings,
                delay_test: DelayResult | None = None,
                schedule: ScheduleEstimate | None = None) -> InnovationsModel:
    """The innovations model: the estimate, the kept terms' scaling and their delay blocks.

    ``info`` keeps the evidence behind the structure that reports show: the criterion curve
    (Fig. 1), the delays and, when they were tested, each input's sequential tests
    (``delay_tests``: lag, LR statistic, df, p-value; §II) at ``delay_alpha``; with a
    ``schedule``, its estimate (``info["delay_schedule"]``: coefficients, standard errors, the
    test against a constant delay) and the model's ``delay_schedule``.
    """
    est, keep = chosen.estimate, list(selection.keep)
    blocks = delay_blocks(term_delays(terms.basis, chosen.channel_delays, data.input_names))
    info = {
        "criterion": settings.criterion,
        "criterion_curve": chosen.criterion_curve,
        "past_lag": res.past_lag,
        "future_horizon": res.future_horizon,
        "delays": dict(zip(data.input_names, chosen.channel_delays)),
        "selected_terms": list(selection.basis.names),
        "basis_kind": terms.kind,
        "correction": settings.correction,
        "canonical_correlations": res.canonical_correlations[: res.max_order].tolist(),
        "n_samples": chosen.n_samples,
        "riccati_gain": bool(est.riccati),
        "refined": chosen.refinement is not None,
        "focus": chosen.focus,
    }
    if delay_test is not None:
        info["delay_alpha"] = float(delay_test.alpha)
        info["delay_tests"] = {
            name: [{"lag": int(t.lag), "statistic": _finite_or_none(t.statistic),
                    "df": int(t.df), "pvalue": _finite_or_none(t.pvalue)} for t in tests]
            for name, tests in zip(delay_test.names, delay_test.tests)}
    if chosen.simulation_rule is not None:
        info["simulation_rule"] = chosen.simulation_rule
    if chosen.past_lag_search:
        info["past_lag_search"] = [[int(lag), _finite_or_none(v)]
                                   for lag, v in chosen.past_lag_search]
    if chosen.simulation_gain is not None:
        info["simulation_gain"] = {
            key: ({k: float(v) for k, v in val.items()} if isinstance(val, Mapping) else val)
            for key, val in chosen.simulation_gain.items()}
    if schedule is not None:
        info["delay_schedule"] = schedule.to_dict()
    return InnovationsModel(
        Phi=est.Phi, G=est.G, H=est.H, A=est.A, K=est.K, R=est.R,
        output_names=data.output_names, basis=selection.basis,
        input_delays=tuple(blocks[j] for j in keep), term_offset=terms.offset[keep],
        term_scale=terms.scale[keep], output_offset=terms.y_offset,
        sample_time=float(settings.sample_time), info=info,
        delay_schedule=None if schedule is None else schedule.schedule)


def _finite_or_none(x: float) -> float | None:
    """``x`` as a float for JSON, None when not finite."""
    x = float(x)
    return x if np.isfinite(x) else None
