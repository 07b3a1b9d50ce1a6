"""The simulation focus's candidate rules on many splits of the real DaISy records (#13).

Issue #13's figures come from one split of each record (the first two thirds identify, the last
third validates).  Two rules for the focus's criterion have been measured there and on sieve
bootstrap replicates, and the two measures disagree:

* (a) today, :func:`identification._pipeline.simulation_rule`: the effective-samples form for
  several outputs, the fresh-record form with the past-lag search for one;
* (b) the fresh-record form with the past-lag search for every number of outputs;
* (c) the fresh-record form for every number of outputs, the past-lag search for one output
  only (ARX AIC's lag for several: (b) without the cost of the search).

With ``--single-output`` each output of each set is identified alone (the 18 one-output problems
of ``simulation_fit_single_output.py``, peers identified on the same), where (a), (b) and (c)
coincide, against the one-output rules before it:

* (e) the effective-samples form without the past-lag search (the one-output rule before
  2026-12-17, and today's multi-output rule);
* (f) the fresh-record form without the search.

On the recorded split (a) puts 16 of 18 outputs at or above the better peer and (b) 10; on 30
replicates (b) is ahead by 1.70 outputs a replicate (``simulation_structure_probe.py
--replicates``: "today" against "t1+p grid T").  This script measures all three on real data away
from that one split: each record is identified on its first fraction f (f = 0.50, 0.55, 0.60,
0.64, 2/3, 0.70) and validated on its last 30 %, and identified on its last fraction f and
validated on its first 30 % (a model of a time-invariant plant may be validated on earlier
data); training and validation never overlap.  The benchmark's own split is printed too, apart.

Per split: the better of SIPPY CVA (one BLAS thread and the default pool) and SLICOT n4sid
(through Octave; not on steamgen, where it does not finish), as ``bench_simulation_fit.py``
runs them, and how many outputs each rule puts at or above it (to 0.1, as printed); then those
counts per split with the sets together; then, per set and in all, the outputs counted, and for (b) and (c) against (a): the splits on which it
counts more, as many, or fewer, the two-sided sign-test p of those
(``scipy.stats.binomtest``), and the outputs on which its own fit is above (a)'s, level, or
below.  The splits of one record share data, so they are
not independent draws: the p-value is a guide, not a test of the rule.

A rule the identification refuses on a split (too few samples once the delays are removed) scores
NaN there, never at or above the peer; a split where no peer identifies is left out.

Run:  python benchmarks/simulation_rule_splits.py [--sets dryer2,steamgen] [--single-output]
      (needs ../shared/data/daisy, sippy_unipi and octave; ~8 min on 2 cores, ~15 with
      --single-output; writes benchmarks/simulation_rule_splits[.single_output].out.txt on a run
      of every set)
"""

from __future__ import annotations

import argparse
import contextlib
import math
import shutil
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

#: Fractions of the record that identify, from its start and from its end.
FRACTIONS = (0.50, 0.55, 0.60, 0.64, 2.0 / 3.0, 0.70)
#: The rules measured (the module docstring's): on the sets, and on their one-output problems.
RULES = ("a", "b", "c")
ONE_OUTPUT_RULES = ("a", "e", "f")
#: Share of the record that validates: its last (first) part for a split from the start (end).
VALIDATE = 0.30


@dataclass(frozen=True)
class Split:
    """Sample ranges of one identification / validation split of a record."""

    label: str
    train: slice
    valid: slice


def splits(n_samples: int) -> list[Split]:
    """The splits of a record of ``n_samples``: from its start, then from its end.

    The validation part never overlaps the identification part (every fraction is at most
    ``1 - VALIDATE``).
    """
    n_valid = int(VALIDATE * n_samples)
    out = []
    for f in FRACTIONS:
        out.append(Split(f"first {f:.2f}", slice(0, int(f * n_samples)),
                         slice(n_samples - n_valid, n_samples)))
    for f in FRACTIONS:
        out.append(Split(f"last {f:.2f}", slice(n_samples - int(f * n_samples), n_samples),
                         slice(0, n_valid)))
    return out


def benchmark_split(n_samples: int) -> Split:
    """``bench_simulation_fit.py``'s split: the first two thirds identify, the rest validates."""
    nt = 2 * n_samples // 3
    return Split("benchmark", slice(0, nt), slice(nt, n_samples))


def at_or_above(fit: np.ndarray, peer: np.ndarray) -> int:
    """Outputs whose ``fit`` is at or above ``peer``, both rounded to 0.1 as printed."""
    return int(np.sum(np.round(fit, 1) >= np.round(peer, 1)))


def paired_summary(count_a: np.ndarray, count_b: np.ndarray, fit_a: np.ndarray,
                   fit_b: np.ndarray, rule: str = "b", unit: str = "splits") -> str:
    """Rule ``rule`` against (a): splits on which it counts more / as many / fewer, their
    sign-test p, and outputs on which its fit is above / level / below (to 0.1).

    ``count_a``, ``count_b``: (S,) outputs at or above the better peer per split of (a) and of
    ``rule``; ``fit_a``, ``fit_b``: (K,) every output's fit of every split, side by side;
    ``unit`` names what a count belongs to.
    """
    from scipy.stats import binomtest

    d = np.asarray(count_b) - np.asarray(count_a)
    ahead, behind = int(np.sum(d > 0)), int(np.sum(d < 0))
    p = binomtest(ahead, ahead + behind).pvalue if ahead + behind else 1.0
    e = np.round(fit_b, 1) - np.round(fit_a, 1)
    return (f"({rule}) counts more on {ahead}, as many on {int(np.sum(d == 0))}, fewer on "
            f"{behind} of {d.size} {unit} (sign test p {p:.2f}); its fit is above (a)'s on "
            f"{int(np.sum(e > 0))}, level on {int(np.sum(e == 0))}, below on "
            f"{int(np.sum(e < 0))} outputs")


@contextlib.contextmanager
def rule_in_force(rule: str):
    """Inside the block ``identify`` runs under rule ``rule`` ("a", "b", "c", "e" or "f", the
    module docstring's)."""
    import identification._identify as ident
    import identification._pipeline as pipeline
    from simulation_structure_probe import replaced

    from identification._pipeline import EFFECTIVE_SAMPLES, FRESH_RECORD

    known = RULES + ONE_OUTPUT_RULES[1:]
    if rule not in known:
        raise ValueError(f"rule must be one of {known}; got {rule!r}")
    with contextlib.ExitStack() as stack:
        if rule in ("b", "c", "f"):
            stack.enter_context(replaced(ident, "simulation_rule", lambda n: FRESH_RECORD))
        if rule == "e":
            stack.enter_context(replaced(ident, "simulation_rule", lambda n: EFFECTIVE_SAMPLES))
        if rule == "f":
            stack.enter_context(replaced(pipeline, "halved_past_lags", lambda lag: (int(lag),)))
        if rule == "c":
            # the search only with one output: several outputs keep ARX AIC's lag
            search = pipeline.search_past_lag

            def one_output_search(res, orders, advanced, *args, **kwargs):
                if advanced.y.shape[1] == 1:
                    return search(res, orders, advanced, *args, **kwargs)
                with replaced(pipeline, "halved_past_lags", lambda lag: (int(lag),)):
                    return search(res, orders, advanced, *args, **kwargs)

            stack.enter_context(replaced(ident, "search_past_lag", one_output_search))
        yield


def main() -> int:
    import bench_simulation_fit as bench

    from identification import DataError, IdentificationError, fit_percent, identify
    from identification._output_error import zero_state_simulation

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", default=",".join(bench.SETS))
    ap.add_argument("--single-output", action="store_true",
                    help="each output of each set identified alone, rules a, e and f")
    args = ap.parse_args()
    names = bench.chosen_sets(args.sets)
    rules = ONE_OUTPUT_RULES if args.single_output else RULES
    missing = bench.missing_for_peers()
    if missing:
        print(f"{missing}; nothing to do")
        return 0
    octave = shutil.which("octave") is not None
    if not octave:
        print("octave is not installed (apt-get install octave octave-control); n4sid skipped")

    failures: list[str] = []  # written after the tables: what failed where

    def ours(label: str, u, y, s: Split, rule: str) -> np.ndarray:
        """Validation fits; NaN (never at or above a peer) where the identification refuses
        the data (e.g. too few samples once the delays are removed)."""
        with warnings.catch_warnings(), rule_in_force(rule):
            warnings.simplefilter("ignore")
            try:
                res = identify(y[s.train], u[s.train],
                               output_names=[f"y{i + 1}" for i in range(y.shape[1])],
                               input_names=[f"u{i + 1}" for i in range(u.shape[1])],
                               basis="linear", delays="auto", focus="simulation")
            except (DataError, IdentificationError) as exc:
                failures.append(f"{label} {s.label} rule {rule}: {type(exc).__name__}: {exc}")
                print(f"  {failures[-1]}", flush=True)
                return np.full(y.shape[1], np.nan)
        return np.atleast_1d(fit_percent(y[s.valid], res.model.predict(
            y[s.valid], u[s.valid], horizon=math.inf)))

    def better_peer(name: str, label: str, u, y, s: Split) -> np.ndarray | None:
        um, ym = u[s.train].mean(axis=0), y[s.train].mean(axis=0)
        ui, yi = u[s.train] - um, y[s.train] - ym
        fits = []
        models = [lambda: bench.sippy_model(ui, yi, 1), lambda: bench.sippy_model(ui, yi)]
        if octave and name != "steamgen":
            models.append(lambda: bench.n4sid_model(ui, yi))
        for model in models:
            try:
                (a, b, c, d), _ = model()
            except Exception as exc:  # a peer that fails on a split is left out there
                failures.append(f"{label} {s.label}: a peer failed ({type(exc).__name__}: "
                                f"{exc}); left out there")
                print(f"  {failures[-1]}", flush=True)
                continue
            sim = zero_state_simulation(a, b, c, d, u[s.valid] - um)
            fits.append(np.atleast_1d(fit_percent(y[s.valid] - ym, sim)))
        return np.max(fits, axis=0) if fits else None

    def fmt(v: np.ndarray) -> str:
        return " ".join(f"{x:7.1f}" if not abs(x) >= 1e4 else f"{x:7.0e}" for x in v)

    lines = [f"identify on the first (last) fraction, validate on the last (first) "
             f"{VALIDATE:.0%}; simulation fit % per output from a zero state; "
             + " / ".join(rules) + ": outputs at or above the better peer"
             + (" (each output identified alone)" if args.single_output else "")]
    bench_lines = ["", "the benchmark's split (first two thirds / last third), for reference"]
    totals: dict[str, list] = {}
    for name in names:
        data = bench._recorded(name)
        uc, yc = bench.SETS[name]
        u = data[:, uc]
        rows = totals.setdefault(name, [])
        problems = ([(f"{name} y{i + 1}", data[:, [c]]) for i, c in enumerate(yc)]
                    if args.single_output else [(name, data[:, yc])])
        for label, y in problems:
            for s in [*splits(u.shape[0]), benchmark_split(u.shape[0])]:
                peer = better_peer(name, label, u, y, s)
                if peer is None:
                    lines.append(f"{label:16s} {s.label:10s} no peer identified: left out")
                    print(lines[-1], flush=True)
                    continue
                fits = {rule: ours(label, u, y, s, rule) for rule in rules}
                counts = {rule: at_or_above(f, peer) for rule, f in fits.items()}
                line = (f"{label:16s} {s.label:10s} peer {fmt(peer)} | "
                        + " | ".join(f"({rule}) {fmt(f)}" for rule, f in fits.items()) + " | "
                        + ", ".join(f"{rule} {c}" for rule, c in counts.items())
                        + f" of {y.shape[1]}")
                (bench_lines if s.label == "benchmark" else lines).append(line)
                rows.append((s.label, counts, fits))
                print(line, flush=True)
    lines += bench_lines + ["", "per split, the sets together (outputs at or above the better peer)"]
    # every split label in order of appearance (a split left out on one problem may be scored on
    # another)
    labels = [*dict.fromkeys(r[0] for rows in totals.values() for r in rows)]
    for label in labels:
        same = [r for rows in totals.values() for r in rows if r[0] == label]
        n_out = sum(r[2]["a"].size for r in same)
        lines.append(f"{label:14s} " + ", ".join(f"({rule}) {sum(r[1][rule] for r in same):3d}"
                                                  for rule in rules) + f" of {n_out}")
        print(lines[-1], flush=True)
    lines += ["", "over the splits (the benchmark's apart)"]
    # (counts, fits) of the splits but the benchmark's, per set
    scored = {name: [r[1:] for r in rows if r[0] != "benchmark"]
              for name, rows in totals.items()}
    every = [r for rows in scored.values() for r in rows]
    for name, rows in [*scored.items(), ("all", every)]:
        count = {rule: np.array([r[0][rule] for r in rows]) for rule in rules}
        fit = {rule: np.concatenate([r[1][rule] for r in rows]) for rule in rules}
        lines.append(f"{name:14s} at or above the better peer: "
                     + ", ".join(f"({rule}) {count[rule].sum()}" for rule in rules)
                     + f" of {fit['a'].size}")
        for rule in rules[1:]:
            lines.append(f"{'':14s} " + paired_summary(
                count["a"], count[rule], fit["a"], fit[rule], rule,
                unit="output splits" if args.single_output else "splits"))
        print("\n".join(lines[-len(rules):]), flush=True)
    if failures:
        lines += ["", "failures (a rule: NaN there, the identification refused the split; a peer: "
                  "left out there)", *failures]
        print("\n".join(lines[-len(failures) - 1:]), flush=True)
    command = "python benchmarks/simulation_rule_splits.py"
    out = Path(__file__).with_suffix(".out.txt")
    if args.single_output:
        command += " --single-output"
        out = out.with_name(f"{Path(__file__).stem}.single_output.out.txt")
    bench.write_figures(out, [command, *lines],
                        complete=args.sets == ap.get_default("sets"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
