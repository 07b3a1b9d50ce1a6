"""Would a full output-error refinement lift enginebench's simulation fit to the peers' (#13)?

For each shared DaISy set (split and fit % as ``benchmarks/bench_simulation_fit.py``: first two
thirds identify, last third validates, simulation from a zero state) it identifies with
``identify(basis="linear", delays="auto", focus="simulation")`` (today: ``G``, the feed-through
and ``x0`` by least squares on the simulation error given CVA's ``Phi`` and ``H``) and then
refines *every* deterministic parameter -- ``Phi``, ``G``, ``H``, the feed-through columns of
``A`` and ``x0``, fully parametrised -- on the same criterion, the weighted simulation error of
the identification data (``scipy.optimize.least_squares``, trust-region reflective, Jacobian by
finite differences, ``--evaluations`` steps).  It prints the validation fits of both against the
better peer (the figures recorded in ``tests/identification/test_simulation_fit_daisy.py``), the
refined ``Phi``'s spectral radius and the seconds spent.  A probe of the "prediction-error
refinement of the output error" the issue names, not an option of ``identify``.

Then a guard that uses the identification data only: the same identification and refinement on
its first three quarters, both simulated on its last quarter; the refinement is kept when it
lowers ``ln det`` of that hold-out's simulation-error covariance and the refined ``Phi`` (on all
the identification data) is stable (``guarded``; a set too short for the inner split keeps
today's model).

Run:  python benchmarks/simulation_oe_probe.py [--sets dryer2,glassfurnace] [--evaluations 25]
      (about a minute; output: benchmarks/simulation_oe_probe.out.txt)
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "identification"))


def refine(model, y: np.ndarray, u: np.ndarray, evaluations: int):
    """``(Phi, G, H, A)`` minimising the weighted simulation error of ``y`` from ``model``'s."""
    from scipy import optimize

    from identification import lti_states

    w = model.model_inputs(u)
    yc = y - model.output_offset
    n, p, m = model.n_states, model.n_outputs, model.n_inputs
    fa = np.flatnonzero(np.any(model.A != 0, axis=0))
    scale = 1.0 / yc.std(axis=0)
    sizes = [n * n, n * m, p * n, p * fa.size, n]

    def unpack(th: np.ndarray):
        parts = np.split(th, np.cumsum(sizes)[:-1])
        a = np.zeros((p, m))
        a[:, fa] = parts[3].reshape(p, fa.size)
        return (parts[0].reshape(n, n), parts[1].reshape(n, m), parts[2].reshape(p, n), a,
                parts[4])

    def residuals(th: np.ndarray) -> np.ndarray:
        phi, g, h, a, x0 = unpack(th)
        with np.errstate(all="ignore"):
            e = (yc - lti_states(phi, w @ g.T, x0) @ h.T - w @ a.T) * scale
        return np.nan_to_num(e.ravel(), nan=1e6, posinf=1e6, neginf=-1e6)

    th0 = np.concatenate([model.Phi.ravel(), model.G.ravel(), model.H.ravel(),
                          model.A[:, fa].ravel(), np.zeros(n)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = optimize.least_squares(residuals, th0, method="trf", x_scale="jac",
                                     max_nfev=evaluations)
    return unpack(res.x)[:4], float(0.5 * residuals(th0) @ residuals(th0)), float(res.cost)


def _identify(y: np.ndarray, u: np.ndarray):
    from identification import identify

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(y, u, output_names=[f"y{i + 1}" for i in range(y.shape[1])],
                        input_names=[f"u{i + 1}" for i in range(u.shape[1])], basis="linear",
                        delays="auto", focus="simulation").model


def _simulate(model, pars, u: np.ndarray) -> np.ndarray:
    from identification import lti_states

    phi, g, h, a = pars
    w = model.model_inputs(u)
    with np.errstate(all="ignore"):
        return lti_states(phi, w @ g.T) @ h.T + w @ a.T + model.output_offset


def _ln_det(y: np.ndarray, yhat: np.ndarray) -> float:
    e = y - yhat
    if not np.all(np.isfinite(e)):
        return float("inf")
    sign, ld = np.linalg.slogdet(np.atleast_2d(np.cov(e.T)))
    return float(ld) if sign > 0 else float("inf")


def _guard(y: np.ndarray, u: np.ndarray, evaluations: int) -> tuple[float, float] | None:
    """``ln det`` on the identification data's last quarter of today's and the refined model,
    both identified on its first three quarters; None when that is too short."""
    from identification import DataError

    ni = 3 * y.shape[0] // 4
    try:
        m = _identify(y[:ni], u[:ni])
    except DataError:
        return None
    pars, _, _ = refine(m, y[:ni], u[:ni], evaluations)
    return (_ln_det(y[ni:], m.predict(y[ni:], u[ni:], horizon=math.inf)),
            _ln_det(y[ni:], _simulate(m, pars, u[ni:])))


def main() -> None:
    from test_simulation_fit_daisy import DAISY, LAYOUT, PEERS

    from identification import fit_percent

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", default=",".join(LAYOUT))
    ap.add_argument("--evaluations", type=int, default=25)
    args = ap.parse_args()
    if not DAISY.is_dir():
        sys.exit(f"no DaISy data at {DAISY}")
    print(f"{'set':14s} {'n':>3s}  {'today':28s} {'output-error refined':28s} "
          f"{'better peer':28s} {'rho':>6s} {'cost':>15s} {'s':>5s}")
    guarded = []
    for name in args.sets.split(","):
        uc, yc = LAYOUT[name]
        data = np.loadtxt(DAISY / f"{name}.dat")
        u, y = data[:, uc], data[:, yc]
        nt = 2 * data.shape[0] // 3
        m = _identify(y[:nt], u[:nt])
        today = fit_percent(y[nt:], m.predict(y[nt:], u[nt:], horizon=math.inf))
        t0 = time.perf_counter()
        pars, c0, c1 = refine(m, y[:nt], u[:nt], args.evaluations)
        seconds = time.perf_counter() - t0
        sim = _simulate(m, pars, u[nt:])
        refined = fit_percent(y[nt:], np.nan_to_num(sim, nan=0.0, posinf=0.0, neginf=0.0))
        peers = [f for f, _ in PEERS[name]]

        def cells(fits) -> str:
            return " ".join(f"{f:6.1f}{'*' if f >= pk else ' '}" for f, pk in zip(fits, peers))

        rho = float(np.max(np.abs(np.linalg.eigvals(pars[0]))))
        guard = _guard(y[:nt], u[:nt], args.evaluations)
        keep = guard is not None and guard[1] < guard[0] and rho < 1.0
        guarded.append((name, guard, keep, refined if keep else today, peers))
        print(f"{name:14s} {m.n_states:3d}  {cells(today):28s} {cells(refined):28s} "
              f"{' '.join(f'{pk:6.1f} ' for pk in peers):28s} {rho:6.3f} "
              f"{c0:7.1f}->{c1:7.1f} {seconds:5.1f}", flush=True)
    print("\n* at or above the better peer; rho: spectral radius of the refined Phi; cost: half "
          "the sum of squared weighted simulation errors on the identification data, before -> "
          "after")
    print("\nguarded (inner hold-out: ln det of the last quarter's simulation error, today -> "
          "refined; kept when lower and the refined Phi is stable):")
    passed = total = 0
    for name, guard, keep, fits, peers in guarded:
        hold = "too short" if guard is None else f"{guard[0]:8.2f} -> {guard[1]:8.2f}"
        print(f"{name:14s} {hold:22s} {'refined' if keep else 'today  '} "
              + " ".join(f"{f:6.1f}{'*' if f >= pk else ' '}" for f, pk in zip(fits, peers)))
        passed += sum(f >= pk for f, pk in zip(fits, peers))
        total += len(peers)
    print(f"outputs at or above the better peer: {passed} of {total}")


if __name__ == "__main__":
    main()
