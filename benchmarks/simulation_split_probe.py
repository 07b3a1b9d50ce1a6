"""How much the DaISy simulation-fit figures move with the identification split (#13).

Issue #13 compares enginebench's simulation fit with the better of SLICOT n4sid and SIPPY CVA
per output, on one split (the first two thirds identify).  This probe identifies on the first
64 %, 66.7 % and 69 % of each record and validates every fit on the same last 30 %, for
enginebench (``identify(basis="linear", delays="auto", focus="simulation")``) and SIPPY CVA
(``select_order_SIM(f=20, weights="CVA", method="AIC", orders=[1, 19])`` on the identification
data less its means): a gap that holds over the splits is the method's, one that changes sign
is the record's.  Then the models of the benchmark's own split (the first two thirds) are
validated from later starts (two thirds, 68, 70, 72 and 75 %), each simulation from a zero state
at its start: a figure that swings with the start is the start-up transient's, not the model's
fit.  Last, the same with the state order scored on four zero-state restarts of the
identification data (at 0, 1/4, 1/2 and 3/4 of it; the private ``_simulation_order`` replaced):
the order a model needs to simulate well from any start.  The validation rows also give
enginebench's fit from the initial state that fits the validation record
(``InnovationsModel.fit_initial_state``, ``predict --initial-state estimate``): what is left
once the start-up transient is taken out.

Run:  python benchmarks/simulation_split_probe.py [--sets steamgen,CD_player_arm,...]
      (needs ../shared/data/daisy and sippy_unipi; ~30 s; output:
      benchmarks/simulation_split_probe.out.txt, on a run of every set)
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

FRACTIONS = (0.64, 2.0 / 3.0, 0.69)
VALIDATE_FROM = 0.70
STARTS = (2.0 / 3.0, 0.68, 0.70, 0.72, 0.75)


RESTARTS = 4


def restart_order(orders, advanced, selection, criterion="aic", rule=None):
    """The stable CVA estimate whose zero-state simulations from ``RESTARTS`` starts fit best.

    ``N ln det S + 2 tau n (p + m)`` with ``S`` the covariance of the errors of all restarts
    together (``tau`` of the first, as ``identification._pipeline._simulation_order`` in its
    effective-samples form; AIC and that form whatever ``criterion`` and ``rule`` say).
    """
    from identification._criteria import autocorrelation_time
    from identification._filter import lti_states

    y, w = advanced.y, selection.w
    n_t, p = y.shape
    best, best_val = None, np.inf
    for est in orders.estimates:
        if est.order and np.max(np.abs(np.linalg.eigvals(est.Phi))) >= 1.0:
            continue
        errs = [y[s:] - (lti_states(est.Phi, w[s:] @ est.G.T) @ est.H.T + w[s:] @ est.A.T)
                for s in (k * n_t // RESTARTS for k in range(RESTARTS))]
        e = np.concatenate(errs)
        sign, ld = np.linalg.slogdet(e.T @ e / e.shape[0])
        if sign <= 0:
            continue
        val = n_t * ld + 2.0 * autocorrelation_time(errs[0]) * est.order * (p + w.shape[1])
        if val < best_val:
            best, best_val = est, val
    return best


def main() -> int:
    import identification._pipeline as pipeline
    from simulation_structure_probe import replaced

    from bench_simulation_fit import DAISY, SETS, write_figures
    from sippy_unipi.OLSims_methods import select_order_SIM

    from identification import fit_percent, identify
    from identification._output_error import zero_state_simulation

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", default="steamgen,CD_player_arm,powerplant,dryer2,glassfurnace")
    args = ap.parse_args()
    if not DAISY.is_dir():
        print(f"the shared DaISy data ({DAISY}) are not present; nothing to do")
        return 0
    def both(y: np.ndarray, u: np.ndarray, nt: int):
        """enginebench's and SIPPY's models of the first ``nt`` samples, as fit functions."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify(y[:nt], u[:nt], output_names=[f"y{i + 1}" for i in range(y.shape[1])],
                           input_names=[f"u{i + 1}" for i in range(u.shape[1])],
                           basis="linear", delays="auto", focus="simulation")
        um, ym = u[:nt].mean(axis=0), y[:nt].mean(axis=0)
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            a, b, c, d, *_ = select_order_SIM((y[:nt] - ym).T.copy(), (u[:nt] - um).T.copy(),
                                              f=20, weights="CVA", method="AIC", orders=[1, 19])

        def ours(s: int, fitted_state: bool = False) -> np.ndarray:
            m = res.model
            x0 = m.fit_initial_state(y[s:], u[s:]) if fitted_state else None
            return np.atleast_1d(fit_percent(y[s:], m.predict(y[s:], u[s:], horizon=math.inf,
                                                              x0=x0)))

        def peer(s: int) -> np.ndarray:
            sim = zero_state_simulation(a, b, c, d, u[s:] - um)
            return np.atleast_1d(fit_percent(y[s:] - ym, sim))

        return res.order, ours, a.shape[0], peer

    def row(label: str, n: int, ours: np.ndarray, n_peer: int, peer: np.ndarray) -> str:
        return (f"{label}  enginebench (n = {n:2d}) " + " / ".join(f"{x:6.1f}" for x in ours)
                + f"   SIPPY CVA (n = {n_peer:2d}) " + " / ".join(f"{x:6.1f}" for x in peer))

    lines = [f"identify on the first fraction, validate on the last {1 - VALIDATE_FROM:.0%}; "
             "simulation fit % per output (order)"]
    windows = ["", "identify on the first two thirds, validate from each start (zero state there)"]
    restarts = ["", f"the same, the order scored on {RESTARTS} zero-state restarts"]
    for name in args.sets.split(","):
        data = np.loadtxt(DAISY / f"{name}.dat")
        uc, yc = SETS[name]
        u, y = data[:, uc], data[:, yc]
        nv = int(VALIDATE_FROM * u.shape[0])
        for frac in FRACTIONS:
            n, ours, n_peer, peer = both(y, u, int(frac * u.shape[0]))
            lines.append(row(f"{name:14s} {frac:6.1%}", n, ours(nv), n_peer, peer(nv)))
            print(lines[-1], flush=True)
        nt = 2 * u.shape[0] // 3
        starts = [nt] + [int(start * u.shape[0]) for start in STARTS[1:]]
        with replaced(pipeline, "_simulation_order", restart_order):
            by_restarts = both(y, u, nt)
        for block, (n, ours, n_peer, peer) in ((windows, both(y, u, nt)),
                                               (restarts, by_restarts)):
            for s in starts:
                block.append(row(f"{name:14s} from {s / u.shape[0]:6.1%}", n, ours(s), n_peer,
                                 peer(s))
                             + "   enginebench, x0 fitted: "
                             + " / ".join(f"{x:6.1f}" for x in ours(s, fitted_state=True)))
                print(block[-1], flush=True)
    lines += windows + restarts
    write_figures(Path(__file__).with_suffix(".out.txt"),
                  [f"python benchmarks/simulation_split_probe.py --sets {args.sets}", *lines],
                  complete=args.sets == ap.get_default("sets"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
