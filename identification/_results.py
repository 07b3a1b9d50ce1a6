"""What an identification returns: the model with the evidence behind its structure.

:class:`IdentificationResult` is the result of :func:`identification.identify`;
:class:`PemRefinement` says how a CVA estimate was refined by prediction error.
Their JSON form is in :mod:`identification._serialize`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._cva import CvaResult
from ._delays import DelayResult
from ._model import InnovationsModel
from ._narx import NarxResult
from ._order import OrderSelection
from ._pem import FedBackDelay, PemOrderSweep
from ._schedule_fit import ScheduleEstimate
from ._serialize import identification_to_json

__all__ = ["IdentificationResult", "PemRefinement"]


@dataclass(frozen=True, slots=True, kw_only=True)
class PemRefinement:
    """How the CVA estimate was refined by prediction error (one output); immutable.

    Attributes
    ----------
    reason : str
        ``"fed-back input"`` (an input fed back without excitation, where the
        CVA future correction is not consistent) or ``"requested"``.
    fed_back : tuple of str
        Inputs found to be functions of the outputs.
    delay_tests : dict of str to FedBackDelay
        Their delays from Wald tests on the extended-numerator fit (empty
        when the delays were given).
    delay_likelihood : dict of str to tuple of (int, float)
        Per fed-back input, the candidate delays (the test's, one later and
        up to three earlier, all past the order plus one) with ``N_e ln
        sigma^2`` of the structured fit at the tested order on common
        samples; the delay used is the minimiser (maximum likelihood: the
        candidates have equally many parameters).
    delay_sweep : PemOrderSweep or None
        The order sweep with the fed-back inputs' numerators extended.
    sweep : PemOrderSweep
        The final order sweep (delays removed); its curve is the result's
        ``criterion_curve``.
    cva_order : int
        The order CVA's own criterion chose.
    """

    reason: str
    fed_back: tuple[str, ...]
    delay_tests: dict[str, FedBackDelay]
    delay_likelihood: dict[str, tuple[tuple[int, float], ...]]
    delay_sweep: PemOrderSweep | None
    sweep: PemOrderSweep
    cva_order: int

    def summary(self) -> str:
        """The reason, and per fed-back input its Wald tests and likelihood choice."""
        lines = [f"Prediction-error refinement ({self.reason}); CVA alone chose order "
                 f"{self.cva_order}"]
        for name, fd in self.delay_tests.items():
            t = fd.tests[-1] if fd.tests else None
            what = (f"lag {t.lag}: Wald={t.statistic:.4g}, df={t.df}, p={t.pvalue:.3g}"
                    if t is not None else "no lag tested")
            lines.append(f"  {name}: fed back without excitation; delay {fd.delay} from Wald "
                         f"tests at order {fd.order} (lags {fd.tests[0].lag}..; {what})")
            if name in self.delay_likelihood:
                cands = self.delay_likelihood[name]
                best = min(cands, key=lambda x: x[1])
                lines.append(f"    delay by maximum likelihood among {[c for c, _ in cands]}: "
                             f"{best[0]} (N ln s2 - min: "
                             + ", ".join(f"{c}: {v - best[1]:.1f}" for c, v in cands) + ")")
        return "\n".join(lines)


@dataclass(frozen=True, slots=True, kw_only=True)
class IdentificationResult:
    """An identified engine model with the evidence behind its structure; immutable.

    Attributes
    ----------
    model : InnovationsModel
    order : int
        Chosen state order.
    delays : dict of str to int
        Estimated (or given) delay of each input channel, in samples: the
        lag of its first effect on the outputs.  A term's delay block in the
        model is ``max(d - 1, 0)`` with ``d`` the smallest delay of its
        channels (one sample stays in the state-space part).
    criterion_curve : list of (int, float)
        The value of ``criterion`` per state order: CVA's
        (``order_selection``) or, when refined, the prediction-error sweep's;
        ``order`` is its minimiser.
    criterion : {"aic", "bic"}
        Which criterion the curve, the past lag and the term selection use.
    selected_terms : tuple of str
    past_lag : int
    innovation_covariance : (p, p) ndarray
    delay_test : DelayResult or None
        The tests behind the delays (None when delays were given).
    order_selection : OrderSelection
    cva : CvaResult
    subset : NarxResult or None
        The NARX fit of the term selection (``basis="auto"``).
    n_samples : int
        Samples used after removing the delays.
    timings : dict of str to float
        Seconds per stage.
    order_at_limit : bool
        The criterion is smallest at the largest order scored (``max_order``
        or what the data support): the curve has no interior minimum there
        and a larger ``max_order`` may give a smaller criterion.
    past_lag_at_limit : bool
        The past lag was selected by the ARX criterion and is the largest lag
        searched (``max_past_lag`` or what the data support): raise
        ``max_past_lag``.
    refinement : PemRefinement or None
        Set when the model was refined by prediction error (``refine``); then
        ``order``, ``criterion_curve`` and the model are the refined ones and
        ``order_selection`` keeps the CVA curve.
    schedule : ScheduleEstimate or None
        The delay schedule's estimate (``delay_schedule``): coefficients,
        standard errors, the test against a constant delay.
    """

    model: InnovationsModel
    order: int
    delays: dict[str, int]
    criterion_curve: list[tuple[int, float]]
    criterion: str
    selected_terms: tuple[str, ...]
    past_lag: int
    innovation_covariance: np.ndarray
    delay_test: DelayResult | None = None
    order_selection: OrderSelection
    cva: CvaResult
    subset: NarxResult | None = None
    n_samples: int
    timings: dict[str, float] = field(default_factory=dict)
    order_at_limit: bool = False
    past_lag_at_limit: bool = False
    refinement: PemRefinement | None = None
    schedule: ScheduleEstimate | None = None

    def summary(self) -> str:
        """A readable report: structure, delays, the criterion curve."""
        m = self.model
        crit = self.criterion.upper()
        lines = [
            f"Innovations model: {', '.join(m.output_names)} <- {len(self.selected_terms)} terms "
            f"of {', '.join(m.input_channels)}",
            f"state order {self.order} ({crit}), past lag {self.past_lag}, "
            f"{self.n_samples} samples",
            "innovation covariance: " + np.array2string(self.innovation_covariance, precision=6),
        ]
        if self.order_at_limit:
            lines.append(f"warning: the {crit} minimum is at the largest order "
                         f"scored ({self.order}); raise max_order")
        if self.past_lag_at_limit:
            lines.append(f"warning: the past lag is at the largest lag searched ({self.past_lag}); "
                         "raise max_past_lag")
        if m.info.get("focus") == "simulation":
            lines.append(_simulation_focus_line(m.info))
        lines += ["", "delays (samples): " + ", ".join(f"{c} {d}" for c, d in self.delays.items()),
                  ""]
        if self.delay_test is not None:
            lines += [self.delay_test.summary(), ""]
        if self.refinement is not None:
            lines += [self.refinement.summary(), ""]
        if self.schedule is not None:
            sch = self.schedule.schedule
            lo, hi = self.schedule.delay_range
            form = " + ".join(f"{c:.6g} ({se:.2g}) * {f.name}" for c, se, f in zip(
                sch.coefficients, self.schedule.standard_errors, sch.features))
            lines += [f"delay schedule of {', '.join(sch.inputs)}: v(t) = {form} samples "
                      f"(s.e.), {lo:.2f} to {hi:.2f} over the data, clipped at {sch.max_delay:g}; "
                      f"against a constant delay LR {self.schedule.lr_statistic:.1f} "
                      f"(df {self.schedule.lr_df}, p {self.schedule.lr_pvalue:.2g})", ""]
        lines.append(f"{'term':<24}{'block':>6}")
        for name, d in zip(m.basis.names, m.input_delays):
            lines.append(f"{name:<24}{d:>6}")
        lines.append("")
        if self.refinement is not None:
            lines.append(f"{'order':>5} {crit:>16}   (prediction-error fits)")
            for n, v in self.criterion_curve:
                lines.append(f"{n:>5} {v:>16.2f}{'  <-' if n == self.order else ''}")
            lines += ["", "CVA criterion curve:"]
        lines.append(self.order_selection.summary())
        return "\n".join(lines)

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready figures: order, delays, criterion curve, terms, past lag, R.

        See :func:`identification._serialize.identification_to_json`.
        """
        return identification_to_json(self)


def _simulation_focus_line(info: Mapping[str, Any]) -> str:
    """What ``focus="simulation"`` chose: the order's criterion (its form, and the past lags
    searched with one output) and which ``G`` it kept."""
    gain = info.get("simulation_gain") or {}
    crit = str(info.get("criterion", "aic")).upper()
    if info.get("simulation_rule") == "fresh record":
        line = (f"focus simulation: order by the {crit} of a fresh record's simulation error "
                "(start-up transient included, every sample counted)")
    else:
        line = f"focus simulation: order by the {crit} of the simulation error (effective samples)"
    searched = info.get("past_lag_search") or []
    if searched:
        lags = ", ".join(str(lag) for lag, _ in searched)
        line += f"; past lag {info.get('past_lag')} of {lags} by the same criterion"
    if gain.get("holdout_samples"):
        cost = gain.get("holdout_cost", {})
        which = "CVA's" if gain.get("kept") == "cva" else "re-estimated on the simulation error"
        line += (f"; G {which} (held-out last {gain['holdout_samples']} samples, weighted "
                 f"squared error: CVA's {cost.get('cva', float('nan')):.4g}, re-estimate "
                 f"{cost.get('output_error', float('nan')):.4g})")
    else:
        line += ("; G re-estimated on the simulation error (the held-out quarter too short for "
                 "the hold-out test)")
    return line
