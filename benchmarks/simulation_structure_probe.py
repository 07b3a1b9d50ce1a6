"""What else might lift the DaISy simulation fits to the better peer's (#13): variants, measured.

Split, fit % and peers as ``benchmarks/bench_simulation_fit.py`` and
``tests/identification/test_simulation_fit_daisy.py`` (its ``PEERS``: per output the better of
SLICOT n4sid and SIPPY CVA).  Each variant of ``identify(basis="linear", delays="auto",
focus="simulation")`` is validated on the last third; ``*`` marks an output at or above the
better peer, and the last column counts them (of 18).

  today        the simulation-error AIC with the error's effective samples
               (``N / tau``, :func:`identification._criteria.autocorrelation_time`), and G
               re-estimated on the simulation error unless CVA's G simulates the held-out
               last quarter better
  always OE G  the re-estimate kept without the hold-out test
  before       both: all N samples and always the re-estimate (the method of 2026-12-16 at the
               start of the day)
  tau = 1      today's, counting all ``N`` samples in the AIC
  BIC          ``N ln det S + ln(N) M``
  per output   one identification per output (MISO), each simulated alone
  H, G alt.    today's model, then ``H`` and ``(G, D, x0)`` re-estimated in turn on the
               simulation error (30 rounds; ``Phi`` kept): the bilinear least squares
  f = 10/20/30 CVA's future horizon fixed (today: CVA's own choice)
  p = 5/20     the past lag fixed (today: ARX AIC)
  CVA's G      today's order and structure, but always CVA's own G and D
  x0 = 0       the re-estimate of G and D without the initial-state nuisance
  ridge G      today's order and structure, G = argmin |W e|^2 + lam |G - G_CVA|^2 with lam
               on a grid (0 ... 1e6, in units of the Gram's mean diagonal) chosen by the same
               hold-out as today's choice (which is lam = 0 against lam = inf)
  hold-out 0   the G test scoring the held-out quarter from a zero state (today:
               from the initial state that fits it best)
  AICc         the simulation AIC with the small-sample factor ``N_e / (N_e - M - 1)`` on
               its penalty, ``N_e = N p / tau``
  OE order     the order by the simulation AIC of the model as delivered: at every stable
               order both CVA's G and the G re-estimated on the simulation error are scored
               (today: CVA's G only, the re-estimate afterwards at the order chosen)
  restarts 2   every in-sample simulation of the criterion (order and structure) restarted
               from a zero state at the middle of the identification data, as a fresh record
               starts away from rest
  transient    the criterion's error covariance plus the expected start-up transient of a
               fresh record as long as the identification data, ``sum_t H Phi^t P Phi'^t H'
               / N`` over its ``N`` samples with ``P`` the covariance of the input-driven
               states, for the order and the structure (the delivered G)
  regression   CVA with the classical correction of the future (regression on the future
               inputs, ``correction="regression"``, as SIPPY's CVA) instead of the predictor's
  both corr.   both corrections identified, the one of lower in-sample simulation AIC kept
  lag BIC      the past lag by ARX BIC instead of ARX AIC
  p grid       the past lag too chosen by the in-sample simulation AIC, over ARX AIC's lag
               and its halvings (rounded up) down to 1
  p grid T     "p grid" scored as "transient" (the start-up transient in the criterion)
  crit. BIC    ``identify(criterion="bic")``: BIC for the past lag and the one-step order,
               and the simulation BIC of the effective samples for the order and the structure
  t1+regr.     "tau = 1" and "regression" together
  t1+p grid T  "tau = 1" and "p grid T" together
  rule b       the library's fresh-record form with the past-lag search for every number of
               outputs (``simulation_rule_splits.py``'s rule (b); "t1+p grid T" emulates it)
  rule c       the same without the search for several outputs (that script's rule (c))
  effective    for one output, the effective-samples form without the past-lag search (the
               one-output default before 2026-12-17; today's one-output rule is the
               fresh-record form with the search, ``identification._pipeline.simulation_rule``,
               which "t1+p grid T" measured); for several outputs the same as today

With one output the rows other than "today" and "effective" change today's one-output rule
(the fresh-record form and the past-lag search), so "tau = 1" (the fresh-record form counts
every sample already) and the past-lag grids repeat or nearly repeat it.

The criterion variants replace ``identification._pipeline.autocorrelation_time``, the
future-horizon ones ``identification._identify.canonical_variates``, "CVA's G"
``identification._identify.refit_for_simulation``, "always OE G"
``identification._pipeline._gain_holdout`` and "x0 = 0"
``identification._pipeline.fit_output_error``, "hold-out 0"
``identification._pipeline.holdout_cost``, "AICc" ``identification._pipeline.simulation_criterion``
"OE order" and "transient" ``identification._pipeline._simulation_order`` (and "transient"
``identification._identify.refit_for_simulation``), "restarts 2"
``identification._pipeline.zero_state_simulation``, "lag BIC" (as the future-horizon ones)
``identification._identify.canonical_variates``, and the grids and "both corr." read each
structure's criterion by wrapping ``identification._identify._structure_pass`` (identify has
no option for them): a probe, not an API.
(The full output-error refinement of every parameter is ``benchmarks/simulation_oe_probe.py``.)

Run:  python benchmarks/simulation_structure_probe.py [--variants today,BIC]
      (needs ../shared/data/daisy; ~2 minutes; output: benchmarks/simulation_structure_probe.out.txt)
      python benchmarks/simulation_structure_probe.py --replicates 30
      (each variant on 30 sieve-bootstrap identification records per set,
      ``benchmarks/simulation_fit_reidentification.py``'s, against the peers identified on the
      same records: a far less noisy comparison than the one recorded record; ~20 minutes;
      output: benchmarks/simulation_structure_probe.replicates.out.txt)
      python benchmarks/simulation_structure_probe.py --single-output [--replicates 20]
      (each output of each set alone, the 18 one-output problems of
      ``benchmarks/simulation_fit_single_output.py``, against the peers identified on the same
      one-output records; output: ``...single_output.out.txt`` and
      ``...single_output.replicates.out.txt``; "per output" does not apply)
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "identification"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_simulation_fit as bench  # noqa: E402


@contextlib.contextmanager
def replaced(module, name: str, value):
    """``module.name`` set to ``value`` inside the block."""
    old = getattr(module, name)
    setattr(module, name, value)
    try:
        yield
    finally:
        setattr(module, name, old)


@contextlib.contextmanager
def refit_replaced(value):
    """``refit_for_simulation`` set to ``value`` inside the block where identify calls it: in
    ``identification._identify`` (the structure pass) and in ``identification._pipeline``
    (the past-lag search of one-output data, ``search_past_lag``)."""
    import identification._identify as ident
    import identification._pipeline as pipeline

    with replaced(ident, "refit_for_simulation", value), \
            replaced(pipeline, "refit_for_simulation", value):
        yield


def alternate_h_g(model, y: np.ndarray, u: np.ndarray, rounds: int = 30):
    """``H`` and ``(G, D, x0)`` re-estimated in turn on the simulation error, ``Phi`` kept."""
    from identification._filter import lti_states
    from identification._output_error import fit_output_error

    w = model.model_inputs(u)[model.max_delay:]
    yc = (y - model.output_offset)[model.max_delay:]
    fa = np.any(model.A != 0, axis=0)
    n = model.Phi.shape[0]
    h = model.H
    for _ in range(rounds):
        fit = fit_output_error(model.Phi, h, yc, w, feedthrough=fa)
        xs = lti_states(model.Phi, w @ fit.G.T, fit.x0)
        coef = np.linalg.lstsq(np.column_stack([xs, w[:, fa]]), yc, rcond=None)[0].T
        h = coef[:, :n]
    fit = fit_output_error(model.Phi, h, yc, w, feedthrough=fa)
    return dataclasses.replace(model, G=fit.G, H=h, A=fit.A)


def after_refit(ident, change):
    """``ident.refit_for_simulation`` followed by ``change(out, advanced, selection, cva_est)``.

    ``cva_est`` is CVA's own estimate at the order the refit kept.
    """
    refit = ident.refit_for_simulation

    def wrapped(chosen, advanced, selection, res, orders=None, **kw):
        out = refit(chosen, advanced, selection, res, orders, **kw)
        cva_est = next(e for e in orders.estimates if e.order == out.order)
        return change(out, advanced, selection, cva_est)

    return wrapped


def ridge_gain(chosen, advanced, selection, cva_estimate):
    """G shrunk toward CVA's by the lam whose hold-out cost is lowest (``ridge G``)."""
    import scipy.linalg

    from identification._order import StateSpaceEstimate
    from identification._output_error import (HOLDOUT_FRACTION, holdout_cost, output_weights,
                                              simulation_regressors)

    est, y, w = chosen.estimate, advanced.y, selection.w
    n, p, m = est.order, y.shape[1], w.shape[1]
    fidx = np.flatnonzero(selection.feedthrough)
    x = simulation_regressors(est.Phi, est.H, w, feedthrough=selection.feedthrough)
    wt = output_weights(y)
    k_g = n * m + p * fidx.size
    prior = np.concatenate([cva_estimate.G.ravel("F"), cva_estimate.A[:, fidx].ravel("F"),
                            np.zeros(x.shape[2] - k_g)])

    def solve(rows, lam):
        xw = (x[rows] * wt[None, :, None]).reshape(-1, x.shape[2])
        gram, rhs = xw.T @ xw, xw.T @ (y[rows] * wt).reshape(-1)
        pen = np.zeros(x.shape[2])
        pen[:k_g] = lam * np.mean(np.diag(gram)[:k_g])
        th = scipy.linalg.lstsq(gram + np.diag(pen), rhs + pen * prior, cond=1e-10)[0]
        a = np.zeros((p, m))
        a[:, fidx] = th[n * m: k_g].reshape(fidx.size, p).T
        return th[: n * m].reshape(m, n).T, a

    cut = y.shape[0] - int(HOLDOUT_FRACTION * y.shape[0])
    if y.shape[0] - cut < 10 * (n + 1):
        return chosen
    grid = [0.0, 1e-4, 1e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 10.0, 1e6]
    costs = [holdout_cost(est.Phi, est.H, *solve(slice(0, cut), lam), y[cut:], w[cut:], wt)
             for lam in grid]
    g, a = solve(slice(None), grid[int(np.argmin(costs))])
    new = StateSpaceEstimate(Phi=est.Phi, G=g, H=est.H, A=a, K=est.K, R=est.R,
                             riccati=est.riccati)
    return dataclasses.replace(chosen, estimate=new)


def least_stable(orders, score):
    """The estimate of ``orders`` with a stable ``Phi`` (or order 0) of least finite
    ``score(est)``, the first among equals; None when there is none (as
    ``identification._pipeline._simulation_order``)."""
    stable = [est for est in orders.estimates
              if not est.order or np.max(np.abs(np.linalg.eigvals(est.Phi))) < 1.0]
    values = [score(est) for est in stable]
    finite = [i for i, v in enumerate(values) if np.isfinite(v)]
    return stable[min(finite, key=values.__getitem__)] if finite else None


def order_as_delivered(orders, advanced, selection, criterion="aic", rule=None):
    """``OE order``: the stable order whose CVA G or re-estimated G has the least simulation AIC
    (the effective-samples form, whatever ``rule`` says)."""
    import identification._pipeline as pipeline

    y, w = advanced.y, selection.w
    p, m = y.shape[1], w.shape[1]
    n_direct = p * int(np.sum(selection.feedthrough))

    def score(est) -> float:
        gains = [(est.G, est.A)]
        with contextlib.suppress(Exception):  # a rank-deficient re-estimate: CVA's G only
            fit = pipeline.fit_output_error(est.Phi, est.H, y, w,
                                            feedthrough=selection.feedthrough)
            gains.append((fit.G, fit.A))
        return min(pipeline.simulation_criterion(
            y - pipeline.zero_state_simulation(est.Phi, g, est.H, a, w),
            est.order * (p + m) + n_direct, criterion) for g, a in gains)

    return least_stable(orders, score)


def restarted_simulation(pieces: int):
    """``restarts 2``: the zero-state simulation restarted from zero at ``pieces`` even cuts."""
    from identification._output_error import zero_state_simulation

    def simulate(phi, g, h, a, w):
        cuts = np.linspace(0, w.shape[0], pieces + 1).astype(int)
        return np.concatenate([zero_state_simulation(phi, g, h, a, w[lo:hi])
                               for lo, hi in zip(cuts[:-1], cuts[1:])])

    return simulate


def transient_aic(err: np.ndarray, n_par: int, est, w: np.ndarray) -> float:
    """``transient``: the simulation AIC of ``S + T / N`` (``T`` the start-up transient over
    the ``N`` samples of ``err``, :func:`identification._output_error.startup_transient`): the
    error a fresh record of that length would show from a zero state, start-up included,
    with the effective samples' penalty (the library's fresh-record form counts every
    sample)."""
    import identification._pipeline as pipeline
    from identification._filter import lti_states
    from identification._output_error import startup_transient

    n_t = err.shape[0]
    states = lti_states(est.Phi, w @ est.G.T) if est.order else np.zeros((n_t, 0))
    s = err.T @ err / n_t + startup_transient(est.Phi, est.H, states, n_t) / n_t
    sign, ld = np.linalg.slogdet(s)
    return float(n_t * ld + 2.0 * pipeline.autocorrelation_time(err) * n_par) if sign > 0 \
        else math.inf


def transient_order(orders, advanced, selection, criterion="aic", rule=None):
    """``transient``: today's order rule with :func:`transient_aic` (CVA's G; AIC only)."""
    import identification._pipeline as pipeline

    y, w = advanced.y, selection.w
    p, m = y.shape[1], w.shape[1]
    return least_stable(orders, lambda est: transient_aic(
        y - pipeline.zero_state_simulation(est.Phi, est.G, est.H, est.A, w),
        est.order * (p + m), est, w))


def transient_refit(ident):
    """``transient``: today's refit, its structure criterion rescored by :func:`transient_aic`."""
    import identification._pipeline as pipeline

    refit = ident.refit_for_simulation

    def wrapped(chosen, advanced, selection, res, orders=None, **kw):
        out = refit(chosen, advanced, selection, res, orders, **kw)
        if out.focus != "simulation":
            return out
        est, y, w = out.estimate, advanced.y, selection.w
        p, m = y.shape[1], w.shape[1]
        err = y - pipeline.zero_state_simulation(est.Phi, est.G, est.H, est.A, w)
        n_par = est.order * (p + m) + p * int(np.sum(selection.feedthrough))
        return dataclasses.replace(out, simulation_criterion=transient_aic(err, n_par, est, w))

    return wrapped


@contextlib.contextmanager
def transient_scored(enabled: bool = True):
    """``transient``'s criterion for the order and the structure inside the block (when
    ``enabled``): :func:`transient_order` and :func:`transient_refit` in place of today's."""
    import identification._identify as ident
    import identification._pipeline as pipeline

    if not enabled:
        yield
        return
    with replaced(pipeline, "_simulation_order", transient_order), \
            refit_replaced(transient_refit(ident)):
        yield


def main() -> int:
    import identification._identify as ident
    import identification._pipeline as pipeline
    from identification import fit_percent, identify
    from identification._cva import cva
    from test_simulation_fit_daisy import DAISY, LAYOUT, PEERS

    if not DAISY.is_dir():
        print(f"the shared DaISy data ({DAISY}) are not present; nothing to do")
        return 0

    def fits(name: str, variant: str, y_train: np.ndarray | None = None,
             outputs: list[int] | None = None) -> np.ndarray:
        u, y, nt = bench.load(name, y_train, outputs)
        uc, yc = LAYOUT[name]
        ins = [f"u{i + 1}" for i in range(len(uc))]

        def run(yi: np.ndarray, **kw):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return identify(yi, u[:nt], output_names=[f"y{i + 1}" for i in
                                                          range(yi.shape[1])],
                                input_names=ins, basis="linear", delays="auto",
                                focus="simulation", **kw).model

        def sim(model, cols=slice(None)) -> np.ndarray:
            yv = y[nt:, cols]
            return np.atleast_1d(fit_percent(yv, model.predict(yv, u[nt:], horizon=math.inf)))

        def least_criterion(candidates: list[dict], more=None):
            """The model of least in-sample simulation criterion over identify's keyword sets
            (a candidate that raises, a past lag too long for the data, is skipped);
            ``more(model)`` gives further keyword sets from the first candidate's model."""
            structure_pass, scores, best = ident._structure_pass, [], (math.inf, None)

            def scored(*args, **kw):
                out = structure_pass(*args, **kw)
                scores.append(out[5].simulation_criterion)
                return out

            pending = list(candidates)
            with replaced(ident, "_structure_pass", scored):
                for i, kw in enumerate(pending):
                    scores.clear()
                    with contextlib.suppress(Exception):
                        model = run(y[:nt], **kw)
                        if i == 0 and more is not None:
                            pending.extend(more(model))
                        if min(scores) < best[0]:
                            best = (min(scores), model)
            return best[1]

        if variant.startswith("t1+"):
            rest = {"regr.": "regression"}.get(variant[3:], variant[3:])
            with replaced(pipeline, "autocorrelation_time", lambda e: 1.0):
                return fits(name, rest, y_train, outputs)
        if variant == "effective":
            with replaced(ident, "simulation_rule", lambda n: pipeline.EFFECTIVE_SAMPLES):
                return sim(run(y[:nt]))
        if variant in ("rule b", "rule c"):
            from simulation_rule_splits import rule_in_force

            with rule_in_force(variant[-1]):
                return sim(run(y[:nt]))
        if variant == "regression":
            return sim(run(y[:nt], correction="regression"))
        if variant == "crit. BIC":
            return sim(run(y[:nt], criterion="bic"))
        if variant == "both corr.":
            return sim(least_criterion([{}, {"correction": "regression"}]))
        if variant in ("p grid", "p grid T"):
            with transient_scored(variant == "p grid T"):
                # ARX AIC's lag (the first candidate), then its halvings
                return sim(least_criterion([{}], more=lambda model: [
                    {"past_lag": q}
                    for q in pipeline.halved_past_lags(model.info["past_lag"])[1:]]))
        if variant == "per output":
            return np.concatenate([sim(run(y[:nt, [i]]), [i]) for i in range(len(yc))])
        if variant == "H, G alt.":
            return sim(alternate_h_g(run(y[:nt]), y[:nt], u[:nt]))
        if variant.startswith("p = "):
            return sim(run(y[:nt], past_lag=int(variant[4:])))
        if variant.startswith("f = ") or variant == "lag BIC":
            fh = int(variant[4:]) if variant.startswith("f = ") else None

            def with_horizon(advanced, selection, settings):
                lag_criterion = "bic" if variant == "lag BIC" else settings.criterion
                return cva(advanced.y, selection.w, past_lag=settings.past_lag,
                           max_order=settings.max_order, max_past_lag=settings.max_past_lag,
                           correction=settings.correction, lag_criterion=lag_criterion,
                           feedthrough=selection.feedthrough, future_horizon=fh)

            with replaced(ident, "canonical_variates", with_horizon):
                return sim(run(y[:nt]))
        if variant in ("CVA's G", "ridge G"):
            def cva_g(out, advanced, selection, cva_est):
                est = dataclasses.replace(out.estimate, G=cva_est.G, A=cva_est.A)
                return dataclasses.replace(out, estimate=est)

            change = cva_g if variant == "CVA's G" else ridge_gain
            with refit_replaced(after_refit(ident, change)):
                return sim(run(y[:nt]))
        if variant == "hold-out 0":
            from identification._output_error import zero_state_simulation

            def zero_state_cost(phi, h, g, a, y_h, w_h, weights):
                resid = y_h - zero_state_simulation(phi, g, h, a, w_h)
                return float(np.sum((resid * weights) ** 2))

            with replaced(pipeline, "holdout_cost", zero_state_cost):
                return sim(run(y[:nt]))
        if variant == "OE order":
            with replaced(pipeline, "_simulation_order", order_as_delivered):
                return sim(run(y[:nt]))
        if variant == "restarts 2":
            with replaced(pipeline, "zero_state_simulation", restarted_simulation(2)):
                return sim(run(y[:nt]))
        if variant == "transient":
            with transient_scored():
                return sim(run(y[:nt]))
        if variant == "AICc":
            def aicc(err, n_par, criterion="aic", startup=None):
                tau = 1.0 if startup is not None else pipeline.autocorrelation_time(err)
                n_e = err.size / tau
                if n_e <= n_par + 1:
                    return math.inf
                cov = err.T @ err / err.shape[0]
                if startup is not None:  # the fresh-record form (one output)
                    cov = cov + startup / err.shape[0]
                sign, ld = np.linalg.slogdet(cov)
                return (err.shape[0] * ld + 2.0 * tau * n_par * n_e / (n_e - n_par - 1)
                        if sign > 0 else math.inf)

            with replaced(pipeline, "simulation_criterion", aicc):
                return sim(run(y[:nt]))
        if variant in ("always OE G", "before"):
            def no_test(*args, **kw):
                return {"kept": "output_error", "holdout_samples": 0}

            tau_before = (lambda e: 1.0) if variant == "before" else pipeline.autocorrelation_time
            with replaced(pipeline, "_gain_holdout", no_test), \
                    replaced(pipeline, "autocorrelation_time", tau_before):
                return sim(run(y[:nt]))
        if variant == "x0 = 0":
            fit_oe = pipeline.fit_output_error

            def without_x0(*args, **kw):
                # the refit hands over its regressors and their factors, which have the x0
                # columns: without x0 the fit builds its own (until 2026-12-25 it used the
                # ones handed over, so this row measured what "today" does)
                return fit_oe(*args, **{**kw, "initial_state": False, "regressors": None,
                                        "factors": None})

            with replaced(pipeline, "fit_output_error", without_x0):
                return sim(run(y[:nt]))
        tau = {"tau = 1": lambda e: 1.0,
               "BIC": lambda e: 0.5 * math.log(e.shape[0])}.get(variant)
        if tau is not None:
            with replaced(pipeline, "autocorrelation_time", tau):
                return sim(run(y[:nt]))
        return sim(run(y[:nt]))

    args = parse_args()
    variants = ["today", "before", "always OE G", "tau = 1", "BIC", "per output", "H, G alt.",
                "f = 10", "f = 20", "f = 30", "p = 5", "p = 20", "CVA's G", "x0 = 0", "ridge G",
                "hold-out 0", "AICc", "OE order", "restarts 2", "transient", "regression",
                "both corr.", "lag BIC", "p grid", "p grid T", "crit. BIC",
                "t1+regr.", "t1+p grid T", "effective", "rule b", "rule c"]
    if args.variants:
        unknown = sorted(set(args.variants.split(",")) - set(variants))
        if unknown:
            sys.exit(f"--variants: unknown {unknown}; expected some of {variants}")
        variants = [v for v in variants if v in args.variants.split(",")]
    if args.single_output:
        variants = [v for v in variants if v != "per output"]

        def scored(name: str, variant: str, y_train: np.ndarray | None = None) -> np.ndarray:
            # each output identified alone; y_train (a replicate) has all the set's outputs
            return np.concatenate([
                fits(name, variant, None if y_train is None else y_train[:, [i]], [i])
                for i in range(len(bench.SETS[name][1]))])
    else:
        scored = fits
    if args.replicates:
        return on_replicates(scored, variants, list(PEERS), args)
    peer_table = one_output_peers(list(PEERS)) if args.single_output else {
        name: [v for v, _ in peers] for name, peers in PEERS.items()}
    lines = [f"{'variant':11s} " + " | ".join(PEERS) + "   at/above peer (of 18), seconds"]
    lines.append(f"{'peer':11s} " + " | ".join(
        " ".join(f"{v:6.1f}" for v in peers) for peers in peer_table.values()))
    print("\n".join(lines), flush=True)
    for variant in variants:
        t0 = time.perf_counter()
        cells, hits = [], 0
        for name, peers in peer_table.items():
            try:
                got = scored(name, variant)
            except Exception as exc:  # a variant may not apply to a set (a past lag too long)
                cells.append(f"{type(exc).__name__}")
                continue
            ok = [g >= round(p, 1) - 1e-9 for g, p in zip(np.round(got, 1), peers)]
            hits += sum(ok)
            cells.append(" ".join(f"{g:6.1f}{'*' if o else ' '}" if abs(g) < 1e4 else
                                  f"{g:6.0e}{'*' if o else ' '}" for g, o in zip(got, ok)))
        lines.append(f"{variant:11s} " + " | ".join(cells)
                     + f"   {hits:2d}  {time.perf_counter() - t0:5.1f} s")
        print(lines[-1], flush=True)
    flag = " --single-output" if args.single_output else ""
    bench.write_figures(_out_path(args.single_output, replicates=False),
                        [f"python benchmarks/simulation_structure_probe.py{flag}", *lines],
                        complete=not args.variants)
    return 0


def _out_path(single_output: bool, replicates: bool) -> Path:
    stem = Path(__file__).stem + (".single_output" if single_output else "")
    return Path(__file__).with_name(stem + (".replicates" if replicates else "") + ".out.txt")


def one_output_peers(names: list[str]) -> dict[str, list[float]]:
    """Per set, each output's better peer when identified alone: the best zero-state fit of
    the peer runs of ``simulation_fit_single_output.methods`` (SIPPY both ways, n4sid)."""
    import simulation_fit_single_output as single

    table = {}
    for name in names:
        best = []
        for i in range(len(bench.SETS[name][1])):
            figures = []
            for label, fit in single.methods(name, i).items():
                if label in single.PEERS:
                    with contextlib.suppress(Exception):  # n4sid's time-out on steamgen
                        figures.append(float(np.atleast_1d(fit()["sim"])[0]))
            best.append(max(figures) if figures else math.nan)
        table[name] = best
    return table


def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", default="", help="comma-separated subset (default: all)")
    ap.add_argument("--replicates", type=int, default=0,
                    help="score each variant on this many sieve-bootstrap identification "
                         "records per set instead of the recorded one")
    ap.add_argument("--single-output", action="store_true",
                    help="each output of each set identified alone (the 18 one-output "
                         "problems), against the peers identified on the same")
    ap.add_argument("--seed", type=int, default=2026)
    return ap.parse_args()


def on_replicates(fits, variants: list[str], names: list[str], args) -> int:
    """Each variant on ``args.replicates`` sieve replicates per set, against the peers on the same.

    The replicates and the peers' fits on them are those of
    ``benchmarks/simulation_fit_reidentification.py`` (SIPPY CVA with one thread, n4sid but
    on steamgen); printed per variant: the median over replicates of enginebench's fit per
    output, and the count of outputs at or above the better peer (median and mean over the
    replicates; replicate ``r`` of every set is one draw).  With ``--single-output`` every
    output of a replicate is identified alone, by enginebench and by the peers.
    """
    import simulation_fit_reidentification as reid

    rng = np.random.default_rng(args.seed)
    records, peer_fits = {}, {}
    for name in names:
        u, y, nt = bench.load(name)
        sieve = reid.fit_sieve(y[:nt], u[:nt])
        records[name] = reid.replicate_records(sieve, y[:nt], u[:nt], args.replicates, rng)
        peer_fits[name] = (_one_output_peer_fits(name, records[name]) if args.single_output
                           else _peer_fits(name, records[name], None))
    flag = " --single-output" if args.single_output else ""
    lines = [f"python benchmarks/simulation_structure_probe.py{flag} --replicates "
             f"{args.replicates} (seed {args.seed}): median fit per output over the replicates; "
             "count of 18 at or above the better peer of the same replicate (median, mean)",
             f"{'variant':11s} " + " | ".join(names)]
    print(*lines, sep="\n", flush=True)
    first_count = None
    for variant in variants:
        t0 = time.perf_counter()
        cells, count = [], 0
        for name in names:
            ours = np.full_like(next(iter(peer_fits[name].values())), np.nan)
            for i, rec in enumerate(records[name]):
                with contextlib.suppress(Exception):  # a failed fit counts as a miss
                    ours[i] = fits(name, variant, rec)
            passed = reid.at_or_above_the_others({"ours": ours, **peer_fits[name]}, "ours")
            count = count + passed.sum(axis=1)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # a variant failing every time
                cells.append(" ".join(f"{v:6.1f}" for v in np.nanmedian(ours, axis=0)))
        lines.append(f"{variant:11s} " + " | ".join(cells) + f"   {np.median(count):4.1f} "
                     f"{np.mean(count):5.2f}  {time.perf_counter() - t0:5.0f} s")
        print(lines[-1], flush=True)
        if first_count is None:
            first_count = count
        else:
            lines.append(paired_counts(count, first_count, variants[0]))
            print(lines[-1], flush=True)
    bench.write_figures(_out_path(args.single_output, replicates=True), lines,
                        complete=not args.variants)
    return 0


def paired_counts(count: np.ndarray, base: np.ndarray, base_name: str) -> str:
    """A variant's per-replicate counts against the first variant's on the same replicates.

    The counts of one replicate are paired (the same records and peer fits), so their
    difference is the variant's gain on that draw: how often it is ahead, level or behind,
    and the spread of the differences, against which a difference on the recorded data can
    be read.
    """
    d = np.asarray(count, dtype=float) - np.asarray(base, dtype=float)
    return (f"{'':11s} paired with {base_name!r}: ahead on {int(np.sum(d > 0))}, level on "
            f"{int(np.sum(d == 0))}, behind on {int(np.sum(d < 0))} of {d.size} replicates; "
            f"difference mean {d.mean():+.2f} (s.d. {d.std(ddof=1) if d.size > 1 else 0.0:.2f}), "
            f"range {d.min():+.0f} to {d.max():+.0f}")


def _peer_fits(name: str, records: np.ndarray, outputs: list[int] | None) -> dict:
    """Zero-state fits ``(R, p)`` of ``simulation_fit_reidentification.peer_methods`` (SIPPY
    with one thread; n4sid but on steamgen) on the replicate records."""
    import shutil

    import simulation_fit_reidentification as reid

    peers = reid.peer_methods(name, shutil.which("octave") is not None, outputs)
    return {k: reid._fits(fn, records, records.shape[2])[0]["sim"] for k, fn in peers.items()}


def _one_output_peer_fits(name: str, records: np.ndarray) -> dict:
    """:func:`_peer_fits` of each output alone, side by side as the set's columns."""
    per_output = [_peer_fits(name, records[:, :, [i]], [i]) for i in range(records.shape[2])]
    return {k: np.concatenate([p[k] for p in per_output], axis=1) for k in per_output[0]}


if __name__ == "__main__":
    sys.exit(main())
