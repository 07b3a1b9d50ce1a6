"""How much the DaISy simulation fits move with the identification record's noise (#13).

Run:  python benchmarks/simulation_fit_reidentification.py [--sets powerplant] [--reps 100]
      [--sieve-criterion bic]   (about 6 minutes)

``benchmarks/simulation_fit_uncertainty.py`` asks what the *validation* third resolves, the
models held fixed.  This asks the other half: each method's model is itself a statistic of
one identification record, so its validation fit would differ on another record of the same
plant.  Replicate identification records come from the sieve bootstrap (Buehlmann 1997;
Kreiss 1992): a long ARX fitted by least squares to the identification two thirds,

    y(t) = c + sum_{j=1..k} A_j y(t - j) + sum_{j=0..k} B_j u(t - j) + e(t),

its lag ``k`` by AIC (``N ln det S + 2 M``) among the lags whose AR part is stable; each
replicate keeps the recorded inputs and the first ``k`` recorded outputs, and runs the ARX
on residual rows drawn with replacement (centred; rows, so the outputs' noise correlation is
kept).  The sieve is neither method's model class (a state-space model of order ``k p``
with a full noise model), and its lag grows with the record, as the bootstrap's consistency
needs.

On each replicate the three methods identify as ``benchmarks/bench_simulation_fit.py`` does
(enginebench ``focus="simulation"``; SIPPY CVA with one BLAS thread, so that its AIC order
does not depend on the thread pool; SLICOT n4sid through Octave, skipped on steamgen where it
does not finish in 180 s) and are scored on the *recorded* validation third, zero state, fit %
as there.  Printed per output: the recorded-record figures, each method's replicate median
and 10-90 % range, where the recorded figure lies in its own method's replicate distribution
(its percentile: a recorded figure near 100 is a lucky record for that method), and the share
of replicates in which enginebench is at or above the better peer of that replicate (to 0.1,
as the benchmark counts), and on each peer's row the share in which it is at or above that
peer alone.  Per set: the share in which every output passes.  Over all sets,
for each method in turn (enginebench first: #13's count), the distribution of the count of
outputs where it is at or above the better of the other two (replicate ``r`` of every set
together is one draw of the count: the sets are independent), with its count on the recorded
record -- so the reader sees how often "every output at or above the better of two others"
holds for any of the three; and the outputs where enginebench's replicate median is at or
above both peers' medians.

What the replicates cannot say: the sieve is linear and time-invariant, so each method's
replicate median measures it on an LTI plant with the ARX's dynamics, which the real plant
is only approximately (the sieve's own validation fit is printed as that reference).  The
spread of the figures is the part to read.

Each model is scored twice, as ``bench_simulation_fit.py`` scores it: from a zero state (#13's
figure; the per-output rows) and from the initial state fitted to the validation outputs
(MATLAB ``compare``'s default; its replicate median and share on the same rows, and its counts
in the summary).

Draws from ``numpy.random.default_rng(seed)`` (``--seed``, 2026), one stream per set in the
order of ``--sets``.  Writes ``benchmarks/simulation_fit_reidentification.out.txt`` on a full run.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import shutil
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

import bench_simulation_fit as bench  # noqa: E402

OUT = Path(__file__).with_suffix(".out.txt")
#: Largest sieve lag tried (fewer where the record leaves under 3 rows per coefficient).
MAX_SIEVE_LAG = 30


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Sieve:
    """A least-squares ARX of ``y`` on its past and ``u``'s present and past; immutable.

    Attributes
    ----------
    lag : int
        ``k``.
    ar : (k, p, p) ndarray
        ``A_1 .. A_k``.
    exo : (k + 1, p, m) ndarray
        ``B_0 .. B_k``.
    constant : (p,) ndarray
    residuals : (N - k, p) ndarray
        ``e(t)``, ``t = k .. N - 1``.
    aic : dict of int to float
        ``N_e ln det S + 2 M`` per lag tried (``N_e = N - k``); ``inf`` for an unstable AR part.
    """

    lag: int
    ar: np.ndarray
    exo: np.ndarray
    constant: np.ndarray
    residuals: np.ndarray
    aic: dict


def lagged_design(y: np.ndarray, u: np.ndarray, lag: int) -> np.ndarray:
    """Regressors ``[y(t-1) .. y(t-k), u(t) .. u(t-k), 1]`` for ``t = k .. N - 1``.

    Parameters
    ----------
    y : (N, p) ndarray
    u : (N, m) ndarray
    lag : int
        ``k >= 1``.

    Returns
    -------
    (N - k, k p + (k + 1) m + 1) ndarray
    """
    n = y.shape[0]
    cols = [y[lag - j: n - j] for j in range(1, lag + 1)]
    cols += [u[lag - j: n - j] for j in range(lag + 1)]
    return np.hstack(cols + [np.ones((n - lag, 1))])


def companion_radius(ar: np.ndarray) -> float:
    """Spectral radius of the AR part ``y(t) = sum_j A_j y(t - j)``.

    Parameters
    ----------
    ar : (k, p, p) ndarray

    Returns
    -------
    float
    """
    k, p, _ = ar.shape
    comp = np.zeros((k * p, k * p))
    comp[:p] = np.hstack(list(ar))
    comp[p:, :-p] = np.eye((k - 1) * p)
    return float(np.max(np.abs(np.linalg.eigvals(comp))))


def fit_sieve(y: np.ndarray, u: np.ndarray, max_lag: int = MAX_SIEVE_LAG,
              criterion: str = "aic") -> Sieve:
    """The ARX of least AIC (or BIC) among lags ``1 .. max_lag`` with a stable AR part.

    Parameters
    ----------
    y : (N, p) ndarray
    u : (N, m) ndarray
    max_lag : int
        Lowered until every lag leaves at least 3 rows per coefficient of one output's
        regression.
    criterion : {"aic", "bic"}
        ``N_e ln det S + c M`` with ``c = 2`` or ``ln N_e`` (stored in ``Sieve.aic``).

    Returns
    -------
    Sieve

    Raises
    ------
    ValueError
        No lag has a stable AR part, or the record is too short for lag 1.
    """
    y = np.asarray(y, dtype=float)
    u = np.asarray(u, dtype=float)
    n, p = y.shape
    m = u.shape[1]
    aic: dict[int, float] = {}
    best = None
    for k in range(1, max_lag + 1):
        width = k * p + (k + 1) * m + 1
        if n - k < 3 * width:
            break
        x = lagged_design(y, u, k)
        theta, *_ = np.linalg.lstsq(x, y[k:], rcond=None)
        resid = y[k:] - x @ theta
        ar = theta[: k * p].T.reshape(p, k, p).transpose(1, 0, 2)
        if companion_radius(ar) >= 1.0:
            aic[k] = math.inf
            continue
        sign, logdet = np.linalg.slogdet(resid.T @ resid / (n - k))
        penalty = 2.0 if criterion == "aic" else math.log(n - k)
        aic[k] = (n - k) * logdet + penalty * width * p if sign > 0 else math.inf
        if math.isfinite(aic[k]) and (best is None or aic[k] < aic[best[0]]):
            exo = theta[k * p: k * p + (k + 1) * m].T.reshape(p, k + 1, m).transpose(1, 0, 2)
            best = (k, ar, exo, theta[-1], resid)
    if best is None:
        raise ValueError(f"no sieve lag in 1..{max_lag} with a stable AR part fits a record of "
                         f"{n} samples")
    k, ar, exo, const, resid = best
    return Sieve(lag=k, ar=ar, exo=exo, constant=const, residuals=resid, aic=aic)


def sieve_outputs(sieve: Sieve, y_start: np.ndarray, u: np.ndarray,
                  noise: np.ndarray) -> np.ndarray:
    """Run the sieve ARX on ``u`` and ``noise`` from the first ``k`` outputs ``y_start``.

    Parameters
    ----------
    sieve : Sieve
    y_start : (k, p) ndarray
    u : (N, m) ndarray
    noise : (R, N - k, p) ndarray
        ``e(t)`` for ``t = k .. N - 1`` of ``R`` records.

    Returns
    -------
    (R, N, p) ndarray
        ``R`` output records; the first ``k`` samples are ``y_start``.

    Notes
    -----
    The recursion runs over time with the ``R`` records as one matrix (``N`` is at most the
    identification two thirds of a DaISy set, 6400 samples); the input part, the same in
    every record, is computed once for all ``t`` (a sum of ``k + 1`` shifted products).
    """
    k = sieve.lag
    n = u.shape[0]
    r, _, p = noise.shape
    forced = sieve.constant + sum(u[k - j: n - j] @ sieve.exo[j].T for j in range(k + 1))
    out = np.empty((r, n, p))
    out[:, :k] = y_start
    stacked = np.hstack(list(sieve.ar))          # (p, k p): [A_1 .. A_k]
    for t in range(k, n):
        past = out[:, t - k: t][:, ::-1]            # y(t-1) .. y(t-k)
        out[:, t] = past.reshape(r, k * p) @ stacked.T + forced[t - k] + noise[:, t - k]
    return out


def replicate_records(sieve: Sieve, y: np.ndarray, u: np.ndarray, reps: int,
                      rng: np.random.Generator) -> np.ndarray:
    """``reps`` sieve-bootstrap identification records of ``(y, u)``.

    Parameters
    ----------
    sieve : Sieve
        Fitted to ``(y, u)``.
    y : (N, p) ndarray
    u : (N, m) ndarray
    reps : int
    rng : numpy.random.Generator

    Returns
    -------
    (reps, N, p) ndarray
        Residual rows drawn with replacement from the centred residuals.
    """
    resid = sieve.residuals - sieve.residuals.mean(axis=0)
    draws = rng.integers(0, resid.shape[0], size=(reps, resid.shape[0]))
    return sieve_outputs(sieve, y[: sieve.lag], u, resid[draws])


def sieve_validation_fit(sieve: Sieve, y: np.ndarray, u: np.ndarray, n_train: int) -> np.ndarray:
    """Fit % of the sieve's noise-free simulation of the validation part.

    The simulation starts at the first identification sample from the recorded ``y`` there and
    runs on the whole record's inputs, so the validation part begins in the state the
    identification inputs left (the peers start there from a zero state instead).

    Returns
    -------
    (p,) ndarray
    """
    from identification import fit_percent

    zero = np.zeros((1, y.shape[0] - sieve.lag, y.shape[1]))
    sim = sieve_outputs(sieve, y[: sieve.lag], u, zero)[0]
    return np.atleast_1d(fit_percent(y[n_train:], sim[n_train:]))


def at_or_above_the_others(fits: dict, candidate: str) -> np.ndarray:
    """Where ``candidate``'s fit is at or above the best of the other methods', to 0.1.

    Parameters
    ----------
    fits : dict of str to (R, p) ndarray
        Fit % per method, NaN where a method failed.
    candidate : str

    Returns
    -------
    (R, p) bool ndarray
        False where the candidate failed; True where it did not and every other method did.
    """
    mine = np.round(fits[candidate], 1)
    others = [np.round(v, 1) for k, v in fits.items() if k != candidate]
    if not others:
        return ~np.isnan(mine)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # all-NaN columns: every other failed
        best = np.nanmax(np.stack(others), axis=0)
    return ~np.isnan(mine) & (np.isnan(best) | (mine >= best))


def _summary(v: np.ndarray) -> str:
    v = v[np.isfinite(v)]
    if not v.size:
        return f"{'-':>22}"
    q = np.percentile(v, [10, 50, 90])
    return f"{_num(q[1]):>7} [{_num(q[0]):>7}, {_num(q[2]):>7}]"


def _num(x: float) -> str:
    return f"{x:.1f}" if abs(x) < 1e4 else f"{x:.0e}"


def _percentile_of(value: float, sample: np.ndarray) -> float:
    sample = sample[np.isfinite(sample)]
    return 100.0 * float(np.mean(sample <= value)) if sample.size else math.nan


SCORES = {"sim": "zero state", "sim_x0": "x0 fitted"}


def _fits(fn, reps: np.ndarray, p: int) -> tuple[dict, int]:
    """``(R, p)`` fits of ``fn(y_train)`` per score of :data:`SCORES` (NaN where it raised).

    Returns the fits and the count of replicates on which ``fn`` raised.
    """
    out = {key: np.full((reps.shape[0], p), np.nan) for key in SCORES}
    failed = 0
    for i, rec in enumerate(reps):
        try:
            r = fn(rec)
        except Exception:  # a method that fails on a replicate: counted and printed
            failed += 1
            continue
        for key in SCORES:
            out[key][i] = np.atleast_1d(r[key])
    return out, failed


def peer_methods(name: str, octave: bool, outputs: list[int] | None = None) -> dict:
    """The peers re-identified on each replicate: label -> ``fit(y_train)`` dict.

    SIPPY CVA with one BLAS thread (its order is then deterministic); n4sid through Octave
    when ``octave``, not on steamgen (it does not finish there).  ``outputs`` as in
    ``bench_simulation_fit.load`` (the structure probe's one-output problems).
    """
    methods = {"SIPPY 1 thr": lambda rec: bench.sippy_fit(name, threads=1, y_train=rec,
                                                          outputs=outputs)}
    if octave and name != "steamgen":
        methods["n4sid"] = lambda rec: bench.n4sid_fit(name, rec, outputs=outputs)
    return methods


def _identify_all(methods: dict, reps: np.ndarray, p: int) -> tuple[dict, dict, dict]:
    """Every method on the recorded record and on every replicate, per score of :data:`SCORES`.

    Returns
    -------
    recorded : dict of score to dict of method to (1, p) ndarray
    replicates : dict of score to dict of method to (R, p) ndarray
        NaN where the method raised.
    failed : dict of method to int
        Replicates on which it raised.
    """
    recorded: dict = {key: {} for key in SCORES}
    replicates: dict = {key: {} for key in SCORES}
    failed = {}
    for k, fn in methods.items():
        r = fn(None)
        got, failed[k] = _fits(fn, reps, p)
        for key in SCORES:
            recorded[key][k] = np.atleast_1d(r[key])[None]
            replicates[key][k] = got[key]
    return recorded, replicates, failed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", default=",".join(bench.SETS))
    ap.add_argument("--reps", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--sieve-criterion", choices=("aic", "bic"), default="aic",
                    help="the sieve lag's criterion (bic: a shorter sieve, to see how much "
                         "the figures depend on it; the .out.txt is written for aic only)")
    args = ap.parse_args()
    missing = bench.missing_for_peers()
    if missing:
        print(f"{missing}; nothing to do")
        return 0
    octave = shutil.which("octave") is not None
    rng = np.random.default_rng(args.seed)
    lines = [f"python benchmarks/simulation_fit_reidentification.py   (sieve bootstrap, "
             f"lag by {args.sieve_criterion.upper()}, "
             f"{args.reps} replicate identification records per set, seed {args.seed})",
             "fit % on the recorded validation third; replicates: median [10 %, 90 %]; pct: the "
             "recorded figure's percentile among its own method's replicates",
             "set            output  method        recorded   replicates                pct"
             "    P(eb >= better peer)"]
    print(*lines, sep="\n", flush=True)
    tallies: dict[tuple[str, str], dict] = {}   # (score, method) -> counts
    median_wins = dict.fromkeys(SCORES, 0)
    t_all = time.perf_counter()
    for name in args.sets.split(","):
        u, y, nt = bench.load(name)
        sieve = fit_sieve(y[:nt], u[:nt], criterion=args.sieve_criterion)
        reps = replicate_records(sieve, y[:nt], u[:nt], args.reps, rng)
        t0 = time.perf_counter()
        methods = {"enginebench": lambda rec: bench.enginebench_fit(name, "simulation", rec),
                   **peer_methods(name, octave)}
        p = y.shape[1]
        rec_score, by_score, failed = _identify_all(methods, reps, p)
        for key in SCORES:
            fits = by_score[key]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)   # a method that always failed
                medians = {k: np.nanmedian(v, axis=0)[None] for k, v in fits.items()}
            median_wins[key] += int(at_or_above_the_others(medians, "enginebench").sum())
            for k in methods:
                tally = tallies.setdefault((key, k), {"outputs": 0, "replicates": 0,
                                                      "recorded": 0})
                tally["outputs"] += p
                tally["replicates"] = tally["replicates"] + at_or_above_the_others(fits,
                                                                                   k).sum(1)
                tally["recorded"] += int(at_or_above_the_others(rec_score[key], k).sum())
        fits = by_score["sim"]
        recorded = {k: v[0] for k, v in rec_score["sim"].items()}
        passed = at_or_above_the_others(fits, "enginebench")
        passed_x0 = at_or_above_the_others(by_score["sim_x0"], "enginebench")
        ref = np.array2string(sieve_validation_fit(sieve, y, u, nt), precision=1,
                              floatmode="fixed")
        fails = ", ".join(f"{k} {v}" for k, v in failed.items() if v) or "none"
        lines.append(f"{name}: sieve lag {sieve.lag}; the sieve's own validation fit {ref}; "
                     f"failed fits: {fails}; {time.perf_counter() - t0:.0f} s")
        print(lines[-1], flush=True)
        for j in range(p):
            for k in methods:
                col = fits[k][:, j]
                x0_median = _num(float(np.nanmedian(by_score["sim_x0"][k][:, j])))
                if k == "enginebench":
                    tail = (f"   {np.mean(passed[:, j]):.2f}   x0 fitted: median {x0_median:>6}, "
                            f"P {np.mean(passed_x0[:, j]):.2f}")
                else:   # enginebench against this peer alone, same replicates, to 0.1
                    duel = at_or_above_the_others({"eb": fits["enginebench"], k: fits[k]}, "eb")
                    tail = (f"   {'':4}   x0 fitted: median {x0_median:>6}; zero state: "
                            f"P(eb >= {k}) {np.mean(duel[:, j]):.2f}")
                lines.append(f"{name:<14} y{j + 1:<5} {k:<12} {_num(recorded[k][j]):>8}   "
                             f"{_summary(col)}   {_percentile_of(recorded[k][j], col):5.0f}"
                             + tail)
                print(lines[-1], flush=True)
        lines.append(f"{name}: every output at or above the better peer in "
                     f"{np.mean(passed.all(axis=1)):.2f} of the replicates "
                     f"({np.mean(passed_x0.all(axis=1)):.2f} with x0 fitted)")
        print(lines[-1], flush=True)
    first = len(lines)
    for key, how in SCORES.items():
        lines.append(f"{how}: each method at or above the better of the other two (one, on "
                     "steamgen), counted over its outputs; recorded record | replicates:")
        for (score, k), tally in tallies.items():
            if score != key:
                continue
            total, n_out = tally["replicates"], tally["outputs"]
            q = np.percentile(total, [10, 50, 90])
            lines.append(f"  {k:<12} of {n_out}: recorded {tally['recorded']:2d} | median "
                         f"{q[1]:.0f}, 10-90 % {q[0]:.0f}-{q[2]:.0f}, mean {total.mean():.1f}; "
                         f"all {n_out} in {np.mean(total == n_out):.2f}, >= {n_out - 2} in "
                         f"{np.mean(total >= n_out - 2):.2f}")
        lines.append(f"  outputs where enginebench's replicate median is at or above both "
                     f"peers' medians: {median_wins[key]} of "
                     f"{tallies[key, 'enginebench']['outputs']}")
    lines.append(f"({time.perf_counter() - t_all:.0f} s)")
    print(*lines[first:], sep="\n")
    bench.write_figures(OUT, lines, complete=(args.sets == ",".join(bench.SETS)
                                              and args.sieve_criterion == "aic"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
