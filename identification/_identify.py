"""The identification pipeline: data to an innovations model with delay blocks (§II-III).

validate -> basis expansion (eqs. 2-3) -> standardise the terms -> delay tests
(hypothesis tests on the NARX, §II) -> remove the delays (one sample kept, so
``A = 0``) -> optional subset selection of the terms by leaps and bounds with
AIC/BIC on the NARX -> CVA between the past and the corrected future (§III)
-> state order by AIC on the model's own innovations (Fig. 1) -> for one
output, optionally (``refine``; automatically when an input is fed back from
the output without excitation) a prediction-error refinement over the orders
(:mod:`identification._pem`) -> an :class:`InnovationsModel` whose delay
blocks put the removed delays back.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from ._basis import Basis
from ._cva import CvaResult, LaggedMoments, cva
from ._errors import DataError, IdentifiabilityWarning, IdentificationError, IdentificationWarning
from ._model import InnovationsModel
from ._order import OrderSelection, select_order

__all__ = ["IdentificationResult", "identify", "make_basis", "BASIS_KINDS"]

BASIS_KINDS = ("linear", "quadratic", "cubic", "cross", "auto")
# Largest delay tested by default (samples).
_DEFAULT_MAX_DELAY = 20


def make_basis(kind: str | Basis, channels: Sequence[str]) -> Basis:
    """The candidate basis of a named kind.

    ``linear``: the channels; ``quadratic``: and their squares; ``cubic``: and
    their cubes; ``cross``: quadratic, cubic and the pairwise products (the
    paper's richest model of Fig. 1); ``auto``: the ``cross`` candidates, to
    be thinned by subset selection.
    """
    if isinstance(kind, Basis):
        if tuple(kind.channels) != tuple(channels):
            raise IdentificationError(
                f"basis channels {list(kind.channels)} differ from input_names {list(channels)}")
        return kind
    if kind == "linear":
        return Basis.linear(channels)
    if kind == "quadratic":
        return Basis.polynomial(channels, degree=2)
    if kind == "cubic":
        return Basis.polynomial(channels, degree=3)
    if kind in ("cross", "auto"):
        return Basis.polynomial(channels, degree=3, cross=True)
    raise IdentificationError(f"basis must be one of {list(BASIS_KINDS)} or a Basis; got {kind!r}")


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
    aic : list of (int, float)
        Criterion per order (named ``aic`` also when the criterion is BIC).
    criterion : str
    selected_terms : tuple of str
    past_lag : int
    innovation_covariance : (p, p) ndarray
    delay_test : object or None
        The :class:`DelayResult` of the tests (None when delays were given).
    order_selection : OrderSelection
    cva : CvaResult
    subset : object or None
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
        ``order``, ``aic`` and the model are the refined ones and
        ``order_selection`` keeps the CVA curve.
    """

    model: InnovationsModel
    order: int
    delays: dict[str, int]
    aic: list[tuple[int, float]]
    criterion: str
    selected_terms: tuple[str, ...]
    past_lag: int
    innovation_covariance: np.ndarray
    delay_test: Any = None
    order_selection: OrderSelection
    cva: CvaResult
    subset: Any = None
    n_samples: int
    timings: dict[str, float] = field(default_factory=dict)
    order_at_limit: bool = False
    past_lag_at_limit: bool = False
    refinement: Any = None

    def summary(self) -> str:
        """A readable report: structure, delays, the criterion curve."""
        m = self.model
        lines = [
            f"Innovations model: {', '.join(m.output_names)} <- {len(self.selected_terms)} terms "
            f"of {', '.join(m.input_channels)}",
            f"state order {self.order} ({self.criterion.upper()}), past lag {self.past_lag}, "
            f"{self.n_samples} samples",
            "innovation covariance: " + np.array2string(self.innovation_covariance, precision=6),
        ]
        if self.order_at_limit:
            lines.append(f"warning: the {self.criterion.upper()} minimum is at the largest order "
                         f"scored ({self.order}); raise max_order")
        if self.past_lag_at_limit:
            lines.append(f"warning: the past lag is at the largest lag searched ({self.past_lag}); "
                         "raise max_past_lag")
        lines += [
            "",
            "delays (samples): " + ", ".join(f"{c} {d}" for c, d in self.delays.items()),
            "",
        ]
        if self.delay_test is not None:
            lines += [self.delay_test.summary(), ""]
        if self.refinement is not None:
            lines += [self.refinement.summary(), ""]
        lines += [
            f"{'term':<24}{'block':>6}",
        ]
        for name, d in zip(m.basis.names, m.input_delays):
            lines.append(f"{name:<24}{d:>6}")
        lines.append("")
        if self.refinement is not None:
            lines.append(f"{'order':>5} {self.criterion.upper():>16}   (prediction-error fits)")
            for n, v in self.aic:
                lines.append(f"{n:>5} {v:>16.2f}{'  <-' if n == self.order else ''}")
            lines += ["", "CVA criterion curve:"]
        lines.append(self.order_selection.summary())
        return "\n".join(lines)

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready figures: order, delays, criterion curve, terms, past lag, R."""
        out: dict[str, Any] = {
            "order": self.order,
            "delays": dict(self.delays),
            "aic": [[n, v] for n, v in self.aic],
            "criterion": self.criterion,
            "selected_terms": list(self.selected_terms),
            "past_lag": self.past_lag,
            "innovation_covariance": self.innovation_covariance.tolist(),
            "output_names": list(self.model.output_names),
            "input_channels": list(self.model.input_channels),
            "delay_blocks": dict(zip(self.model.basis.names, self.model.input_delays)),
            "n_samples": self.n_samples,
            "timings": dict(self.timings),
            "order_at_limit": self.order_at_limit,
            "past_lag_at_limit": self.past_lag_at_limit,
        }
        if self.delay_test is not None:
            out["delay_test"] = _jsonable_delay_test(self.delay_test)
        if self.refinement is not None:
            rf = self.refinement
            out["refinement"] = {
                "reason": rf.reason, "fed_back": list(rf.fed_back), "cva_order": rf.cva_order,
                "cva_aic": [[n, v] for n, v in self.order_selection.curve()],
                "delay_likelihood": {name: [[c, v] for c, v in cands]
                                     for name, cands in rf.delay_likelihood.items()},
                "delay_tests": {
                    name: {"delay": fd.delay, "order": fd.order, "identifiable": fd.identifiable,
                           "tests": [{"lag": t.lag, "statistic": t.statistic, "df": t.df,
                                      "pvalue": t.pvalue} for t in fd.tests]}
                    for name, fd in rf.delay_tests.items()},
            }
        return out


def _jsonable_delay_test(res: Any) -> dict[str, Any]:
    """A :class:`DelayResult` as JSON: each delay with its sequential tests (lag, LR, df, p)."""
    return {
        "names": list(res.names),
        "delays": list(res.delays),
        "capped": list(res.capped),
        "test": res.test,
        "alpha": res.alpha,
        "first_lag": res.first_lag,
        "max_delay": res.max_delay,
        "na": res.na,
        "nb": res.nb,
        "n_eff": res.n_eff,
        "tests": {name: [{"lag": t.lag, "statistic": t.statistic, "df": t.df, "pvalue": t.pvalue}
                         for t in tests] for name, tests in zip(res.names, res.tests)},
    }


# ------------------------------------------------------------- validation
def _channels_from(data: Any, names: Sequence[str], what: str) -> np.ndarray:
    if isinstance(data, Mapping):
        missing = [n for n in names if n not in data]
        if missing:
            raise DataError(f"{what}: channel(s) {missing} not in the data; have {sorted(data)}")
        cols = [np.asarray(data[n], dtype=float).reshape(-1) for n in names]
        if len({c.shape[0] for c in cols}) != 1:
            raise DataError(f"{what}: channels have different lengths")
        return np.column_stack(cols)
    arr = np.asarray(data, dtype=float)
    if arr.ndim == 1 and len(names) == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[1] != len(names):
        hint = " — channels first?" if arr.ndim == 2 and arr.shape[0] == len(names) else ""
        raise DataError(f"{what} must have shape (n_samples, {len(names)}); got {arr.shape}{hint}")
    return arr


def _check_finite(arr: np.ndarray, names: Sequence[str], what: str) -> None:
    bad = [names[j] for j in range(arr.shape[1]) if not np.all(np.isfinite(arr[:, j]))]
    if bad:
        raise DataError(f"{what} contain NaN or inf in channel(s) {bad}")


def _dependent_terms(z: np.ndarray, tol: float = 1e-8) -> list[int]:
    """Terms whose part not explained by the earlier kept terms has relative variance < tol.

    Sequential Gram-Schmidt on the correlation matrix in the basis order
    (linear terms first), so it is the higher-degree duplicate that goes.
    """
    n = z.shape[0]
    corr = z.T @ z / n
    kept: list[int] = []
    dropped: list[int] = []
    chol = np.zeros((0, 0))
    for j in range(corr.shape[0]):
        c = corr[kept, j]
        if kept:
            v = scipy.linalg.solve_triangular(chol, c, lower=True)
            resid = corr[j, j] - v @ v
        else:
            v = np.zeros(0)
            resid = corr[j, j]
        if resid < tol * corr[j, j]:
            dropped.append(j)
            continue
        k = len(kept)
        new = np.zeros((k + 1, k + 1))
        new[:k, :k] = chol
        new[k, :k] = v
        new[k, k] = np.sqrt(resid)
        chol = new
        kept.append(j)
    return dropped


# Fraction of an input's variance left unexplained by y(t), ..., y(t-L) below which the input is
# taken as fed back without excitation (truth case u1 = sat(-0.1 y): 5e-4; with a reference 0.6;
# the engine's inputs, fpw under closed-loop fuel control included: > 0.99).
_FEEDBACK_TOL = 1e-2


def _fed_back_channels(yc: np.ndarray, uv: np.ndarray, lags: int) -> tuple[list[int], np.ndarray]:
    """Inputs that are (nearly) linear functions of the current and past outputs.

    ``u_j(t) = F(q) y(t)`` with no excitation of its own (a controller without a reference)
    makes the predictor's ``y`` and ``u_j`` regressors collinear: the high-order ARX behind
    the CVA future correction cannot split them.  Returns the indices and, per input, the
    fraction of its variance not explained by ``y(t) .. y(t-lags)``.
    """
    n = yc.shape[0]
    if n <= 10 * (lags + 1) * yc.shape[1]:
        return [], np.ones(uv.shape[1])
    x = np.hstack([yc[lags - k: n - k] for k in range(lags + 1)])
    uc = uv[lags:] - uv[lags:].mean(axis=0)
    coef = np.linalg.lstsq(x, uc, rcond=None)[0]
    frac = np.sum((uc - x @ coef) ** 2, axis=0) / np.sum(uc ** 2, axis=0)
    return [j for j in range(uv.shape[1]) if frac[j] < _FEEDBACK_TOL], frac


def _warn_fed_back(bad: Sequence[int], frac: np.ndarray, names: Sequence[str], lags: int,
                   why: str) -> None:
    """Warn naming inputs fed back without excitation whose open-loop effect stays unidentified."""
    warnings.warn(
        f"input(s) {[names[j] for j in bad]} are (nearly) functions of the current and past "
        f"outputs (fraction of variance not explained by y(t)..y(t-{lags}): "
        f"{', '.join(f'{frac[j]:.2g}' for j in bad)}): output feedback without excitation, so "
        f"the open-loop dynamics and Markov parameters are not identifiable from these data "
        f"(the one-step predictor is; {why}); add a reference or dither signal",
        IdentifiabilityWarning, stacklevel=3)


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
        The final order sweep (delays removed); its curve is the result's ``aic``.
    cva_order : int
        The order CVA's own criterion chose.
    """

    reason: str
    fed_back: tuple[str, ...]
    delay_tests: dict
    delay_likelihood: dict
    delay_sweep: Any
    sweep: Any
    cva_order: int

    def summary(self) -> str:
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


def _term_delays(basis: Basis, chan_delays: Sequence[int], input_names: Sequence[str]) -> list[int]:
    """Delay of each term of ``basis``: the smallest delay of the channels it uses."""
    index = {c: i for i, c in enumerate(input_names)}
    return [min(chan_delays[index[c]] for c in t.channels) for t in basis.terms]


def _delay_blocks(term_delays: Sequence[int]) -> list[int]:
    """Delay block of each term, ``max(d - 1, 0)``: one sample of delay stays in the state part."""
    return [max(d - 1, 0) for d in term_delays]


def _advanced(z: np.ndarray, yc: np.ndarray, basis: Basis, chan_delays: Sequence[int],
              input_names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Terms with their delays removed (one sample kept) and the outputs over the same rows."""
    from ._delays import advance_inputs

    term_d = _term_delays(basis, chan_delays, input_names)
    return advance_inputs(z, term_d, keep=1), yc[max(_delay_blocks(term_d)):]


# Earlier candidate delays (besides the tested one and one later) of an input fed back without
# excitation, compared by likelihood.
_ML_DELAY_SPAN = 3


# --------------------------------------------------------------- pipeline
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
             refine: str = "auto") -> IdentificationResult:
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
        For the state order, the past lag and the term selection.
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
        CVA past; default by AIC of ARX fits up to ``max_past_lag``.
    alpha : float
        Level of the sequence of delay tests of one input: each of its
        ``max_delay - 1`` sequential LR tests (lags 1, 2, ...) runs at
        ``alpha / (max_delay - 1)`` (Bonferroni), so an input is declared
        too early with probability at most ``alpha`` whatever its delay.
    sample_time : float
        Seconds per sample (stored in the model).
    max_delay : int, optional
        Largest delay tested (default 20 samples); the test regression has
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

    Returns
    -------
    IdentificationResult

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
    timings: dict[str, float] = {}
    output_names = tuple(str(s) for s in output_names)
    input_names = tuple(str(s) for s in input_names)
    if not output_names:
        raise IdentificationError("output_names must name at least one output")
    if not input_names:
        raise IdentificationError("input_names must name at least one input")
    if criterion not in ("aic", "bic"):
        raise IdentificationError(f"criterion must be 'aic' or 'bic'; got {criterion!r}")
    if isinstance(max_order, bool) or not isinstance(max_order, (int, np.integer)) or max_order < 1:
        raise IdentificationError(f"max_order must be an integer >= 1; got {max_order!r}")
    if not (0.0 < alpha < 1.0):
        raise IdentificationError(f"alpha must be in (0, 1); got {alpha}")
    if refine not in ("auto", "pem", "none"):
        raise IdentificationError(f"refine must be 'auto', 'pem' or 'none'; got {refine!r}")
    if isinstance(y, Mapping):
        if u is not None:
            raise IdentificationError("give either a mapping of channels or arrays y and u, not both")
        yv = _channels_from(y, output_names, "outputs")
        uv = _channels_from(y, input_names, "inputs")
    else:
        if u is None:
            raise IdentificationError("u is required when y is an array")
        yv = _channels_from(y, output_names, "y")
        uv = _channels_from(u, input_names, "u")
    if yv.shape[0] != uv.shape[0]:
        raise DataError(f"y has {yv.shape[0]} samples but u has {uv.shape[0]}")
    _check_finite(yv, output_names, "outputs")
    _check_finite(uv, input_names, "inputs")
    kind = basis if isinstance(basis, str) else "given"
    cand = make_basis(basis, input_names)
    terms = cand.evaluate(uv)
    offset = terms.mean(axis=0)
    scale = terms.std(axis=0)
    const = [cand.names[j] for j in range(cand.n_terms) if not scale[j] > 1e-12 * max(1.0, abs(offset[j]))]
    if const:
        raise DataError(f"input term(s) {const} are constant over the data")
    z = (terms - offset) / scale
    dependent = _dependent_terms(z)
    if dependent:
        warnings.warn(
            f"input term(s) {[cand.names[j] for j in dependent]} are linear combinations of "
            "earlier terms over these data (e.g. a channel with few distinct values) and are "
            "left out", IdentifiabilityWarning, stacklevel=2)
        kept = [j for j in range(cand.n_terms) if j not in set(dependent)]
        cand, z, offset, scale = cand.select(kept), z[:, kept], offset[kept], scale[kept]
    y_off = yv.mean(axis=0)
    ys = np.std(yv, axis=0)
    if np.any(ys <= 0):
        raise DataError(f"output(s) {[output_names[i] for i in np.flatnonzero(ys <= 0)]} are constant")
    yc = yv - y_off
    fed, fed_frac = _fed_back_channels(yc, uv, narx_lags)
    pem_route = bool(fed) and refine != "none" and yc.shape[1] == 1
    if fed and not pem_route:
        _warn_fed_back(fed, fed_frac, input_names, narx_lags,
                       "prediction-error refinement needs one output" if yc.shape[1] > 1
                       else "refine='none'")
    timings["basis"] = time.perf_counter() - t_start

    # ---- delays per input channel (first lag of effect, >= 1); a term takes the
    # smallest delay of the channels it uses
    t0 = time.perf_counter()
    delay_test = None
    nch = len(input_names)
    if isinstance(delays, str):
        if delays == "none":
            chan_delays = [1] * nch
        elif delays == "auto":
            from ._delays import estimate_delays

            md = int(max_delay) if max_delay is not None else _DEFAULT_MAX_DELAY
            if md < 1:
                raise IdentificationError(f"max_delay must be >= 1; got {max_delay}")
            n_tests = max(md - 1, 1)
            u_std = (uv - uv.mean(axis=0)) / uv.std(axis=0)
            # a channel that is a linear combination of earlier ones (warned about above as a
            # dropped term) has no testable lags of its own: test the others, give it delay 1
            tested = [j for j in range(nch) if j not in set(_dependent_terms(u_std))]
            # an input fed back without excitation has lags aliased with the AR lags (the
            # test regression is singular): its delay comes from the prediction-error fit
            # below (delay 1 until then, and for good without the refinement)
            tested = [j for j in tested if j not in set(fed)]
            delay_test = estimate_delays(yc, u_std[:, tested], na=narx_lags,
                                         nb=md + narx_lags // 2, alpha=alpha / n_tests,
                                         max_delay=md, first_lag=1,
                                         names=[input_names[j] for j in tested],
                                         output_names=output_names)
            chan_delays = [1] * nch
            for j, d in zip(tested, delay_test.delays):
                chan_delays[j] = int(d)
        else:
            raise IdentificationError(
                f"delays must be 'auto', 'none' or a sequence of int; got {delays!r}")
    elif isinstance(delays, Mapping):
        missing = [c for c in input_names if c not in delays]
        if missing:
            raise IdentificationError(f"delays: no delay given for input(s) {missing}")
        chan_delays = [int(delays[c]) for c in input_names]
    else:
        chan_delays = [int(d) for d in delays]
        if len(chan_delays) != nch:
            raise IdentificationError(
                f"delays must give {nch} values (one per input {list(input_names)}); "
                f"got {len(chan_delays)}")
    if any(d < 0 for d in chan_delays):
        raise IdentificationError(f"delays must be >= 0; got {chan_delays}")
    term_delays = _term_delays(cand, chan_delays, input_names)
    blocks = _delay_blocks(term_delays)
    timings["delays"] = time.perf_counter() - t0

    # ---- remove the delays (one sample kept), drop the start-up rows
    from ._delays import advance_inputs

    trim = max(blocks, default=0)
    w_all = advance_inputs(z, term_delays, keep=1)
    yc_t = yc[trim:]
    n = yc_t.shape[0]
    if n < 200:
        raise DataError(f"too few samples: {n} after removing delays of up to {trim}")

    # ---- term selection (basis="auto")
    t0 = time.perf_counter()
    subset = None
    keep = list(range(cand.n_terms))
    if kind == "auto":
        from ._narx import fit_narx

        subset = fit_narx(yc_t, w_all, na=narx_lags, nb=narx_lags, criterion=criterion,
                          names=cand.names, output_names=output_names,
                          max_evaluations=selection_budget)
        if not subset.selection.search_complete:
            warnings.warn(
                f"term selection stopped after {subset.selection.n_evaluated} subset "
                f"regressions (selection_budget={selection_budget}) over "
                f"{len(subset.selection.group_labels)} candidate groups: the {criterion.upper()} "
                f"choice is the best subset met, not proven optimal; raise the budget or use "
                f"a smaller candidate basis", IdentificationWarning, stacklevel=2)
        keep = sorted(int(j) for j in subset.selected)
        if not keep:
            raise IdentificationError(
                f"term selection by {criterion.upper()} kept no input term; use a fixed basis")
    sel_basis = cand.select(keep)
    w = np.ascontiguousarray(w_all[:, keep])
    timings["selection"] = time.perf_counter() - t0

    # ---- CVA and order
    t0 = time.perf_counter()
    moments = LaggedMoments(np.hstack([yc_t, w]), 0)
    # a term the user gave delay 0 acts on y(t) directly: estimate its column of A
    feedthrough = np.array([term_delays[j] == 0 for j in keep], dtype=bool)
    res = cva(yc_t, w, past_lag=past_lag, max_order=max_order, max_past_lag=max_past_lag,
              correction=correction, lag_criterion=criterion, moments=moments,
              feedthrough=feedthrough)
    timings["cva"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sel = select_order(res, yc_t, w, criterion=criterion, max_order=max_order)
    timings["order"] = time.perf_counter() - t0
    est = sel.chosen
    order, curve = sel.order, sel.curve()
    refinement = None
    if pem_route or (refine == "pem" and yc.shape[1] == 1):
        t0 = time.perf_counter()
        out = _refine_by_prediction_error(
            yc, z[:, keep], sel_basis, chan_delays, input_names, fed if pem_route else [],
            fed_frac, auto_delays=isinstance(delays, str) and delays == "auto",
            sel=sel, past_lag=res.past_lag, criterion=criterion, max_order=max_order,
            max_delay=int(max_delay) if max_delay is not None else _DEFAULT_MAX_DELAY,
            alpha=alpha, feedthrough=feedthrough, narx_lags=narx_lags)
        timings["refine"] = time.perf_counter() - t0
        if out is not None:
            est, refinement, chan_delays, yc_t = out
            n = yc_t.shape[0]
            order, curve = refinement.sweep.order, refinement.sweep.curve()
            term_delays = _term_delays(cand, chan_delays, input_names)
            blocks = _delay_blocks(term_delays)
    elif refine == "pem":
        raise IdentificationError("refine='pem' needs one output (the prediction-error fit is "
                                  f"for one output); got {yc.shape[1]}")
    names = sel_basis.names
    delay_map = dict(zip(input_names, chan_delays))
    info = {
        "criterion": criterion,
        "criterion_curve": curve,
        "past_lag": res.past_lag,
        "future_horizon": res.future_horizon,
        "delays": delay_map,
        "selected_terms": list(names),
        "basis_kind": kind,
        "correction": correction,
        "canonical_correlations": res.canonical_correlations[: res.max_order].tolist(),
        "n_samples": n,
        "riccati_gain": bool(est.riccati),
        "refined": refinement is not None,
    }
    model = InnovationsModel(
        Phi=est.Phi, G=est.G, H=est.H, A=est.A, K=est.K, R=est.R, output_names=output_names,
        basis=sel_basis, input_delays=tuple(blocks[j] for j in keep),
        term_offset=offset[keep], term_scale=scale[keep], output_offset=y_off,
        sample_time=float(sample_time), info=info)
    timings["total"] = time.perf_counter() - t_start
    # (a prediction-error sweep runs past its minimum unless it ran out of orders)
    order_at_limit = len(curve) > 1 and order == curve[-1][0]
    past_lag_at_limit = (past_lag is None and len(res.arx_aic) > 1
                         and res.past_lag == res.arx_aic[-1][0])
    return IdentificationResult(
        model=model, order=order, delays=delay_map, aic=curve, criterion=criterion,
        selected_terms=names, past_lag=res.past_lag, innovation_covariance=est.R,
        delay_test=delay_test, order_selection=sel, cva=res, subset=subset, n_samples=n,
        timings=timings, order_at_limit=order_at_limit, past_lag_at_limit=past_lag_at_limit,
        refinement=refinement)


def _refine_by_prediction_error(yc: np.ndarray, z: np.ndarray, basis: Basis, chan_delays: list[int],
                                input_names: Sequence[str], fed: Sequence[int], fed_frac: np.ndarray,
                                *, auto_delays: bool, sel: OrderSelection, past_lag: int,
                                criterion: str, max_order: int, max_delay: int, alpha: float,
                                feedthrough: np.ndarray, narx_lags: int) -> tuple | None:
    """Prediction-error fits over orders (and the fed-back inputs' delays); None if unresolved.

    Returns ``(estimate, PemRefinement, channel delays, y window)``.
    """
    from ._delays import advance_inputs
    from ._pem import (fed_back_delay, fit_common_denominator, numerator_lags, realize,
                       sweep_orders)

    # a fed-back channel none of whose terms is in the model (dropped as a linear combination of
    # other terms, or not selected) needs nothing
    fed = [j for j in fed if any(input_names[j] in t.channels for t in basis.terms)]
    fed_names = tuple(input_names[j] for j in fed)
    chan_delays = list(chan_delays)
    top = min(int(max_order), sel.orders[-1] + 3)
    delay_tests: dict = {}
    delay_likelihood: dict = {}
    delay_sweep = None
    initial: list = list(sel.estimates)
    if fed and auto_delays:
        # numerators of the fed-back inputs' terms reach lag n + max_delay - 1 (their delay
        # is not removed yet): linear terms from lag n+1 (lags 1..n alias y's), others from 1
        groups = {j: [i for i, t in enumerate(basis.terms) if input_names[j] in t.channels]
                  for j in fed}
        aliased = [i for j in fed for i in groups[j]
                   if len(basis.terms[i].channels) == 1 and getattr(basis.terms[i], "degree", 0) == 1]
        long_ = [i for j in fed for i in groups[j] if i not in aliased]
        w0, y0 = _advanced(z, yc, basis, chan_delays, input_names)
        extra = max(int(max_delay) - 1, 1)
        delay_sweep = sweep_orders(y0, w0, initial, max_order=top, burn_in=past_lag,
                                   criterion=criterion, feedthrough=feedthrough,
                                   aliased=aliased, long=long_, extra_lags=extra)
        ch = delay_sweep.chosen
        full = fit_common_denominator(y0, w0, ch.denominator, ch.lags,
                                      burn_in=y0.shape[0] - ch.n_effective)
        for j in fed:
            fd = fed_back_delay(full, groups[j], alpha=alpha / extra)
            delay_tests[input_names[j]] = fd
        bad = [j for j in fed if not delay_tests[input_names[j]].identifiable]
        if bad:
            found = ", ".join(f"{input_names[j]}: {delay_tests[input_names[j]].delay}" for j in bad)
            _warn_fed_back(bad, fed_frac, input_names, narx_lags,
                           f"its first effect found by Wald tests ({found}) is not past the "
                           f"order plus one ({full.order + 1}), so it cannot be told from the "
                           "feedback itself")
            return None
        for j in fed:
            chan_delays[j] = int(delay_tests[input_names[j]].delay)
        # the first significant lag can come one or more lags late when the input's first
        # coefficient is small (a too-late delay drops a real effect and misfits): choose the
        # delay among the test's and a few earlier ones (all past the order plus one) by
        # maximum likelihood of the order-n structured fit, on one common set of scored samples
        for j in fed:
            d_test = chan_delays[j]
            cands = list(range(max(full.order + 2, d_test - _ML_DELAY_SPAN), d_test + 2))
            term_ds = {c: _term_delays(basis, chan_delays[:j] + [c] + chan_delays[j + 1:],
                                       input_names) for c in cands}
            trims = {c: max(_delay_blocks(td)) for c, td in term_ds.items()}
            start_abs = max(trims.values()) + max(past_lag, full.order)
            scores = []
            for c in cands:
                wc = advance_inputs(z, term_ds[c], keep=1)
                lags = numerator_lags(full.order, wc.shape[1], feedthrough=feedthrough)
                fc = fit_common_denominator(yc[trims[c]:], wc, ch.denominator, lags,
                                            burn_in=start_abs - trims[c], tol=1e-8,
                                            covariance=False)
                scores.append((c, float(fc.n_effective * math.log(fc.residual_variance))))
            best = min(scores, key=lambda x: x[1])[0]
            delay_likelihood[input_names[j]] = tuple(scores)
            chan_delays[j] = int(best)
        initial = [f.denominator for f in delay_sweep.fits]
    w1, y1 = _advanced(z, yc, basis, chan_delays, input_names)
    sweep = sweep_orders(y1, w1, initial, max_order=top, burn_in=past_lag, criterion=criterion,
                         feedthrough=feedthrough)
    ch = sweep.chosen
    final = fit_common_denominator(y1, w1, ch.denominator, ch.lags,
                                   burn_in=y1.shape[0] - ch.n_effective, covariance=False)
    overlap = [j for j in fed if chan_delays[j] < final.order + 1]
    if overlap or (final.rank_deficient and fed):
        bad = overlap or list(fed)
        _warn_fed_back(bad, fed_frac, input_names, narx_lags,
                       f"its delay ({', '.join(str(chan_delays[j]) for j in bad)}) is not past the "
                       f"order {final.order}, so its lags overlap the output's")
        return None
    est = realize(final)
    ref = PemRefinement(reason="fed-back input" if fed else "requested", fed_back=fed_names,
                        delay_tests=delay_tests, delay_likelihood=delay_likelihood,
                        delay_sweep=delay_sweep, sweep=sweep, cva_order=sel.order)
    return est, ref, chan_delays, y1
