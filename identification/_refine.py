"""Prediction-error refinement of the CVA estimate of a one-output model (§III, feedback).

When an input is fed back from the output without excitation, the CVA future
correction is not consistent and the delay tests cannot test that input; when
it acts through a delay past the order the order-``n`` model is still
identifiable by prediction error (:mod:`identification._pem`).  The steps:

1. (delays estimated, inputs fed back) an order sweep whose numerators of the
   fed-back inputs' terms reach past the order, Wald tests of their lags
   (:func:`identification._pem.fed_back_delay`), and the delay settled by
   maximum likelihood among the test's, one later and up to three earlier;
2. the order sweep with every delay removed, started from CVA's estimates
   (or step 1's fits), scored by the criterion;
3. the chosen order refitted and realised as an innovations model.

Where the fed-back input's delay does not exceed the order plus one, the
open-loop model is not identifiable: an :class:`IdentifiabilityWarning` says
so and the CVA estimate is kept.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._basis import Basis
from ._delays import delay_blocks, remove_delays, term_delays
from ._feedback import FeedbackCheck, warn_fed_back
from ._order import OrderSelection, StateSpaceEstimate
from ._pem import (CommonDenominatorFit, FedBackDelay, PemOrderSweep, fed_back_delay,
                   fit_common_denominator, numerator_lags, realize, sweep_orders)
from ._results import PemRefinement
from ._settings import IdentifySettings

__all__ = ["RefinementProblem", "RefinedEstimate", "refine_by_prediction_error"]

# Earlier candidate delays (besides the tested one and one later) of an input fed back without
# excitation, compared by likelihood.
_ML_DELAY_SPAN = 3


@dataclass(frozen=True, slots=True, kw_only=True)
class RefinementProblem:
    """What the refinement starts from; immutable.

    Attributes
    ----------
    y : (n_samples, 1) ndarray
        Output, mean removed, delays not removed.
    z : (n_samples, m) ndarray
        The model's standardised terms, delays not removed.
    basis : Basis
        Those terms.
    input_names : tuple of str
    channel_delays : tuple of int
        Delay of each raw channel (tested, given, or 1 for an untested fed-back input).
    feedback : FeedbackCheck
    fed_back : tuple of int
        Inputs to treat as fed back without excitation (empty when the
        refinement was requested on other grounds).
    test_delays : bool
        The delays were estimated (so the fed-back inputs' delays are to be found).
    feedthrough : (m,) bool ndarray
    cva_orders : OrderSelection
        CVA's estimates per order (the starting points).
    past_lag : int
        Samples left out of every score.
    """

    y: np.ndarray
    z: np.ndarray
    basis: Basis
    input_names: tuple[str, ...]
    channel_delays: tuple[int, ...]
    feedback: FeedbackCheck
    fed_back: tuple[int, ...]
    test_delays: bool
    feedthrough: np.ndarray
    cva_orders: OrderSelection
    past_lag: int


@dataclass(frozen=True, slots=True, kw_only=True)
class RefinedEstimate:
    """The refined estimate and the delays and samples it was fitted on; immutable.

    Attributes
    ----------
    estimate : StateSpaceEstimate
    refinement : PemRefinement
    channel_delays : tuple of int
    n_samples : int
        Samples after removing the delays.
    """

    estimate: StateSpaceEstimate
    refinement: PemRefinement
    channel_delays: tuple[int, ...]
    n_samples: int


@dataclass(frozen=True, slots=True, kw_only=True)
class _FedBackDelays:
    """Delays of the fed-back inputs from Wald tests and likelihood (step 1)."""

    channel_delays: tuple[int, ...]
    tests: dict[str, FedBackDelay]
    likelihood: dict[str, tuple[tuple[int, float], ...]]
    sweep: PemOrderSweep


def refine_by_prediction_error(problem: RefinementProblem,
                               settings: IdentifySettings) -> RefinedEstimate | None:
    """Prediction-error fits over orders (and the fed-back inputs' delays); None if unresolved.

    None (after an :class:`IdentifiabilityWarning`) when a fed-back input's
    effect cannot be told from the feedback itself.
    """
    names, basis = problem.input_names, problem.basis
    # a fed-back channel none of whose terms is in the model (dropped as a linear combination of
    # other terms, or not selected) needs nothing
    fed = [j for j in problem.fed_back if any(names[j] in t.channels for t in basis.terms)]
    top = min(int(settings.max_order), problem.cva_orders.orders[-1] + 3)
    chan = problem.channel_delays
    found = None
    initial: list = list(problem.cva_orders.estimates)
    if fed and problem.test_delays:
        found = _fed_back_delays(problem, fed, top, settings)
        if found is None:
            return None
        chan = found.channel_delays
        initial = [f.denominator for f in found.sweep.fits]
    adv = remove_delays(problem.z, problem.y, basis, chan, names)
    sweep = sweep_orders(adv.y, adv.w, initial, max_order=top, burn_in=problem.past_lag,
                         criterion=settings.criterion, feedthrough=problem.feedthrough)
    ch = sweep.chosen
    final = fit_common_denominator(adv.y, adv.w, ch.denominator, ch.lags,
                                   burn_in=adv.n_samples - ch.n_effective, covariance=False)
    overlap = [j for j in fed if chan[j] < final.order + 1]
    if overlap or (final.rank_deficient and fed):
        bad = overlap or list(fed)
        warn_fed_back(problem.feedback, bad, names,
                      f"its delay ({', '.join(str(chan[j]) for j in bad)}) is not past the "
                      f"order {final.order}, so its lags overlap the output's", stacklevel=4)
        return None
    ref = PemRefinement(reason="fed-back input" if fed else "requested",
                        fed_back=tuple(names[j] for j in fed),
                        delay_tests=found.tests if found else {},
                        delay_likelihood=found.likelihood if found else {},
                        delay_sweep=found.sweep if found else None, sweep=sweep,
                        cva_order=problem.cva_orders.order)
    return RefinedEstimate(estimate=realize(final), refinement=ref, channel_delays=tuple(chan),
                           n_samples=adv.n_samples)


def _fed_back_delays(problem: RefinementProblem, fed: Sequence[int], top: int,
                     settings: IdentifySettings) -> _FedBackDelays | None:
    """Step 1: Wald tests on a fit with the fed-back numerators extended, then likelihood."""
    names, basis = problem.input_names, problem.basis
    # numerators of the fed-back inputs' terms reach lag n + max_delay - 1 (their delay
    # is not removed yet): linear terms from lag n+1 (lags 1..n alias y's), others from 1
    groups = {j: [i for i, t in enumerate(basis.terms) if names[j] in t.channels] for j in fed}
    aliased = [i for j in fed for i in groups[j]
               if len(basis.terms[i].channels) == 1 and getattr(basis.terms[i], "degree", 0) == 1]
    long_ = [i for j in fed for i in groups[j] if i not in aliased]
    adv = remove_delays(problem.z, problem.y, basis, problem.channel_delays, names)
    extra = max(settings.delay_limit - 1, 1)
    sweep = sweep_orders(adv.y, adv.w, list(problem.cva_orders.estimates), max_order=top,
                         burn_in=problem.past_lag, criterion=settings.criterion,
                         feedthrough=problem.feedthrough, aliased=aliased, long=long_,
                         extra_lags=extra)
    ch = sweep.chosen
    full = fit_common_denominator(adv.y, adv.w, ch.denominator, ch.lags,
                                  burn_in=adv.n_samples - ch.n_effective)
    tests = {names[j]: fed_back_delay(full, groups[j], alpha=settings.alpha / extra) for j in fed}
    bad = [j for j in fed if not tests[names[j]].identifiable]
    if bad:
        found = ", ".join(f"{names[j]}: {tests[names[j]].delay}" for j in bad)
        warn_fed_back(problem.feedback, bad, names,
                      f"its first effect found by Wald tests ({found}) is not past the "
                      f"order plus one ({full.order + 1}), so it cannot be told from the "
                      "feedback itself", stacklevel=5)
        return None
    chan = list(problem.channel_delays)
    for j in fed:
        chan[j] = int(tests[names[j]].delay)
    # the first significant lag can come one or more lags late when the input's first
    # coefficient is small (a too-late delay drops a real effect and misfits): choose the
    # delay among the test's and a few earlier ones (all past the order plus one) by
    # maximum likelihood of the order-n structured fit, on one common set of scored samples
    likelihood = {}
    for j in fed:
        scores = _delay_likelihood(problem, chan, j, full, ch.denominator)
        likelihood[names[j]] = scores
        chan[j] = int(min(scores, key=lambda x: x[1])[0])
    return _FedBackDelays(channel_delays=tuple(chan), tests=tests, likelihood=likelihood,
                          sweep=sweep)


def _delay_likelihood(problem: RefinementProblem, chan: Sequence[int], j: int,
                      full: CommonDenominatorFit,
                      denominator: np.ndarray) -> tuple[tuple[int, float], ...]:
    """``(delay, N_e ln sigma^2)`` of input ``j``'s candidate delays, on common samples."""
    names, basis = problem.input_names, problem.basis
    d_test = chan[j]
    cands = list(range(max(full.order + 2, d_test - _ML_DELAY_SPAN), d_test + 2))
    delays = {c: list(chan[:j]) + [c] + list(chan[j + 1:]) for c in cands}
    trims = {c: max(delay_blocks(term_delays(basis, d, names))) for c, d in delays.items()}
    start_abs = max(trims.values()) + max(problem.past_lag, full.order)
    scores = []
    for c in cands:
        adv = remove_delays(problem.z, problem.y, basis, delays[c], names)
        lags = numerator_lags(full.order, adv.w.shape[1], feedthrough=problem.feedthrough)
        fc = fit_common_denominator(adv.y, adv.w, denominator, lags,
                                    burn_in=start_abs - adv.trim, tol=1e-8, covariance=False)
        scores.append((c, float(fc.n_effective * math.log(fc.residual_variance))))
    return tuple(scores)
