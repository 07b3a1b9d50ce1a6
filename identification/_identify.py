"""The identification pipeline: data to an innovations model with delay blocks (§II-III).

:func:`identify` checks its options and data once and runs the steps of
:mod:`identification._pipeline` in the paper's order:

basis expansion (eqs. 2-3), standardised -> inputs fed back without
excitation -> delays by hypothesis tests on the NARX (§II) -> the delays
removed (one sample kept, so ``A = 0``) -> for ``basis="auto"``, subset
selection of the terms by leaps and bounds with AIC/BIC on the NARX -> CVA
between the past and the corrected future (§III) -> state order by the
criterion on the model's own innovations (Fig. 1) -> for one output,
optionally (``refine``; automatically when an input is fed back from the
output without excitation) a prediction-error refinement over the orders
(:mod:`identification._refine`) -> for ``focus="simulation"``, the order by
the simulation error's AIC and ``G`` re-estimated on the simulation error
(:mod:`identification._output_error`), with and without direct terms -> an
:class:`InnovationsModel` whose delay blocks put the removed delays back.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

from ._basis import Basis
from ._data import read_channels
from ._order import select_order
from ._pipeline import (FRESH_RECORD, ChannelDelays, advance_terms, build_model,
                        canonical_variates, choose_delays, choose_estimate,
                        detect_fed_back_inputs, expand_basis, refine_estimate,
                        refit_for_simulation, search_past_lag, select_terms, simulation_rule,
                        wants_refinement)
from ._pipeline import schedule_delays
from ._results import IdentificationResult
from ._schedule_fit import schedule_spec
from ._settings import IdentifySettings

__all__ = ["SELECTION_BUDGET", "identify"]

#: Default budget of subset regressions of the ``basis="auto"`` term selection
#: (a few tens of seconds at N = 117k on 41 groups; the exact searches of the
#: tests and benchmarks, up to 33 groups, finish well inside it).
SELECTION_BUDGET = 20_000


def identify(y: Any, u: Any = None, *, output_names: Sequence[str], input_names: Sequence[str],
             basis: str | Basis = "linear", criterion: str = "aic",
             delays: str | Sequence[int] | Mapping[str, int] = "auto", max_order: int = 30,
             past_lag: int | None = None, alpha: float = 0.01, sample_time: float = 1.0,
             max_delay: int | None = None, narx_lags: int = 8, max_past_lag: int = 60,
             correction: str = "predictor",
             selection_budget: int | None = SELECTION_BUDGET,
             refine: str = "auto", focus: str = "prediction",
             delay_schedule: Any = None) -> IdentificationResult:
    """Identify an innovations model with delay blocks from input-output data (§II-III).

    Parameters
    ----------
    y : (n_samples, p) array_like or mapping of str to (n_samples,) array_like
        Outputs, or a mapping of named channels holding outputs and inputs
        (then ``u`` is omitted).
    u : (n_samples, n_channels) array_like, optional
        Raw input channels in the order of ``input_names``.
    output_names, input_names : sequence of str
    basis : {"linear", "quadratic", "cubic", "cross", "auto"} or Basis
        Input terms (see :func:`make_basis`); ``"auto"`` selects groups of
        ``cross`` terms by leaps and bounds with ``criterion`` on the NARX.
    criterion : {"aic", "bic"}
        For the state order, the past lag and the term selection (and, with
        ``focus="simulation"``, the simulation-error criterion of the order and the
        delay structure).
    delays : "auto", "none", sequence of int or mapping of input to int
        Delay of each raw input channel (the first lag at which it acts on
        the outputs, >= 0).  ``"auto"``: sequential likelihood-ratio tests
        on a NARX of the standardised channels (§II; a channel that is a
        linear combination of earlier channels is not tested and gets
        delay 1); ``"none"``: no delay
        removed (every channel delay 1); otherwise the delays, in the order
        of ``input_names``; a given delay of 0 means a direct feed-through
        (its terms get an estimated column of ``A``; never give 0 for an
        input fed back from the output without delay).  A basis term takes
        the smallest delay of the channels it uses (``TPS*rpm``: min of the
        two).
    max_order : int
        Largest state order scored (capped by what the data support).
    past_lag : int, optional
        CVA past; default by AIC of ARX fits up to ``max_past_lag`` (and with
        ``focus="simulation"`` and one output, that lag or one of its halvings, by the
        simulation criterion: :func:`~._pipeline.search_past_lag`).
    alpha : float
        Level of the sequence of delay tests of one input: each of its
        ``max_delay - 1`` sequential LR tests (lags 1, 2, ...) runs at
        ``alpha / (max_delay - 1)`` (Bonferroni), so an input is declared
        too early with probability at most ``alpha`` whatever its delay.
    sample_time : float
        Seconds per sample (stored in the model).
    max_delay : int, optional
        Largest delay tested (default 20 samples, lowered on short records until the
        test regression has at least two rows per coefficient); the test regression has
        ``narx_lags`` AR lags and input lags ``1 .. max_delay + narx_lags // 2``.
    narx_lags : int
        AR and input lags of the NARX used by the delay tests and the term
        selection.
    max_past_lag : int
        Largest past lag searched when ``past_lag`` is not given (60: the
        engine's fuel-to-UEGO delay reaches 35 samples at idle, plus the
        sensor lag and the manifold, so the 40 used before bound on the
        engine data; see :attr:`IdentificationResult.past_lag_at_limit`).
    correction : {"predictor", "regression"}
        CVA future correction (see :func:`identification._cva.cva`).
    selection_budget : int or None
        Most subset regressions the leaps-and-bounds term selection of
        ``basis="auto"`` may evaluate (None: no limit, always exact).  Exact
        selection is exponential in the worst case: AIC over the 41 ``cross``
        groups of the 7 engine channels, where every group carries some
        signal at N = 117k, did not finish in 12 CPU-minutes.  When the budget
        is spent the best subset met is used and an
        :class:`IdentificationWarning` says so (``subset.selection`` in the result
        has ``search_complete=False``).
    refine : {"auto", "pem", "none"}
        Prediction-error refinement of the CVA estimate (one output only;
        :mod:`identification._pem`): ``"pem"`` always; ``"auto"`` only when
        an input is a function of the outputs without excitation of its own
        (a controller without reference), where the CVA future correction is
        not consistent.  Then that input's delay comes from sequential Wald
        tests (level ``alpha / (max_delay - 1)`` each) on a fit whose
        numerator for it spans lags ``n+1 .. n+max_delay-1`` (its lags
        ``1..n`` are copies of the output's), settled by maximum likelihood
        among the tested delay, one later and up to three earlier; the
        order comes from the prediction-error criterion curve, and the
        open-loop model is
        recovered when the delay exceeds the order plus one; otherwise an
        :class:`IdentifiabilityWarning` says it is not identifiable and the
        CVA estimate is kept.  ``"none"``: CVA only.
    focus : {"prediction", "simulation"}
        What the deterministic part is fitted for.  ``"prediction"``: ``G`` (and
        the feed-through columns of ``A``) from the CVA state regression, which
        serves the one-step predictor (and the score statistic).
        ``"simulation"``: given CVA's ``Phi`` and ``H`` at the chosen order, ``G``,
        the feed-through columns of ``A`` and the initial state are re-estimated
        by least squares on the simulation error, each output weighted by
        ``1 / std`` (:mod:`identification._output_error`; SLICOT IB01BD, MATLAB
        ``n4sidOptions('Focus','simulation')``); ``K`` is kept and ``R`` is
        recomputed from the model's own one-step innovations.  Not applied on
        top of a prediction-error refinement (that fit already minimises the
        one-step error of its own structure).  The order is the one of least
        simulation-error AIC (BIC under ``criterion="bic"``) among the stable CVA
        orders, and with
        ``delays="auto"`` two structures are identified -- delays tested from
        lag 1 (no direct term) and from lag 0 (a direct term ``A`` where an
        input acts within the sample, as n4sid's ``D``) -- and the one of least
        in-sample simulation AIC, ``N ln det S + 2 tau (n (p + m) + p m_A)`` with
        ``tau`` the error's autocorrelation time (the 2 is ``ln(N / tau)`` under BIC), is
        kept.  With one output the criterion is a fresh record's instead,
        ``N ln det (S + T / N) + 2 M`` with every sample counted and ``T`` the start-up
        transient of a simulation from a zero state (``ln N`` for the 2 under BIC;
        :func:`~._pipeline.simulation_criterion`), and unless ``past_lag`` is given the past
        lag is chosen by it as well, among ARX AIC's lag and its halvings
        (:func:`~._pipeline.search_past_lag`; measured on the DaISy plants,
        :func:`~._pipeline.simulation_rule`).  ``model.info`` records ``focus``,
        ``simulation_rule`` and, after a search, ``past_lag_search`` (each lag's
        criterion).  The monitor scores the one-step predictor: give it a ``"prediction"``
        model (a direct term under output feedback biases the predictor).
    delay_schedule : mapping or ScheduleSpec, optional
        A variable delay on some inputs (:mod:`identification._schedule`):
        ``{"inputs": [...] or "all", "features": ["120/rpm", "1/maf"],
        "max_delay": 60}`` gives ``v(t) = c' f(u(t))`` samples, the ECU's
        transport-delay table as a linear form in the features.  The
        coefficients are estimated by maximum likelihood on the NARX
        (:func:`~identification._schedule_fit.estimate_schedule`: standard
        errors, the LR test against a constant delay), every term that reads a
        scheduled input is read at ``t - v(t)`` (between samples), and the
        delays above (tests or given) are then those left on the advanced
        channels; the model carries the schedule (``model.delay_schedule``,
        ``model.info["delay_schedule"]``).

    Returns
    -------
    IdentificationResult
        With ``criterion_curve`` the ``criterion`` per state order.

    Raises
    ------
    DataError
        Wrong shapes, NaN/inf, constant terms, too few samples.
    IdentificationError
        Bad options.

    Notes
    -----
    A term with delay ``d`` gets the delay block ``b = max(d - 1, 0)``, so
    one sample of delay stays in the state-space part and ``A = 0`` (except
    on terms whose given delay is 0): no
    direct feed-through is estimated, which keeps the estimate consistent
    when an input is computed from the current output by a controller (the
    engine's closed-loop fuel control).  Terms are standardised,
    ``(term - mean) / std``, the outputs centred; the model stores both.
    The first ``max(b)`` samples (no delayed input yet) are dropped.
    """
    t_start = time.perf_counter()
    settings = IdentifySettings(
        output_names=tuple(str(s) for s in output_names),
        input_names=tuple(str(s) for s in input_names), criterion=criterion,
        max_order=max_order, past_lag=past_lag, alpha=alpha, sample_time=sample_time,
        max_delay=max_delay, narx_lags=narx_lags, max_past_lag=max_past_lag,
        correction=correction, selection_budget=selection_budget, refine=refine,
        focus=focus)
    spec = schedule_spec(delay_schedule, settings.input_names)
    data = read_channels(y, u, settings.output_names, settings.input_names)
    timings: dict[str, float] = {}
    terms = expand_basis(data, basis)
    feedback = detect_fed_back_inputs(data, terms, settings)
    timings["basis"] = time.perf_counter() - t_start
    schedule = None
    if spec is not None:
        t0 = time.perf_counter()
        data, terms, schedule = schedule_delays(data, terms, spec, settings)
        timings["schedule"] = time.perf_counter() - t0
    if settings.focus == "simulation" and isinstance(delays, str) and delays == "auto":
        # two structures: delays tested from lag 1 (no direct term, the predictor's) and
        # from lag 0 (direct terms, as n4sid's D); the in-sample simulation criterion picks one
        # (when the tests from lag 0 find the lag-1 delays, the rest of that pass would
        # repeat the first: it is not run)
        passes = [_structure_pass(delays, data, terms, feedback, settings, timings, 1)]
        t0 = time.perf_counter()
        direct = choose_delays(delays, data, terms, feedback, settings, first_lag=0)
        timings["delays"] += time.perf_counter() - t0
        if direct.delays != passes[0][0].delays:
            passes.append(_structure_pass(delays, data, terms, feedback, settings, timings, 0,
                                          chan=direct))
        chan, advanced, selection, res, orders, chosen = min(
            passes, key=lambda ps: ps[5].simulation_criterion)
    else:
        chan, advanced, selection, res, orders, chosen = _structure_pass(
            delays, data, terms, feedback, settings, timings, None)
    model = build_model(chosen, terms, selection, res, data, settings, delay_test=chan.test,
                        schedule=schedule)
    timings["total"] = time.perf_counter() - t_start
    return IdentificationResult(
        model=model, order=chosen.order, delays=dict(zip(data.input_names, chosen.channel_delays)),
        criterion_curve=chosen.criterion_curve, criterion=settings.criterion,
        selected_terms=selection.basis.names, past_lag=res.past_lag,
        innovation_covariance=chosen.estimate.R, delay_test=chan.test, order_selection=orders,
        cva=res, subset=selection.narx, n_samples=chosen.n_samples, timings=timings,
        order_at_limit=chosen.order_at_limit,
        past_lag_at_limit=(past_lag is None and len(res.arx_aic) > 1
                           and res.past_lag == res.arx_aic[-1][0]),
        refinement=chosen.refinement, schedule=schedule)


def _structure_pass(delays, data, terms, feedback, settings: IdentifySettings,
                    timings: dict[str, float], first_lag: int | None,
                    chan: ChannelDelays | None = None):
    """Delays -> terms -> CVA -> order -> (refinement) -> (simulation refit) for one structure.

    ``first_lag`` is the first lag of the delay tests (None: by the focus); ``chan``, when
    given, the delays already chosen with it (the tests are not run again).  Returns
    ``(channel delays, delay-free data, term selection, CVA, order selection, chosen)``;
    ``timings`` gains the seconds of each step (summed over passes).
    """
    def tick(key: str, t0: float) -> None:
        timings[key] = timings.get(key, 0.0) + time.perf_counter() - t0

    t0 = time.perf_counter()
    if chan is None:
        chan = choose_delays(delays, data, terms, feedback, settings, first_lag=first_lag)
    tick("delays", t0)
    advanced = advance_terms(terms, chan, data)
    t0 = time.perf_counter()
    selection = select_terms(terms, advanced, data, settings)
    tick("selection", t0)
    t0 = time.perf_counter()
    res = canonical_variates(advanced, selection, settings)
    tick("cva", t0)
    t0 = time.perf_counter()
    orders = select_order(res, advanced.y, selection.w, criterion=settings.criterion,
                          max_order=settings.max_order)
    tick("order", t0)
    refined = None
    if wants_refinement(feedback, settings):
        t0 = time.perf_counter()
        refined = refine_estimate(terms, selection, chan, feedback, res, orders, data, settings)
        tick("refine", t0)
    chosen = choose_estimate(orders, refined, chan, advanced)
    if settings.focus == "simulation" and chosen.refinement is None:
        t0 = time.perf_counter()
        rule = simulation_rule(advanced.y.shape[1])
        if rule == FRESH_RECORD and settings.past_lag is None:
            res, orders, chosen = search_past_lag(res, orders, advanced, selection, chan,
                                                  settings, rule)
        else:
            chosen = refit_for_simulation(chosen, advanced, selection, res, orders,
                                          criterion=settings.criterion, rule=rule)
        tick("simulation_focus", t0)
    return chan, advanced, selection, res, orders, chosen
