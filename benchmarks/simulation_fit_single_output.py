"""Each DaISy output alone: one-output simulation fit against SLICOT n4sid and SIPPY CVA (#13).

Run:  python benchmarks/simulation_fit_single_output.py [--sets dryer2,powerplant]
      (needs ../shared/data/daisy, SIPPY and Octave's control; ~3 minutes;
      output: benchmarks/simulation_fit_single_output.out.txt)

#13's table has records of one, two and three outputs; the shared DaISy sets have two to six.
This script poses the 18 one-output (MISO) problems that the shared sets hold: every input,
one output, the split, fit % and peers of ``benchmarks/bench_simulation_fit.py`` (SIPPY CVA
with one BLAS thread and with the default pool, n4sid through Octave, each simulated from a
zero state and also from the fitted initial state).  Per problem: enginebench with
``focus="simulation"`` and ``focus="prediction"``, each peer, and the better peer; then, for
every method, the count of problems where it is at or above the better of the others, from a
zero state and with x0 fitted, among enginebench's simulation focus, SIPPY with one thread and
n4sid (``simulation_fit_reidentification.at_or_above_the_others``, as that script counts), and
enginebench's count against the better of every peer run (#13's bar, the ``*``).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_simulation_fit as bench  # noqa: E402
from simulation_fit_reidentification import at_or_above_the_others  # noqa: E402

OUT = Path(__file__).with_suffix(".out.txt")


def methods(name: str, output: int) -> dict:
    """Label -> a call returning the fit dict of that method on ``output`` of ``name`` alone.

    The peers' labels are :data:`PEERS` (those installed here); the structure probe's
    ``--single-output`` takes its peers from here too.
    """
    one = [output]
    methods = {
        "enginebench simulation": lambda: bench.enginebench_fit(name, "simulation", outputs=one),
        "enginebench prediction": lambda: bench.enginebench_fit(name, "prediction", outputs=one),
        "SIPPY CVA, 1 thread": lambda: bench.sippy_fit(name, threads=1, outputs=one),
    }
    if (os.cpu_count() or 1) > 1:
        methods["SIPPY CVA"] = lambda: bench.sippy_fit(name, outputs=one)
    if shutil.which("octave"):
        methods["SLICOT n4sid"] = lambda: bench.n4sid_fit(name, outputs=one)
    return methods


PEERS = ("SIPPY CVA, 1 thread", "SIPPY CVA", "SLICOT n4sid")
#: compared each against the other two (SIPPY's default-pool run is a second draw of SIPPY)
COUNTED = ("enginebench simulation", "SIPPY CVA, 1 thread", "SLICOT n4sid")


def _cell(r: dict | None) -> str:
    if r is None:
        return f"{'failed':>22}"
    sim, x0 = float(np.atleast_1d(r["sim"])[0]), float(np.atleast_1d(r["sim_x0"])[0])
    fmt = (lambda v: f"{v:6.1f}" if abs(v) < 1e4 else f"{v:6.0e}")
    return f"{fmt(sim)} / {fmt(x0)} (n = {r['order']:2d})"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", default=",".join(bench.SETS))
    args = ap.parse_args()
    missing = bench.missing_for_peers()
    if missing:
        print(f"{missing}; nothing to do")
        return 0
    names = bench.chosen_sets(args.sets)
    if not shutil.which("octave"):
        print("octave is not installed (apt-get install octave octave-control); n4sid skipped")
    t_start = time.perf_counter()
    lines = ["python benchmarks/simulation_fit_single_output.py",
             "each output alone (every input); fit % on the validation third: zero state / x0 "
             "fitted (order); * at or above the better peer (zero state, to 0.1)"]
    print(*lines, sep="\n", flush=True)
    fits: dict[str, dict[str, list[float]]] = {"sim": {}, "sim_x0": {}}
    failures, stars = [], {"enginebench simulation": 0, "enginebench prediction": 0}
    n_problems = 0
    for name in names:
        for output in range(len(bench.SETS[name][1])):
            got: dict[str, dict | None] = {}
            for label, fit in methods(name, output).items():
                try:
                    got[label] = fit()
                except Exception as exc:  # the table says which method failed where
                    got[label] = None
                    failures.append(f"{name} y{output + 1} {label}: {type(exc).__name__}: {exc}")
            for key in fits:
                for label in (c for c in COUNTED if c in got):   # n4sid absent without Octave
                    r = got[label]
                    value = math.nan if r is None else float(np.atleast_1d(r[key])[0])
                    fits[key].setdefault(label, []).append(value)
            peer = [float(np.atleast_1d(r["sim"])[0]) for k, r in got.items()
                    if k in PEERS and r is not None]
            best = round(max(peer), 1) if peer else math.nan
            mark = {k: r is not None and bool(peer)
                    and round(float(np.atleast_1d(r["sim"])[0]), 1) >= best
                    for k, r in got.items() if k.startswith("enginebench")}
            n_problems += 1
            for k in stars:
                stars[k] += bool(mark.get(k))
            cells = [f"{k.replace('enginebench ', 'eb ')}: {_cell(r)}"
                     f"{'*' if mark.get(k) else ' '}" for k, r in got.items()]
            lines.append(f"{name:<14} y{output + 1}  " + " | ".join(cells)
                         + f" | better peer {best:6.1f}")
            print(lines[-1], flush=True)
    for k, hits in stars.items():
        lines.append(f"zero state: {k:<24} at or above the better of every peer run on "
                     f"{hits:2d} of {n_problems} problems")
        print(lines[-1])
    for key, how in (("sim", "zero state"), ("sim_x0", "x0 fitted")):
        table = {k: np.asarray(v, dtype=float)[None, :] for k, v in fits[key].items()}
        for label in table:
            hits = at_or_above_the_others(table, label)
            lines.append(f"{how}: {label:<24} at or above the better of the others on "
                         f"{int(hits.sum()):2d} of {hits.size} problems")
            print(lines[-1])
    lines += [f"failed: {f}" for f in failures]
    lines.append(f"({time.perf_counter() - t_start:.0f} s)")
    print(*lines[-1 - len(failures):], sep="\n")
    bench.write_figures(OUT, lines, complete=args.sets == ",".join(bench.SETS)
                        and shutil.which("octave") is not None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
