"""Simulation and one-step fit on the shared DaISy plants against SLICOT n4sid and SIPPY CVA (#13).

Run:  python benchmarks/bench_simulation_fit.py [--sets dryer2,steamgen] [--skip-peers]

Each set of ``../shared/data/daisy`` (column layouts in its README): the first two thirds
identify, the last third validates; fit % = 100 (1 - |y - yhat| / |y - mean y|) on the
validation third (:func:`identification.fit_percent`), the simulation from a zero state
(``predict --horizon inf``), the one-step prediction from a zero state.

* enginebench: ``identify(basis="linear", delays="auto")`` with ``focus="prediction"`` and
  ``focus="simulation"``: the simulation fit, the one-step fit, the order, identification
  seconds;
* SLICOT n4sid through Octave ``control`` (``n4sid(dat, 's', s, 'tol', -1)``: s = 20 block
  rows, or n4sid's largest on a short record; the order at the largest gap of the singular
  values, confirmed "yes"; given up after ``N4SID_TIMEOUT`` s), simulated with the
  measured-input part ``(A, B, C, D)``;
* SIPPY CVA (``select_order_SIM(f=20, weights="CVA", method="AIC", orders=[1, 19])``), with
  the default BLAS threads and with one (its AIC order moves with them on powerplant).

The peers get the identification data less its means and are simulated from a zero state on
the validation data less the same means (the centring enginebench does itself).  Each model is
also scored from the initial state that fits the validation outputs best ("x0 fitted": the
default of MATLAB's ``compare``, ``InitialCondition 'e'``; least squares on ``H Phi^t x0``,
each output weighted by 1 / std, the same rule for every method), which takes the start-up
transient of a record that does not start at rest out of the score; the counts are printed
for both.  The test's ``PEERS`` (and #13's acceptance) are the zero-state figures.  A peer that
is not installed is skipped with a line saying so.  Writes the table to
``benchmarks/bench_simulation_fit.out.txt`` (not on a partial run: ``--sets`` or
``--skip-peers``).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from identification import fit_percent, identify  # noqa: E402
from identification._output_error import (  # noqa: E402
    initial_state_fit, output_weights, zero_state_simulation)

DAISY = ROOT.parent / "shared" / "data" / "daisy"
OUT = Path(__file__).with_suffix(".out.txt")
#: Seconds Octave's n4sid may take on one set.
N4SID_TIMEOUT = 180

#: name -> (input columns, output columns), from shared/data/README.md
SETS = {
    "dryer2": ([1, 2, 3], [4, 5, 6]),
    "steamgen": ([1, 2, 3, 4], [5, 6, 7, 8]),
    "glassfurnace": ([1, 2, 3], [4, 5, 6, 7, 8, 9]),
    "CD_player_arm": ([0, 1], [2, 3]),
    "powerplant": ([1, 2, 3, 4, 5], [6, 7, 8]),
}


@functools.lru_cache(maxsize=None)
def _recorded(name: str) -> np.ndarray:
    data = np.loadtxt(DAISY / f"{name}.dat")
    data.setflags(write=False)  # shared between calls: slices of it are only read
    return data


def load(name: str, y_train: np.ndarray | None = None,
         outputs: list[int] | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """``(u, y, n_train)`` of a shared set; the first two thirds identify.

    ``y_train``, ``(n_train, p)``: identification outputs to use instead of the recorded ones
    (a replicate record, ``benchmarks/simulation_fit_reidentification.py``); the validation
    third is always the recorded one.  ``outputs``: the set's outputs to keep (0-based; None:
    all), for one-output problems (``benchmarks/simulation_fit_single_output.py``);
    ``y_train`` then has those columns.
    """
    data = _recorded(name)
    uc, yc = SETS[name]
    if outputs is not None:
        if not outputs or any(not 0 <= i < len(yc) for i in outputs):
            raise ValueError(f"outputs must be indices in 0..{len(yc) - 1} for {name}; got "
                             f"{outputs}")
        yc = [yc[i] for i in outputs]
    u, y, nt = data[:, uc], data[:, yc], 2 * data.shape[0] // 3
    if y_train is not None:
        y_train = np.asarray(y_train, dtype=float)
        if y_train.shape != (nt, len(yc)):
            raise ValueError(f"y_train must have shape {(nt, len(yc))} for {name}; got "
                             f"{y_train.shape}")
        y = np.concatenate([y_train, y[nt:]])
    return u, y, nt


def enginebench_fit(name: str, focus: str, y_train: np.ndarray | None = None,
                    outputs: list[int] | None = None) -> dict:
    """Simulation and one-step fit of ``identify(..., focus=focus)`` on the validation third.

    ``y_train`` and ``outputs`` as in :func:`load`.
    """
    u, y, nt = load(name, y_train, outputs)
    ins = [f"u{i + 1}" for i in range(u.shape[1])]
    outs = [f"y{i + 1}" for i in range(y.shape[1])]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(y[:nt], u[:nt], output_names=outs, input_names=ins, basis="linear",
                       delays="auto", focus=focus)
    seconds = time.perf_counter() - t0
    yv, uv = y[nt:], u[nt:]
    y_sim = res.model.predict(yv, uv, horizon=math.inf)
    x0 = res.model.fit_initial_state(yv, uv)
    return {"sim": fit_percent(yv, y_sim), "y_sim": y_sim,
            "sim_x0": fit_percent(yv, res.model.predict(yv, uv, horizon=math.inf, x0=x0)),
            "one": fit_percent(yv, res.model.predict(yv, uv, horizon=1)),
            "order": res.order, "seconds": seconds, "delays": list(res.delays.values())}


def _fitted_state_fit(a: np.ndarray, c: np.ndarray, yv: np.ndarray, y_sim: np.ndarray):
    """Fit % of the simulation from the initial state that fits ``yv`` best (compare's 'e').

    ``y_sim`` is the zero-state simulation; the state is fitted as enginebench's
    ``InnovationsModel.fit_initial_state`` fits its own (each output weighted by 1 / std).
    """
    left = initial_state_fit(a, c, yv - y_sim, output_weights(yv))[1]
    return fit_percent(yv, yv - left)


def _centred(name: str, y_train: np.ndarray | None = None,
             outputs: list[int] | None = None):
    u, y, nt = load(name, y_train, outputs)
    um, ym = u[:nt].mean(axis=0), y[:nt].mean(axis=0)
    return u[:nt] - um, y[:nt] - ym, u[nt:] - um, y[nt:] - ym


def sippy_model(ui: np.ndarray, yi: np.ndarray, threads: int | None = None):
    """SIPPY's CVA model ``(a, b, c, d)`` of centred identification data, and its seconds.

    ``ui`` (N, m) and ``yi`` (N, p), less their means; ``threads`` limits the BLAS threads
    (None: the default pool).
    """
    from sippy_unipi.OLSims_methods import select_order_SIM
    from threadpoolctl import threadpool_limits

    t0 = time.perf_counter()
    limit = threadpool_limits(limits=threads) if threads else contextlib.nullcontext()
    with limit, contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a, b, c, d, *_ = select_order_SIM(yi.T.copy(), ui.T.copy(), f=20, weights="CVA",
                                          method="AIC", orders=[1, 19])
    return (a, b, c, d), time.perf_counter() - t0


def sippy_fit(name: str, threads: int | None = None, y_train: np.ndarray | None = None,
              outputs: list[int] | None = None) -> dict:
    """SIPPY's CVA (:func:`sippy_model`) on a set's split; ``threads`` limits the BLAS threads.

    ``y_train`` and ``outputs`` as in :func:`load`.

    Its AIC order is not stable in the BLAS thread count on every set (powerplant: n = 9 with
    two threads, n = 3 with one), so the benchmark runs it both ways.
    """
    ui, yi, uv, yv = _centred(name, y_train, outputs)
    (a, b, c, d), seconds = sippy_model(ui, yi, threads)
    y_sim = zero_state_simulation(a, b, c, d, uv)
    return {"sim": fit_percent(yv, y_sim), "y_sim": y_sim, "order": a.shape[0],
            "sim_x0": _fitted_state_fit(a, c, yv, y_sim), "seconds": seconds}


def n4sid_model(ui: np.ndarray, yi: np.ndarray):
    """SLICOT n4sid's model ``(a, b, c, d)`` of centred identification data through Octave
    (see the module docstring), and its seconds; ``ui`` (N, m) and ``yi`` (N, p)."""
    p, m = yi.shape[1], ui.shape[1]
    # 20 block rows (SIPPY's f), fewer where the record is too short for them (n4sid's own
    # default, (N + 1) / (2 (m + p + 1)), is the most it allows)
    s = min(20, (yi.shape[0] + 1) // (2 * (m + p + 1)))
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        np.savetxt(t / "y.txt", yi)
        np.savetxt(t / "u.txt", ui)
        (t / "run.m").write_text(
            "pkg load control\n"
            "y = load('y.txt'); u = load('u.txt');\n"
            f"sys = n4sid(iddata(y, u, 1), 's', {s}, 'tol', -1);\n"
            "[a, b, c, d] = ssdata(sys);\n"
            "save('-ascii', 'a.txt', 'a'); save('-ascii', 'b.txt', 'b');\n"
            "save('-ascii', 'c.txt', 'c'); save('-ascii', 'd.txt', 'd');\n")
        t0 = time.perf_counter()
        # the order is confirmed interactively by SLICOT's IB01OY: answer "yes"
        try:
            subprocess.run(["octave", "--no-gui", "--quiet", "run.m"], input="yes\n", cwd=tmp,
                           capture_output=True, text=True, timeout=N4SID_TIMEOUT)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"n4sid did not finish in {N4SID_TIMEOUT} s") from None
        seconds = time.perf_counter() - t0
        if not (t / "a.txt").exists():
            raise RuntimeError("n4sid gave no model")
        a = np.atleast_2d(np.loadtxt(t / "a.txt"))
        n = a.shape[0]
        b = np.loadtxt(t / "b.txt").reshape(n, -1)[:, :m]
        c = np.loadtxt(t / "c.txt").reshape(p, n)
        d = np.loadtxt(t / "d.txt").reshape(p, -1)[:, :m]
    return (a.reshape(n, n), b, c, d), seconds


def n4sid_fit(name: str, y_train: np.ndarray | None = None,
              outputs: list[int] | None = None) -> dict:
    """SLICOT n4sid (:func:`n4sid_model`) on a set's split; ``y_train`` and ``outputs`` as in
    :func:`load`."""
    ui, yi, uv, yv = _centred(name, y_train, outputs)
    (a, b, c, d), seconds = n4sid_model(ui, yi)
    y_sim = zero_state_simulation(a, b, c, d, uv)
    return {"sim": fit_percent(yv, y_sim), "y_sim": y_sim, "order": a.shape[0],
            "seconds": seconds, "sim_x0": _fitted_state_fit(a, c, yv, y_sim)}


def write_figures(path: Path, lines: list[str], complete: bool) -> None:
    """``lines`` into ``path`` when the run was ``complete``; else say it was left as it was.

    The file is written beside ``path`` and renamed over it, so an interrupted run never
    leaves a half-written table.  Shared by the DaISy scripts of #13.
    """
    shown = path.relative_to(ROOT)
    if not complete:
        print(f"(a partial run: {shown} not rewritten)")
        return
    with tempfile.NamedTemporaryFile("w", dir=path.parent, prefix=f".{path.name}.",
                                     delete=False, encoding="utf-8") as tmp:
        tmp.write("\n".join(lines) + "\n")
    os.replace(tmp.name, path)
    print(f"wrote {shown}")


def missing_for_peers() -> str | None:
    """What a script that compares with SIPPY lacks here: the DaISy data or SIPPY (None: nothing).

    For ``simulation_fit_uncertainty.py`` and ``simulation_fit_reidentification.py``, which
    need both (this script runs without SIPPY and says so).
    """
    if not DAISY.is_dir():
        return "the shared DaISy data (../shared/data/daisy) are not present"
    try:
        import sippy_unipi  # noqa: F401  (installed?)
    except ImportError:
        return "sippy_unipi is not installed (pip install 'enginebench[compare]')"
    return None


def chosen_sets(text: str) -> list[str]:
    """The set names of a ``--sets`` argument (comma-separated); exits naming any unknown one."""
    names = text.split(",")
    unknown = sorted(set(names) - set(SETS))
    if unknown:
        sys.exit(f"--sets: unknown {unknown}; expected some of {list(SETS)}")
    return names


def _fmt(v) -> str:
    # a diverging simulation (an unstable model) prints as its order of magnitude
    return " / ".join(f"{x:.1f}" if abs(x) < 1e4 else f"{x:.1e}" for x in np.atleast_1d(v))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", default=",".join(SETS))
    ap.add_argument("--skip-peers", action="store_true")
    args = ap.parse_args()
    if not DAISY.is_dir():
        print("the shared DaISy data (../shared/data/daisy) are not present; nothing to do")
        return 0
    peers = []
    if not args.skip_peers:
        try:
            import sippy_unipi  # noqa: F401
            peers.append(("SIPPY CVA", sippy_fit))
            if (os.cpu_count() or 1) > 1:
                peers.append(("SIPPY CVA, 1 thread", lambda name: sippy_fit(name, threads=1)))
        except ImportError:
            print("sippy_unipi is not installed (pip install 'enginebench[compare]'); "
                  "SIPPY skipped")
        if shutil.which("octave"):
            peers.append(("SLICOT n4sid", n4sid_fit))
        else:
            print("octave is not installed (apt-get install octave octave-control); n4sid skipped")
    lines = ["set        focus       sim fit % per output (order, s)            one-step fit %"]
    ours: dict[tuple[str, str], np.ndarray] = {}
    best_peer: dict[str, np.ndarray] = {}
    ours_x0: dict[tuple[str, str], np.ndarray] = {}
    best_peer_x0: dict[str, np.ndarray] = {}
    for name in args.sets.split(","):
        for focus in ("prediction", "simulation"):
            try:
                r = enginebench_fit(name, focus)
                ours[name, focus] = np.atleast_1d(r["sim"])
                ours_x0[name, focus] = np.atleast_1d(r["sim_x0"])
                lines.append(f"{name:<14} enginebench {focus:<10} sim {_fmt(r['sim'])} "
                             f"(n = {r['order']}, delays {r['delays']}, {r['seconds']:.2f} s) | "
                             f"one-step {_fmt(r['one'])} | x0 fitted {_fmt(r['sim_x0'])}")
            except Exception as exc:  # report and go on: the table says which set failed
                lines.append(f"{name:<14} enginebench {focus:<10} FAILED: "
                             f"{type(exc).__name__}: {exc}")
            print(lines[-1], flush=True)
        for label, fn in peers:
            try:
                r = fn(name)
                sim = np.atleast_1d(r["sim"])
                best_peer[name] = np.maximum(best_peer.get(name, sim), sim)
                sim_x0 = np.atleast_1d(r["sim_x0"])
                best_peer_x0[name] = np.maximum(best_peer_x0.get(name, sim_x0), sim_x0)
                lines.append(f"{name:<14} {label:<22} sim {_fmt(r['sim'])} "
                             f"(n = {r['order']}, {r['seconds']:.2f} s) | "
                             f"x0 fitted {_fmt(r['sim_x0'])}")
            except Exception as exc:
                lines.append(f"{name:<14} {label:<22} FAILED: {type(exc).__name__}: {exc}")
            print(lines[-1], flush=True)
    if best_peer:
        for focus in ("prediction", "simulation"):
            for mine, peer, how in ((ours, best_peer, "zero state"),
                                    (ours_x0, best_peer_x0, "x0 fitted")):
                hits = [np.round(mine[k, focus], 1) >= np.round(peer[k], 1)
                        for k in peer if (k, focus) in mine]
                total = sum(h.size for h in hits)
                lines.append(f"focus {focus}, {how}: {sum(int(h.sum()) for h in hits)} of "
                             f"{total} outputs at or above the better peer (as printed, to 0.1)")
                print(lines[-1])
    write_figures(OUT, ["python benchmarks/bench_simulation_fit.py", *lines],
                  complete=not args.skip_peers and args.sets == ",".join(SETS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
